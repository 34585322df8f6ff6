"""Compiled right-hand side and fixed-step RK4 integrator of the monolithic model.

The model is a set of degrees of freedom (rotations and translations) with diagonal
inertia, linear spring-dampers between them or to ground (shafts, bearings), gear meshes
whose line-of-action deflection is a linear combination of the degrees of freedom, and
torque laws (motors, loads).  The component physics is in :mod:`gearcore.dynamics.laws`.

State vector: ``[q (n), q_dot (n), controller states (n_c), energy (3)]``; the three
energy states integrate the source power, the dissipated power and the power put in by
the parametric excitation (time-varying stiffness and static transmission error), so a
run can be checked for its energy balance.
"""

from __future__ import annotations

import math
from pathlib import Path

import numba as nb
import numpy as np

from ..base.jit import CACHE, drop_stale_cache, pointer
from .laws import (LAW_CURVE, curve_torque, fluctuation, mesh_force, periodic_position, pitch_error, spring_damper,
                   torque_law)


# numba keys a cached function on its own source file only: a change in the inlined
# component laws must drop the cached kernel too
drop_stale_cache(__file__, Path(__file__).resolve().parent / "laws.py")

_JIT = dict(cache=CACHE, nogil=True)

STATUS_OK = 0
STATUS_DIVERGED = 1


@nb.njit(**_JIT)
def _te(amp, mult, phase, theta, omega, alpha):
    """Static transmission error e = a sin(m theta + phase) and its first two time derivatives."""
    if amp == 0.0:
        return 0.0, 0.0, 0.0
    arg = mult * theta + phase
    s, c = math.sin(arg), math.cos(arg)
    e = amp * s
    ed = amp * c * mult * omega
    edd = amp * (c * mult * alpha - s * (mult * omega) ** 2)
    return e, ed, edd


