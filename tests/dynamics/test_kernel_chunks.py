"""The compiled kernel's state across calls, and its raw record.

The reference engine runs its samples in chunks (about 50 ms each) and an FMU body runs one
communication step per call, so whatever :func:`gearcore.dynamics.kernel.integrate` keeps
in its own working copies during a call (the sensor filter's states are held section-major
there, see docs/architecture.md, "Compiled kernel") must be back in the kernel's arrays when
the call returns: one call over 2 N samples and two calls over N each are the same
arithmetic, so they must agree to the bit, samples and filter states alike.  The raw record
(the final state's unfiltered outputs, which an FMU's coupling outputs read) must be the
outputs of that state, as a fresh evaluation (``sub = 0``) of it gives them, to the bit.
Checked on two_stage_spur, healthy, with the sensor filter on and off.
"""

from __future__ import annotations

import math
import warnings
from pathlib import Path

import numpy as np
import pytest

from gearcore.dynamics.description import load_description
from gearcore.dynamics.kernel import Recording, sensor_sos
from gearcore.dynamics.reference import ReferenceModel

SYSTEM = Path(__file__).resolve().parents[2] / "system_models" / "two_stage_spur"
FS = 25600.0
SUB = 24
N = 40


def _model():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return ReferenceModel(load_description(SYSTEM).build("healthy"))


def _start(model, filtered: bool):
    """The model's kernel with its filter at rest at the initial state, and that state."""
    kr = model.kernel
    y = model.initial_state()
    rec = Recording(kr, 1)
    kr.run(y, 0.0, 1.0 / (FS * SUB), 0, 1, rec, 0, math.inf)
    sos = sensor_sos(0.3 * FS, 1.0 / (FS * SUB)) if filtered else None
    kr.set_sensor(sos, kr.channels_of(rec, 0))
    return kr, y


def _records(rec):
    return rec.y, rec.acc, rec.mesh, rec.src


@pytest.mark.parametrize("filtered", [True, False])
def test_two_calls_are_one(filtered):
    h = 1.0 / (FS * SUB)
    kr, y = _start(_model(), filtered)
    one = Recording(kr, 2 * N)
    assert kr.run(y, 0.0, h, SUB, 2 * N, one) == (2 * N, 0)
    z_one = kr.f_z.copy()

    kr, y2 = _start(_model(), filtered)
    two = Recording(kr, 2 * N)
    t = 0.0
    assert kr.run(y2, t, h, SUB, N, two, 0) == (N, 0)
    for _ in range(SUB * N):  # the time the kernel reached, added up as it adds it
        t += h
    assert kr.run(y2, t, h, SUB, N, two, N) == (N, 0)

    np.testing.assert_array_equal(y2, y)
    np.testing.assert_array_equal(kr.f_z, z_one)
    for a, b in zip(_records(two), _records(one)):
        np.testing.assert_array_equal(a, b)


def test_raw_record_is_the_final_state_unfiltered():
    h = 1.0 / (FS * SUB)
    kr, y = _start(_model(), True)
    rec, raw = Recording(kr, N), Recording(kr, 1)
    assert kr.run(y, 0.0, h, SUB, N, rec, 0, raw=raw) == (N, 0)
    t = 0.0
    for _ in range(SUB * N):
        t += h
    now = Recording(kr, 1)
    kr.run(y.copy(), t, h, 0, 1, now, 0, math.inf)
    for a, b in zip(_records(raw), _records(now)):
        np.testing.assert_array_equal(a, b)
    # and the filtered record is not that (the check above would hold for a kernel that
    # recorded raw values everywhere)
    assert not np.array_equal(rec.acc[-1], raw.acc[0])
