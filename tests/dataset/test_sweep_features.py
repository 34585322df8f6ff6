"""What a dataset carries for learning: replicates, an SNR axis, variability, the housing
path, tachometer channels, operating conditions, severity, splits, self-describing signal
files, the dataset card and the MATLAB export; a full disk."""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from gearcore.dataset import export_mat, load_sweep, open_dataset, run_sweep
from gearcore.dataset.channels import apply_transfer, shaft_channels
from gearcore.dataset.run import add_noise, simulate
from gearcore.dataset.store import read_signal_metadata, signals_path
from gearcore.base.errors import ParameterError

ROOT = Path(__file__).resolve().parents[2]
ACC = "stage2.pinion.y_acceleration_m_per_s2"
FEATURES = f"""
[sweep]
name = "features"
system = "two_stage_spur"
duration_s = 0.01
signals = ["{ACC}", "stage2.dte_m"]
replicates = 2
[grid]
scenario = ["healthy", "chipped"]
[noise]
snr_dB = [10.0, 20.0]
seed = 3
[variability]
seed = 5
[variability.params]
"stage2.te_amplitude_um" = {{ uniform = [0.5, 1.0] }}
[transfer]
modes = 2
frequency_range_Hz = [3000.0, 6000.0]
seed = 1
[split]
train = 0.5
validation = 0.0
test = 0.5
seed = 2
"""


@pytest.fixture(scope="module")
def features(tmp_path_factory, client):
    d = tmp_path_factory.mktemp("features")
    (d / "sweep.toml").write_text(FEATURES)
    spec = load_sweep(d / "sweep.toml")
    s = run_sweep(spec, d / "ds", client=client, progress=False)
    assert (s.computed, s.failed) == (8, 0)
    return spec, d / "ds"


def test_replicates_and_snr_axis(features):
    spec, out = features
    r = open_dataset(out).runs
    assert len(r) == 2 * 2 * 2  # conditions x SNRs x replicates
    assert r.groupby("condition_id").size().tolist() == [4, 4]
    assert sorted(set(r["noise_snr_dB"])) == [10.0, 20.0] and sorted(set(r["replicate"])) == [0, 1]
    assert r["noise_seed"].nunique() == 8
    # one draw per condition and replicate, the same at both SNRs (equal physics compared)
    assert r["variability.stage2.te_amplitude_um"].nunique() == 4
    assert (r.groupby(["condition_id", "replicate"])["variability.stage2.te_amplitude_um"].nunique() == 1).all()
    assert r["variability.stage2.te_amplitude_um"].between(0.5, 1.0).all()
    # every condition in one split, both splits used (2 groups, half each)
    assert (r.groupby("condition_id")["split"].nunique() == 1).all()
    assert sorted(set(r["split"])) == ["test", "train"]
    assert [x.split for x in load_sweep(spec.path).runs()] == [x.split for x in spec.runs()]  # seeded


def test_conditions_severity_and_fault_defaults_are_columns(features):
    _, out = features
    r = open_dataset(out).runs.set_index("scenario")
    # not varied, still there: the system's speed and load (system_models/two_stage_spur)
    assert set(r["system.input_speed_rpm"]) == {2896.0138}
    assert "load.torque_N_m" in r.columns
    assert (r.loc["healthy", "severity.mean_stiffness_drop"] == 0.0).all()
    ch = r.loc["chipped"]
    assert (ch["severity.mean_stiffness_drop"] > 0).all() and (ch["severity.min_stiffness_drop"] > 0).all()
    assert (ch["severity.min_stiffness_drop"] > ch["severity.mean_stiffness_drop"]).all()  # local fault
    assert (ch["fault[0].face_start_mm"] == 0.0).all()


