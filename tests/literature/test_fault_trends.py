"""Fault trends reported by the seed papers, and closed forms of missing-tooth curves."""

import math

import numpy as np
import pytest

from gearcore.base.errors import ParameterError
from gearcore.geometry import BevelPair, CylindricalPair
from gearcore.stiffness.material import Material
from gearcore.stiffness import (Chipping, MeshStiffnessModel, RootCrack, Spall, ToothBreakage,
                                mesh_stiffness)

MM = 1e-3
ALPHA_20 = math.radians(20.0)
STEEL = Material(206.8e9, 0.3)          # seed 004 Table 1 / Table 3
SEED000_STEEL = Material(210e9, 0.3)    # seed 000 Table 1
SEED002_STEEL = Material(206e9, 0.3)    # seed 002 Table 1
PPM = 50
#: Crack angle to the tooth centre line: 45 deg as in examples/seed001_bevel_crack.toml
#: (seed 001 names an angle gamma but gives no value).
CRACK_ANGLE = math.radians(45.0)


def seed004_table1():
    """Seed 004 Table 1: 19/31, m 3.2 mm, b 38.1 mm; bores 17.5 mm (sec. 2.5.4)."""
    return CylindricalPair.from_teeth((19, 31), 3.2 * MM, 38.1 * MM,
                                      bore_radius=(17.5 * MM, 17.5 * MM))


def seed004_stage2():
    """Seed 004 Table 2, second stage: 36/90, m 1.5 mm, b 15 mm, bores 10/15 mm."""
    return CylindricalPair.from_teeth((36, 90), 1.5 * MM, 15.0 * MM,
                                      bore_radius=(10.0 * MM, 15.0 * MM))


def seed000_pair():
    """Seed 000 Table 1; b = 30 mm and bores 15 mm as in the example spec."""
    beta = math.radians(22.5)
    alpha_n = math.atan(math.tan(ALPHA_20) * math.cos(beta))
    return CylindricalPair.from_teeth((25, 31), 3.0 * MM, 30.0 * MM, alpha_n, beta,
                                      bore_radius=(15.0 * MM, 15.0 * MM))


def seed001_bevel():
    """Seed 001 table: 18/36, m 4.25 mm, L 27.66 mm; bores 12/25 mm (example spec)."""
    return BevelPair((18, 36), 4.25 * MM, 27.66 * MM, bore_radius=(12.0 * MM, 25.0 * MM))


def seed002_pair(face_width=16.0 * MM):
    """Seed 002 Table 1: 19/48, m_n 3.175 mm, alpha_n 20 deg, beta 0.2443 rad, B 16 mm;
    bores 15/25 mm as in examples/seed002_helical_breakage.toml; zero-backlash distance."""
    return CylindricalPair.from_teeth((19, 48), 3.175 * MM, face_width, ALPHA_20, 0.2443,
                                      bore_radius=(15.0 * MM, 25.0 * MM))


# --- root crack ------------------------------------------------------------------------

def test_bevel_crack_depth_lowers_mean_and_min():
    # Seed 001 sec. 3.1: q from 0.5 mm upward, "as the crack propagates, the mesh stiffness
    # decreases"; seed 001 sec. 3.2 also names 1.5 and 2.5 mm.
    bev = seed001_bevel()
    healthy = mesh_stiffness(bev, STEEL, points_per_mesh=PPM)
    means, mins = [healthy.mean], [healthy.minimum]
    for q in (0.5, 1.0, 1.5, 2.0, 2.5):
        ms = mesh_stiffness(bev, STEEL, [RootCrack("pinion", 0, q * MM, CRACK_ANGLE)],
                            points_per_mesh=PPM)
        means.append(ms.mean)
        mins.append(ms.minimum)
    assert np.all(np.diff(means) < 0.0)
    assert np.all(np.diff(mins) < 0.0)


