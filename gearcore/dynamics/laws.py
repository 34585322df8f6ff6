"""Component equations as compiled scalar functions.

These are the single place where the component physics is written.  The monolithic
reference engine calls them from its compiled right-hand side, and the FMU slaves call
the same functions (compiled, or as plain Python through ``.py_func``), so the two
engines cannot drift apart.

Sign conventions: every rotation is positive in the sense of its shaft's rotation when
driven (so a pinion and its gear both turn positively); a torque is positive when it
accelerates its body in that sense; a spring element's force is positive in tension of
the coordinate difference it acts on.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from ..base.jit import CACHE

_JIT = dict(cache=CACHE, nogil=True, inline="always")

# torque-law codes (Motor and Load share them)
LAW_CONSTANT = 0        # T = p0
LAW_SPEED_CONTROL = 1   # PI on speed: T = p2 + Kp (w_ref - w) + Ki int(w_ref - w), limited to |T| <= p3
LAW_CURVE = 2           # T = table(w) (linear interpolation, held constant outside)
LAW_INDUCTION = 3       # Kloss: T = 2 T_b / (s/s_b + s_b/s), s = (w_s - w) / w_s
LAW_POLYNOMIAL = 4      # T = p0 + p1 w + p2 w |w|  (brake + viscous + fan, seed 004's load)
LAW_RAMP = 5            # T = p0 + p1 t  (an outside torque linear in time: FMU port coupling)

# the names of these codes are declared with the TorqueLaw parameters
# (gearcore.dynamics.components.LAW_NAMES; tests/test_declarations.py checks both agree)

# mesh damping modes (kernel m_damp_mode): 0 constant c, 1 stiffness-proportional c = beta k(t)


@nb.njit(**_JIT)
def spring_damper(k, c, dx, dv):
    """Force (torque) of a linear spring-damper: k dx + c dv.

    Shaft: torque k (phi_a - phi_b) + c (w_a - w_b) (seed 004 eq. 1, k_23, c_23).
    Bearing: force k x + c v against the support (seed 000, seed 004 k_b, c_b).
    """
    return k * dx + c * dv


@nb.njit(**_JIT)
def backlash(lam, b):
    """Clearance function f(lambda) of seed 001 with half backlash b (total clearance 2b).

    f = lambda - b for lambda > b, 0 for |lambda| <= b, lambda + b for lambda < -b.
    """
    if lam > b:
        return lam - b
    if lam < -b:
        return lam + b
    return 0.0


@nb.njit(**_JIT)
def periodic_lookup(tables, row, n, period, angle):
    """Linear interpolation in a table sampled uniformly over [0, period), periodic.

    The table is ``tables[row, :n]`` (a row of the kernel's padded 2-D table, indexed in
    place: a slice would cost an atomic reference count at every call).
    Returns ``(value, slope)`` with the slope d(value)/d(angle) of the segment.
    """
    step = period / n
    i, j, f = periodic_position(n, step, period, angle)
    slope = (tables[row, j] - tables[row, i]) / step
    return tables[row, i] + f * (tables[row, j] - tables[row, i]), slope


@nb.njit(**_JIT)
def periodic_position(n, step, period, angle):
    """Where ``angle`` falls in a periodic table of ``n`` nodes ``step`` apart (``period = n
    step``): the segment's nodes ``i``, ``j`` (``j`` wraps to 0) and the fraction ``f`` of
    the segment, for :func:`periodic_lookup` and for the kernel
    (``gearcore.dynamics.kernel.integrate``: several tables at one angle, ``step`` once per
    run), which calls it when its guess from the evaluation before does not hold.
    """
    # np.floor keeps the float (math.floor goes through an int and back, on the critical path)
    a = angle - period * np.floor(angle / period)
    pos = a / step
    i = int(pos)
    if i >= n:
        i = n - 1
    if i < 0:  # only a non-finite angle: a node index rather than a read outside the table
        i = 0
    f = pos - i
    j = i + 1
    if j == n:
        j = 0
    return i, j, f


@nb.njit(**_JIT)
def _tooth_table(te, row, start, z, angle, rate, accel):
    """One gear's share of :func:`pitch_error`: the deviations ``te[row, start:start + z]``."""
    step = 2.0 * math.pi / z
    a = angle - 2.0 * math.pi * math.floor(angle / (2.0 * math.pi))
    pos = a / step
    i = int(pos)
    if i >= z:
        i = z - 1
    j = i + 1
    if j == z:
        j = 0
    e0 = te[row, start + i]
    slope = (te[row, start + j] - e0) / step
    return e0 + (pos - i) * step * slope, slope * rate, slope * accel


