"""Every term of the dynamics against a check that does not share its code path.

Each test builds a small System through the public API, runs the reference engine and
compares a signal with a closed form, a hand integration written here from the geometry,
or a figure of a seed paper.  ``sensor_cutoff=0`` (plain samples) is used wherever an anti-aliasing filter's
lag or smoothing would blur a pointwise comparison.

Sign conventions (gearcore.dynamics.laws): every rotation is positive in its shaft's
driven sense, the mesh deflection lambda = r_b1 phi_1 - r_b2 phi_2 (+ translations) - e(t)
is positive when the pinion drives, the mesh force F = k f(lambda) + c lambda_dot acts
with -F dlambda/dq on every degree of freedom.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from gearcore.dynamics import Bearing, Connection, GearStage, Load, Motor, Shaft, System, TorqueLaw
from gearcore.dynamics.description import load_description
from gearcore.dynamics.reference import ReferenceModel
from gearcore.geometry import CylindricalPair
from gearcore.stiffness.material import Material
from gearcore.stiffness import MeshStiffnessModel, TabulatedStiffness

SYSTEM_MODELS = Path(__file__).resolve().parents[2] / "system_models"
STEEL = Material(206.8e9, 0.3)
JP, JG = 1.21e-4, 3.89e-3          # seed 004 stage-2 inertias (tests/dynamics builder)
MP, MG = 0.294, 1.79


def spur_pair():
    # seed 004 second stage (Table 2): spur 36/90, m 1.5 mm, b 15 mm
    return CylindricalPair.from_teeth((36, 90), 1.5e-3, 15e-3, bore_radius=(10e-3, 15e-3))


def constant_stiffness(k):
    table = TabulatedStiffness(np.linspace(0, 2 * math.pi / 36, 16, endpoint=False), np.full(16, k))
    return MeshStiffnessModel(spur_pair(), STEEL, [table])


def single_stage(speed_rpm=300.0, torque=20.0, stiffness=None, coupling=2e4, coupling_damping=0.1,
                 dof="torsional", bearing=(6.56e8, 1.8e3), inertias=(JP, JG), **mesh):
    """Motor - coupling - pinion/gear - coupling - load (as tests/dynamics), mesh options free."""
    model = stiffness or MeshStiffnessModel(spur_pair(), STEEL)
    w = speed_rpm * math.pi / 30
    comps = {
        "motor": Motor(6.63e-3, TorqueLaw("speed_control", speed=w, kp=1.0, ki=20.0)),
        "c_in": Shaft(coupling, coupling_damping),
        "mesh": GearStage(model, MP, MG, *inertias, dof=dof, **mesh),
        "c_out": Shaft(coupling, coupling_damping),
        "load": Load(0.05, TorqueLaw("constant_torque", torque=torque)),
    }
    cons = [("motor.flange", "c_in.flange_a"), ("c_in.flange_b", "mesh.pinion"),
            ("mesh.gear", "c_out.flange_a"), ("c_out.flange_b", "load.flange")]
    if dof != "torsional":
        comps["bp"] = Bearing(*bearing)
        comps["bg"] = Bearing(*bearing)
        cons += [("mesh.pinion_center", "bp.body"), ("mesh.gear_center", "bg.body")]
    return System("single", comps, tuple(Connection(a, b) for a, b in cons), w)


def mesh_mode(k, rb1, rb2, j1=JP, j2=JG):
    """Closed form of the torsional mesh mode of two free rotors: w^2 = k (rb1^2/J1 + rb2^2/J2)."""
    return math.sqrt(k * (rb1 ** 2 / j1 + rb2 ** 2 / j2))


def log_decrement(x, fs, f_n):
    """Damping ratio from the decay of the positive peaks of a free vibration x(t) ringing at f_n.

    delta = ln(x_i / x_{i+N}) / N and zeta = delta / sqrt(4 pi^2 + delta^2).
    """
    from scipy.signal import find_peaks

    peaks, _ = find_peaks(x, distance=max(1, int(0.7 * fs / f_n)))
    peaks = peaks[x[peaks] > 0]
    a = x[peaks]
    n = a.size - 1
    delta = math.log(a[0] / a[-1]) / n
    return delta / math.sqrt(4 * math.pi ** 2 + delta ** 2)


# --- mesh friction (seed 003 M_1, M_2) ---------------------------------------------------

def hand_friction_arms(pair, table, theta):
    """Friction moment arms of pinion and gear at pinion angles theta, from the involute geometry.

    Path of contact on the line of action T1T2 (length L = a' sin alpha'), measured from
    T1: it starts where the gear tip circle cuts it, s_A = L - sqrt(r_a2^2 - r_b2^2), the
    pitch point lies at s_P = r_b1 tan(alpha'); pair n (tooth-pair number of the stiffness
    table, whose pair 0 enters contact at theta = 0) sits at s_1 = s_A + r_b1 theta - n p_b,
    and s_2 = L - s_1 on the gear.  The surfaces' velocities normal to the line of action
    are w_1 s_1 (pinion) and w_2 s_2 (gear); beyond the pitch point the pinion's is the
    larger, so friction brakes the pinion (arm +s_1) and drags the gear along (arm +s_2),
    and both reverse before the pitch point.  Load shared by the pair stiffnesses k_n / k.
    """
    p, g = pair.pinion, pair.gear
    a = pair.operating_center_distance
    aw = math.acos((p.base_radius + g.base_radius) / a)
    length = a * math.sin(aw)
    s_a = length - math.sqrt(g.tip_radius ** 2 - g.base_radius ** 2)
    s_p = p.base_radius * math.tan(aw)
    pb = 2 * math.pi * p.base_radius / p.teeth
    period = table.pinion_angle.size * (table.pinion_angle[1] - table.pinion_angle[0])
    th = np.mod(theta, period)
    step = table.pinion_angle[1] - table.pinion_angle[0]
    i = np.minimum((th / step).astype(int), table.pinion_angle.size - 1)
    k = table.pair_stiffness[i]            # load sharing at the nearest table sample
    n = table.pair_index[i]
    s1 = s_a + p.base_radius * th[:, None] - n * pb
    s2 = length - s1
    sgn = np.sign(s1 - s_p)
    share = k / np.where(k.sum(axis=1) > 0, k.sum(axis=1), 1.0)[:, None]
    return (share * s1 * sgn).sum(axis=1), (share * s2 * sgn).sum(axis=1), s1, s2, share



def _friction_run(mu=0.08):
    system = single_stage(speed_rpm=300.0, torque=20.0, friction=mu, mesh_damping_ratio=0.05,
                          points_per_mesh=512)
    ref = ReferenceModel(system)
    r = ref.simulate(5 / 180, sample_rate=51200.0, sensor_cutoff=0)  # 5 mesh periods
    st = system.stages["mesh"]
    rb1, rb2 = st.base_radii
    f = r["mesh.force_N"]
    # friction torques recovered from each body's equation of motion (no friction code)
    tp = JP * r["mesh.pinion.angular_acceleration_rad_per_s2"] - r["c_in.torque_N_m"] + f * rb1
    tg = JG * r["mesh.gear.angular_acceleration_rad_per_s2"] - f * rb2 + r["c_out.torque_N_m"]
    wp, wg = r["mesh.pinion.speed_rad_per_s"], r["mesh.gear.speed_rad_per_s"]
    # pinion angle: static deflection + integral of the speed (trapezoid)
    theta = ref.static_q[ref.index["mesh.pinion.phi"]] + np.concatenate(
        [[0.0], np.cumsum(0.5 * (wp[1:] + wp[:-1]) / r.sample_rate)])
    a1, a2, s1, s2, share = hand_friction_arms(st.pair, st.table, theta)
    # samples away from the arms' jumps (pitch point, contact changes): the hand arms do
    # not move by more than 1 % of their range within +/- 2 table intervals
    step = 2 * math.pi / 36 / 512
    ok = np.ones(theta.size, bool)
    for dt in (-2 * step, 2 * step):
        b1, b2, *_ = hand_friction_arms(st.pair, st.table, theta + dt)
        ok &= (np.abs(b1 - a1) < 0.01 * np.ptp(a1)) & (np.abs(b2 - a2) < 0.01 * np.ptp(a2))
    return dict(mu=mu, f=f, tp=tp, tg=tg, wp=wp, wg=wg, theta=theta, a1=a1, a2=a2, s1=s1, s2=s2,
                share=share, ok=ok, period=2 * math.pi / 36)


@pytest.fixture(scope="module")
def friction_run():
    return _friction_run()


def test_friction_moments_follow_the_hand_integrated_arms(friction_run):
    """Seed 003: I_p phi_p'' = ... - M_1, I_g phi_g'' = ... + M_2 with M_i = mu F A_i.

    Numbers: the hand integration of mu F s_i sgn(s_1 - s_P) along the involute path of
    contact (``hand_friction_arms``, written from the tip circles, base circles and the
    working pressure angle), mu = 0.08, seed 004's 36/90 spur pair at 300 rpm, 20 N.m.
    The engine's friction torques are recovered from the bodies' equations of motion
    (J phi'' minus the shaft and mesh-force torques), not from its friction code.
    Tolerance: the load sharing of the hand integration is taken at the nearest table
    sample (1/512 mesh period), which moves the double-contact arms by up to ~1e-3 of
    mu F max|A|; 3e-3 pointwise away from the jumps (pitch point, contact changes), which
    the engine's linear interpolation spreads over one table interval.  Means over the 5
    whole mesh periods: see the comments.
    """
    d = friction_run
    mu, f, ok = d["mu"], d["f"], d["ok"]
    hand_p = -mu * f * d["a1"]
    hand_g = mu * f * d["a2"]
    assert ok.mean() > 0.8
    scale_p = mu * f.mean() * np.abs(d["a1"]).max()
    scale_g = mu * f.mean() * np.abs(d["a2"]).max()
    assert np.abs(d["tp"] - hand_p)[ok].max() < 3e-3 * scale_p
    assert np.abs(d["tg"] - hand_g)[ok].max() < 3e-3 * scale_g
    # the mean friction moments over whole mesh periods: sign and size.  Away from the
    # jumps to 1 %; over all samples to 5 %: the ~1.5 % of samples that fall inside a jump
    # (284 samples per period against the table's 512 intervals) each differ by up to the
    # jump, mu F 2 s_P, about 15 times the mean moment
    assert d["tp"][ok].mean() == pytest.approx(hand_p[ok].mean(), rel=0.01)
    assert d["tg"][ok].mean() == pytest.approx(hand_g[ok].mean(), rel=0.01)
    assert d["tp"].mean() == pytest.approx(hand_p.mean(), rel=0.05)
    assert d["tg"].mean() == pytest.approx(hand_g.mean(), rel=0.05)
    # beyond the pitch point in single contact the pinion is braked (arm +s_1 > 0)
    single = ok & (d["share"].max(axis=1) > 0.999) & (d["a1"] > 0)
    assert single.sum() > 10 and np.all(d["tp"][single] < 0)


def test_friction_dissipates_mu_f_times_the_sliding_speed(friction_run):
    """Friction power -(M_p w_p + M_g w_g) = mu F sum_n (k_n/k) sgn(s_1 - s_P) (w_1 s_1 - w_2 s_2).

    The sliding speed w_1 s_1 - w_2 s_2 of the hand geometry vanishes at the pitch point
    for the nominal speed ratio, so with the friction reversing there (seed 003) the power
    is mu F |v_s| >= 0: friction only dissipates.  Numbers: the hand geometry; the torques
    from the bodies' equations of motion.  Tolerance: 1 % on the mean power over 5 mesh
    periods (the sharing at the nearest table sample, as above).  The power must be
    positive at every sample away from the jumps, except within the few um of the pitch
    point where the dynamic speed fluctuation (w_2/w_1 off 36/90 by ~1e-3) moves the point
    of zero sliding away from the geometric pitch point while the model reverses the
    friction at the latter (a Coulomb sign keyed on position): there the sign of v_s and
    of s_1 - s_P differ, and those samples are excluded.
    """
    d = friction_run
    p = -(d["tp"] * d["wp"] + d["tg"] * d["wg"])
    vs = d["wp"][:, None] * d["s1"] - d["wg"][:, None] * d["s2"]
    pair = spur_pair()
    s_pitch = pair.pinion.base_radius * math.tan(pair.working_pressure_angle)
    sgn = np.sign(d["s1"] - s_pitch)
    hand = d["mu"] * d["f"] * (d["share"] * sgn * vs).sum(axis=1)
    assert p.mean() == pytest.approx(hand.mean(), rel=0.01)
    agree = np.all((d["share"] == 0) | (np.sign(vs) == sgn), axis=1)
    keep = d["ok"] & agree
    assert keep.mean() > 0.75
    assert np.all(p[keep] > 0.5 * d["mu"] * d["f"][keep] * (d["share"] * np.abs(vs)).sum(axis=1)[keep])
    assert p.mean() > 0


# --- helical6 and bevel8 projections (seeds 000 and 001) ---------------------------------

def _static_reactions(system_dir):
    system = load_description(SYSTEM_MODELS / system_dir).build("healthy")
    ref = ReferenceModel(system)
    kb = {c: system.components[c].stiffness for c in ("bearing_p", "bearing_g")}
    q = ref.static_q
    return system, ref, kb, q


def test_helical6_axial_bearing_reactions_are_f_tan_beta_b():
    """Seed 000 6-DOF model: m_p x_p'' = N tan(beta_b) - k_px x_p, m_g x_g'' = -N tan(beta_b)
    - k_gx x_g, and along the line of action the pinion is pushed by -N, the gear by +N.

    Numbers: helical_spall (seed 000 pair: beta 22.5 deg, alpha_t 20 deg, so tan(beta_b)
    = tan(beta) cos(alpha_t) = 0.3892), N = T_load / r_b2 (torque balance of the gear,
    62 N.m), bearings 1e8 N/m.  The static reactions k x must be +N tan(beta_b) on the
    pinion and -N tan(beta_b) on the gear.  Tolerance 1e-6: a linear solve, round-off only;
    then the mean of a 2-mesh-period run around that state: 2 % (the mesh-frequency
    response of the bearings about the static point has ~1 % of its mean over whole periods).
    """
    system, ref, kb, q = _static_reactions("helical_spall")
    st = system.stages["mesh"]
    n = system.components["load"].law.torque / st.base_radii[1]
    tb = math.tan(math.radians(22.5)) * math.cos(math.radians(20.0))
    assert ref.static_mesh_force[0] == pytest.approx(n, rel=1e-9)
    expected = {"mesh.pinion.x": n * tb, "mesh.gear.x": -n * tb, "mesh.pinion.y": -n, "mesh.gear.y": n}
    for dof, force in expected.items():
        bearing = "bearing_p" if ".pinion." in dof else "bearing_g"
        assert kb[bearing] * q[ref.index[dof]] == pytest.approx(force, rel=1e-6), dof
    r = ref.simulate(2 / 83.333, sample_rate=10000.0, sensor_cutoff=0)
    for dof, force in expected.items():
        bearing = "bearing_p" if ".pinion." in dof else "bearing_g"
        mean_force = kb[bearing] * r[f"{dof}_m"].mean()
        assert mean_force == pytest.approx(force * r["mesh.force_N"].mean() / n, rel=0.02), dof


def test_bevel8_bearing_reactions_are_the_cone_projections():
    """Seed 001 8-DOF model: lambda = (x_1 sin(a) cos(d_1) + y_1 cos(a) + z_1 sin(a) sin(d_1) +
    R_1 th_1) - (x_2 sin(a) cos(d_2) + y_2 cos(a) - z_2 sin(a) sin(d_2) + R_2 th_2), and
    m_1 x_1'' + F sin(a) cos(d_1) + k x_1 = 0 etc.: the static reactions k q = -F dlambda/dq.

    Signs from the geometry: both gears are pushed axially away from the cone apex (the
    z reactions have the same sign for pinion and gear, as the seed's -z_2 term implies),
    radially apart, and along y opposite to each other.  Numbers: bevel_crack (seed 001:
    alpha 20 deg, 18/36 so d_1 = atan(18/36)), F = T_load / r_b2 (mean-section base radius),
    32 N.m, bearings 1e8 N/m.  Tolerance 1e-6: a linear solve, round-off only; the mean
    over a 2-mesh-period run: 2 % (mesh-frequency response about the static point).
    """
    system, ref, kb, q = _static_reactions("bevel_crack")
    st = system.stages["mesh"]
    f = system.components["load"].law.torque / st.base_radii[1]
    assert ref.static_mesh_force[0] == pytest.approx(f, rel=1e-9)
    a = math.radians(20.0)
    d1 = math.atan(18 / 36)
    d2 = math.pi / 2 - d1
    expected = {"mesh.pinion.x": -f * math.sin(a) * math.cos(d1), "mesh.pinion.y": -f * math.cos(a),
                "mesh.pinion.z": -f * math.sin(a) * math.sin(d1),
                "mesh.gear.x": f * math.sin(a) * math.cos(d2), "mesh.gear.y": f * math.cos(a),
                "mesh.gear.z": -f * math.sin(a) * math.sin(d2)}
    for dof, force in expected.items():
        bearing = "bearing_p" if ".pinion." in dof else "bearing_g"
        assert kb[bearing] * q[ref.index[dof]] == pytest.approx(force, rel=1e-6), dof
    r = ref.simulate(2 / 90.0, sample_rate=10000.0, sensor_cutoff=0)
    for dof, force in expected.items():
        bearing = "bearing_p" if ".pinion." in dof else "bearing_g"
        mean_force = kb[bearing] * r[f"{dof}_m"].mean()
        assert mean_force == pytest.approx(force * r["mesh.force_N"].mean() / f, rel=0.02), dof


# --- mesh damping --------------------------------------------------------------------------

K_MESH = 3.0e8


def _ring_down(**mesh):
    """Free vibration of the mesh mode: constant k, couplings ~0, a pinion speed kick."""
    system = single_stage(stiffness=constant_stiffness(K_MESH), coupling=1e-3, coupling_damping=0.0,
                          **mesh)
    ref = ReferenceModel(system)
    ref.operating_speed[ref.index["mesh.pinion.phi"]] += 0.5
    rb1, rb2 = system.stages["mesh"].base_radii
    w = mesh_mode(K_MESH, rb1, rb2)
    fs = 400000.0
    r = ref.simulate(25 * 2 * math.pi / w, sample_rate=fs, sensor_cutoff=0)
    x = r["mesh.dte_m"] - ref.static_mesh_force[0] / K_MESH
    return log_decrement(x, fs, w / (2 * math.pi)), w


@pytest.mark.parametrize("zeta", [0.01, 0.05])
def test_mesh_damping_ratio_gives_its_logarithmic_decrement(zeta):
    """c_m = 2 zeta sqrt(k m_e), m_e = J_p J_g / (J_p r_b2^2 + J_g r_b1^2) (seed 002 Table 1's
    zeta; Kahraman & Singh): the mesh mode of two free rotors, m_e lambda'' + c lambda' +
    k lambda = 0, decays with delta = 2 pi zeta / sqrt(1 - zeta^2).

    Numbers: k = 3e8 N/m constant, seed 004 stage-2 inertias, couplings of 1e-3 N.m/rad
    (their modes near 0 Hz), 25 cycles of the 7 kHz mode sampled at 400 kHz.  Tolerance
    2 %: the peaks are read at the samples (57 per cycle, amplitude error <= 0.15 % per
    peak, over 24 cycles); RK4 at h w = 0.1 adds ~1e-7 per cycle of numerical damping.
    """
    measured, _ = _ring_down(mesh_damping_ratio=zeta)
    assert measured == pytest.approx(zeta, rel=0.02)


def test_stiffness_proportional_mesh_damping_zeta_is_beta_w_over_2():
    """c_m(t) = beta k(t) (``mesh_damping_factor``): a mode of frequency w has zeta = beta w / 2.

    Numbers: beta chosen for zeta = 0.03 at the closed-form mesh mode of the pair above.
    Tolerance 2 % as the damping-ratio test (peak reading at the samples).
    """
    rb1, rb2 = spur_pair().pinion.base_radius, spur_pair().gear.base_radius
    w = mesh_mode(K_MESH, rb1, rb2)
    beta = 2 * 0.03 / w
    measured, _ = _ring_down(mesh_damping_factor=beta)
    assert measured == pytest.approx(beta * w / 2, rel=0.02)


# --- static transmission error -------------------------------------------------------------

def test_dte_follows_minus_the_static_transmission_error_above_resonance():
    """lambda = r_b1 phi_1 - r_b2 phi_2 - e(t), e = a sin(h z_1 phi_1 + phase) (seed 001 and
    seed 003: k (th_p - th_g - e)).  Gears far heavier than the mesh can move at the
    excitation frequency cannot follow e: their relative displacement stays at its static
    value and the DTE is lambda_0 - e(t).

    Numbers: a = 2 um, harmonic 2, phase 0.7 rad; inertias x 1e6 so the mesh mode is 7 Hz
    against e's 360 Hz at 300 rpm.  Tolerance 1 % of a: the inertial response is
    (w_n / w_e)^2 = 4e-4 of a, plus the slow start-up drift of the 7 Hz mode.
    """
    a, h, phase = 2e-6, 2, 0.7
    system = single_stage(stiffness=constant_stiffness(K_MESH), inertias=(JP * 1e6, JG * 1e6),
                          te_amplitude=a, te_harmonic=h, te_phase=phase)
    ref = ReferenceModel(system)
    r = ref.simulate(1 / 120, sample_rate=50000.0, sensor_cutoff=0)  # 3 periods of e
    wp = r["mesh.pinion.speed_rad_per_s"]
    theta = ref.static_q[ref.index["mesh.pinion.phi"]] + np.concatenate(
        [[0.0], np.cumsum(0.5 * (wp[1:] + wp[:-1]) / r.sample_rate)])
    e = a * np.sin(h * 36 * theta + phase)
    lam0 = r["mesh.dte_m"][0] + e[0]
    assert np.abs(r["mesh.dte_m"] - (lam0 - e)).max() < 0.01 * a


# --- backlash --------------------------------------------------------------------------------

def test_backlash_free_flight_impact_and_rebound():
    """f(lambda) of seed 001 with total clearance 2b: an unloaded pair flies freely across
    the gap, and with no damping the impact is elastic.

    Closed forms: the pinion is slowed by dw, so lambda' = -r_b1 dw and the flight from
    the drive flank (lambda = b, where the static state leaves the unloaded pair) to the
    coast flank (lambda = -b) lasts 2b / (r_b1 dw); the contact is half a period of the
    mesh mode, pi / w_n (w_n^2 = k (r_b1^2/J_1 + r_b2^2/J_2)); the rebound reverses
    lambda' (restitution 1) and the flight back lasts 2b / (r_b1 dw) again.
    Numbers: 2b = 100 um, dw = 1 rad/s, k = 3e8 N/m.  Tolerance: the contact events are
    located to one sample (5 us at 200 kHz); the speeds to 1e-3 (the couplings of 1e-3
    N.m/rad and the speed-controlled motor behind them act on the rotors in flight).
    """
    b2 = 100e-6
    system = single_stage(torque=0.0, stiffness=constant_stiffness(K_MESH), coupling=1e-3,
                          coupling_damping=0.0, backlash=b2)
    ref = ReferenceModel(system)
    dw = 1.0
    ref.operating_speed[ref.index["mesh.pinion.phi"]] -= dw
    rb1, rb2 = system.stages["mesh"].base_radii
    fs = 200000.0
    flight = b2 / (rb1 * dw)
    contact = math.pi / mesh_mode(K_MESH, rb1, rb2)
    r = ref.simulate(2 * flight + contact + 2e-4, sample_rate=fs, sensor_cutoff=0)
    t, lam, f = r.time, r["mesh.dte_m"], r["mesh.force_N"]
    assert lam[0] == pytest.approx(b2 / 2, rel=1e-3)
    assert r["mesh.dte_velocity_m_per_s"][0] == pytest.approx(-rb1 * dw, rel=1e-6)
    touching = f != 0.0
    first = np.argmax(touching)
    assert t[first] == pytest.approx(flight, abs=1.0 / fs)
    assert np.all(f[touching[: first + 1].size:][:0] == 0)
    leave = first + np.argmax(~touching[first:])
    assert t[leave] - t[first] == pytest.approx(contact, abs=1.0 / fs)
    assert r["mesh.dte_velocity_m_per_s"][leave + 2] == pytest.approx(rb1 * dw, rel=1e-3)
    back = leave + np.argmax(touching[leave:])
    assert t[back] - t[leave] == pytest.approx(flight, abs=2.0 / fs)
    assert np.all(f[first:leave] < 0)  # coast-flank contact: a negative (tensile-sign) force


# --- torque laws (Motor - Shaft - Load) ------------------------------------------------------

JM, JL = 2e-3, 4e-3
J_TOTAL = JM + JL


def drive_line(motor_law, load_law, speed, stiffness=1e4, damping=2.0):
    comps = {"motor": Motor(JM, motor_law), "shaft": Shaft(stiffness, damping),
             "load": Load(JL, load_law)}
    cons = (Connection("motor.flange", "shaft.flange_a"), Connection("shaft.flange_b", "load.flange"))
    return ReferenceModel(System("line", comps, cons, speed))


def momentum_speed(r):
    return (JM * r["motor.speed_rad_per_s"] + JL * r["load.speed_rad_per_s"]) / J_TOTAL


def test_constant_torque_laws_accelerate_the_line_at_net_torque_over_inertia():
    """d(J_m w_m + J_l w_l)/dt = T_m - T_l (Newton; the shaft is internal).

    Numbers: 5 N.m against 2 N.m on 6e-3 kg.m^2: 500 rad/s^2.  Tolerance 1e-9: the
    momentum rate is constant, which RK4 integrates exactly (round-off only).
    """
    ref = drive_line(TorqueLaw("constant_torque", torque=5.0), TorqueLaw("constant_torque", torque=2.0), 100.0)
    r = ref.simulate(0.1, sample_rate=2000.0, sensor_cutoff=0)
    assert np.allclose(momentum_speed(r) - 100.0, 3.0 / J_TOTAL * r.time, rtol=1e-9, atol=1e-9)
    assert np.all(r["motor.torque_N_m"] == 5.0) and np.all(r["load.torque_N_m"] == 2.0)


def test_speed_controller_saturates_then_recovers_without_windup():
    """PI speed control T = T_ff + kp e + ki int(e), |T| <= T_lim, the integral frozen while
    the output is limited and the error drives it further out (anti-windup).

    Closed forms: from 10 rad/s below the reference the controller sits at T_lim and the
    line accelerates at (T_lim - T_l)/J; it leaves the limit when T_ff + kp e = T_lim,
    e* = (T_lim - T_ff)/kp, with int(e) = 0, after which J e' = -(kp e + ki int e): the
    linear second-order solution from (e*, 0) (matrix exponential).  T_ff is the static
    reaction, the load torque.  Numbers: kp 0.5, ki 5, T_lim 4 N.m, load 2 N.m.
    Tolerance: the acceleration during saturation to 1e-6 (constant torque, exact for
    RK4); the recovery to 1 % of e* (the controller reads the motor speed, which the
    shaft mode, 436 Hz, zeta 0.27, excites by 0.16 rad/s at the limit's onset and has
    damped to < 1e-3 rad/s by the time the limit is left).
    """
    from scipy.linalg import expm

    kp, ki, lim, tl, w_ref = 0.5, 5.0, 4.0, 2.0, 100.0
    ref = drive_line(TorqueLaw("speed_control", speed=w_ref, kp=kp, ki=ki, torque_limit=lim),
                     TorqueLaw("constant_torque", torque=tl), w_ref)
    ref.operating_speed[:] = w_ref - 10.0
    fs = 20000.0
    r = ref.simulate(0.15, sample_rate=fs, sensor_cutoff=0)
    t, w = r.time, momentum_speed(r)
    acc = (lim - tl) / J_TOTAL
    e_star = (lim - tl) / kp
    t_star = (10.0 - e_star) / acc
    sat = t < t_star - 1e-3
    assert np.allclose(w[sat], w_ref - 10.0 + acc * t[sat], rtol=1e-6)
    assert np.all(r["motor.torque_N_m"][sat] == lim)
    after = t > t_star + 1e-3
    a = np.array([[-kp / J_TOTAL, -ki / J_TOTAL], [1.0, 0.0]])
    e = np.array([(expm(a * (ti - t_star)) @ [e_star, 0.0])[0] for ti in t[after]])
    assert np.abs((w_ref - w[after]) - e).max() < 0.01 * e_star


def test_curve_torque_law_interpolates_its_table():
    """Curve law: T(w) linear between (0, 10), (100, 6), (200, 2) N.m.  Against a 4 N.m load
    the line settles at 150 rad/s; inside the (100, 200) segment T = 10 - 0.04 w, so
    J w' = 6 - 0.04 w: w(t) = 150 - 30 exp(-0.04 t / J) from 120 rad/s.

    Tolerance 1e-3 of the 30 rad/s offset: the law reads the motor speed, which the shaft
    mode perturbs by ~1e-4 rad/s after the start (its static twist is that of the load).
    """
    law = TorqueLaw("curve", curve_speed=(0.0, 100.0, 200.0), curve_torque=(10.0, 6.0, 2.0))
    ref = drive_line(law, TorqueLaw("constant_torque", torque=4.0), 120.0)
    r = ref.simulate(0.3, sample_rate=2000.0, sensor_cutoff=0)
    expected = 150.0 - 30.0 * np.exp(-0.04 * r.time / J_TOTAL)
    assert np.abs(momentum_speed(r) - expected).max() < 1e-3 * 30.0
    wm = r["motor.speed_rad_per_s"]
    assert np.allclose(r["motor.torque_N_m"], 10.0 - 0.04 * wm, rtol=1e-12)


def test_induction_motor_settles_at_the_kloss_slip():
    """Kloss curve T = 2 T_b / (s/s_b + s_b/s), s = (w_s - w)/w_s (seed 004 ref. [22]).
    Against a constant load T_l the steady slip is the stable root of T_l = T(s):
    s* = s_b (T_b/T_l - sqrt((T_b/T_l)^2 - 1)).

    Numbers: w_s 150 rad/s, T_b 20 N.m, s_b 0.2, load 8 N.m: s* = 0.04174.  Tolerance:
    the torque signal equals the formula at the motor's speed to 1e-12 (a formula);
    the settled slip to 1e-3: the approach rate is dT/dw / J = 220 /s, so after 0.3 s
    the residual is e^-66 of the start's 3.7 rad/s offset.
    """
    ws, tb, sb, tl = 150.0, 20.0, 0.2, 8.0
    ref = drive_line(TorqueLaw("induction", speed=ws, torque_limit=tb, breakdown_slip=sb),
                     TorqueLaw("constant_torque", torque=tl), 140.0)
    r = ref.simulate(0.3, sample_rate=2000.0, sensor_cutoff=0)
    s = (ws - r["motor.speed_rad_per_s"]) / ws
    assert np.allclose(r["motor.torque_N_m"], 2 * tb / (s / sb + sb / s), rtol=1e-12)
    s_star = sb * (tb / tl - math.sqrt((tb / tl) ** 2 - 1))
    assert s[-1] == pytest.approx(s_star, rel=1e-3)


def test_polynomial_load_settles_at_the_root_of_its_quadratic():
    """Polynomial law T = T_0 + c w + q w|w| (seed 004's brake with a fan).  Driven by a
    constant 20 N.m, the line settles where T_0 + c w + q w^2 = 20:
    w* = (-c + sqrt(c^2 + 4 q (20 - T_0))) / (2 q).

    Numbers: T_0 1 N.m, c 0.05 N.m.s/rad, q 2e-3 N.m.s^2/rad^2: w* = 85.77 rad/s.
    Tolerance: the torque signal equals the polynomial at the load's speed to 1e-12; the
    settled speed to 1e-4 (approach rate (c + 2 q w*)/J = 65 /s, 0.3 s: e^-20 of the
    6 rad/s start offset).
    """
    t0, c, q = 1.0, 0.05, 2e-3
    ref = drive_line(TorqueLaw("constant_torque", torque=20.0),
                     TorqueLaw("polynomial", torque=t0, viscous=c, quadratic=q), 80.0)
    r = ref.simulate(0.3, sample_rate=2000.0, sensor_cutoff=0)
    wl = r["load.speed_rad_per_s"]
    assert np.allclose(r["load.torque_N_m"], t0 + c * wl + q * wl * np.abs(wl), rtol=1e-12)
    w_star = (-c + math.sqrt(c * c + 4 * q * (20.0 - t0))) / (2 * q)
    assert wl[-1] == pytest.approx(w_star, rel=1e-4)


# --- shafts and bearings ------------------------------------------------------------------------

def test_shaft_mode_frequency_damping_and_static_torque():
    """Two rotors on a shaft: w_n^2 = k (1/J_m + 1/J_l), zeta = c / (2 sqrt(k J_eq)),
    J_eq = J_m J_l / (J_m + J_l); a speed kick dw rings the shaft torque as
    k (dw / w_d) e^(-zeta w_n t) sin(w_d t) + c (...)'.

    Numbers: k 1e4 N.m/rad, c 0.2 N.m.s/rad, 2e-3 and 4e-3 kg.m^2: 436 Hz, zeta 0.027.
    Tolerance: frequency from the zero crossings, 0.2 % (the crossings are interpolated
    between samples at 100 kHz); damping 2 % (peaks read at the samples, 230 per cycle);
    the eigensolver's mode to 1e-9.
    """
    k, c = 1e4, 0.2
    ref = drive_line(TorqueLaw("constant_torque", torque=0.0), TorqueLaw("constant_torque", torque=0.0),
                     100.0, stiffness=k, damping=c)
    je = JM * JL / J_TOTAL
    wn = math.sqrt(k / je)
    assert ref.linearized_modes()[-1] == pytest.approx(wn / (2 * math.pi), rel=1e-9)
    ref.operating_speed[ref.index["motor.phi"]] += 1.0
    fs = 100000.0
    r = ref.simulate(20 * 2 * math.pi / wn, sample_rate=fs, sensor_cutoff=0)
    x = r["shaft.torque_N_m"]
    zeta = c / (2 * math.sqrt(k * je))
    assert log_decrement(x, fs, wn / (2 * math.pi)) == pytest.approx(zeta, rel=0.02)
    up = np.nonzero((x[:-1] < 0) & (x[1:] >= 0))[0]
    tc = r.time[up] + x[up] / (x[up] - x[up + 1]) / fs
    wd = wn * math.sqrt(1 - zeta ** 2)
    assert 2 * math.pi / np.mean(np.diff(tc)) == pytest.approx(wd, rel=2e-3)


def test_static_shaft_torques_are_the_transmitted_torques():
    """Torque balance of the static state of a single stage: the output coupling carries the
    load torque, the input coupling that torque referred to the pinion, T r_b1 / r_b2.

    Numbers: 20 N.m on seed 004's 36/90 pair.  Tolerance 1e-9 at t = 0 (a linear solve);
    the mean over 4 mesh periods of a run: 0.5 % (the mesh-frequency ripple of the
    couplings' torques averages out over whole periods to ~0.1 %).
    """
    system = single_stage(torque=20.0)
    ref = ReferenceModel(system)
    rb1, rb2 = system.stages["mesh"].base_radii
    r = ref.simulate(4 / 180, sample_rate=51200.0, sensor_cutoff=0)
    assert r["c_out.torque_N_m"][0] == pytest.approx(20.0, rel=1e-9)
    assert r["c_in.torque_N_m"][0] == pytest.approx(20.0 * rb1 / rb2, rel=1e-9)
    assert r["c_out.torque_N_m"].mean() == pytest.approx(20.0, rel=5e-3)
    assert r["c_in.torque_N_m"].mean() == pytest.approx(20.0 * rb1 / rb2, rel=5e-3)


def test_bearing_force_is_k_x_plus_c_v():
    """Seed 004 eq. 2 (lateral variant): m y'' = -k_b y - c_b y' - F dlambda/dy with
    dlambda/dy = +1 (pinion), -1 (gear).  Identified from the signals by least squares
    over a free vibration (a kick of the gear centre), k and c must be the bearing's, and
    the static deflections -F/k_b, +F/k_b.

    Numbers: k_b 6.56e8 N/m, c_b 1.8e3 N.s/m (seed 004), 20 N.m.  Tolerance: static
    1e-9 (a linear solve); identified k 1e-4 and c 1e-2 (the recorded acceleration is the
    RK4 stage derivative at the sample; the fit's residual is round-off, but the damping
    force is ~1e-3 of the spring force, so its share carries the round-off up by 1e3).
    """
    kb, cb = 6.56e8, 1.8e3
    system = single_stage(torque=20.0, dof="lateral", bearing=(kb, cb))
    ref = ReferenceModel(system)
    f0 = ref.static_mesh_force[0]
    assert kb * ref.static_q[ref.index["mesh.pinion.y"]] == pytest.approx(-f0, rel=1e-9)
    assert kb * ref.static_q[ref.index["mesh.gear.y"]] == pytest.approx(f0, rel=1e-9)
    ref.operating_speed[ref.index["mesh.gear.y"]] = 0.05
    r = ref.simulate(0.004, sample_rate=200000.0, sensor_cutoff=0)
    for gear, mass, sign in (("pinion", MP, 1.0), ("gear", MG, -1.0)):
        y, v = r[f"mesh.{gear}.y_m"], r[f"mesh.{gear}.y_velocity_m_per_s"]
        a = r[f"mesh.{gear}.y_acceleration_m_per_s2"]
        rhs = -(mass * a + sign * r["mesh.force_N"])
        (k_fit, c_fit), *_ = np.linalg.lstsq(np.column_stack([y, v]), rhs, rcond=None)
        assert k_fit == pytest.approx(kb, rel=1e-4), gear
        assert c_fit == pytest.approx(cb, rel=1e-2), gear
