"""Healthy TVMS curves: periodicity, contact zones, helical smoothing, seed 000's
contact-line length l_0(tau) and the bevel curve of seed 001."""

import math

import numpy as np
import pytest

from gearcore.geometry import BevelPair, CylindricalPair
from gearcore.stiffness.material import Material
from gearcore.stiffness import MeshStiffnessModel, mesh_stiffness

MM = 1e-3
ALPHA_20 = math.radians(20.0)
#: Seed 004 Table 1 and seed 001 (our choice for seed 001, which gives no E): steel.
STEEL = Material(206.8e9, 0.3)
#: Seed 000 Table 1: E = 210 GPa, nu = 0.3.
SEED000_STEEL = Material(210e9, 0.3)
PPM = 50  # samples per mesh period


def seed004_pairs():
    """Seed 004: Table 1 pair (bores 17.5 mm, sec. 2.5.4) and both stages of Table 2."""
    return {
        "table1-19/31": CylindricalPair.from_teeth((19, 31), 3.2 * MM, 38.1 * MM,
                                                   bore_radius=(17.5 * MM, 17.5 * MM)),
        "stage1-29/100": CylindricalPair.from_teeth((29, 100), 1.5 * MM, 15.0 * MM,
                                                    bore_radius=(10.0 * MM, 15.0 * MM)),
        "stage2-36/90": CylindricalPair.from_teeth((36, 90), 1.5 * MM, 15.0 * MM,
                                                   bore_radius=(10.0 * MM, 15.0 * MM)),
        # seed 004 sec. 2.5.2: centre distance opened from 80 to 80.5 mm
        "table1-a80.5": CylindricalPair.from_teeth((19, 31), 3.2 * MM, 38.1 * MM,
                                                   bore_radius=(17.5 * MM, 17.5 * MM),
                                                   center_distance=80.5 * MM),
    }


def seed000_pair(helix_deg=22.5):
    """Seed 000 Table 1 (transverse pressure angle 20 deg); b and bores as in
    examples/seed000_helical_spall.toml (30 mm, 15 mm)."""
    beta = math.radians(helix_deg)
    alpha_n = math.atan(math.tan(ALPHA_20) * math.cos(beta))
    return CylindricalPair.from_teeth((25, 31), 3.0 * MM, 30.0 * MM, alpha_n, beta,
                                      bore_radius=(15.0 * MM, 15.0 * MM))


def seed001_bevel():
    """Seed 001 table: 18/36, m = 4.25 mm, L = 27.66 mm; bores as in the example spec."""
    return BevelPair((18, 36), 4.25 * MM, 27.66 * MM, bore_radius=(12.0 * MM, 25.0 * MM))


def _periodic_error(ms):
    k = ms.stiffness
    n = ms.points_per_mesh
    return float(np.max(np.abs(k[n:] - k[:-n]) / np.abs(k[n:])))


@pytest.mark.parametrize("name", list(seed004_pairs()))
def test_spur_curve_periodic_with_mesh_period(name):
    ms = mesh_stiffness(seed004_pairs()[name], STEEL, points_per_mesh=PPM)
    assert ms.mesh_periods == ms.teeth[0]  # one pinion revolution for a healthy pair
    # 1e-9: every mesh period is the same arithmetic on shifted rolls; round-off only.
    assert _periodic_error(ms) < 1e-9


def test_helical_curve_periodic_with_mesh_period():
    ms = mesh_stiffness(seed000_pair(), SEED000_STEEL, points_per_mesh=PPM)
    assert _periodic_error(ms) < 1e-9  # same arithmetic each mesh period: round-off only


@pytest.mark.parametrize("name", list(seed004_pairs()))
def test_double_contact_fraction_equals_eps_minus_one(name):
    pair = seed004_pairs()[name]
    ms = mesh_stiffness(pair, STEEL, points_per_mesh=PPM, mesh_periods=1)
    count = np.count_nonzero(ms.pair_stiffness > 0.0, axis=1)
    assert set(np.unique(count)) == {1, 2}  # 1 < eps_alpha < 2: single/double alternation
    fraction = np.mean(count == 2)
    # one sample (1/PPM of a mesh period): the zone edges fall between samples
    assert fraction == pytest.approx(pair.transverse_contact_ratio - 1.0, abs=1.0 / PPM)


