"""``gearcosim report``: the healthy-against-faulty page, its figures, its bad input, and the
page as a real headless browser (Chromium) shows it."""

from __future__ import annotations

import html
import json
import re
import shutil
import subprocess
from pathlib import Path

import pytest

from gearcore.app.cli import main
from gearcore.dynamics.result import SimulationResult
from gearcore.app.plotting import signal_label
from gearcore.app.report import ReportData

TWO_STAGE = str(Path(__file__).resolve().parents[2] / "system_models" / "two_stage_spur")
FIGURES = {"summary", "time", "spectrum", "tsa", "envelope", "stiffness"}


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """0.5 s healthy and chipped runs of the two-stage gearbox (reference engine), once."""
    d = tmp_path_factory.mktemp("report")
    for scen in ("healthy", "chipped"):
        assert main(["run", TWO_STAGE, "--scenario", scen, "--duration", "0.5",
                     "--out", str(d / f"{scen}.csv")]) == 0
    return d


@pytest.fixture(scope="module")
def view(runs):
    return ReportData.build(SimulationResult.from_csv(runs / "chipped.csv"),
                            SimulationResult.from_csv(runs / "healthy.csv"))


@pytest.fixture(scope="module")
def page(runs):
    out = runs / "report.html"
    assert main(["report", str(runs / "chipped.csv"), "--baseline", str(runs / "healthy.csv"),
                 "--out", str(out), "--figures", str(runs / "figures")]) == 0
    return out


@pytest.mark.parametrize("name,text,scale", [
    ("stage2.pinion.y_acceleration_m_per_s2", "stage-2 pinion acceleration y [m/s²]", 1.0),
    ("stage2.dte_m", "stage-2 DTE [µm]", 1e6),
    ("stage1.stiffness_N_per_m", "stage-1 mesh stiffness [N/µm]", 1e-6),
    ("mesh.dte_acceleration_m_per_s2", "mesh DTE acceleration [m/s²]", 1.0),
    ("shaft_mid.torque_N_m", "shaft mid torque [N·m]", 1.0),
    ("motor.speed_rad_per_s", "motor speed [rad/s]", 1.0),
    ("stage2.gear.y_velocity_m_per_s", "stage-2 gear velocity y [mm/s]", 1e3),
    ("time_s", "time [s]", 1.0),
])
def test_signal_label(name, text, scale):
    lab = signal_label(name)
    assert lab.text == text and lab.scale == scale


def test_page_is_self_contained_and_complete(page):
    text = page.read_text(encoding="utf-8")
    # nothing fetched at view time
    assert not re.search(r"""(src|href)\s*=\s*['"]?(https?:|//)""", text, re.I)
    assert "<script" not in text.lower() and "<link" not in text.lower()
    imgs = re.findall(r"<img src='data:image/png;base64,", text)
    assert len(imgs) == len(FIGURES)
    assert {m for m in re.findall(r"<figure id='fig-(\w+)'", text)} == FIGURES
    # provenance from the JSON sidecar
    for word in ("two_stage_spur", "chipped", "healthy", "reference", "chipping on pinion tooth 0",
                 "0.5 s"):
        assert word in text, word
    # units written as people read them
    assert "m/s²" in text and "µm" in text and "m_per_s2</td>" not in text


def test_table_flags_the_fault(view):
    rows = {r["name"]: r for r in view.table()}
    fm4 = rows["FM4: kurtosis of the difference signal (about 3 healthy)"]
    assert fm4["ratio"] > 5 and fm4["flag"]
    sb = rows["sidebands of 1 × f_m, Σ n = ±1..3"]
    assert sb["dB"] is not None
    assert view.tooth == 0 and view.gear_name == "pinion" and view.mesh == "stage2"
    # the tooth span starts where tooth 0 enters the mesh, about 1.8 pitches (contact ratio)
    lo, hi = view.tooth_span_deg
    assert 0.0 <= lo < 2.0 and 10.0 < hi < 25.0
    # the difference signal peaks within the faulty tooth's span
    import numpy as np
    peak = np.degrees(view.tsa.angle_rad[np.argmax(np.abs(view.difference))])
    assert lo - 2.0 <= peak <= hi + 2.0
    # the tooth passes are once per revolution of the stage-2 pinion (13.997 Hz)
    assert np.allclose(np.diff(view.passes), 1 / view.fr, rtol=2e-3)


def test_at_a_glance_bullets_name_their_mesh(view):
    """Both meshes have lines of the same names (1 × f_m, its sidebands): each change bullet
    says which mesh it belongs to, so no two bullets read alike."""
    meshes = [m.mesh for m in view.signature.meshes]
    assert meshes == ["stage1", "stage2"]
    changes = view.findings()[2:]
    assert len(changes) == 4  # the four largest changes against the baseline
    for text in changes:
        assert any(text.startswith(f"{m}, ") for m in meshes), text
    assert len(set(changes)) == len(changes)
    rows = view.table()
    assert {r["mesh"] for r in rows} == set(meshes)


