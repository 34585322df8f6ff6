"""The compiled kernel's shortcuts give what the component laws give, to the bit.

:func:`gearcore.dynamics.kernel.integrate` takes two shortcuts the laws do not (docstring of
``integrate``, docs/architecture.md, "Compiled kernel"):

* it skips the pitch-error and fluctuation branches unless some mesh or source of the model
  has one (flags set once per call): a model with a pitch error on its last mesh only and a
  fluctuation in the third term of its last source's law only must still get both, each
  exactly as ``laws.pitch_error`` and ``laws.fluctuation`` give it;
* it guesses each mesh's period count and table segment from the evaluation before and
  checks the guess: the stiffness it records must be ``laws.periodic_lookup`` at the recorded
  angle, sample for sample, over a run that crosses many tooth periods and table nodes, and
  at a negative angle and at an angle of exactly zero.

The expected values are the laws' own (``.py_func``, plain Python on the same IEEE
operations), so every comparison is exact.  Checked on two_stage_spur, healthy.
"""

from __future__ import annotations

import dataclasses
import math
import warnings
from pathlib import Path

import numpy as np
import pytest

from gearcore.dynamics.components import GearStage, Load
from gearcore.dynamics.description import load_description
from gearcore.dynamics.kernel import Recording
from gearcore.dynamics.laws import fluctuation, periodic_lookup, pitch_error
from gearcore.dynamics.reference import ReferenceModel

SYSTEM = Path(__file__).resolve().parents[2] / "system_models" / "two_stage_spur"


def _system(pitch: bool = False, fluct: bool = False):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        system = load_description(SYSTEM).build("healthy")
    comps = dict(system.components)
    if pitch:  # the second stage only: the flag must look past the first mesh
        comps["stage2"] = dataclasses.replace(comps["stage2"], pinion_pitch_error_rms=3e-6,
                                              gear_pitch_error_rms=2e-6, pitch_error_seed=11)
    if fluct:  # the load's third term only: the flag must look past the first source and term
        load = comps["load"]
        law = dataclasses.replace(load.law, fluctuation3_amplitude=0.04, fluctuation3_frequency=13.0,
                                  fluctuation3_phase=0.7)
        comps["load"] = dataclasses.replace(load, law=law)
    assert isinstance(comps["stage2"], GearStage) and isinstance(comps["load"], Load)
    return dataclasses.replace(system, components=comps)


def _outputs_now(model, t, y):
    """The kernel's outputs at state ``y`` and time ``t`` (one evaluation, unfiltered)."""
    rec = Recording(model.kernel, 1)
    model.kernel.run(y.copy(), t, 1e-6, 0, 1, rec, 0, math.inf)
    return rec


def test_a_pitch_error_on_the_last_mesh_and_a_fluctuation_in_the_last_term_are_applied():
    plain = ReferenceModel(_system())
    var = ReferenceModel(_system(pitch=True, fluct=True))
    kr = var.kernel
    assert kr.m_te[0, 3] == 0.0 and kr.m_te[1, 3] != 0.0          # stage1 none, stage2 some
    s_load = list(var.source_names).index("load")
    assert s_load == len(var.source_names) - 1
    assert not kr.s_par[:, 6:12].any() and kr.s_par[s_load, 12] != 0.0
    y = plain.initial_state()
    y[: plain.n] += np.linspace(0.3, 2.9, plain.n)                  # angles off the teeth's nodes
    t = 0.0123
    a, b = _outputs_now(plain, t, y), _outputs_now(var, t, y)
    n = plain.n
    # lambda of the mesh with a pitch error is the plain one less e(theta_p, theta_g)
    m = 1
    e, _, _ = pitch_error.py_func(kr.m_te, m, y[kr.m_ang[m]], y[n + kr.m_ang[m]], 0.0,
                                  y[kr.m_rotg[m]], y[n + kr.m_rotg[m]], 0.0)
    assert e != 0.0
    assert b.mesh[0, m, 0] == a.mesh[0, m, 0] - e
    assert b.mesh[0, 0, 0] == a.mesh[0, 0, 0]                       # stage1 unchanged
    # the load's torque is its constant torque times g(t); the motor's is untouched
    g = fluctuation.py_func(t, tuple(kr.s_par[s_load, 6:15]))
    assert g != 1.0
    assert b.src[0, s_load] == g * a.src[0, s_load]
    assert b.src[0, 0] == a.src[0, 0]


def test_without_variability_the_outputs_are_the_plain_laws():
    """The same evaluation with both models off: the laws' own results (g = 1, e = 0)."""
    model = ReferenceModel(_system())
    kr = model.kernel
    y = model.initial_state()
    rec = _outputs_now(model, 0.0123, y)
    s_load = list(model.source_names).index("load")
    assert rec.src[0, s_load] == kr.s_par[s_load, 0]


@pytest.mark.parametrize("start", ["run", "negative", "zero"])
def test_recorded_stiffness_is_the_table_at_the_recorded_angle(start):
    model = ReferenceModel(_system())
    kr = model.kernel
    n = model.n
    if start == "run":
        # 0.1 s at 25.6 kHz, plain samples (the recorded values are those of the state)
        rec = Recording(kr, 2560)
        y = model.initial_state()
        kr.set_sensor(None)
        kr.run(y, 0.0, 1.0 / (25600 * 24), 0, 1, rec, 0, math.inf)
        assert kr.run(y, 0.0, 1.0 / (25600 * 24), 24, 2559, rec, 1) == (2559, 0)
        angles, stiff = rec.y[:, :n], rec.mesh[:, :, 2]
    else:
        y = model.initial_state()
        for m in range(kr.m_idx.shape[0]):
            y[kr.m_ang[m]] = -0.0 if start == "zero" else -1.234 - m
        rec = _outputs_now(model, 0.0, y)
        angles, stiff = rec.y[:, :n], rec.mesh[:, :, 2]
    periods, segments = set(), set()
    for m in range(kr.m_idx.shape[0]):
        theta = angles[:, kr.m_ang[m]]
        k_of = np.floor(theta / kr.m_period[m])
        periods |= {(m, k) for k in k_of}
        segments |= {(m, k, int((a - kr.m_period[m] * k) / (kr.m_period[m] / kr.m_n[m])))
                     for a, k in zip(theta, k_of)}
        for k in range(theta.size):
            want, _ = periodic_lookup.py_func(kr.m_tab, m, int(kr.m_n[m]), float(kr.m_period[m]), float(theta[k]))
            assert stiff[k, m] == want, (m, k, theta[k])
    if start == "run":  # the guesses crossed many period and node boundaries
        assert len(periods) >= 8 and len(segments) > 4000   # measured: 9 and 5120