def test_crack_loss_grows_toward_the_tip():
    # Seed 001 sec. 3.1: the reduction "becomes progressively larger as the meshing point
    # moves towards the tooth tip".  Pair 0 carries the cracked pinion tooth 0; its
    # pinion contact radius grows with the roll.
    pair = seed004_table1()
    healthy = mesh_stiffness(pair, STEEL, points_per_mesh=PPM)
    cracked = mesh_stiffness(pair, STEEL, [RootCrack("pinion", 0, 2.0 * MM, CRACK_ANGLE)],
                             points_per_mesh=PPM)
    rows, cols = np.nonzero(healthy.pair_index == 0)
    k_h = healthy.pair_stiffness[rows, cols]
    k_c = cracked.pair_stiffness[rows, cols]
    on = k_h > 0.0
    assert np.count_nonzero(on) > PPM  # the whole contact window of the pair (eps = 1.6)
    loss = 1.0 - k_c[on] / k_h[on]
    assert np.all(loss > 0.0)
    assert np.all(np.diff(loss) > 0.0)  # samples are in increasing roll


def test_partial_linear_crack_between_none_and_uniform():
    pair = seed004_table1()
    crack = dict(gear="pinion", tooth=0, depth=2.0 * MM, angle=CRACK_ANGLE)
    healthy = mesh_stiffness(pair, STEEL, slices=100, points_per_mesh=PPM)
    linear = mesh_stiffness(pair, STEEL, [RootCrack(**crack, depth_profile="linear")],
                            slices=100, points_per_mesh=PPM)
    uniform = mesh_stiffness(pair, STEEL, [RootCrack(**crack)], slices=100, points_per_mesh=PPM)
    assert uniform.mean < linear.mean < healthy.mean
    assert uniform.minimum < linear.minimum < healthy.minimum


# --- spall -----------------------------------------------------------------------------

def test_spall_length_lowers_stiffness():
    # Seed 000 Table 2: a longer spall lowers the average stiffness; A = 6 and 22 mm from
    # seed 000 Table 3 (intermediate sizes ours), B = 2 mm ("6mm x 2mm").  gearcore reads
    # A along the face width (face_extent), see faults.Spall.
    pair = seed000_pair()
    healthy = mesh_stiffness(pair, SEED000_STEEL, points_per_mesh=PPM)
    means, mins = [healthy.mean], [healthy.minimum]
    for a in (6.0, 10.0, 14.0, 18.0, 22.0):
        ms = mesh_stiffness(pair, SEED000_STEEL, [Spall("pinion", 0, 2.0 * MM, a * MM)],
                            points_per_mesh=PPM)
        means.append(ms.mean)
        mins.append(ms.minimum)
    assert np.all(np.diff(means) < 0.0)
    assert np.all(np.diff(mins) <= 0.0)
    assert mins[-1] < mins[0]


def test_spall_width_lowers_stiffness():
    # Seed 000 Table 2: a wider spall gives a "more significant reduction in minimum
    # stiffness"; B along the profile (profile_extent), A = 22 mm (seed 000 Table 3).
    pair = seed000_pair()
    healthy = mesh_stiffness(pair, SEED000_STEEL, points_per_mesh=PPM)
    means, mins = [healthy.mean], [healthy.minimum]
    for b in (0.5, 1.0, 1.5, 2.0, 2.5):
        ms = mesh_stiffness(pair, SEED000_STEEL, [Spall("pinion", 0, b * MM, 22.0 * MM)],
                            points_per_mesh=PPM)
        means.append(ms.mean)
        mins.append(ms.minimum)
    assert np.all(np.diff(means) < 0.0)
    assert np.all(np.diff(mins) < 0.0)


def _pair0_ratio(pair, fault, slices=100):
    """Pinion roll from T1 and faulty/healthy stiffness of pair 0 where it is in contact."""
    healthy = mesh_stiffness(pair, STEEL, slices=slices, points_per_mesh=PPM)
    faulty = mesh_stiffness(pair, STEEL, [fault], slices=slices, points_per_mesh=PPM)
    rows, cols = np.nonzero(healthy.pair_index == 0)
    k_h = healthy.pair_stiffness[rows, cols]
    on = k_h > 0.0
    roll = pair.contact_start + pair.pinion.base_radius * healthy.pinion_angle[rows][on]
    return roll, faulty.pair_stiffness[rows, cols][on] / k_h[on]


