"""``gearcosim run`` and ``gearcosim analyze``: outputs, overrides, bad input, partial runs."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from gearcore.app.cli import main
from gearcore.dynamics.result import SimulationResult

TWO_STAGE = str(Path(__file__).resolve().parents[2] / "system_models" / "two_stage_spur")


@pytest.fixture(scope="module")
def healthy_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("run") / "healthy.csv"
    plots = out.parent / "plots"
    assert main(["run", TWO_STAGE, "--scenario", "healthy", "--duration", "0.3", "--out", str(out),
                 "--plot", str(plots)]) == 0
    return out


def test_run_writes_the_documented_columns(healthy_run):
    header = healthy_run.read_text().splitlines()[0].split(",")
    assert header[0] == "time_s"
    for mesh in ("stage1", "stage2"):
        for col in ("dte_m", "force_N", "stiffness_N_per_m"):
            assert f"{mesh}.{col}" in header
    assert "stage2.pinion.y_acceleration_m_per_s2" in header
    assert "motor.speed_rad_per_s" in header
    r = SimulationResult.from_csv(healthy_run)
    # default sample rate: seed 004's 25.6 kHz
    assert r.sample_rate == pytest.approx(25600.0, rel=1e-6)  # CSV time column, 11 digits
    assert r.time.size == int(0.3 * 25600)
    meta = json.loads(healthy_run.with_suffix(".json").read_text())
    assert meta["status"] == "complete" and meta["scenario"] == "healthy"
    # GMF1 = 1399.74 Hz (seed 004 sec. 3.2), GMF2 = 36/100 of it
    assert meta["meshes"]["stage1"]["mesh_frequency_Hz"] == pytest.approx(1399.74, abs=1e-3)
    assert meta["meshes"]["stage2"]["mesh_frequency_Hz"] == pytest.approx(503.9064, abs=1e-3)


def test_run_plots(healthy_run):
    pngs = sorted((healthy_run.parent / "plots").glob("*.png"))
    assert len(pngs) == 2 and all(p.stat().st_size > 20_000 for p in pngs)


def test_analyze_text_and_json(healthy_run, capsys):
    capsys.readouterr()
    assert main(["analyze", str(healthy_run), "--mesh", "stage2"]) == 0
    text = capsys.readouterr().out
    assert "mesh stage2" in text and "503.906" in text and "fm4" in text
    assert main(["analyze", str(healthy_run), "--signal", "stage2.dte_m", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["signal"] == "stage2.dte_m"
    assert {m["mesh"] for m in data["meshes"]} == {"stage1", "stage2"}
    assert set(data["meshes"][1]["indicators"]) >= {"rms", "crest_factor", "kurtosis", "fm0", "fm4",
                                                     "m6a", "m8a", "na4", "er", "slf", "ser"}


def test_set_override_scales_the_static_deflection(tmp_path, capsys):
    out = tmp_path / "r.csv"
    assert main(["run", TWO_STAGE, "--duration", "0.15", "--set", "load.torque_N_m=56.896",
                 "--out", str(out)]) == 0
    r = SimulationResult.from_csv(out)
    # twice the seed load: the static mesh force doubles exactly (linear static solution)
    assert r.info["static_mesh_force_N"]["stage2"] == pytest.approx(2 * 448.504, rel=1e-4)
    assert r.info["overrides"] == ["load.torque_N_m=56.896"]


@pytest.mark.parametrize("args,key,allowed", [
    (["--scenario", "nope"], "--scenario", "unknown"),
    (["--set", "load.torque_N_m=abc"], "load.torque_N_m", "must be a number"),
    (["--set", "load.colour=3"], "load.colour", "unknown key for Load"),
    (["--set", "nocomp.x=1"], "nocomp.x", "unknown component"),
    (["--set", "fault[0].depth_mm=1"], "fault[0].depth_mm", "0 fault(s)"),
    (["--set", "stage2.mesh_damping_ratio=-1"], "stage2.mesh_damping_ratio", ">= 0"),
    (["--set", "stage2.pair.teeth=[3,90]"], "stage2.pair.teeth[0]", ">= 5"),
    (["--set", "shaft_mid.stiffness_N_m_per_rad=0"], "shaft_mid.stiffness_N_m_per_rad", "> 0"),
    (["--set", "motor.law=turbo"], "motor.law", "speed_control"),
    (["--set", "stage2.dof=wobble"], "stage2.dof", "lateral"),
    (["--set", "noequals"], "--set", "KEY=VALUE"),
    (["--duration", "-1"], "--duration", "> 0"),
    (["--set", "system.input_speed_rpm=0"], "system.input_speed_rpm", "> 0"),
])
def test_run_bad_input_one_line_exit_2(tmp_path, capsys, args, key, allowed, one_error_line):
    assert main(["run", TWO_STAGE, *args, "--out", str(tmp_path / "r.csv")]) == 2
    line = one_error_line()
    assert key in line and allowed in line and " = " in line
    assert not (tmp_path / "r.csv").exists()


def test_run_missing_system_dir(tmp_path, capsys, one_error_line):
    assert main(["run", str(tmp_path), "--out", str(tmp_path / "r.csv")]) == 2
    assert "system.toml" in one_error_line()


@pytest.mark.parametrize("content,allowed", [
    (b"[system\n", "not valid TOML"),
    (b"[system]\nname = '\xff'\n", "not a UTF-8 text file"),
])
def test_run_unreadable_system_toml(tmp_path, capsys, one_error_line, content, allowed):
    (tmp_path / "system.toml").write_bytes(content)
    assert main(["run", str(tmp_path), "--out", str(tmp_path / "r.csv")]) == 2
    line = one_error_line()
    assert "SYSTEM_DIR" in line and allowed in line


def test_implausible_torque_warns_but_runs(tmp_path, capsys):
    out = tmp_path / "r.csv"
    assert main(["run", TWO_STAGE, "--duration", "0.05", "--set", "load.torque_N_m=5000",
                 "--out", str(out)]) == 0
    err = capsys.readouterr().err
    assert "warning" in err and "contact stress" in err and "MPa" in err
    assert out.exists()


def test_diverging_run_keeps_a_marked_partial_result(tmp_path, capsys, one_error_line):
    # a 1 mg pinion on a 6.56e8 N/m bearing: w = 2.6e7 rad/s, far beyond RK4's stability
    # at the 3.9 us step, so the run must stop by itself
    out = tmp_path / "r.csv"
    assert main(["run", TWO_STAGE, "--duration", "0.1", "--set", "stage2.pinion_mass_kg=1e-6",
                 "--out", str(out)]) == 1
    line = one_error_line()
    assert "partial" in line and "diverged" in line
    text = out.read_text().splitlines()
    assert text[0].startswith("# partial result:")
    r = SimulationResult.from_csv(out)
    assert r.partial and r.time.size < 2560
    assert all(np.all(np.isfinite(v)) for v in r.signals.values())
    assert json.loads(out.with_suffix(".json").read_text())["status"] == "partial"


def test_run_with_the_fmi_engine(tmp_path, capsys):
    # the helical pair (5 FMUs): builds the FMUs when stale, writes the reference engine's
    # mesh columns; the run is short, agreement is tested in tests/cosim
    out = tmp_path / "r.csv"
    system = str(Path(__file__).resolve().parents[2] / "system_models" / "helical_breakage")
    assert main(["run", system, "--scenario", "broken", "--engine", "fmi", "--duration", "0.05",
                 "--out", str(out)]) == 0
    r = SimulationResult.from_csv(out)
    assert r.info["engine"] == "fmi" and not r.partial
    assert {"mesh.dte_m", "mesh.force_N", "mesh.stiffness_N_per_m", "motor.speed_rad_per_s"} <= set(r.signals)
    assert r.time.size == int(0.05 * 25600)