@nb.njit(**_JIT)
def integrate(y, t0, h, sub, n_out, n, inv_m, spr_i, spr_j, spr_k, spr_c, spr_anchor,
              m_idx, m_coef, m_ang, m_n, m_tab, m_arm1, m_arm2, m_period, m_damp_mode, m_damp, m_b,
              m_te, m_fric, m_rotp, m_rotg,
              s_dof, s_code, s_par, s_cw, s_ct, s_sign, s_state, f_sos, f_z,
              m_cnt, m_dof, m_cf, m_step, flags,
              out_y, out_acc, out_mesh, out_src, raw_y, raw_acc, raw_mesh, raw_src, lam_limit):
    """Advance ``y`` by ``n_out`` output intervals of ``sub`` RK4 steps of size ``h``.

    Records, at the end of each interval, the state, the accelerations, the mesh quantities
    (lambda, F, k, lambda_dot, lambda_ddot) and the source torques, each passed through the
    sensor filter (``f_sos`` second-order sections run at every sub-step on the channel's
    mean over the sub-step, states ``f_z`` of shape (sections + 1, 2, channels), its last
    section row the last two means; no sections: plain samples).  ``sub = 0`` records the outputs of
    the current state, unfiltered, into row 0.  Stops early when the state stops being
    finite or a mesh deflection exceeds ``lam_limit``; returns the number of recorded
    samples and a status code.

    A spring with no second end (``spr_j = -1``) is tied to an anchor that moves as
    ``q + v s + a s^2 / 2``, ``s = t - t_ref`` (``spr_anchor`` rows ``[t_ref, q, v, a]``):
    zero for a bearing or a fixed support, the far end's extrapolated motion when the
    spring is a compliance cut between two co-simulated bodies (docs/architecture.md,
    "Coupling").
    """
    # One loop over every right-hand-side evaluation, with the right-hand side written out
    # once in its body: no inner function and no array argument on the hot path.  An inner
    # function (a closure over the model's ~40 arrays) cost an atomic incref and decref of
    # every captured array at every call, 3/4 of the whole kernel's time (a
    # one-DOF rotor took 0.65 us per RK4 step).
    ns = y.shape[0]
    nm = m_idx.shape[0]
    nsrc = s_dof.shape[0]
    nq = ns - 3                      # positions, velocities, controller states
    ne = nq                          # the three energy integrals follow
    nsec = f_sos.shape[0]
    nch = nq + n + 5 * nm + nsrc
    # The filter states ``f_z`` are used in place, section-major with the channels
    # contiguous: the filter runs one section over all channels at a time, a loop of
    # independent channels the compiler vectorises, with the section's coefficients in
    # registers.  The working arrays the hot loop writes are each allocated here: memory of
    # a fresh allocation is known to alias nothing else, which lets the compiler keep values
    # in registers across the stores and vectorise without run-time overlap checks (views of
    # one scratch array made once per Kernel saved the allocations and cost more: 8 % on the
    # reference engine).
    if f_z.shape[0] != nsec + 1 or f_z.shape[2] != nch or m_cnt.shape[0] != nm or flags.shape[0] < 2:
        raise ValueError("integrate: filter states or mesh terms of another model")
    kk = np.empty((4, ns))          # RK4 stages; row 0 is also the derivative at the state
    tmp = np.empty(ns)
    mo = np.empty((nm, 4))
    so = np.empty(nsrc)
    f = np.empty(n)
    chan = np.empty(nch)
    # the sub-step's start and the RK4-weighted means: one allocation
    sm = np.empty(2 * ns + 4 * nm + nsrc)
    y0 = sm[0:ns]
    d0 = sm[ns:2 * ns]
    mo0 = sm[2 * ns:2 * ns + 2 * nm].reshape((nm, 2))          # deflection and its rate at the sub-step's start
    amo = sm[2 * ns + 2 * nm:2 * ns + 4 * nm].reshape((nm, 2))  # RK4-weighted means of the mesh force and stiffness
    aso = sm[2 * ns + 4 * nm:]
    kfl = np.zeros(nm)                  # each mesh's period count and table segment at the
    kti = np.zeros(nm, dtype=np.int64)  # evaluation before (the table lookup, below)
    # with the sensor filter on, it is fed each channel's mean over the sub-step (see below)
    means = nsec > 0
    # Indices read from the model's arrays index as unsigned: a signed one gets numba's
    # negative-index wrap-around (three instructions an access, on every access of the
    # right-hand side); the model's indices are never negative (-1 marks a missing
    # spring end, tested before use).  They have names of their own (si, ju, d, ua, ui, uj):
    # numba gives a name one type in the whole function, and a name also used for a signed
    # index would make them signed again.
    un = np.uint64(n)

    # Per run, not per evaluation: whether any mesh has a pitch error and any source a slow
    # fluctuation (the variability models, off in most runs).  Without them the right-hand side
    # skips their branches: the same result, as fluctuation() is exactly 1.0 and a mesh
    # without pitch error adds nothing.
    # They are read from ``flags`` at each use: a loop-invariant local let the compiler
    # duplicate the whole evaluation loop per combination, which cost the reference engine
    # more than the branches it saved.
    flags[0] = 0
    for m in range(nm):
        if m_te[m, 3] != 0.0:
            flags[0] = 1
    flags[1] = 0
    for s in range(nsrc):
        if s_par[s, 6] != 0.0 or s_par[s, 9] != 0.0 or s_par[s, 12] != 0.0:
            flags[1] = 1

    t = t0
    te = t0
    # evaluation 0 is the derivative at (t0, y); each sub-step then evaluates at its three
    # intermediate points and at its end (the next sub-step's first stage and the outputs)
    evaluations = 1 if sub == 0 else 1 + 4 * sub * n_out
    done = 0                         # sub-steps completed
    # The stage counts up and wraps (no modulo); the first three stages differ only in the
    # row of kk and the step fraction: (0.5 h) kk and t + 0.5 h as before, the same operations.
    hs = 0.5 * h
    h6 = h / 6.0
    stage = 3
    for e in range(evaluations):
        if e == 0:
            for i in range(ns):
                tmp[i] = y[i]
            dst = 0
        else:
            stage = 0 if stage == 3 else stage + 1
            if stage < 3:
                if stage == 0 and means:  # the sub-step's start, and its share of the RK4-weighted means
                    for i in range(ns):
                        y0[i] = y[i]
                        d0[i] = kk[0, i]
                    for m in range(nm):
                        mo0[m, 0] = mo[m, 0]
                        mo0[m, 1] = mo[m, 3]
                        amo[m, 0] = mo[m, 1] / 6.0
                        amo[m, 1] = mo[m, 2] / 6.0
                    for s in range(nsrc):
                        aso[s] = so[s] / 6.0
                a = h if stage == 2 else hs
                for i in range(ns):
                    tmp[i] = y[i] + a * kk[stage, i]
                te = t + a
                dst = stage + 1
            else:
                for i in range(ns):
                    y[i] += h6 * (kk[0, i] + 2.0 * kk[1, i] + 2.0 * kk[2, i] + kk[3, i])
                t += h
                te = t
                for i in range(ns):
                    tmp[i] = y[i]
                dst = 0

        # --- right-hand side at (te, tmp) into kk[dst]; mesh and source outputs into mo, so
        for i in range(n):
            f[i] = 0.0
        p_diss = 0.0
        p_exc = 0.0
        p_src = 0.0
        for s in range(spr_i.shape[0]):
            si = np.uint64(spr_i[s])
            j = spr_j[s]
            ju = np.uint64(j)
            dx = tmp[si]
            dv = tmp[un + si]
            if j >= 0:
                dx -= tmp[ju]
                dv -= tmp[un + ju]
            else:
                sa = te - spr_anchor[s, 0]
                dx -= spr_anchor[s, 1] + sa * (spr_anchor[s, 2] + sa * (0.5 * spr_anchor[s, 3]))
                dv -= spr_anchor[s, 2] + sa * spr_anchor[s, 3]
            force = spring_damper(spr_k[s], spr_c[s], dx, dv)
            f[si] -= force
            if j >= 0:
                f[ju] += force
            p_diss += spr_c[s] * dv * dv
        for m in range(nm):
            lam = 0.0
            lamd = 0.0
            for a in range(m_cnt[m]):
                d = np.uint64(m_dof[m, a])
                lam += m_cf[m, a] * tmp[d]
                lamd += m_cf[m, a] * tmp[un + d]
            ua = np.uint64(m_ang[m])
            theta = tmp[ua]
            omega = tmp[un + ua]
            ev, evd, _ = _te(m_te[m, 0], m_te[m, 1], m_te[m, 2], theta, omega, 0.0)
            if flags[0] and m_te[m, 3] != 0.0:  # per-tooth pitch deviations of either gear
                pe, ped, _ = pitch_error(m_te, m, theta, omega, 0.0, tmp[m_rotg[m]], tmp[n + m_rotg[m]], 0.0)
                ev += pe
                evd += ped
            lam -= ev
            lamd -= evd
            # laws.periodic_position (its node spacing per run, its position shared by the
            # tables), with the period count k = floor(theta / period) and the segment i
            # guessed from the evaluation before and checked after.  The reduction theta -
            # period k, the division by the spacing and the table's reads then start without
            # waiting for the division and floor that give k and the conversion that gives i:
            # these were on the chain from one RK4 stage to the next, and the check is not (a
            # branch the processor predicts).  A wrong guess (a node or a period boundary
            # crossed, the first evaluation of a call: 2.5 % of them on two_stage_spur) takes
            # periodic_position itself; theta = 0 always does (-0.0 and 0.0 reduce
            # differently).  Either way the numbers are periodic_position's: a guess that
            # holds is its k and, in the table's range, its unclamped i.
            per = m_period[m]
            nt = m_n[m]
            ti = kti[m]
            pos = (theta - per * kfl[m]) / m_step[m]
            q = np.floor(theta / per)
            if q == kfl[m] and int(pos) == ti and theta != 0.0:
                tf = pos - ti
                tj = ti + 1
                if tj == nt:
                    tj = 0
            else:
                ti, tj, tf = periodic_position(nt, m_step[m], per, theta)
                kfl[m] = q
                kti[m] = ti
            ui = np.uint64(ti)
            uj = np.uint64(tj)
            slope = (m_tab[m, uj] - m_tab[m, ui]) / m_step[m]
            km = m_tab[m, ui] + tf * (m_tab[m, uj] - m_tab[m, ui])
            if m_damp_mode[m] == 1:
                cm = m_damp[m] * km
            else:
                cm = m_damp[m]
            force = mesh_force(km, cm, lam, lamd, m_b[m])
            for a in range(m_cnt[m]):
                f[np.uint64(m_dof[m, a])] -= force * m_cf[m, a]
            fl = lam
            if m_b[m] > 0.0:
                fl = lam - m_b[m] if lam > m_b[m] else (lam + m_b[m] if lam < -m_b[m] else 0.0)
            damp_force = force - km * fl
            p_diss += damp_force * lamd
            p_exc += 0.5 * slope * omega * fl * fl - force * evd
            if m_fric[m] > 0.0:
                a1 = m_arm1[m, ui] + tf * (m_arm1[m, uj] - m_arm1[m, ui])
                a2 = m_arm2[m, ui] + tf * (m_arm2[m, uj] - m_arm2[m, ui])
                tp = -m_fric[m] * force * a1
                tg = m_fric[m] * force * a2
                f[m_rotp[m]] += tp
                f[m_rotg[m]] += tg
                p_diss -= tp * tmp[n + m_rotp[m]] + tg * tmp[n + m_rotg[m]]
            mo[m, 0] = lam
            mo[m, 1] = force
            mo[m, 2] = km
            mo[m, 3] = lamd
        for s in range(nsrc):
            d = np.uint64(s_dof[s])
            st = s_state[s]
            integ = tmp[2 * n + st] if st >= 0 else 0.0
            # the law's slow fluctuation at this RK4 stage's own time te
            g = 1.0
            if flags[1]:
                g = fluctuation(te, (s_par[s, 6], s_par[s, 7], s_par[s, 8], s_par[s, 9], s_par[s, 10],
                                     s_par[s, 11], s_par[s, 12], s_par[s, 13], s_par[s, 14]))
            if s_code[s] == LAW_CURVE:  # its table's slices are counted references: not on the common path
                tq, di = g * curve_torque(s_cw[s], s_ct[s], tmp[un + d]), 0.0
            else:
                tq, di = torque_law(s_code[s], (s_par[s, 0], s_par[s, 1], s_par[s, 2], s_par[s, 3],
                                                s_par[s, 4], s_par[s, 5]), tmp[un + d], integ, te, g)
            f[d] += s_sign[s] * tq
            p_src += s_sign[s] * tq * tmp[un + d]
            so[s] = tq
            if st >= 0:
                kk[dst, 2 * n + st] = di
        for i in range(n):
            kk[dst, i] = tmp[n + i]
            kk[dst, n + i] = f[i] * inv_m[i]
        kk[dst, ne] = p_src
        kk[dst, ne + 1] = p_diss
        kk[dst, ne + 2] = p_exc

        if means and dst != 0:  # k2 and k3 weigh 1/3, k4 1/6
            w = 1.0 / 6.0 if dst == 3 else 1.0 / 3.0
            for m in range(nm):
                amo[m, 0] += w * mo[m, 1]
                amo[m, 1] += w * mo[m, 2]
            for s in range(nsrc):
                aso[s] += w * so[s]
        if dst != 0 or (e == 0 and sub != 0):
            continue
        if e > 0:
            done += 1
            bad = False
            for i in range(ns):
                if not math.isfinite(y[i]):
                    bad = True
            for m in range(nm):
                if not (abs(mo[m, 0]) < lam_limit):
                    bad = True
            if bad:
                return (done - 1) // sub, STATUS_DIVERGED

        last = done == sub * n_out
        # --- the recorded channels at (t, y), from kk[0], mo, so: the filter's input when it
        # takes no means; with the means only the final state's raw record needs them
        if not means or last or sub == 0:
            for i in range(nq):
                chan[i] = y[i]
            for i in range(n):
                chan[nq + i] = kk[0, n + i]
            base = nq + n
            for m in range(nm):
                # lambda_ddot = sum coef * q_ddot - e_ddot
                acc = 0.0
                for a in range(m_cnt[m]):
                    acc += m_cf[m, a] * kk[0, n + m_dof[m, a]]
                dang = m_ang[m]
                _, _, edd = _te(m_te[m, 0], m_te[m, 1], m_te[m, 2], y[dang], y[n + dang], kk[0, n + dang])
                if flags[0] and m_te[m, 3] != 0.0:
                    gang = m_rotg[m]
                    _, _, ped = pitch_error(m_te, m, y[dang], y[n + dang], kk[0, n + dang], y[gang], y[n + gang],
                                            kk[0, n + gang])
                    edd += ped
                for j in range(4):
                    chan[base + 5 * m + j] = mo[m, j]
                chan[base + 5 * m + 4] = acc - edd
            base += 5 * nm
            for s in range(nsrc):
                chan[base + s] = so[s]
        if sub == 0:  # the outputs now, unfiltered, and nothing else
            _record(0, y, chan, nq, n, nm, nsrc, out_y, out_acc, out_mesh, out_src)
            _record(0, y, chan, nq, n, nm, nsrc, raw_y, raw_acc, raw_mesh, raw_src)
            return 1, STATUS_OK
        if last:  # the final state's unfiltered outputs
            _record(0, y, chan, nq, n, nm, nsrc, raw_y, raw_acc, raw_mesh, raw_src)
        if means:
            # The sensor filter's input is each channel's mean over the sub-step, not its value
            # at the end: a box pre-filter whose zeros at the multiples of the sub-step rate
            # keep the content there (the stiffness table's kinks, a lost contact's jumps)
            # from folding onto the spectrum when the filter samples at that rate
            # (docs/architecture.md, "Sensor model").  Velocities and accelerations: exact
            # (differences of the integrated state); positions and the deflection: cubic
            # Hermite (exact to the RK4 order); forces, stiffness, torques: RK4's weights.
            for i in range(n):
                chan[i] = 0.5 * (y0[i] + y[i]) + h / 12.0 * (d0[i] - kk[0, i])
                chan[n + i] = (y[i] - y0[i]) / h
                chan[nq + i] = (y[n + i] - y0[n + i]) / h
            for i in range(2 * n, nq):
                chan[i] = 0.5 * (y0[i] + y[i]) + h / 12.0 * (d0[i] - kk[0, i])
            base = nq + n
            for m in range(nm):
                chan[base + 5 * m] = 0.5 * (mo0[m, 0] + mo[m, 0]) + h / 12.0 * (mo0[m, 1] - mo[m, 3])
                chan[base + 5 * m + 1] = amo[m, 0]
                chan[base + 5 * m + 2] = amo[m, 1]
                chan[base + 5 * m + 3] = (mo[m, 0] - mo0[m, 0]) / h
                chan[base + 5 * m + 4] = (mo[m, 3] - mo0[m, 1]) / h
            base += 5 * nm
            for s in range(nsrc):
                chan[base + s] = aso[s]
            # A mean lags the sub-step's end by h/2, an h-dependent delay that moves FM4 of an
            # impulsive signal by 3 % between 1.65 and 0.275 us.  11/6 M_n - 7/6 M_n-1 + 1/3
            # M_n-2 is the value at the end to third order: with the box, gain 1 + O((w h)^3),
            # 1e-6 at 4.2 kHz and 1.65 us (the box alone: -(w h)^2/24, 7.7e-5), and the box's
            # zeros at the multiples of the sub-step rate stay.  M_n-1, M_n-2: the filter
            # states' last row.
            for c in range(nch):
                v = chan[c]
                chan[c] = 11.0 / 6.0 * v - 7.0 / 6.0 * f_z[nsec, 0, c] + f_z[nsec, 1, c] / 3.0
                f_z[nsec, 1, c] = f_z[nsec, 0, c]
                f_z[nsec, 0, c] = v
        # sensor model: causal low-pass over every sub-step (transposed direct form II
        # biquads), so the samples carry no aliased content (docs/architecture.md)
        for q in range(nsec):
            b0 = f_sos[q, 0]
            b1 = f_sos[q, 1]
            b2 = f_sos[q, 2]
            a1 = f_sos[q, 4]
            a2 = f_sos[q, 5]
            for c in range(nch):
                v = chan[c]
                yv = b0 * v + f_z[q, 0, c]
                f_z[q, 0, c] = b1 * v - a1 * yv + f_z[q, 1, c]
                f_z[q, 1, c] = b2 * v - a2 * yv
                chan[c] = yv
        if done % sub == 0:
            _record(done // sub - 1, y, chan, nq, n, nm, nsrc, out_y, out_acc, out_mesh, out_src)
    return n_out, STATUS_OK


@nb.njit(**_JIT)
def mesh_terms(m_idx, m_coef, m_period, m_n):
    """Each mesh's degrees of freedom without the padding of ``m_idx`` (the same terms in
    the same order as the padded row): counts, DOF indices and coefficients, and its
    table's node spacing.  Once per Kernel, compiled so that a zero node count raises as
    the kernel's own division did."""
    nm, na = m_idx.shape
    m_cnt = np.zeros(nm, dtype=np.int64)
    m_dof = np.zeros((nm, na), dtype=np.int64)
    m_cf = np.zeros((nm, na))
    m_step = np.empty(nm)
    for m in range(nm):
        k = 0
        for a in range(na):
            if m_idx[m, a] >= 0:
                m_dof[m, k] = m_idx[m, a]
                m_cf[m, k] = m_coef[m, a]
                k += 1
        m_cnt[m] = k
        m_step[m] = m_period[m] / m_n[m]
    return m_cnt, m_dof, m_cf, m_step


@nb.njit(**_JIT)
def _record(k, y, chan, nq, n, nm, nsrc, out_y, out_acc, out_mesh, out_src):
    """Row ``k`` of the output buffers from the channels (the energy integrals from ``y``)."""
    ns = y.shape[0]
    for i in range(nq):
        out_y[k, i] = chan[i]
    for i in range(nq, ns):
        out_y[k, i] = y[i]           # energy integrals: never filtered
    for i in range(n):
        out_acc[k, i] = chan[nq + i]
    base = nq + n
    for m in range(nm):
        for j in range(5):
            out_mesh[k, m, j] = chan[base + 5 * m + j]
    base += 5 * nm
    for s in range(nsrc):
        out_src[k, s] = chan[base + s]


#: The arrays of a compiled model, in the order :func:`integrate` takes them.
KERNEL_FIELDS = ("n", "inv_m", "spr_i", "spr_j", "spr_k", "spr_c", "spr_anchor",
                 "m_idx", "m_coef", "m_ang", "m_n", "m_tab", "m_arm1", "m_arm2", "m_period",
                 "m_damp_mode", "m_damp", "m_b", "m_te", "m_fric", "m_rotp", "m_rotg",
                 "s_dof", "s_code", "s_par", "s_cw", "s_ct", "s_sign", "s_state", "f_sos", "f_z")
#: What :class:`Kernel` derives from them, made once per Kernel, in the order :func:`integrate`
#: takes them after :data:`KERNEL_FIELDS`: the meshes' compacted terms (:func:`mesh_terms`),
#: and the flags of the variability models (set by each call).
KERNEL_DERIVED = ("m_cnt", "m_dof", "m_cf", "m_step", "flags")


class Recording:
    """Output buffers of :func:`integrate` for ``samples`` records of a model."""

    def __init__(self, kernel: "Kernel", samples: int):
        ns = 2 * kernel.n + kernel.n_controller + 3
        self.y = np.empty((samples, ns))
        self.acc = np.zeros((samples, kernel.n))
        self.mesh = np.zeros((samples, kernel.m_idx.shape[0], 5))
        self.src = np.zeros((samples, kernel.s_dof.shape[0]))
        self._all = (self.y, self.acc, self.mesh, self.src)

    def view(self, start: int) -> tuple:
        if start == 0:
            return self._all
        return self.y[start:], self.acc[start:], self.mesh[start:], self.src[start:]


class Kernel:
    """The named interface of the compiled model: one object instead of 36 positional arguments.

    Attributes are the arrays of :data:`KERNEL_FIELDS` (degrees of freedom, springs with
    their anchors, meshes, torque sources, the sensor filter) and of :data:`KERNEL_DERIVED`,
    made here from them; :meth:`run` is the only caller of :func:`integrate` in Python.
    """

    def __init__(self, **arrays):
        n_ctrl = int(np.count_nonzero(arrays["s_state"] >= 0))
        self.channels = 2 * arrays["n"] + n_ctrl + arrays["n"] + 5 * arrays["m_idx"].shape[0] \
            + arrays["s_dof"].shape[0]
        arrays.setdefault("f_sos", np.zeros((0, 6)))
        arrays.setdefault("f_z", np.zeros((arrays["f_sos"].shape[0] + 1, 2, self.channels)))
        missing = [f for f in KERNEL_FIELDS if f not in arrays]
        if missing:
            raise TypeError(f"Kernel needs {', '.join(missing)}")
        for f in KERNEL_FIELDS:
            setattr(self, f, arrays[f])
        self.n_controller = n_ctrl
        self._scratch = None
        # The model's arrays do not change after this (the ports' couplings, s_par column 0
        # and the sensor aside), so the meshes' compacted terms are made here, not per call.
        self.m_cnt, self.m_dof, self.m_cf, self.m_step = mesh_terms(self.m_idx, self.m_coef, self.m_period,
                                                                    self.m_n)
        self.flags = np.zeros(2, dtype=np.int64)
        self._pack()

    def _pack(self) -> None:
        self._args = tuple(getattr(self, f) for f in KERNEL_FIELDS + KERNEL_DERIVED)

    def set_sensor(self, sos, channels_now=None) -> None:
        """Use the sensor filter ``sos`` (second-order sections, or None for plain samples),
        with its states at rest at the channel values ``channels_now`` (a raw record)."""
        sos = np.zeros((0, 6)) if sos is None else np.ascontiguousarray(sos, dtype=float)
        self.f_sos = sos
        # (sections + 1, 2, channels): the states of each section, and one more row: each
        # channel's last two sub-step means
        self.f_z = np.zeros((sos.shape[0] + 1, 2, self.channels))
        if sos.shape[0] and channels_now is not None:
            self.f_z[:-1] = steady_state(sos, channels_now)
            self.f_z[-1, :, :] = np.asarray(channels_now, dtype=float)[None, :]
        self._pack()

    def set_sos(self, sos) -> None:
        """Replace the filter's coefficients (same order), keeping its states."""
        self.f_sos = np.ascontiguousarray(sos, dtype=float)
        self._pack()

    def channels_of(self, rec: "Recording", row: int = 0) -> np.ndarray:
        """The recorded channels of a row, in the kernel's filter order."""
        nq = rec.y.shape[1] - 3
        return np.concatenate([rec.y[row, :nq], rec.acc[row], rec.mesh[row].ravel(), rec.src[row]])

    def run(self, y, t0, h, sub, n_out, rec: Recording, start: int = 0, lam_limit: float = 1e-3,
            raw: Recording | None = None):
        """Advance ``y`` by ``n_out`` intervals of ``sub`` RK4 steps ``h``, recording into
        ``rec`` from row ``start`` (and the final state's unfiltered outputs into ``raw``);
        returns (samples recorded, status)."""
        if raw is None:
            if self._scratch is None:
                self._scratch = Recording(self, 1)
            raw = self._scratch
        return integrate(y, t0, h, sub, n_out, *self._args, *rec.view(start), *raw._all, lam_limit)



#: Order of the sensor's Butterworth low-pass and its cutoff as a fraction of the sample rate:
#: at 25.6 kHz, flat to 0.01 dB up to 5 kHz, -48 dB at 19.2 kHz (what folds onto 6.4 kHz).
SENSOR_ORDER = 6
SENSOR_CUTOFF_RATIO = 0.3
#: Smallest cutoff x sub-step the sensor filter is designed for: the 6th-order Butterworth's
#: second-order sections keep their DC gain within 1.2e-6 of 1 down to 1e-6, lose 1e-4 at 1e-7,
#: 2 % at 1e-8, and at 1e-9 SciPy's sections give 0/0 (NaN outputs for ever).
SENSOR_MIN_RATIO = 1e-6


def sensor_sos(cutoff: float, substep: float):
    """Second-order sections of the sensor low-pass (Butterworth, SENSOR_ORDER) at the RK4
    sub-step rate 1/``substep``; None when ``cutoff`` is 0 (plain samples)."""
    from scipy.signal import butter

    if not cutoff:
        return None
    fs = 1.0 / substep
    if not cutoff * substep >= SENSOR_MIN_RATIO:
        from ..base.errors import ParameterError
        raise ParameterError("sensor_cutoff", cutoff, f"must be >= {SENSOR_MIN_RATIO / substep:.6g} Hz for an RK4 "
                             f"sub-step of {substep:.4g} s (a lower cutoff makes the filter numerically singular)")
    if not 0.0 < cutoff < 0.45 * fs:
        from ..base.errors import ParameterError
        raise ParameterError("sensor_cutoff", cutoff, f"must lie in (0, {0.45 * fs:.6g}) Hz for an "
                             f"RK4 sub-step of {substep:.4g} s")
    return butter(SENSOR_ORDER, cutoff, fs=fs, output="sos")


def steady_state(sos, x0) -> np.ndarray:
    """Filter states (sections, 2, channels) at rest with constant inputs ``x0``."""
    x = np.asarray(x0, dtype=float).copy()
    z = np.zeros((sos.shape[0], 2, x.size))
    for q, (b0, b1, b2, _, a1, a2) in enumerate(sos):
        y = x * (b0 + b1 + b2) / (1.0 + a1 + a2)
        z[q, 1] = b2 * x - a2 * y
        z[q, 0] = b1 * x - a1 * y + z[q, 1]
        x = y
    return z


#: What :func:`port_step` writes into an output slot (``out_map`` column 1).
OUT_Q, OUT_V, OUT_ACC, OUT_COUPLING, OUT_SENSOR_Y, OUT_SENSOR_ACC, OUT_SENSOR_MESH, OUT_SENSOR_SRC, OUT_TIME = range(9)
PORT_OK, PORT_CHANGED, PORT_DIVERGED, PORT_NONFINITE = range(4)


@nb.njit(cache=CACHE, nogil=True, inline="always")
def _copy_state(y, f_z, y_to, z_to):
    """``y`` and ``f_z`` into ``y_to`` and ``z_to`` (same shapes): plain loops, as a slice
    assignment costs more than these few numbers."""
    for i in range(y.shape[0]):
        y_to[i] = y[i]
    for a in range(f_z.shape[0]):
        for b in range(f_z.shape[1]):
            for c in range(f_z.shape[2]):
                z_to[a, b, c] = f_z[a, b, c]


@nb.njit(**_JIT)
def port_step(values, in_map, out_map, cache_k, cache_c, law_sources, filtered, y, time, step, h, sub,
              n, inv_m, spr_i, spr_j, spr_k, spr_c, spr_anchor,
              m_idx, m_coef, m_ang, m_n, m_tab, m_arm1, m_arm2, m_period, m_damp_mode, m_damp, m_b,
              m_te, m_fric, m_rotp, m_rotg,
              s_dof, s_code, s_par, s_cw, s_ct, s_sign, s_state, f_sos, f_z,
              m_cnt, m_dof, m_cf, m_step, flags,
              out_y, out_acc, out_mesh, out_src, raw_y, raw_acc, raw_mesh, raw_src, y0, fz0):
    """One communication step of a co-simulated body, from its inputs to its outputs, in one
    call: the FMU's step without Python (gearcore/fmi/framework/slave.py, the fast step).

    ``values`` holds the FMU's Real values by value reference; ``in_map`` per port DOF the
    value references of (force, stiffness, damping, phi_far, w_far, a_far, t_far) (-1: none,
    a translation's anchor is fixed); ``out_map`` rows (value reference, what, index).  The
    couplings are written as ``gearcore.fmi`` ``read_ports`` writes them, the step is
    :meth:`gearcore.dynamics.coupled.CoupledModel.advance_ports` with ``sub`` sub-steps
    ``h``, and the outputs are those of the slaves' ``update_outputs`` at ``time + step``.
    Returns PORT_CHANGED, leaving everything as it was, when a stiffness or damping differs
    from ``cache_k``/``cache_c`` (the sub-step count may change: the caller's Python path
    decides); PORT_DIVERGED with the state put back (y, filter states; the couplings and
    recordings as the Python path leaves them); PORT_NONFINITE when an output is not finite
    (the state advanced, the outputs written); PORT_OK.
    """
    ports = in_map.shape[0]
    for i in range(ports):
        if values[in_map[i, 1]] != cache_k[i] or values[in_map[i, 2]] != cache_c[i]:
            return PORT_CHANGED
    for i in range(ports):
        k = values[in_map[i, 1]]
        c = values[in_map[i, 2]]
        spr_k[i] = k
        spr_c[i] = c
        if k != 0.0 or c != 0.0:
            s_par[law_sources + i, 0] = 0.0
            if in_map[i, 3] >= 0:
                spr_anchor[i, 0] = values[in_map[i, 6]]
                spr_anchor[i, 1] = values[in_map[i, 3]]
                spr_anchor[i, 2] = values[in_map[i, 4]]
                spr_anchor[i, 3] = values[in_map[i, 5]]
            else:
                for j in range(4):
                    spr_anchor[i, j] = 0.0
        else:
            s_par[law_sources + i, 0] = values[in_map[i, 0]]
            for j in range(4):
                spr_anchor[i, j] = 0.0
    _copy_state(y, f_z, y0, fz0)
    _, status = integrate(y, time, h, sub, 1, n, inv_m, spr_i, spr_j, spr_k, spr_c, spr_anchor,
                          m_idx, m_coef, m_ang, m_n, m_tab, m_arm1, m_arm2, m_period, m_damp_mode, m_damp,
                          m_b, m_te, m_fric, m_rotp, m_rotg, s_dof, s_code, s_par, s_cw, s_ct, s_sign,
                          s_state, f_sos, f_z, m_cnt, m_dof, m_cf, m_step, flags,
                          out_y, out_acc, out_mesh, out_src, raw_y, raw_acc, raw_mesh, raw_src, 1e-3)
    if status == STATUS_DIVERGED:
        _copy_state(y0, fz0, y, f_z)
        return PORT_DIVERGED
    if not filtered:  # the sensor off: the measured outputs are the raw ones
        for i in range(out_y.shape[1]):
            out_y[0, i] = raw_y[0, i]
        for i in range(out_acc.shape[1]):
            out_acc[0, i] = raw_acc[0, i]
        for a in range(out_mesh.shape[1]):
            for b in range(out_mesh.shape[2]):
                out_mesh[0, a, b] = raw_mesh[0, a, b]
        for i in range(out_src.shape[1]):
            out_src[0, i] = raw_src[0, i]
    now = time + step
    bad = False
    for r in range(out_map.shape[0]):
        what = out_map[r, 1]
        i = out_map[r, 2]
        if what == OUT_Q:
            x = y[i]
        elif what == OUT_V:
            x = y[n + i]
        elif what == OUT_ACC:
            x = raw_acc[0, i]
        elif what == OUT_COUPLING:  # as CoupledModel.coupling_force, operation for operation
            s = now - spr_anchor[i, 0]
            dx = y[i] - (spr_anchor[i, 1] + s * (spr_anchor[i, 2] + s * (0.5 * spr_anchor[i, 3])))
            dv = y[n + i] - (spr_anchor[i, 2] + s * spr_anchor[i, 3])
            x = -(spr_k[i] * dx + spr_c[i] * dv) + s_par[law_sources + i, 0]
        elif what == OUT_SENSOR_Y:
            x = out_y[0, i]
        elif what == OUT_SENSOR_ACC:
            x = out_acc[0, i]
        elif what == OUT_SENSOR_MESH:
            x = out_mesh[0, i // 5, i % 5]
        elif what == OUT_SENSOR_SRC:
            x = out_src[0, i]
        else:
            x = now
        values[out_map[r, 0]] = x
        if not math.isfinite(x):
            bad = True
    return PORT_NONFINITE if bad else PORT_OK


# --- port_step behind one array of addresses ----------------------------------------------
# numba unboxes every array argument of a call from Python (about 0.1 us each): port_step's
# 51 arrays cost a body FMU's step about as much as its RK4 sub-steps.  port_step_packed
# takes them as one int64 array of (address, shape) rows, made once per armed step by
# pack_port_arrays, and rebuilds each as a view of the same memory, so the compiled call
# unboxes one array; the arithmetic is port_step's, on the same arrays.

#: (dtype, ndim) of port_step's array arguments, in its order, its scalars left out.
PORT_ARRAYS = ((np.float64, 1), (np.int64, 2), (np.int64, 2), (np.float64, 1), (np.float64, 1), (np.float64, 1),
               (np.float64, 1), (np.int64, 1), (np.int64, 1), (np.float64, 1), (np.float64, 1),
               (np.float64, 2), (np.int64, 2), (np.float64, 2), (np.int64, 1), (np.int64, 1),
               (np.float64, 2), (np.float64, 2), (np.float64, 2), (np.float64, 1), (np.int64, 1),
               (np.float64, 1), (np.float64, 1), (np.float64, 2), (np.float64, 1), (np.int64, 1),
               (np.int64, 1), (np.int64, 1), (np.int64, 1), (np.float64, 2), (np.float64, 2),
               (np.float64, 2), (np.float64, 1), (np.int64, 1), (np.float64, 2), (np.float64, 3),
               (np.int64, 1), (np.int64, 2), (np.float64, 2), (np.float64, 1), (np.int64, 1),
               (np.float64, 2), (np.float64, 2), (np.float64, 3), (np.float64, 2), (np.float64, 2),
               (np.float64, 2), (np.float64, 3), (np.float64, 2), (np.float64, 1), (np.float64, 3))


def pack_port_arrays(arrays):
    """The rows port_step_packed reads ``arrays`` (port_step's array arguments, in its order)
    from, or None when one is not the C-contiguous array PORT_ARRAYS expects.

    The rows hold addresses: the caller keeps ``arrays`` alive as long as it uses them.
    """
    if len(arrays) != len(PORT_ARRAYS):
        return None
    rows = np.zeros((len(arrays), 4), dtype=np.int64)
    for r, (a, (dtype, ndim)) in enumerate(zip(arrays, PORT_ARRAYS)):
        if not (isinstance(a, np.ndarray) and a.dtype == dtype and a.ndim == ndim and a.flags.c_contiguous
                and a.flags.aligned):
            return None
        rows[r, 0] = a.ctypes.data
        rows[r, 1:1 + ndim] = a.shape
    return rows


@nb.njit(**_JIT)
def _f1(p, r):
    return nb.carray(pointer(p[r, 0]), (p[r, 1],), np.float64)


@nb.njit(**_JIT)
def _f2(p, r):
    return nb.carray(pointer(p[r, 0]), (p[r, 1], p[r, 2]), np.float64)


@nb.njit(**_JIT)
def _f3(p, r):
    return nb.carray(pointer(p[r, 0]), (p[r, 1], p[r, 2], p[r, 3]), np.float64)


@nb.njit(**_JIT)
def _i1(p, r):
    return nb.carray(pointer(p[r, 0]), (p[r, 1],), np.int64)


@nb.njit(**_JIT)
def _i2(p, r):
    return nb.carray(pointer(p[r, 0]), (p[r, 1], p[r, 2]), np.int64)


@nb.njit(**_JIT)
def port_step_packed(p, law_sources, filtered, time, step, h, sub, n):
    """:func:`port_step` on the arrays of ``p`` (rows of :func:`pack_port_arrays`)."""
    return port_step(_f1(p, 0), _i2(p, 1), _i2(p, 2), _f1(p, 3), _f1(p, 4), law_sources, filtered,
                     _f1(p, 5), time, step, h, sub, n, _f1(p, 6), _i1(p, 7), _i1(p, 8), _f1(p, 9),
                     _f1(p, 10), _f2(p, 11), _i2(p, 12), _f2(p, 13), _i1(p, 14), _i1(p, 15),
                     _f2(p, 16), _f2(p, 17), _f2(p, 18), _f1(p, 19), _i1(p, 20), _f1(p, 21),
                     _f1(p, 22), _f2(p, 23), _f1(p, 24), _i1(p, 25), _i1(p, 26), _i1(p, 27),
                     _i1(p, 28), _f2(p, 29), _f2(p, 30), _f2(p, 31), _f1(p, 32), _i1(p, 33),
                     _f2(p, 34), _f3(p, 35), _i1(p, 36), _i2(p, 37), _f2(p, 38), _f1(p, 39),
                     _i1(p, 40), _f2(p, 41), _f2(p, 42), _f3(p, 43), _f2(p, 44), _f2(p, 45),
                     _f2(p, 46), _f3(p, 47), _f2(p, 48), _f1(p, 49), _f3(p, 50))