def test_signals_are_the_pipeline_bit_for_bit_and_self_describing(features):
    spec, out = features
    run = next(x for x in spec.runs() if x.scenario == "chipped")
    clean = simulate(run)
    want = {s: clean[s] for s in run.signals}
    want[ACC] = apply_transfer(want[ACC], run.sample_rate, run.transfer)  # accelerometers only
    want = add_noise(want, run.noise_snr_dB, run.noise_seed)
    got = open_dataset(out).signals(run.run_id)
    for s in run.signals:
        np.testing.assert_array_equal(got[s].to_numpy(), want[s])
    meta = read_signal_metadata(signals_path(out, run.run_id))
    assert meta["gearcosim.run_id"] == run.run_id and float(meta["gearcosim.sample_rate_Hz"]) == 25600.0
    ch = meta["gearcosim.channels"]
    assert ch[ACC]["unit"] == "m/s^2" and "housing transfer path" in ch[ACC]["added"]
    assert ch["stage2.dte_m"]["unit"] == "m" and ch["stage2.pinion.tacho_pulse"]["unit"] == "1"
    assert "once-per-revolution" in ch["stage2.pinion.tacho_pulse"]["description"]


def test_tachometer_of_a_constant_speed():
    # w = 100 rad/s from t = 0: angle w t (trapezoid exact for a linear integral), a pulse
    # at the first sample after each t_k = 2 pi k / w
    t = np.arange(2000) / 1000.0
    w = 100.0
    ch = shaft_channels(t, {"s.speed_rad_per_s": np.full_like(t, w), "s.y_m": t})
    assert set(ch) == {"s.angle_rad", "s.tacho_pulse"}
    # a running sum of 2000 rounded terms: relative error below 2000 x 2.2e-16 = 4.4e-13
    np.testing.assert_allclose(ch["s.angle_rad"], w * t, rtol=4.4e-13, atol=0)
    want = [math.ceil(2 * math.pi * k / w * 1000.0) for k in range(1, int(w * t[-1] / (2 * math.pi)) + 1)]
    assert np.flatnonzero(ch["s.tacho_pulse"]).tolist() == want


def test_transfer_path_resonates_at_its_modes():
    # one mode: unit gain at its frequency (iirpeak), residue r: a sine there comes out r times
    fs, f0 = 25600.0, 4000.0
    t = np.arange(51200) / fs
    y = apply_transfer(np.sin(2 * np.pi * f0 * t), fs, {"frequency_Hz": [f0], "damping_ratio": [0.02],
                                                       "residue": [0.7]})
    steady = y[25600:]  # after 25600 samples the transient is down by exp(-2 pi 0.02 4000 1) ~ 0
    assert abs(np.max(np.abs(steady)) - 0.7) < 1e-3  # the sampled peak of a 6.4-sample period


def test_dataset_card_and_matlab_export(features, tmp_path):
    from scipy.io import loadmat

    spec, out = features
    card = json.loads((out / "dataset_card.json").read_text())
    assert card["runs"] == 8 and card["splits"] == {"train": 4, "test": 4}
    assert card["sample_rate_Hz"] == 25600.0 and "CC0" in card["licence"]
    assert card["signals"][ACC] == "m/s^2"
    text = (out / "README.md").read_text()
    assert "## Labels" in text and "pd.read_parquet" in text
    mat = loadmat(export_mat(out, tmp_path / "ds.mat"), squeeze_me=True, simplify_cells=True)
    ds = open_dataset(out)
    assert sorted(mat["runs"]["run_id"]) == sorted(ds.runs["run_id"])
    rid = ds.runs["run_id"].iloc[0]
    np.testing.assert_array_equal(mat["signals"][f"r_{rid}"]["stage2_dte_m"],
                                  ds.signals(rid)["stage2.dte_m"].to_numpy())
    assert json.loads(mat["names"])["stage2_dte_m"] == "stage2.dte_m"


