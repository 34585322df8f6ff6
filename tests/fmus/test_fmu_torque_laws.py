"""Torque laws of the Motor and Load FMUs against their closed forms (every law in
the FMUs too, not only in the reference engine).  The formulas here are written out
independently of gearcore.dynamics.laws."""

from __future__ import annotations

import math

import numpy as np
import pytest


def _kloss(w, ws, tb, sb):
    s = (ws - w) / ws
    return 2.0 * tb / (s / sb + sb / s)


def test_motor_induction_law_kloss_acceleration_and_synchronous_run_up(slave):
    # a free rotor on the Kloss curve: J w' = 2 T_b / (s/s_b + s_b/s), s = (w_s - w)/w_s
    J, ws, tb, sb, w0 = 0.02, 157.08, 50.0, 0.2, 100.0
    s = slave("Motor")
    s.initialize({"law": "induction", "inertia": J, "speed": ws, "torque_limit": tb, "breakdown_slip": sb,
                  "flange.w_start": w0, "flange.tau": 0.0, "sensor_cutoff": 0.0})
    # at the start: the raw acceleration output is the law over J (round-off only)
    assert s.get("flange.a") == pytest.approx(_kloss(w0, ws, tb, sb) / J, rel=1e-12)
    assert s.get("law_torque") == pytest.approx(_kloss(w0, ws, tb, sb), rel=1e-12)
    # run-up: integrate the same ODE by hand (RK4, 1 us) for 0.05 s and compare the speed
    h, n = 1e-3, 50
    w = w0
    for _ in range(n * 1000):
        f = lambda x: _kloss(x, ws, tb, sb) / J  # noqa: E731
        k1 = f(w); k2 = f(w + 5e-7 * k1); k3 = f(w + 5e-7 * k2); k4 = f(w + 1e-6 * k3)  # noqa: E702
        w += 1e-6 / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    for _ in range(n):
        s.step(h)
    # 1e-6: both RK4 with steps <= 4 us on a smooth law (error ~ h^4 w'''' far below)
    assert s.get("flange.w") == pytest.approx(w, rel=1e-6)
    assert w0 < s.get("flange.w") < ws


def test_load_polynomial_law_settles_at_the_root_of_its_quadratic(slave):
    # J w' = tau - (T0 + c w + q w|w|): steady w* = (-c + sqrt(c^2 + 4 q (tau - T0))) / (2 q)
    J, T0, c, q, tau = 0.05, 2.0, 0.05, 1e-3, 20.0
    w_star = (-c + math.sqrt(c * c + 4 * q * (tau - T0))) / (2 * q)
    s = slave("Load")
    s.initialize({"law": "polynomial", "inertia": J, "torque": T0, "viscous": c, "quadratic": q,
                  "flange.w_start": 0.5 * w_star, "flange.tau": tau, "sensor_cutoff": 0.0})
    w0 = 0.5 * w_star
    assert s.get("flange.a") == pytest.approx((tau - (T0 + c * w0 + q * w0 * w0)) / J, rel=1e-12)
    for _ in range(400):          # 4 s: the speed's time constant is J / (c + 2 q w*) ~ 0.3 s
        s.step(1e-2)
    assert s.get("flange.w") == pytest.approx(w_star, rel=1e-6)
    assert s.get("law_torque") == pytest.approx(tau, rel=1e-6)


def test_motor_speed_control_limit_and_anti_windup(slave):
    # PI with |T| <= T_lim: against a load above the limit the rotor decelerates at
    # (T_lim - T_l) / J exactly; once the load drops below it, the speed error comes back
    # to zero without the overshoot an unbounded integral would build (anti-windup)
    J, w_ref, kp, ki, lim = 0.01, 100.0, 0.5, 5.0, 3.0
    s = slave("Motor")
    s.initialize({"law": "speed_control", "inertia": J, "speed": w_ref, "kp": kp, "ki": ki, "torque": 0.0,
                  "torque_limit": lim, "flange.w_start": w_ref, "flange.tau": -5.0, "sensor_cutoff": 0.0})
    for _ in range(100):                                # the PI reaches its limit within ~15 ms
        s.step(1e-3)
    w_mid = s.get("flange.w")
    for _ in range(100):
        s.step(1e-3)
    w_sat = s.get("flange.w")
    assert s.get("law_torque") == pytest.approx(lim, rel=1e-12)
    # at the limit the net torque is constant: w falls by (T_lim - T_l) 0.1 s / J over the
    # second 0.1 s, exactly (RK4 integrates a constant rate without error; round-off only)
    assert w_sat - w_mid == pytest.approx((lim - 5.0) * 0.1 / J, rel=1e-9)
    s.set({"flange.tau": -1.0})                         # load below the limit
    ws = []
    for _ in range(3000):
        s.step(1e-3)
        ws.append(s.get("flange.w"))
    ws = np.array(ws)
    assert abs(ws[-1] - w_ref) < 1e-3 * w_ref           # back to the reference
    # anti-windup: no overshoot beyond 5 % of the speed lost (a wound-up integral of the
    # 0.2 s at the limit would overshoot by far more)
    assert ws.max() - w_ref < 0.05 * (w_ref - w_sat)


def test_load_fluctuating_torque_follows_the_integral_of_its_sines(slave):
    # a load T0 (1 + sum a_k sin(2 pi f_k t + phi_k)) against a flange torque T0: the rotor
    # feels -T0 sum a_k sin(...), so w(t) = w0 + T0 sum a_k / (J W_k) (cos(W_k t + phi_k) - cos phi_k)
    J, T0, w0 = 0.006, 2.0, 50.0
    terms = ((0.05, 3.0, 0.4), (0.03, 7.5, 2.1), (0.02, 1.2, -1.0))
    start = {"law": "constant_torque", "inertia": J, "torque": T0, "flange.w_start": w0, "flange.tau": T0,
             "sensor_cutoff": 0.0}
    for k, (a, f, ph) in enumerate(terms, start=1):
        start.update({f"fluctuation{k}_amplitude": a, f"fluctuation{k}_frequency": f, f"fluctuation{k}_phase": ph})
    s = slave("Load")
    s.initialize(start)
    g0 = 1.0 + sum(a * math.sin(ph) for a, _, ph in terms)
    assert s.get("law_torque") == pytest.approx(T0 * g0, rel=1e-12)
    ts, ws = [], []
    for i in range(200):
        s.step(1e-3)
        ts.append((i + 1) * 1e-3)
        ws.append(s.get("flange.w"))
    t = np.array(ts)
    expected = w0 + sum(T0 * a / (J * 2 * np.pi * f) * (np.cos(2 * np.pi * f * t + ph) - np.cos(ph))
                        for a, f, ph in terms)
    # 1e-9 of the 1.4 rad/s swing: RK4 on slow sines is exact to round-off; the law read at
    # the sub-step's start instead of each stage's time is 2.4e-5 off (tests/dynamics/test_fluctuation.py)
    assert np.abs(np.array(ws) - expected).max() < 1e-9 * np.ptp(expected)