def _label_boxes(fig):
    """Window extents of every axes' title and axis labels, as matplotlib's renderer draws them."""
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    out = []
    for i, ax in enumerate(fig.axes):
        for what, t in (("ylabel", ax.yaxis.label), ("xlabel", ax.xaxis.label), ("title", ax.title)):
            if t.get_text() and t.get_visible():
                out.append((f"axes {i} {what} {t.get_text()!r}", t.get_window_extent(renderer)))
    return out


@pytest.mark.parametrize("key", sorted(FIGURES))
def test_figure_labels_do_not_overlap(view, key):
    import matplotlib.pyplot as plt

    from gearcore.app import plotting
    from gearcore.app.report import FIGURES as REPORT_FIGURES

    fn = dict((k, f) for k, f, _ in REPORT_FIGURES)[key]
    fig = getattr(plotting, fn)(view)
    try:
        boxes = _label_boxes(fig)
        clashes = [(a, b) for i, (a, ba) in enumerate(boxes) for b, bb in boxes[i + 1:] if ba.overlaps(bb)]
        assert not clashes, clashes
    finally:
        plt.close(fig)


def test_envelope_labels_every_shown_shaft_harmonic(view):
    """Fig. 5 marks n × f_r up to the axis' end, and every mark has its visible label."""
    import math

    import matplotlib.pyplot as plt

    from gearcore.app.plotting import envelope_figure

    fig = envelope_figure(view)
    try:
        ax = fig.axes[0]
        fig.canvas.draw()
        renderer = fig.canvas.get_renderer()
        labels = [t for t in ax.texts if t.get_gid() == "harmonic-label"]
        shown = math.floor(ax.get_xlim()[1] / view.fr)
        assert shown == 12  # the axis spans 12.5 f_r
        assert [t.get_text() for t in labels] == [f"{n}×" for n in range(1, shown + 1)]
        legend = ax.get_legend().get_window_extent(renderer)
        inside = ax.get_window_extent(renderer)
        for t in labels:
            box = t.get_window_extent(renderer)
            assert not box.overlaps(legend), t.get_text()
            assert inside.x0 <= box.x0 and box.x1 <= inside.x1 and box.y1 <= inside.y1, t.get_text()
    finally:
        plt.close(fig)


def test_figures_have_titles_and_labelled_axes(page):
    files = sorted(p.name for p in (page.parent / "figures").iterdir())
    assert files == sorted(f"{k}.{e}" for k in FIGURES for e in ("png", "svg"))
    svg = (page.parent / "figures" / "time.svg").read_text()
    assert "stage-2 pinion acceleration y [m/s²]" in svg and "pinion tooth 0" in svg


def test_run_and_tvms_plots_use_the_labels(runs, tmp_path):
    from gearcore.app.report import plot_result
    files = plot_result(SimulationResult.from_csv(runs / "chipped.csv"), tmp_path / "plots")
    names = {p.name for p in files}
    sig = "stage2.pinion.y_acceleration_m_per_s2"
    assert names == {f"{sig}_{k}.{e}" for k in ("time", "spectrum") for e in ("png", "svg")}
    svg = (tmp_path / "plots" / f"{sig}_time.svg").read_text()
    assert "stage-2 pinion acceleration y [m/s²]" in svg and "stage-2 DTE [µm]" in svg
    spec = Path(__file__).resolve().parents[2] / "examples" / "seed004_stage2_chipped.toml"
    assert main(["tvms", str(spec), "--out", str(tmp_path / "t.csv"), "--plot", str(tmp_path / "t.png"),
                 "--points-per-mesh", "20"]) == 0
    assert (tmp_path / "t.png").stat().st_size > 10_000
    assert "mesh stiffness k [N/µm]" in (tmp_path / "t.svg").read_text()


def test_bad_input(runs, tmp_path, one_error_line):
    chipped = str(runs / "chipped.csv")
    assert main(["report", str(tmp_path / "missing.csv"), "--out", str(tmp_path / "r.html")]) == 2
    assert "missing.csv" in one_error_line()
    assert main(["report", chipped, "--baseline", str(tmp_path / "none.csv"),
                 "--out", str(tmp_path / "r.html")]) == 2
    assert "--baseline" in one_error_line()
    # a baseline of another system
    other = tmp_path / "other.csv"
    shutil.copy(runs / "healthy.csv", other)
    meta = json.loads((runs / "healthy.json").read_text())
    meta["system"] = "helical_spall"
    other.with_suffix(".json").write_text(json.dumps(meta))
    assert main(["report", chipped, "--baseline", str(other), "--out", str(tmp_path / "r.html")]) == 2
    assert "helical_spall" in one_error_line()
    # unwritable outputs: a missing folder, a folder, a file under a regular file
    for out in (tmp_path / "no" / "r.html", tmp_path, other / "r.html"):
        assert main(["report", chipped, "--out", str(out)]) == 2
        assert "--out" in one_error_line()
    assert main(["report", chipped, "--signal", "nope", "--out", str(tmp_path / "r.html")]) == 2
    assert "nope" in one_error_line()