@pytest.mark.parametrize("text, key", [
    ("replicates = 0", "sweep.replicates"),
    ("[noise]\nsnr_dB = { start = 10.0, stop = 0.0, step = 5.0 }", "noise.snr_dB"),
    ("[split]\ntrain = 0.9", "split"),
    ("[transfer]\nmodes = 0", "transfer.modes"),
    ("[variability]\nparams = { \"load.torque_N_m\" = { uniform = [2.0, 1.0] } }",
     "variability.params.load.torque_N_m.uniform"),
])
def test_bad_new_keys_name_themselves(sweep_file, text, key):
    head, _, tail = text.partition("\n")
    body = f"""
[sweep]
system = "two_stage_spur"
duration_s = 0.01
{head if not tail else ''}
[grid]
"load.torque_N_m" = [20.0]
{text if tail else ''}
"""
    with pytest.raises(ParameterError) as err:
        load_sweep(sweep_file(body)).runs()
    assert err.value.name == key


def test_snr_range_is_an_axis(sweep_file):
    spec = load_sweep(sweep_file("""
        [sweep]
        system = "two_stage_spur"
        duration_s = 0.01
        [grid]
        "load.torque_N_m" = [20.0]
        [noise]
        snr_dB = { start = 0.0, stop = 20.0, step = 10.0 }
        """))
    assert [r.noise_snr_dB for r in spec.runs()] == [0.0, 10.0, 20.0]


FULL_DISK = """
import errno, sys
from gearcore.dataset import store
from gearcore.app.cli import main

calls = [0]
real = store.write_table

def write_table(out, df):
    calls[0] += 1
    if calls[0] >= 2:  # the first commit stores, then the disk is full
        raise OSError(errno.ENOSPC, "No space left on device", str(out) + "/runs.parquet")
    real(out, df)

store.write_table = write_table
sys.exit(main(sys.argv[1:]))
"""


def test_a_full_disk_stops_with_one_line_and_a_rerun_resumes(tmp_path, sweep_file, client):
    path = sweep_file("""
        [sweep]
        system = "two_stage_spur"
        duration_s = 0.01
        [grid]
        "load.torque_N_m" = [20.0, 21.0, 22.0, 23.0]
        """)
    (tmp_path / "full.py").write_text(textwrap.dedent(FULL_DISK))
    out = tmp_path / "ds"
    p = subprocess.run([sys.executable, str(tmp_path / "full.py"), "sweep", str(path), "--out", str(out),
                        "--scheduler", client.scheduler.address, "--no-progress"],
                       env={**os.environ, "PYTHONPATH": str(ROOT)}, capture_output=True, text=True,
                       timeout=180)
    assert p.returncode == 2, p.stderr
    errors = [line for line in p.stderr.splitlines() if "error" in line]
    assert errors == [f"gearcosim: error: {out}/runs.parquet: No space left on device"], p.stderr
    assert "Traceback" not in p.stderr
    kept = {q.stem for q in (out / "records").glob("*.json")}
    assert len(kept) >= 1
    assert sorted(open_dataset(out).runs["run_id"]) == sorted(kept)
    s = run_sweep(load_sweep(path), out, client=client, progress=False)
    assert (s.skipped, s.computed, s.failed) == (len(kept), 4 - len(kept), 0)
    assert len(list((out / "records").glob("*.json"))) == 4


def test_a_reported_run_without_its_signals_on_the_clients_disk_is_failed(tmp_path, sweep_file):
    # a worker that wrote into its own folder of that name reported "ok": the client must
    # not count it done
    from gearcore.dataset.run import _confirmed

    spec = load_sweep(sweep_file("""
        [sweep]
        system = "two_stage_spur"
        duration_s = 0.01
        [grid]
        "load.torque_N_m" = [20.0]
        """))
    (run,) = spec.runs()
    rec = _confirmed({"run_id": run.run_id, "status": "ok", "worker": "tcp://10.0.0.9:1"}, run, tmp_path)
    assert rec["status"] == "failed"
    assert "does not share the dataset folder" in rec["message"] and "tcp://10.0.0.9:1" in rec["message"]
    (tmp_path / "signals").mkdir()
    (tmp_path / "signals" / f"{run.run_id}.parquet").write_bytes(b"")
    ok = {"run_id": run.run_id, "status": "ok", "worker": "w"}
    assert _confirmed(ok, run, tmp_path) is ok
