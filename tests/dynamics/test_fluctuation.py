"""The slow fluctuation of a torque law, T(t) = T0 (1 + sum a_k sin(2 pi f_k t + phi_k)),
against closed forms written out here (not from gearcore.dynamics.laws)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from gearcore.base.errors import ParameterError
from gearcore.dynamics import Connection, Load, Motor, Shaft, System, TorqueLaw
from gearcore.dynamics.coupled import RotorModel
from gearcore.dynamics.reference import ReferenceModel

JM, JL = 2e-3, 4e-3
J = JM + JL
T0 = 2.0
# three terms well below the line's shaft mode (436 Hz) and of unequal phase
TERMS = ((0.05, 3.0, 0.4), (0.03, 7.5, 2.1), (0.02, 1.2, -1.0))   # (a, f Hz, phi rad)


def _law(**kw):
    fl = {}
    for k, (a, f, ph) in enumerate(TERMS, start=1):
        fl.update({f"fluctuation{k}_amplitude": a, f"fluctuation{k}_frequency": f, f"fluctuation{k}_phase": ph})
    return TorqueLaw(**kw, **fl)


def g_of(t):
    return 1.0 + sum(a * np.sin(2 * np.pi * f * t + ph) for a, f, ph in TERMS)


def speed_change(t, torque):
    """int_0^t -torque sum a sin(W s + phi) ds / J for a mean-balanced rotor of inertia J
    (its mean torque cancelled): torque sum a / (J W) (cos(W t + phi) - cos phi)."""
    return sum(torque * a / (J * 2 * np.pi * f) * (np.cos(2 * np.pi * f * t + ph) - np.cos(ph))
               for a, f, ph in TERMS)


def test_fluctuating_load_on_a_free_line_follows_the_integral_of_its_torque():
    """Motor (constant T0) - shaft - load (T0 (1 + sum a_k sin(W_k t + phi_k))): the line's
    momentum obeys J W' = -T0 sum a_k sin(W_k t + phi_k) (the shaft is internal), so
    W(t) = W0 + T0 sum a_k / (J W_k) (cos(W_k t + phi_k) - cos phi_k) exactly.

    Tolerance 1e-9 of the response's range (0.37 rad/s): RK4 at 1.65 us integrates these
    slow sines with an error ~(W h)^4, 1e-20; round-off over 1.2e5 sub-steps of a 100 rad/s
    speed is ~1e-12 rad/s.  Evaluating the law at the sub-step's start time instead of each
    RK4 stage's own time shifts the response by h/2, a relative error of W h / 2 ~ 4e-5:
    40000 times the tolerance.  The torque output is T0 g(t) at the sample times to 1e-11:
    the kernel's time is a running sum of sub-steps (3e-13 measured); a law read one
    sub-step off differs by g' h ~ 4e-6.
    """
    comps = {"motor": Motor(JM, TorqueLaw("constant_torque", torque=T0)), "shaft": Shaft(1e4, 2.0),
             "load": Load(JL, _law(kind="constant_torque", torque=T0))}
    cons = (Connection("motor.flange", "shaft.flange_a"), Connection("shaft.flange_b", "load.flange"))
    ref = ReferenceModel(System("line", comps, cons, 100.0))
    r = ref.simulate(0.2, sample_rate=2000.0, sensor_cutoff=0)
    w = (JM * r["motor.speed_rad_per_s"] + JL * r["load.speed_rad_per_s"]) / J
    expected = 100.0 + speed_change(r.time, T0)
    span = np.ptp(expected)
    assert span > 0.3
    assert np.abs(w - expected).max() < 1e-9 * span
    assert np.allclose(r["load.torque_N_m"], T0 * g_of(r.time), rtol=1e-11, atol=0)


def test_fluctuating_load_rotor_of_the_fmus_follows_the_same_closed_form():
    """The Load FMU's engine (RotorModel, one rotor with its port held at a constant torque
    T0): J w' = T0 - T0 g(t), the same closed form as above.  Tolerance as above (the body
    takes its own sub-steps, <= 1.65 us, within each 1 ms step)."""
    rotor = RotorModel(J, _law(kind="constant_torque", torque=T0), sign=-1.0, name="load")
    rotor.set_state([0.0], [50.0])
    t, w = [], []
    for _ in range(200):
        rotor.advance(1e-3, force=np.array([T0]))
        t.append(rotor.time)
        w.append(float(rotor.v[0]))
    t, w = np.array(t), np.array(w)
    expected = 50.0 + speed_change(t, T0)
    assert np.abs(w - expected).max() < 1e-9 * np.ptp(expected)


def test_speed_laws_fluctuate_their_set_speed():
    """A speed-controlled motor's reference is w0 g(t).  A P controller (kp, no load, no
    integral) on the line: J W' = kp (w0 g(t) - W), a first-order lag tau = J / kp = 0.2 ms,
    so after the start W = w0 (1 + sum a_k sin(W_k t + phi_k - atan(W_k tau)) /
    sqrt(1 + (W_k tau)^2)).  Tolerance 1e-2 rad/s of a 10 rad/s swing: the controller reads
    the motor's speed, which differs from the line's by JL / J of the shaft's twist rate
    (the load's 1 N.m of acceleration torque twists the shaft by 1e-4 rad: 3e-3 rad/s);
    the reference read without g leaves W at w0, 10 rad/s off, and the plain reference
    w0 g(t) without the lag is 0.05 rad/s off."""
    kp = 30.0
    tau = J / kp
    comps = {"motor": Motor(JM, _law(kind="speed_control", speed=100.0, kp=kp, ki=0.0)),
             "shaft": Shaft(1e4, 2.0), "load": Load(JL, TorqueLaw("constant_torque", torque=0.0))}
    cons = (Connection("motor.flange", "shaft.flange_a"), Connection("shaft.flange_b", "load.flange"))
    ref = ReferenceModel(System("line", comps, cons, 100.0))
    r = ref.simulate(0.4, sample_rate=2000.0, sensor_cutoff=0)
    w = (JM * r["motor.speed_rad_per_s"] + JL * r["load.speed_rad_per_s"]) / J
    late = r.time > 0.05                               # the start's transient (the PI and shaft modes) is gone
    t = r.time[late]
    expected = 100.0 * (1.0 + sum(a * np.sin(2 * np.pi * f * t + ph - np.arctan(2 * np.pi * f * tau))
                                  / np.sqrt(1.0 + (2 * np.pi * f * tau) ** 2) for a, f, ph in TERMS))
    assert np.ptp(w[late]) > 5.0
    assert np.abs(w[late] - expected).max() < 1e-2


def test_fluctuation_amplitudes_must_sum_below_one():
    with pytest.raises(ParameterError, match="fluctuation1_amplitude = 0.6: the fluctuation amplitudes must sum"):
        TorqueLaw(fluctuation1_amplitude=0.6, fluctuation2_amplitude=0.5)
    with pytest.raises(ParameterError, match="fluctuation2_frequency"):
        TorqueLaw(fluctuation2_frequency=-1.0)
