"""Output paths and interrupts: one line and exit 2 for a bad path, never over an input,
atomic files, SIGTERM and SIGINT leave a well-formed partial result marked as such."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from gearcore.app.cli import main

ROOT = Path(__file__).resolve().parents[2]
TWO_STAGE = ROOT / "system_models" / "two_stage_spur"
SPEC = ROOT / "examples" / "seed004_stage2_chipped.toml"


def _one_line_exit_2(capsys, argv, *needles):
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("gearcosim: error: "), err
    for n in needles:
        assert n in err[0], err[0]


def test_tvms_refuses_to_write_over_its_input(capsys, tmp_path):
    spec = tmp_path / "s.toml"
    spec.write_text(SPEC.read_text())
    before = spec.read_bytes()
    _one_line_exit_2(capsys, ["tvms", str(spec), "--out", str(spec)], "--out", "is the input")
    assert spec.read_bytes() == before


@pytest.mark.parametrize("argv, needles", [
    (["tvms", str(SPEC), "--out", "."], ("--out", "folder")),
    (["tvms", str(SPEC), "--out", "{tmp}/nowhere/t.csv"], ("--out", "does not exist")),
    (["tvms", str(SPEC), "--out", "{tmp}/t.csv", "--plot", "{tmp}/nowhere/t.png"], ("--plot", "does not exist")),
    (["tvms", str(SPEC), "--out", "{tmp}/t.csv", "--plot", "{tmp}/t.txt"], ("--plot", ".png, .svg, .pdf")),
    (["run", str(TWO_STAGE), "--out", str(TWO_STAGE / "system.toml")], ("--out", "is the input")),
    (["run", str(TWO_STAGE), "--out", "{tmp}/r.csv", "--plot", "{tmp}/afile"], ("--plot", "exists as a file")),
    (["build-fmus", "--out", "{tmp}/afile"], ("--out", "exists as a file")),
    (["demo", "--out", "{tmp}/afile"], ("--out", "exists as a file")),
    (["export-ssp", str(TWO_STAGE), "--out", "{tmp}"], ("--out", "folder")),
], ids=["dot", "missing-folder", "plot-folder", "plot-suffix", "run-over-input", "plot-file",
        "build-fmus-file", "demo-file", "ssp-folder"])
def test_output_path_problems_are_one_line(capsys, tmp_path, argv, needles):
    (tmp_path / "afile").write_text("keep me\n")
    argv = [a.replace("{tmp}", str(tmp_path)) for a in argv]
    _one_line_exit_2(capsys, argv, *needles)
    assert (tmp_path / "afile").read_text() == "keep me\n"


def test_demo_checks_its_arguments_before_creating_anything(capsys, tmp_path):
    out = tmp_path / "demo_out"
    _one_line_exit_2(capsys, ["demo", "--duration", "-1", "--out", str(out)], "--duration")
    assert not out.exists()


def test_analyze_a_non_utf8_file(capsys, tmp_path):
    bad = tmp_path / "bad.csv"
    bad.write_bytes(b"time_s,x\n\xff\xfe\x00\n")
    _one_line_exit_2(capsys, ["analyze", str(bad)], "RESULT", "UTF-8")


def test_analyze_into_a_closed_pipe_has_no_traceback(tmp_path):
    out = tmp_path / "r.csv"
    # 0.6 s: 0.5 s after settling resolves the 14 Hz sidebands (2 Hz bins)
    assert main(["run", str(TWO_STAGE), "--duration", "0.6", "--out", str(out)]) == 0
    cmd = f"{sys.executable} -m gearcore analyze {out} | head -1"
    res = subprocess.run(cmd, shell=True, capture_output=True, text=True, timeout=120)
    assert "Traceback" not in res.stderr and res.stdout.startswith("signal "), res.stderr


@pytest.mark.parametrize("sig, status", [(signal.SIGTERM, 143), (signal.SIGINT, 130)])
def test_an_interrupted_run_leaves_a_marked_partial_result(tmp_path, sig, status):
    """The reference engine stops between chunks (50 ms of simulated time): the CSV is whole
    (every row parses), starts with the partial marker, and its JSON says partial."""
    out = tmp_path / "r.csv"
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    proc = subprocess.Popen([sys.executable, "-m", "gearcore", "run", str(TWO_STAGE), "--duration", "60",
                             "--out", str(out)], stderr=subprocess.PIPE, text=True, env=env)
    # signal once the run has started writing (its temporary CSV exists), not on a timer: a
    # slow machine's start-up (imports, stiffness tables) must not decide the outcome
    deadline = time.monotonic() + 120
    while not list(tmp_path.glob(".r.csv.*.part")) and time.monotonic() < deadline and proc.poll() is None:
        time.sleep(0.05)
    time.sleep(1.0)  # a few chunks computed
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == status, err
    assert f"interrupted by {sig.name}" in err and "Traceback" not in err
    lines = out.read_text().splitlines()
    assert lines[0].startswith(f"# partial result: interrupted by {sig.name} at t = ")
    rows = [ln.split(",") for ln in lines[2:]]
    assert rows and all(len(r) == len(lines[1].split(",")) for r in rows)
    meta = json.loads(out.with_suffix(".json").read_text())
    assert meta["status"] == "partial" and meta["samples"] == len(rows)
    assert not list(tmp_path.glob(".*.part"))  # no temporary file left