def test_spur_spall_removes_the_covered_share_of_the_face():
    # Seed 000: K_hb ~ l_gb = l_0 - l_b; a slice wholly inside the spall keeps no contact.
    # On a spur pair every slice is alike, so while the contact is on the spall the pair
    # keeps exactly 1 - A/b of its stiffness.  A = 7.62 mm = 20 of 100 slices of the
    # 38.1 mm face, centred (slice edges coincide with the spall's); B = 2 mm (seed 000).
    pair = seed004_table1()
    a, b_prof = 7.62 * MM, 2.0 * MM
    roll, ratio = _pair0_ratio(pair, Spall("pinion", 0, b_prof, a))
    # Spall along the involute from the pitch point: arc length s^2/(2 r_b) from the base
    # circle, so the roll limits are sqrt(2 r_b (arc_pitch -+ B/2)).
    rb = pair.pinion.base_radius
    arc_pitch = (rb * math.tan(pair.working_pressure_angle)) ** 2 / (2 * rb)
    lo = math.sqrt(2 * rb * (arc_pitch - b_prof / 2))
    hi = math.sqrt(2 * rb * (arc_pitch + b_prof / 2))
    inside = (roll > lo + 1e-12) & (roll < hi - 1e-12)
    assert np.count_nonzero(inside) > 5
    # 1e-9: exact slice alignment, the rest is round-off
    np.testing.assert_allclose(ratio[inside], 1.0 - a / pair.face_width, rtol=1e-9)
    outside = (roll < lo - 1e-12) | (roll > hi + 1e-12)
    np.testing.assert_allclose(ratio[outside], 1.0, rtol=1e-12)  # healthy: same arithmetic


def test_spur_partial_breakage_removes_the_broken_share():
    # A tooth broken over a third of the face carries with the other two thirds: on a spur
    # pair pair 0 keeps exactly 2/3 of its stiffness (99 slices: the edge at b/3 is a
    # slice edge).
    pair = seed004_stage2()
    b = pair.face_width
    _, ratio = _pair0_ratio(pair, ToothBreakage("pinion", 0, 0.0, b / 3.0), slices=99)
    np.testing.assert_allclose(ratio, 2.0 / 3.0, rtol=1e-9)  # round-off of slice sums


# --- chipping and breakage (seed 004) --------------------------------------------------

def test_chipped_and_broken_stage2():
    pair = seed004_stage2()
    g = pair.pinion
    chip = Chipping("pinion", 0, (g.tip_radius - g.root_radius) / 3.0)  # "one-third of the tooth"
    healthy = mesh_stiffness(pair, STEEL, points_per_mesh=PPM)
    chipped = mesh_stiffness(pair, STEEL, [chip], points_per_mesh=PPM)
    broken = mesh_stiffness(pair, STEEL, [ToothBreakage("pinion", 0)], points_per_mesh=PPM)
    assert broken.mean < chipped.mean < healthy.mean
    assert broken.minimum < chipped.minimum < healthy.minimum


def test_chip_loss_only_above_the_chip_radius():
    # gearcore's chipping (faults.Chipping): contact above r_a - height is lost, below it
    # the tooth is healthy.  The pinion contact of pair 0 reaches radius r at roll
    # s = sqrt(r^2 - r_b^2) from T1, i.e. at tau = (s - s_A)/p_bt mesh periods, so the
    # curve may differ only for tau in [tau_chip, eps_alpha] (closed form).
    pair = seed004_stage2()
    g = pair.pinion
    height = (g.tip_radius - g.root_radius) / 3.0  # seed 004 sec. 3.3.1: a third
    ms = mesh_stiffness(pair, STEEL, [Chipping("pinion", 0, height)], points_per_mesh=PPM)
    s_chip = math.sqrt((g.tip_radius - height) ** 2 - g.base_radius ** 2)
    tau_chip = (s_chip - pair.contact_start) / pair.transverse_base_pitch
    lo, hi = _nonzero_window(ms)
    # one sample: the first sample past the chip edge
    assert lo == pytest.approx(tau_chip, abs=1.0 / PPM)
    assert hi <= pair.transverse_contact_ratio


def _nonzero_window(ms):
    diff = np.nonzero(ms.stiffness != ms.healthy_stiffness)[0]
    return diff.min() / ms.points_per_mesh, diff.max() / ms.points_per_mesh