def test_opened_center_distance_lengthens_single_contact():
    # Seed 004 sec. 2.5.2: a centre distance above 80 mm "delays engagement, elongating
    # the single-contact region and reducing double-contact duration".
    pairs = seed004_pairs()
    single = {}
    for name in ("table1-19/31", "table1-a80.5"):
        ms = mesh_stiffness(pairs[name], STEEL, points_per_mesh=200, mesh_periods=1)
        single[name] = np.mean(np.count_nonzero(ms.pair_stiffness > 0.0, axis=1) == 1)
    assert single["table1-a80.5"] > single["table1-19/31"]


def test_helical_fluctuation_well_below_spur():
    helical = mesh_stiffness(seed000_pair(), SEED000_STEEL, points_per_mesh=PPM, mesh_periods=1)
    # Same teeth, module, transverse pressure angle (20 deg), face width, bores; beta = 0.
    spur = CylindricalPair.from_teeth((25, 31), 3.0 * MM, 30.0 * MM, ALPHA_20,
                                      bore_radius=(15.0 * MM, 15.0 * MM))
    straight = mesh_stiffness(spur, SEED000_STEEL, points_per_mesh=PPM, mesh_periods=1)
    # "well below": less than a third (gradual engagement, seed 000 introduction)
    assert helical.fluctuation < straight.fluctuation / 3.0


def test_seed000_contact_line_length_follows_l0():
    pair = seed000_pair()
    slices = 100
    ms = mesh_stiffness(pair, SEED000_STEEL, slices=slices, points_per_mesh=PPM)
    ea, eb = pair.transverse_contact_ratio, pair.axial_contact_ratio
    eg = ea + eb
    assert eb <= ea  # seed 000's piecewise l_0 assumes eps_beta <= eps_alpha
    lmax = pair.face_width / math.cos(pair.base_helix_angle)
    rb1, pbt = pair.pinion.base_radius, pair.transverse_base_pitch

    def l0(tau):  # seed 000, "Slicing Technique for Helical Gears"
        return np.where(tau <= eb, lmax * tau / eb,
                        np.where(tau <= ea, lmax, -lmax * (tau - eg) / eb))

    checked = 0
    for n in (0, 3, 7, 24):
        rows, cols = np.nonzero(ms.pair_index == n)
        tau = (rb1 * ms.pinion_angle[rows] - n * pbt) / pbt
        length = ms.pair_contact_length[rows, cols]
        inside = (tau >= 0.0) & (tau <= eg)
        # one slice width along the contact line: the slicing discretization
        tol = lmax / slices
        assert np.all(np.abs(length[inside] - l0(tau[inside])) <= tol)
        assert np.all(length[~inside] <= tol)
        checked += np.count_nonzero(inside)
    assert checked > 4 * PPM  # each pair is seen over its whole window (eps_gamma > 2.7)


def test_bevel_curve_resembles_spur():
    bev = seed001_bevel()
    ms = mesh_stiffness(bev, STEEL, points_per_mesh=PPM, mesh_periods=1)
    count = np.count_nonzero(ms.pair_stiffness > 0.0, axis=1)
    assert set(np.unique(count)) == {1, 2}  # single/double contact alternation as in a spur pair
    eps = bev.virtual_pair.transverse_contact_ratio
    # same count check as a spur pair: one sample
    assert np.mean(count == 2) == pytest.approx(eps - 1.0, abs=1.0 / PPM)


def test_bevel_mean_close_to_mean_virtual_spur_pair():
    bev = seed001_bevel()
    ms = mesh_stiffness(bev, STEEL, points_per_mesh=PPM, mesh_periods=1)
    virtual = bev.mean_virtual_pair  # same face width, spur, at R_m
    # mesh_periods given explicitly: see test_virtual_pair_default_mesh_periods
    spur = mesh_stiffness(virtual, STEEL, points_per_mesh=PPM, mesh_periods=1)
    # 3 %: the slices are scaled copies of one virtual tooth (equal normalised
    # compliances), their referral to R_m adds (b/R_m)^2/12 (1.2 % here), and the
    # fillet bore ratio r_f(R)/r_int varies along the face.
    assert ms.mean == pytest.approx(spur.mean, rel=0.03)
    # the (b/R_m)^2/12 term itself, for the record of the 1.2 %
    assert (bev.face_width / bev.mean_cone_distance) ** 2 / 12 == pytest.approx(0.0124, abs=5e-4)


def test_virtual_pair_default_mesh_periods():
    virtual = seed001_bevel().mean_virtual_pair
    ms = MeshStiffnessModel(virtual, STEEL).compute(points_per_mesh=PPM)
    # a virtual pair has no whole revolution: round(z1) mesh periods are covered
    assert ms.mesh_periods == round(virtual.pinion.teeth)
    assert ms.pinion_angle.size == ms.mesh_periods * PPM
