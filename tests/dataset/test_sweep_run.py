"""Sweeps on a 2-worker process LocalCluster: the dataset against direct runs, resume,
failed and lost runs, noise, interruption."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from gearcore.signals.analysis import result_signature
from gearcore.dataset import execute_run, load_sweep, open_dataset, run_sweep
from gearcore.dataset.run import add_noise, simulate
from gearcore.dataset.store import signature_columns
from gearcore.dynamics.result import SimulationResult
from gearcore.scenario import run_scenario

ROOT = Path(__file__).resolve().parents[2]
SIGNALS = ["stage2.pinion.y_acceleration_m_per_s2", "stage2.dte_m"]
SMALL = f"""
[sweep]
name = "small"
system = "two_stage_spur"
duration_s = 0.2
settle_s = 0.02
signals = {json.dumps(SIGNALS)}

[[grid]]
scenario = ["healthy"]
"load.torque_N_m" = [20.0, 28.448]

[[grid]]
scenario = ["chipped"]
"fault[0].height_fraction" = [0.3]

[random]
count = 2
seed = 4
[random.params]
"stage2.mesh_damping_ratio" = {{ log_uniform = [0.03, 0.08] }}
"""


@pytest.fixture(scope="module")
def small(tmp_path_factory, client):
    """The small seeded sweep (6 runs) run once on the cluster."""
    d = tmp_path_factory.mktemp("small")
    (d / "sweep.toml").write_text(SMALL)
    spec = load_sweep(d / "sweep.toml")
    summary = run_sweep(spec, d / "ds", client=client, progress=False)
    return spec, summary, d / "ds"


def test_dataset_matches_direct_runs_bit_for_bit(small):
    spec, summary, out = small
    assert (summary.total, summary.computed, summary.failed) == (6, 6, 0)
    ds = open_dataset(out)
    assert len(ds.runs) == 6 and set(ds.runs["status"]) == {"ok"}
    for run in spec.runs():
        direct = run_scenario(run.system_dir, run.scenario, "reference", run.duration, run.set_texts,
                              run.sample_rate)
        sig = ds.signals(run.run_id)
        assert list(sig.columns)[:3] == ["time_s", *SIGNALS]
        assert {"stage2.pinion.angle_rad", "stage2.pinion.tacho_pulse"} <= set(sig.columns)
        np.testing.assert_array_equal(sig["time_s"].to_numpy(), direct.time)
        for s in SIGNALS:  # the same compiled engine on the same input: identical floats
            np.testing.assert_array_equal(sig[s].to_numpy(), direct[s])
        row = ds.runs.set_index("run_id").loc[run.run_id]
        want = signature_columns(result_signature(direct, SIGNALS[0], 0.02).as_dict())
        for k in ("stage2.fm4", "stage2.gmf1-1_m_per_s2", "stage2.kurtosis", "stage1.gmf1_m_per_s2"):
            assert row[k] == want[k]


def test_runs_table_has_parameters_labels_and_units(small):
    _, _, out = small
    ds = open_dataset(out)
    r = ds.runs
    for c in ("run_id", "status", "message", "scenario", "duration_s", "sample_rate_Hz", "load.torque_N_m",
              "stage2.mesh_damping_ratio", "fault_kind", "fault_gear", "fault_tooth",
              "fault[0].height_fraction", "stage2.fm4", "stage2.mesh_frequency_Hz", "wall_time_s"):
        assert c in r.columns, c
    chipped = r[r["scenario"] == "chipped"]
    assert set(chipped["fault_kind"]) == {"chipping"} and set(chipped["fault[0].height_fraction"]) == {0.3}
    assert set(r[r["scenario"] == "healthy"]["fault_kind"]) == {"healthy"}
    m = ds.manifest
    assert m["sweep"] == SMALL and len(m["sweep_sha256"]) == 64
    assert "[components.stage2]" in m["system_description"]
    assert m["versions"]["dask"] and m["versions"]["numpy"] and m["created"]


def test_signals_slice_by_columns_and_time(small):
    spec, _, out = small
    ds = open_dataset(out)
    rid = spec.runs()[0].run_id
    part = ds.signals(rid, columns=["stage2.dte_m"], t0=0.05, t1=0.1)
    assert list(part.columns) == ["time_s", "stage2.dte_m"]
    assert part["time_s"].min() >= 0.05 and part["time_s"].max() < 0.1
    assert len(part) == pytest.approx(0.05 * 25600, abs=1)


def test_resume_recomputes_only_deleted_runs(small, client):
    spec, _, out = small
    ids = [r.run_id for r in spec.runs()]
    stamps = {i: json.loads((out / "records" / f"{i}.json").read_text())["finished_at"] for i in ids}
    mtimes = {i: (out / "records" / f"{i}.json").stat().st_mtime_ns for i in ids}
    (out / "records" / f"{ids[1]}.json").unlink()
    (out / "signals" / f"{ids[4]}.parquet").unlink()  # an ok record without its signals is redone
    summary = run_sweep(spec, out, client=client, progress=False)
    assert (summary.skipped, summary.computed, summary.failed) == (4, 2, 0)
    for i in ids:
        changed = (out / "records" / f"{i}.json").stat().st_mtime_ns != mtimes.get(i)
        assert changed == (i in (ids[1], ids[4])), i
    assert len(open_dataset(out).runs) == 6
    again = run_sweep(spec, out, client=client, progress=False)
    assert again.computed == 0 and again.skipped == 6
    assert stamps[ids[0]] == json.loads((out / "records" / f"{ids[0]}.json").read_text())["finished_at"]


def test_a_diverging_run_is_recorded_failed_and_retried(tmp_path, sweep_file, client):
    spec = load_sweep(sweep_file("""
        [sweep]
        system = "two_stage_spur"
        duration_s = 0.05
        [grid]
        "stage2.pinion_mass_kg" = [1e-6, 0.294]
        """))
    s = run_sweep(spec, tmp_path / "ds", client=client, progress=False)
    assert s.failed == 1
    r = open_dataset(tmp_path / "ds").runs.set_index("stage2.pinion_mass_kg")
    assert r.loc[1e-6, "status"] == "failed" and "diverged" in r.loc[1e-6, "message"]
    assert r.loc[0.294, "status"] == "ok"
    again = run_sweep(spec, tmp_path / "ds", client=client, progress=False)
    assert (again.computed, again.failed) == (1, 1)


def test_a_run_that_kills_its_worker_is_recorded_failed(tmp_path, sweep_file, client):
    spec = load_sweep(sweep_file("""
        [sweep]
        system = "two_stage_spur"
        duration_s = 0.05
        [grid]
        "load.torque_N_m" = [20.0, 25.0]
        """))
    victim = spec.runs()[0].run_id

    def task(run, out, fmu_dir):  # pickled by value: runs on the workers
        if run.run_id == victim:
            os._exit(3)
        return execute_run(run, out, fmu_dir)

    s = run_sweep(spec, tmp_path / "ds", client=client, progress=False, task=task)
    assert s.failed == 1
    r = open_dataset(tmp_path / "ds").runs.set_index("run_id")
    assert r.loc[victim, "status"] == "failed"
    assert "worker process died" in r.loc[victim, "message"]
    assert (r["status"] == "ok").sum() == 1
    client.wait_for_workers(2, timeout=60)


def test_noise_at_the_recorded_seed(tmp_path, sweep_file, client):
    spec = load_sweep(sweep_file("""
        [sweep]
        system = "two_stage_spur"
        duration_s = 0.2
        settle_s = 0.02
        signals = ["stage2.dte_m", "stage2.pinion.y_acceleration_m_per_s2"]
        signal = "stage2.pinion.y_acceleration_m_per_s2"
        [grid]
        scenario = ["chipped"]
        [noise]
        snr_dB = 10.0
        seed = 9
        """))
    run_sweep(spec, tmp_path / "ds", client=client, progress=False)
    ds = open_dataset(tmp_path / "ds")
    (run,) = spec.runs()
    row = ds.runs.iloc[0]
    assert row["noise_seed"] == run.noise_seed and row["noise_snr_dB"] == 10.0
    clean = simulate(run)
    noisy = add_noise({s: clean[s] for s in run.signals}, 10.0, run.noise_seed)
    got = ds.signals(run.run_id)
    for s in run.signals:
        np.testing.assert_array_equal(got[s].to_numpy(), noisy[s])
        snr = 10 * np.log10(np.var(clean[s]) / np.var(noisy[s] - clean[s]))
        assert abs(snr - 10.0) < 0.3
    sig = result_signature(SimulationResult(clean.time, noisy, clean.sample_rate, clean.info),
                           run.signal, run.settle)
    assert row["stage2.fm4"] == sig.mesh("stage2").indicators["fm4"]


def test_fmi_engine_on_the_cluster(tmp_path, sweep_file, client):
    spec = load_sweep(sweep_file("""
        [sweep]
        system = "helical_breakage"
        engine = "fmi"
        duration_s = 0.02
        signals = ["mesh.dte_m"]
        [grid]
        scenario = ["healthy", "broken"]
        """))
    s = run_sweep(spec, tmp_path / "ds", client=client, progress=False, fmu_dir=tmp_path / "fmus")
    ds = open_dataset(tmp_path / "ds")
    assert s.failed == 0, list(ds.runs["message"])
    assert set(ds.runs["engine"]) == {"fmi"} and len(ds.runs) == 2
    rid = spec.runs()[1].run_id
    direct = run_scenario(spec.system_dir, "broken", "fmi", 0.02, fmu_dir=tmp_path / "fmus")
    np.testing.assert_array_equal(ds.signals(rid)["mesh.dte_m"].to_numpy(), direct["mesh.dte_m"])


def _sweep_with_two_records(tmp_path, sweep_file, new_session=False):
    """A 12-run ``gearcosim sweep`` in a child process, once 2 records are written:
    (process, dataset folder, sweep file)."""
    path = sweep_file("""
        [sweep]
        system = "two_stage_spur"
        duration_s = 0.2
        [grid]
        "load.torque_N_m" = [20.0, 21.0, 22.0, 23.0, 24.0, 25.0, 26.0, 27.0, 28.0, 29.0, 30.0, 31.0]
        """)
    out = tmp_path / "ds"
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    proc = subprocess.Popen([sys.executable, "-m", "gearcore", "sweep", str(path), "--out", str(out),
                             "--workers", "2", "--no-progress"], env=env, cwd=tmp_path,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=new_session)
    deadline = time.time() + 120
    while time.time() < deadline and len(list((out / "records").glob("*.json"))) < 2:
        time.sleep(0.05)
    return proc, out, path


def test_sigterm_leaves_a_consistent_dataset(tmp_path, sweep_file, client):
    proc, out, path = _sweep_with_two_records(tmp_path, sweep_file)
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err
    assert "interrupted" in err
    ds = open_dataset(out)
    recs = sorted(p.stem for p in (out / "records").glob("*.json"))
    assert 2 <= len(recs) and sorted(ds.runs["run_id"]) == recs
    import pandas as pd  # the table on disk itself, no repair by open_dataset

    assert sorted(pd.read_parquet(out / "runs.parquet")["run_id"]) == recs
    assert not list(out.rglob("*.tmp"))
    spec = load_sweep(path)
    s = run_sweep(spec, out, client=client, progress=False)
    assert s.skipped == len([r for r in ds.runs["status"] if r == "ok"]) and s.skipped < 12
    assert s.skipped + s.computed == 12 and s.failed == 0


@pytest.mark.parametrize("group", [False, True], ids=["SIGINT", "Ctrl-C of the process group"])
def test_sigint_stops_a_sweep_and_never_hangs(tmp_path, sweep_file, group):
    # one SIGINT was swallowed (the sweep ran to its end, exit 0); a terminal's Ctrl-C, which
    # reaches the workers too, left the main process waiting for ever
    proc, out, _ = _sweep_with_two_records(tmp_path, sweep_file, new_session=True)
    if group:
        os.killpg(proc.pid, signal.SIGINT)
    else:
        proc.send_signal(signal.SIGINT)
    try:
        _, err = proc.communicate(timeout=90)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.communicate()
        pytest.fail("the sweep did not stop within 90 s of a SIGINT")
    assert proc.returncode == 130, err
    assert "interrupted" in err
    recs = sorted(p.stem for p in (out / "records").glob("*.json"))
    assert 2 <= len(recs) < 12, recs                # stopped, not run to its end
    assert sorted(open_dataset(out).runs["run_id"]) == recs


def test_two_sweeps_on_one_dataset_compute_each_run_once(tmp_path, sweep_file, client):
    # both computed everything (no lock), and each one's start cleaned the other's temporary files
    import threading

    path = sweep_file("""
        [sweep]
        system = "two_stage_spur"
        duration_s = 0.05
        [grid]
        "load.torque_N_m" = [20.0, 21.0, 22.0, 23.0]
        """)
    spec, out, summaries, errors = load_sweep(path), tmp_path / "ds", [], []

    def sweep():
        try:
            summaries.append(run_sweep(spec, out, client=client, progress=False))
        except BaseException as exc:  # noqa: BLE001 - reported below
            errors.append(repr(exc))

    threads = [threading.Thread(target=sweep) for _ in range(2)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert not errors, errors
    assert sorted(s.computed for s in summaries) == [0, 4], [(s.computed, s.skipped) for s in summaries]
    assert sorted(open_dataset(out).runs["status"]) == ["ok"] * 4


def test_cli_on_an_existing_scheduler(tmp_path, sweep_file, client, capsys):
    from gearcore.app.cli import main

    path = sweep_file("""
        [sweep]
        system = "two_stage_spur"
        duration_s = 0.05
        [grid]
        "load.torque_N_m" = [20.0, 22.0, 1.0e9]
        """)
    out = tmp_path / "ds"
    addr = client.scheduler.address
    status = main(["sweep", str(path), "--out", str(out), "--scheduler", addr, "--no-progress"])
    captured = capsys.readouterr()
    # 1e9 N.m: a warning (contact stress) at validation, a divergence at run time
    assert status == 1, captured.err
    assert "3 runs, 0 already done, 3 computed (1 failed)" in captured.out, list(open_dataset(out).runs["message"])
    assert "gearcosim: error: 1 run(s) failed" in captured.err
    assert main(["sweep", str(path), "--out", str(out), "--scheduler", addr, "--no-progress"]) == 1
    assert "3 runs, 2 already done, 1 computed (1 failed)" in capsys.readouterr().out



def test_the_chip_severity_example_reads_a_dataset(tmp_path, sweep_file, client, monkeypatch, capsys):
    """examples/sweep_chip_severity.py, imported (examples/ is on pytest's pythonpath), reads a
    real sweep dataset of its shape (chip heights at input speeds, 0.2 s runs): the healthy
    runs at chip height 0, the chipped one at its height, a table per input speed."""
    from sweep_chip_severity import UNIT, main, trend

    spec = load_sweep(sweep_file("""
        [sweep]
        name = "chip severity, small"
        system = "two_stage_spur"
        duration_s = 0.2
        settle_s = 0.02
        signals = ["stage2.pinion.y_acceleration_m_per_s2"]

        [[grid]]
        scenario = ["healthy"]
        "system.input_speed_rpm" = [1500.0, 2896.0138]

        [[grid]]
        scenario = ["chipped"]
        "fault[0].height_fraction" = [0.3]
        "system.input_speed_rpm" = [1500.0]
        """))
    run_sweep(spec, tmp_path / "ds", client=client, progress=False)
    runs = trend(tmp_path / "ds")
    assert list(runs["chip_height_fraction"]) == [0.0, 0.3, 0.0]       # sorted by speed, then chip
    assert list(runs["system.input_speed_rpm"]) == [1500.0, 1500.0, 2896.0138]
    assert "stage2.sidebands1_" + UNIT in runs   # NaN in 0.2 s runs: below the floor
    monkeypatch.setattr(sys, "argv", ["sweep_chip_severity.py", str(tmp_path / "ds")])
    main()
    out = capsys.readouterr().out
    assert out.count("input speed") == 2 and "stage2.fm4" in out
