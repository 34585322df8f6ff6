"""The sweep's slow load fluctuation: each replicate its own seeded draw, recorded as columns,
reproduced bit for bit from the recorded seed."""

from __future__ import annotations

import numpy as np
import pytest

from gearcore.base.errors import ParameterError
from gearcore.dataset import load_sweep, open_dataset, run_sweep
from gearcore.dataset.run import simulate
from gearcore.dataset.spec import Fluctuation

T0 = 28.448  # system_models/two_stage_spur load torque, N.m
SWEEP = """
[sweep]
name = "fluctuation"
system = "two_stage_spur"
duration_s = 0.01
signals = ["load.torque_N_m", "load.speed_rad_per_s"]
replicates = 3
[grid]
scenario = ["healthy"]
[fluctuation]
component = "load"
terms = 2
amplitude = [0.02, 0.1]
frequency_range_Hz = [0.5, 5.0]
seed = 11
"""
KEYS = [f"load.fluctuation{k}_{q}" for k in (1, 2) for q in ("amplitude", "frequency_Hz", "phase_deg")]


@pytest.fixture(scope="module")
def fluctuating(tmp_path_factory, client):
    d = tmp_path_factory.mktemp("fluctuation")
    (d / "sweep.toml").write_text(SWEEP)
    spec = load_sweep(d / "sweep.toml")
    s = run_sweep(spec, d / "ds", client=client, progress=False)
    assert (s.computed, s.failed) == (3, 0)
    return spec, d / "ds"


def test_each_replicate_draws_its_own_fluctuation_from_its_recorded_seed(fluctuating):
    spec, out = fluctuating
    r = open_dataset(out).runs.sort_values("replicate")
    assert r["condition_id"].nunique() == 1 and r["fluctuation_seed"].nunique() == 3
    for k in KEYS:
        assert r[f"variability.{k}"].nunique() == 3            # the replicates differ by their draws
    assert r["variability.load.fluctuation1_amplitude"].between(0.02, 0.1).all()
    assert r["variability.load.fluctuation2_frequency_Hz"].between(0.5, 5.0).all()
    assert r["variability.load.fluctuation1_phase_deg"].between(0.0, 360.0).all()
    # the draw is a function of the recorded seed alone
    fl = Fluctuation("load", 2, (0.02, 0.1), (0.5, 5.0), 11)
    for _, row in r.iterrows():
        assert dict(fl.draw(int(row["fluctuation_seed"]))) == {k: row[f"variability.{k}"] for k in KEYS}
    # the same sweep file gives the same seeds and draws (and so the same run ids)
    again = load_sweep(spec.path).runs()
    assert [x.run_id for x in again] == [x.run_id for x in spec.runs()]
    assert sorted(x.fluctuation_seed for x in again) == sorted(r["fluctuation_seed"])


def test_stored_load_torque_is_the_drawn_fluctuation_and_reruns_bit_for_bit(fluctuating):
    """The stored load torque is T0 g(t) of the record's own draw, and a fresh simulation of
    the run (from the sweep file, nothing else) reproduces every stored sample exactly.

    Tolerance 1e-3 T0: the signal passes the sensor's low-pass (group delay ~6e-5 s at the
    7.7 kHz cutoff) and |g'| <= 2 x 0.1 x 2 pi 5 Hz = 6.3 /s: at most 4e-4 T0 off; two
    replicates' draws differ at t = 0 by a_k sin(phi_k) of a few percent of T0."""
    spec, out = fluctuating
    ds = open_dataset(out)
    runs = {x.run_id: x for x in load_sweep(spec.path).runs()}
    torques = []
    for rid, row in ds.runs.set_index("run_id").iterrows():
        sig = ds.signals(rid)
        t = sig["time_s"].to_numpy()
        g = 1.0
        for k in (1, 2):
            a, f, ph = (row[f"variability.load.fluctuation{k}_{q}"] for q in ("amplitude", "frequency_Hz", "phase_deg"))
            g = g + a * np.sin(2 * np.pi * f * t + np.radians(ph))
        tq = sig["load.torque_N_m"].to_numpy()
        late = t > 1e-3                                       # past the filter's start
        assert np.abs(tq[late] - T0 * g[late]).max() < 1e-3 * T0
        torques.append(tq)
        fresh = simulate(runs[rid])
        for s in spec.signals:
            np.testing.assert_array_equal(sig[s].to_numpy(), fresh[s])
    assert not np.array_equal(torques[0], torques[1])


@pytest.mark.parametrize("body, key", [
    ("terms = 4", "fluctuation.terms"),
    ("amplitude = [0.2, 0.6]", "fluctuation.amplitude"),          # 2 x 0.6 >= 1: the torque could reverse
    ("frequency_range_Hz = [0.0, 1.0]", "fluctuation.frequency_range_Hz"),
    ("component = \"stage1\"", "fluctuation.component"),          # a GearStage has no torque law
    ("offset = 1", "fluctuation.offset"),
])
def test_bad_fluctuation_keys_name_themselves(sweep_file, body, key):
    text = f"""
[sweep]
system = "two_stage_spur"
duration_s = 0.01
[grid]
scenario = ["healthy"]
[fluctuation]
{body}
"""
    with pytest.raises(ParameterError) as err:
        load_sweep(sweep_file(text)).runs()
    assert err.value.name == key
