"""The two variability models through the FMUs: a random pitch error per tooth (GearMesh
FMU) and a slow load fluctuation (Load FMU) give the reference engine's run."""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np

from gearcore.dynamics.description import load_description
from gearcore.dynamics.reference import ReferenceModel
from gearcore.fmi.master import CoSimulation

SYSTEMS = Path(__file__).resolve().parents[2] / "system_models"
FS = 25600.0
VARIED = ("stage2.pinion_pitch_error_rms_um=3", "stage2.gear_pitch_error_rms_um=2", "stage2.pitch_error_seed=5",
          "load.fluctuation1_amplitude=0.05", "load.fluctuation1_frequency_Hz=20", "load.fluctuation1_phase_deg=30")


def _dynamic_error(ref, other) -> float:
    return float(np.sqrt(np.mean((ref - other) ** 2)) / np.std(ref))


def test_pitch_error_and_load_fluctuation_agree_between_the_engines(fmu_dir):
    """two_stage_spur healthy with both models on, 0.15 s.  The co-simulation's DTE is within
    2 % of the reference's dynamic part (the bound of tests/cosim/test_cosim_agreement.py;
    measured 1.1e-3) and the load torque within 1e-6 of its mean (the same law,
    read at the same times; measured 3e-13), while the two models change the DTE by a
    seventh of its dynamic part (measured 0.15): an FMU that ignored them would be outside the bound."""
    desc = load_description(SYSTEMS / "two_stage_spur")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        varied = desc.build("healthy", VARIED)
        plain = desc.build("healthy")
    ref = ReferenceModel(varied).simulate(0.15, FS).after(0.05)
    cos = CoSimulation(varied, fmu_dir).run(0.15, FS, 1)
    assert not cos.partial, cos.message
    cos = cos.after(0.05)
    base = ReferenceModel(plain).simulate(0.15, FS).after(0.05)
    assert _dynamic_error(ref["stage2.dte_m"], cos["stage2.dte_m"]) < 0.02
    assert _dynamic_error(ref["stage2.dte_m"], base["stage2.dte_m"]) > 0.1
    tq = ref["load.torque_N_m"]
    assert np.abs(cos["load.torque_N_m"] - tq).max() < 1e-6 * np.abs(tq).max()
    assert np.ptp(tq) > 0.05 * 28.448            # the fluctuation is on: 2 x 5 % of the load, nearly