# ---------------------------------------------------------------------------------------
# The page in a real headless browser
# ---------------------------------------------------------------------------------------

PROBE = """<script>
window.__errors = [];
window.addEventListener('error', e => window.__errors.push(String(e.message || e.target && e.target.src || e)), true);
window.addEventListener('load', () => {
  const out = {errors: window.__errors, figures: [...document.images].map(im => ({
    figure: im.closest('figure') ? im.closest('figure').id : null,
    complete: im.complete, width: im.naturalWidth, height: im.naturalHeight,
    alt: im.alt, title: im.dataset.title || '', axes: JSON.parse(im.dataset.axes || '[]'),
    caption: im.closest('figure') && im.closest('figure').querySelector('figcaption') ?
             im.closest('figure').querySelector('figcaption').textContent : ''})),
    tables: document.querySelectorAll('table').length,
    flagged: document.querySelectorAll('#indicators tr.flag').length};
  const pre = document.createElement('pre'); pre.id = 'probe'; pre.textContent = JSON.stringify(out);
  document.body.appendChild(pre);
  %s
});
</script>"""


def _chromium():
    exe = shutil.which("chromium") or shutil.which("chromium-browser")
    if exe is None:
        pytest.fail("chromium is not installed: the report's browser test needs it "
                    "(apt-get install -y chromium; .ci/run installs it)")
    return exe


def _browse(url: str, profile: Path, *extra) -> subprocess.CompletedProcess:
    profile.mkdir(parents=True, exist_ok=True)
    cmd = [_chromium(), "--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
           "--disable-component-update", "--disable-sync", "--no-first-run", "--disable-extensions",
           f"--user-data-dir={profile}", "--enable-logging=stderr", "--v=0",
           "--virtual-time-budget=10000", *extra, url]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=120)


def _console_lines(stderr: str) -> list:
    return [ln for ln in stderr.splitlines() if "CONSOLE" in ln or "Uncaught" in ln]


def _probe(page: Path, tmp: Path, extra_js: str = "") -> tuple:
    copy = tmp / f"probe_{len(extra_js)}.html"
    copy.write_text(page.read_text(encoding="utf-8").replace("</body>", PROBE % extra_js + "</body>"),
                    encoding="utf-8")
    run = _browse(copy.as_uri(), tmp / f"profile_probe_{len(extra_js)}", "--dump-dom")
    assert run.returncode == 0, run.stderr[-2000:]
    m = re.search(r'<pre id="probe">(.*?)</pre>', run.stdout, re.S)
    assert m, "the probe script did not run: " + run.stdout[-500:]
    return json.loads(html.unescape(m.group(1))), run


def test_page_in_headless_chromium(page, tmp_path):
    # the console scan sees a console message, so a silent pass is impossible
    _, run = _probe(page, tmp_path, "console.error('probe-console-error');")
    assert any("probe-console-error" in ln for ln in _console_lines(run.stderr)), run.stderr[-2000:]

    data, run = _probe(page, tmp_path)
    assert not data["errors"], data["errors"]
    assert not _console_lines(run.stderr), _console_lines(run.stderr)
    figs = data["figures"]
    assert {f["figure"] for f in figs} == {f"fig-{k}" for k in FIGURES}
    for f in figs:
        assert f["complete"] and f["width"] > 500 and f["height"] > 200, f["figure"]
        assert f["title"] and f["title"] in f["alt"] and f["title"] in f["caption"], f["figure"]
        assert f["axes"], f["figure"]
        for ax in f["axes"]:
            assert ax["xlabel"] and ax["ylabel"], (f["figure"], ax)
            assert "[" in ax["ylabel"] and "]" in ax["ylabel"], (f["figure"], ax)
            assert "_per_" not in ax["ylabel"] + ax["xlabel"] and " um" not in ax["ylabel"]
    assert data["tables"] >= 2 and data["flagged"] >= 3

    # the page itself: no console output at all, and a screenshot kept as an artefact
    shot = tmp_path / "report_screenshot.png"
    run = _browse(page.as_uri(), tmp_path / "profile_page", f"--screenshot={shot}",
                  "--window-size=1400,7000", "--hide-scrollbars")
    assert run.returncode == 0, run.stderr[-2000:]
    assert not _console_lines(run.stderr), _console_lines(run.stderr)
    assert shot.stat().st_size > 100_000
    print(f"\nreport screenshot: {shot}\nreport page: {page}")


def test_fault_identity_is_read_as_data():
    from gearcore.base.errors import ParameterError
    from gearcore.app.report import parse_faults

    info = {"meshes": {"stage2": {"faults": [{"kind": "chipping", "gear": "pinion", "tooth": 0}]},
                       "stage1": {"faults": []}}}
    assert parse_faults(info) == [("stage2", "pinion", 0, "chipping")]
    with pytest.raises(ParameterError, match=r"meshes\.stage2\.faults\[0\]"):
        parse_faults({"meshes": {"stage2": {"faults": ["chipping on pinion tooth 0"]}}})
