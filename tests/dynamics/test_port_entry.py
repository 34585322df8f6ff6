"""A body's communication step as the C function the guard shim calls (gearcore.dynamics.port_entry).

The shim calls it without Python; what it must do is exactly what the slave's Python fast
step does (``port_step_packed`` on the same arrays, then ``time + step``), and tell the shim
by the result cell what it found, leaving the model's clock alone unless the step is done.
Checked on a rotor under a constant torque (the Motor FMU's model) against the closed form
and against the Python call, bit for bit; the FMUs' transcripts against the Python path are
in tests/fmus/test_fmu_shared_values.py.
"""

from __future__ import annotations

import numpy as np
import pytest

from gearcore.dynamics import kernel as K
from gearcore.dynamics import port_entry as P
from gearcore.dynamics.components import TorqueLaw
from gearcore.dynamics.coupled import RotorModel

J, TORQUE, STEP = 0.01, 2.0, 1.0 / 25600
# value references of the block: the port's (force, k, c, phi_far, w_far, a_far, t_far),
# then the outputs phi, w, time
IN = (0, 1, 2, 3, 4, 5, 6)
OUT = ((7, K.OUT_Q, 0), (8, K.OUT_V, 0), (9, K.OUT_TIME, 0))


def _armed(stiffness: float = 0.0):
    m = RotorModel(J, TorqueLaw("constant_torque", torque=TORQUE))
    values = np.zeros(10)
    values[1] = stiffness
    m.substeps(STEP, np.array([stiffness]), np.zeros(1))
    a = P.arm(m, values, np.array([IN], dtype=np.int64), np.array(OUT, dtype=np.int64), STEP)
    assert a.block is not None and a.entry
    return m, values, a


def test_the_c_step_is_a_constant_torque_rotor_and_advances_the_clock():
    m, values, a = _armed()
    for k in range(1, 4):
        assert P.run(a.block) == K.PORT_OK + 1 and a.block[0, 0] == K.PORT_OK + 1
        t = k * STEP
        # free rotor from rest: w = T t / J, phi = T t^2 / (2 J); RK4 is exact for this
        # quadratic, so only round-off separates them (1e-12 relative)
        assert values[8] == pytest.approx(TORQUE * t / J, rel=1e-12)
        assert values[7] == pytest.approx(TORQUE * t * t / (2 * J), rel=1e-12)
        assert values[9] == m.time
    assert m.time == STEP + STEP + STEP  # the same additions as the Python path's m.time += step


def test_the_c_step_is_the_python_fast_step_bit_for_bit():
    c_model, c_values, c = _armed()
    p_model, p_values, p = _armed()
    for _ in range(5):
        P.run(c.block)
        args = p.call_args
        assert p.function(*args[:3], p_model.time, *args[3:]) == K.PORT_OK
        p_model.time += STEP
        assert np.array_equal(c_values, p_values) and np.array_equal(c_model.y, p_model.y)
        assert c_model.time == p_model.time


def test_what_it_cannot_settle_leaves_the_model_as_it_was():
    m, values, a = _armed()
    P.run(a.block)
    y, t = m.y.copy(), m.time
    values[1] = 5.0  # another coupling stiffness than the step was armed for
    assert P.run(a.block) == K.PORT_CHANGED + 1 and a.block[0, 0] == K.PORT_CHANGED + 1
    assert np.array_equal(m.y, y) and m.time == t


def test_the_block_refuses_a_clock_it_cannot_point_to():
    packed = np.zeros((len(K.PORT_ARRAYS), 4), dtype=np.int64)
    with pytest.raises(ValueError, match="clock and params"):
        P.entry_block(packed, 0, False, 1, 1, np.zeros(2), np.zeros(2))
    with pytest.raises(ValueError, match="clock and params"):
        P.entry_block(packed, 0, False, 1, 1, np.zeros(1), [STEP, STEP])