@nb.njit(**_JIT)
def pitch_error(te, row, theta_p, omega_p, alpha_p, theta_g, omega_g, alpha_g):
    """Transmission error of per-tooth cumulative pitch deviations and its time derivatives.

    Each gear's tooth ``j`` carries its deviation at the gear's angle ``2 pi j / z`` (from
    the engine's zero angle); between two teeth the deviation is interpolated linearly over
    the tooth pitch, and the pattern repeats every revolution of that gear, so it excites
    that gear's shaft orders.  The pinion's and the gear's add, e = e_p(theta_p) +
    e_g(theta_g), and enter the mesh deflection as the static transmission error does
    (lambda = sum (d lambda / d q) q - e).

    ``te[row]`` is the kernel's transmission-error row: ``te[row, 3]``, ``te[row, 4]`` the
    tooth counts z_p, z_g (0: no pitch error), then z_p pinion and z_g gear deviations (m).
    Returns ``(e, de/dt, d2e/dt2)`` with the second derivative the slope times the angular
    acceleration (the kinks at the teeth are not resolved).
    """
    zp = int(te[row, 3])
    if zp == 0:
        return 0.0, 0.0, 0.0
    zg = int(te[row, 4])
    e1, d1, a1 = _tooth_table(te, row, 5, zp, theta_p, omega_p, alpha_p)
    e2, d2, a2 = _tooth_table(te, row, 5 + zp, zg, theta_g, omega_g, alpha_g)
    return e1 + e2, d1 + d2, a1 + a2


@nb.njit(**_JIT)
def mesh_force(k, c, lam, lam_dot, b):
    """Mesh force along the line of action: k f(lambda) + c lambda_dot (seed 001).

    The damping acts only while teeth touch: not across an open backlash
    (|lambda| <= b), and not while no tooth pair is in contact (k = 0, e.g. the gap a
    broken tooth leaves when the contact ratio is below 2).
    """
    f = backlash(lam, b)
    if (b > 0.0 and f == 0.0) or k <= 0.0:
        return 0.0
    return k * f + c * lam_dot


@nb.njit(**_JIT)
def fluctuation(t, q):
    """Slow fluctuation factor g(t) = 1 + sum_k a_k sin(w_k t + phi_k) of a torque law.

    ``q`` is the tuple (a_1, w_1, phi_1, a_2, w_2, phi_2, a_3, w_3, phi_3), w_k = 2 pi f_k
    in rad/s.  A term with a_k = 0 is skipped, so a law without fluctuation gets exactly 1.0
    (and its torque is bit for bit the unmodulated one).
    """
    g = 1.0
    if q[0] != 0.0:
        g += q[0] * math.sin(q[1] * t + q[2])
    if q[3] != 0.0:
        g += q[3] * math.sin(q[4] * t + q[5])
    if q[6] != 0.0:
        g += q[6] * math.sin(q[7] * t + q[8])
    return g


@nb.njit(**_JIT)
def torque_law(code, p, w, integ, t, g):
    """Torque of a motor or load law and the rate of its controller state.

    Parameters
    ----------
    code : int
        One of the ``LAW_*`` codes except ``LAW_CURVE`` (:func:`curve_torque`).
    p : tuple of 6 floats
        Law parameters (a tuple, not an array row: an array argument costs an atomic
        reference count at every call of the kernel's right-hand side): constant (p0
        torque); speed control (p0 reference speed, p1 Kp, p2 feed-forward torque, p3
        torque limit, p4 Ki); induction (p0 synchronous speed, p1 breakdown torque, p2
        breakdown slip); polynomial (p0, p1, p2); ramp (p0 + p1 t).
    w : float
        Speed of the flange, rad/s.
    integ : float
        Controller state (integral of the speed error), rad.
    t : float
        Time, s.
    g : float
        Slow fluctuation factor (:func:`fluctuation`, 1: none): the set speed of a speed
        law (speed control, induction: a fluctuating speed command or supply frequency) is
        ``g p0``, the torque of every other law ``g`` times its torque.

    Returns
    -------
    torque, d_integ : float
    """
    if code == LAW_CONSTANT:
        return g * p[0], 0.0
    if code == LAW_SPEED_CONTROL:
        err = g * p[0] - w
        tq = p[2] + p[1] * err + p[4] * integ
        lim = p[3]
        if tq > lim:
            return lim, 0.0 if err > 0 else err  # anti-windup: stop integrating outward
        if tq < -lim:
            return -lim, 0.0 if err < 0 else err
        return tq, err
    if code == LAW_INDUCTION:
        ws = g * p[0]
        s = (ws - w) / ws
        sb = p[2]
        if abs(s) < 1e-12:
            return 0.0, 0.0
        return 2.0 * p[1] / (s / sb + sb / s), 0.0
    if code == LAW_RAMP:
        return g * (p[0] + p[1] * t), 0.0
    # LAW_POLYNOMIAL
    return g * (p[0] + p[1] * w + p[2] * w * abs(w)), 0.0


@nb.njit(**_JIT)
def curve_torque(curve_w, curve_t, w):
    """Torque of a ``LAW_CURVE`` law: the torque-speed table (speeds increasing) interpolated
    linearly at ``w``, held constant outside it."""
    return np.interp(w, curve_w, curve_t)