@pytest.mark.parametrize("tooth", [0, 5])
def test_pinion_fault_shows_once_per_pinion_revolution(tooth):
    # Seed 001 sec. 3.2 / seed 000: impulses once per revolution of the faulty gear.  Pair n
    # (pinion tooth n) is in contact for tau in [n, n + eps_alpha] mesh periods.
    pair = seed004_stage2()
    ms = mesh_stiffness(pair, STEEL, [RootCrack("pinion", tooth, 0.5 * MM, CRACK_ANGLE)],
                        points_per_mesh=PPM)
    assert ms.mesh_periods == 36  # one pinion revolution
    lo, hi = _nonzero_window(ms)
    eps = pair.transverse_contact_ratio
    assert lo >= tooth and hi <= tooth + eps  # exact: no sample outside the window differs
    assert hi - lo >= eps - 2.0 / PPM  # and the whole window does (two end samples)


def test_gear_fault_shows_once_per_gear_revolution():
    pair = seed004_stage2()
    ms = mesh_stiffness(pair, STEEL, [RootCrack("gear", 3, 0.5 * MM, CRACK_ANGLE)],
                        points_per_mesh=PPM)
    assert ms.mesh_periods == 90  # one gear revolution: z2 mesh periods
    lo, hi = _nonzero_window(ms)
    eps = pair.transverse_contact_ratio
    assert lo >= 3 and hi <= 3 + eps  # gear tooth 3 meets pinion tooth 3 in pair 3 only
    assert hi - lo >= eps - 2.0 / PPM


def test_helical_spall_shows_once_per_revolution():
    pair = seed000_pair()
    ms = mesh_stiffness(pair, SEED000_STEEL, [Spall("pinion", 2, 2.0 * MM, 22.0 * MM)],
                        points_per_mesh=PPM)
    lo, hi = _nonzero_window(ms)
    assert lo >= 2 and hi <= 2 + pair.total_contact_ratio  # pair 2's window, eps_gamma long


def test_spur_breakage_vanishes_in_single_contact_zone():
    # Seed 004 sec. 3.3.2 / seed 001 sec. 3.1: with a broken tooth "the single-tooth contact
    # stiffness ... effectively vanishes".  Pair 0 (tau in [0, eps]) is missing; pairs -1
    # and 1 cover tau < eps - 1 and tau > 1, so the stiffness is zero for
    # eps - 1 < tau < 1: a duration of 2 - eps mesh periods.
    pair = seed004_stage2()
    eps = pair.transverse_contact_ratio
    healthy = mesh_stiffness(pair, STEEL, points_per_mesh=PPM)
    broken = mesh_stiffness(pair, STEEL, [ToothBreakage("pinion", 0)], points_per_mesh=PPM)
    tau = np.arange(broken.stiffness.size) / PPM
    zero = broken.stiffness == 0.0
    gap = (tau > eps - 1.0) & (tau < 1.0)
    assert np.all(zero[gap])
    assert np.all(~zero[~gap] | (np.abs(tau[~gap] - (eps - 1.0)) < 1.0 / PPM)
                  | (np.abs(tau[~gap] - 1.0) < 1.0 / PPM))  # zone edges: one sample
    assert np.count_nonzero(zero) / PPM == pytest.approx(2.0 - eps, abs=1.0 / PPM)  # one sample
    # In the double-contact zones only the sound pair carries (seed 004 sec. 3.3.2):
    # faulty = healthy - pair-0 healthy stiffness, the same arithmetic: round-off only.
    pair0 = np.where(healthy.pair_index == 0, healthy.pair_stiffness, 0.0).sum(axis=1)
    np.testing.assert_allclose(broken.stiffness, healthy.stiffness - pair0,
                               rtol=1e-12, atol=1e-9 * healthy.mean)


@pytest.mark.parametrize("make_pair,z1", [(seed004_stage2, 36), (seed002_pair, 19),
                                         (seed001_bevel, 18)])
def test_whole_tooth_breakage_removes_one_pair_in_z1(make_pair, z1):
    # Over a pinion revolution every pair carries the same stiffness integral (the curve
    # is mesh-periodic), so removing pair 0 leaves (z1 - 1)/z1 of the mean.
    pair = make_pair()
    mat = SEED002_STEEL if z1 == 19 else STEEL
    healthy = mesh_stiffness(pair, mat, points_per_mesh=PPM)
    broken = mesh_stiffness(pair, mat, [ToothBreakage("pinion", 0)], points_per_mesh=PPM)
    assert broken.mean == pytest.approx(healthy.mean * (z1 - 1) / z1, rel=1e-9)  # round-off


