"""Defaults that depend on the request follow it: the analysis' settling time scales with
--duration, ``--set system.<key>`` changes the run's defaults as the file would, and a
message names the option the user gave."""

from __future__ import annotations

from pathlib import Path

import pytest

import gearcore.scenario
from gearcore.signals.analysis import default_settle
from gearcore.app.cli import main
from gearcore.dynamics.description import load_description
from gearcore.dynamics.result import SimulationResult
from gearcore.app.report import ReportData

TWO_STAGE = Path(__file__).resolve().parents[2] / "system_models" / "two_stage_spur"
#: system.settle_s of two_stage_spur (its system.toml).
SETTLE = 0.1


def test_the_system_settle_is_the_file_value():
    assert load_description(TWO_STAGE).defaults["settle"] == SETTLE


@pytest.mark.parametrize("duration, settle", [(1.0, SETTLE), (0.2, SETTLE), (0.05, 0.025)])
def test_default_settle_is_at_most_half_the_run(duration, settle):
    assert default_settle(SETTLE, duration) == pytest.approx(settle, rel=1e-12)


@pytest.fixture(scope="module")
def short_run(tmp_path_factory):
    """A 0.05 s chipped run (reference engine), shorter than twice the system's settle_s."""
    out = tmp_path_factory.mktemp("short") / "chipped.csv"
    assert main(["run", str(TWO_STAGE), "--scenario", "chipped", "--duration", "0.05",
                 "--out", str(out)]) == 0
    return out


def test_a_short_run_records_a_settle_that_fits_it(short_run):
    r = SimulationResult.from_csv(short_run)
    assert r.info["settle_s"] == pytest.approx(0.025, rel=1e-12)


def test_the_report_of_a_short_run_never_blames_an_option_not_given(short_run, one_error_line):
    """0.05 s is too short for the sideband table: the refusal must not name --settle (the
    old default 0.1 s of a 0.05 s run gave "--settle = 0.1: must lie in [0, 0.05) s")."""
    status = main(["report", str(short_run), "--out", str(short_run.with_suffix(".html"))])
    if status != 0:
        assert "--settle" not in one_error_line()


def test_a_given_settle_is_named_as_given(short_run):
    with pytest.raises(ValueError, match=r"^--settle = 0.06: must lie in \[0, 0.05\) s$"):
        ReportData.build(SimulationResult.from_csv(short_run), settle=0.06)


def test_demo_too_short_names_duration(monkeypatch, tmp_path, one_error_line):
    """gearcosim demo --duration 0.05: one line naming --duration (the FMU runs are replaced
    by the reference engine here; the demo's analysis is the same)."""
    real = gearcore.scenario.run_scenario

    def reference(system_dir, scenario, engine, duration, **kw):
        return real(system_dir, scenario, "reference", duration)

    monkeypatch.setattr(gearcore.scenario, "run_scenario", reference)
    assert main(["demo", "--duration", "0.05", "--out", str(tmp_path / "demo")]) == 2
    line = one_error_line()
    assert line.startswith("gearcosim: error: --duration = 0.05: too short for the demo's analysis"), line
    assert "--settle" not in line


def test_set_system_keys_change_the_run_defaults(tmp_path):
    """--set system.duration_s / sample_rate_Hz are the run's defaults, as in the file."""
    out = tmp_path / "r.csv"
    assert main(["run", str(TWO_STAGE), "--set", "system.duration_s=0.02",
                 "--set", "system.sample_rate_Hz=12800", "--out", str(out)]) == 0
    r = SimulationResult.from_csv(out)
    assert r.sample_rate == pytest.approx(12800.0)
    assert r.time.size == 256  # 0.02 s x 12.8 kHz
    assert r.info["settle_s"] == pytest.approx(0.01, rel=1e-12)  # half of 0.02 s


def test_a_bad_system_override_names_its_key(tmp_path, one_error_line):
    assert main(["run", str(TWO_STAGE), "--set", "system.duration_s=-1",
                 "--out", str(tmp_path / "r.csv")]) == 2
    assert one_error_line() == "gearcosim: error: system.duration_s = -1: must be a number > 0 s"
