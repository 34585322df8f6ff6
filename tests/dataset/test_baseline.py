"""The classifier baseline of examples/train_baseline.py on a tiny sweep."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pytest

from gearcore.dataset import load_sweep, open_dataset, run_sweep

ROOT = Path(__file__).resolve().parents[2]
TINY = """
[sweep]
name = "tiny baseline"
system = "two_stage_spur"
duration_s = 0.2
settle_s = 0.02
signals = ["stage2.pinion.y_acceleration_m_per_s2"]
[grid]
scenario = ["healthy", "broken"]
"load.torque_N_m" = [20.0, 28.448]
[noise]
snr_dB = 20.0
seed = 1
[split]
by = ["load.torque_N_m"]
train = 0.5
validation = 0.0
test = 0.5
"""


def test_baseline_trains_and_prints_accuracy_with_operating_points_held_out(tmp_path, client, capsys):
    pytest.importorskip("sklearn")
    (tmp_path / "sweep.toml").write_text(TINY)
    s = run_sweep(load_sweep(tmp_path / "sweep.toml"), tmp_path / "ds", client=client, progress=False)
    assert (s.computed, s.failed) == (4, 0)
    spec = importlib.util.spec_from_file_location("train_baseline", ROOT / "examples" / "train_baseline.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    assert mod.main([str(tmp_path / "ds")]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0].startswith("4 runs, ") and "label fault_kind" in lines[0]
    held = [ln for ln in lines if ln.startswith("held out ")]
    assert [ln.split(":")[0] for ln in held] == ["held out 2896 rpm, 20 N.m", "held out 2896 rpm, 28.448 N.m"]
    assert "mean accuracy, operating points held out:" in lines[-2]
    assert lines[-1].startswith("accuracy on the dataset's test split:")
    # a broken tooth at 20 dB SNR is far from healthy in FM4 and the sidebands (the 54-run
    # baseline of docs/datasets.md: 1.000 on every held-out operating point): each held-out
    # load is classified from the other one
    assert [ln.split(": ")[1] for ln in held] == ["accuracy 1.000", "accuracy 1.000"]
    assert "stage2.fm4" in mod.features(open_dataset(tmp_path / "ds").runs)