def test_seed002_helical_breakage_zero_duration():
    # eps_gamma < 2: pairs -1 and 1 leave tau in (eps_gamma - 1, 1) uncovered, a zero of
    # (2 - eps_gamma) mesh periods once per revolution.
    pair = seed002_pair()
    eg = pair.total_contact_ratio
    assert 1.96 < eg < 1.98  # seed-002 pair: eps_gamma about 1.97 (closed form 1.968)
    ppm = 200  # 2 - eps_gamma is 0.03 mesh periods: 6 samples at this rate
    slices = 100
    healthy = mesh_stiffness(pair, SEED002_STEEL, slices=slices, points_per_mesh=ppm)
    broken = mesh_stiffness(pair, SEED002_STEEL, [ToothBreakage("pinion", 0)], slices=slices,
                            points_per_mesh=ppm)
    assert broken.mean < healthy.mean
    assert healthy.minimum > 0.0
    duration = np.count_nonzero(broken.stiffness == 0.0) / ppm
    # one sample plus one slice (eps_beta / slices of a mesh period) of discretization
    tol = 1.0 / ppm + pair.axial_contact_ratio / slices
    assert duration == pytest.approx(2.0 - eg, abs=tol)
    zeros = np.nonzero(broken.stiffness == 0.0)[0] / ppm
    assert zeros.min() >= eg - 1.0 - tol and zeros.max() <= 1.0 + tol  # in (eps_g - 1, 1)


def test_seed003_partial_breakage_never_zero():
    # Seed 003: the breakage removes "a section of one tooth"; the rest of the face keeps
    # contact and, with the neighbours, the total stays > 0 (seed 002: "will not be zero").
    pair = seed002_pair()
    for face_end in (8.0 * MM, 12.0 * MM):  # half and three quarters (example spec) of 16 mm
        ms = mesh_stiffness(pair, SEED002_STEEL,
                            [ToothBreakage("pinion", 0, 0.0, face_end)], points_per_mesh=200)
        assert ms.minimum > 0.0
        assert ms.mean < float(np.mean(ms.healthy_stiffness))


def test_wider_face_breakage_never_zero():
    # With b = 25 mm (our choice) eps_gamma > 2: pairs -1 and 1 overlap and cover pair 0's
    # whole window, so even a whole broken tooth leaves the stiffness > 0 (seed 002).
    pair = seed002_pair(25.0 * MM)
    assert pair.total_contact_ratio > 2.0
    ms = mesh_stiffness(pair, SEED002_STEEL, [ToothBreakage("pinion", 0)], points_per_mesh=200)
    assert ms.minimum > 0.0


# --- bad inputs ------------------------------------------------------------------------

BAD_FAULTS = {
    "crack deeper than the tooth": RootCrack("pinion", 0, 20.0 * MM),
    "crack deeper than the tooth, inclined": RootCrack("pinion", 0, 15.0 * MM, CRACK_ANGLE),
    "spall longer than the flank profile": Spall("pinion", 0, 20.0 * MM, 5.0 * MM),
    "spall wider than the face": Spall("pinion", 0, 1.0 * MM, 40.0 * MM),
    "pinion tooth 19 of 19": RootCrack("pinion", 19, 1.0 * MM),
    "gear tooth 31 of 31": ToothBreakage("gear", 31),
    "spall on pinion tooth 25 of 19": Spall("pinion", 25, 1.0 * MM, 1.0 * MM),
    "chip deeper than the tooth": Chipping("pinion", 0, 10.0 * MM),
}


@pytest.mark.parametrize("name", list(BAD_FAULTS))
def test_bad_fault_raises_parameter_error(name):
    # On the seed 004 Table 1 pair: whole depth 7.2 mm, face 38.1 mm, flank about 5.5 mm.
    with pytest.raises(ParameterError):
        MeshStiffnessModel(seed004_table1(), STEEL, [BAD_FAULTS[name]])


def test_bad_fault_on_bevel_raises_parameter_error():
    with pytest.raises(ParameterError):
        MeshStiffnessModel(seed001_bevel(), STEEL, [RootCrack("pinion", 18, 1.0 * MM)])
    with pytest.raises(ParameterError):
        MeshStiffnessModel(seed001_bevel(), STEEL, [RootCrack("pinion", 0, 12.0 * MM)])
