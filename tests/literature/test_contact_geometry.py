"""Gear geometry against ISO 21771 closed forms and the seed tables."""

import math
import warnings

import pytest

from gearcore.base.errors import GeometryWarning, ParameterError
from gearcore.geometry import BevelPair, CylindricalPair, Gear

from . import iso6336 as iso

MM = 1e-3
ALPHA_20 = math.radians(20.0)


def seed004_table1(center_distance=None):
    """Seed 004 Table 1: 19/31, m = 3.2 mm, alpha = 20 deg, b = 38.1 mm."""
    return CylindricalPair.from_teeth((19, 31), 3.2 * MM, 38.1 * MM,
                                      center_distance=center_distance)


def seed004_stage2():
    """Seed 004 Table 2, second stage: 36/90, m = 1.5 mm, b = 15 mm, bores 10/15 mm."""
    return CylindricalPair.from_teeth((36, 90), 1.5 * MM, 15.0 * MM,
                                      bore_radius=(10.0 * MM, 15.0 * MM))


# --- transverse contact ratio ----------------------------------------------------------

def test_contact_ratio_seed004_table1():
    pair = seed004_table1()
    expected = iso.transverse_contact_ratio(19, 31, 3.2 * MM, ALPHA_20)
    # Same closed form evaluated two ways: round-off only.
    assert pair.transverse_contact_ratio == pytest.approx(expected, rel=1e-9)
    # Seed 004 sec. 2.5.2: 80 mm is the reference (zero-backlash) centre distance.
    assert pair.operating_center_distance == pytest.approx(80.0 * MM, rel=1e-12)  # round-off


def test_contact_ratio_seed004_stage2_and_base_below_root():
    pair = seed004_stage2()
    expected = iso.transverse_contact_ratio(36, 90, 1.5 * MM, ALPHA_20)
    assert pair.transverse_contact_ratio == pytest.approx(expected, rel=1e-9)  # round-off
    # Seed 004 Table 2, base radius of gear 2: 63.429 mm (the extracted table text runs
    # its cells together as "70.477063.4293"; read to 3 decimals: +-0.5e-3 mm).
    assert pair.gear.base_radius == pytest.approx(63.429 * MM, abs=0.5e-3 * MM)
    # The 90-tooth gear has its base circle inside the root circle (r_b < r_f).
    assert pair.gear.base_radius < pair.gear.root_radius


def test_seed004_stage1_gear_base_radius():
    # Seed 004 Table 2: r_b of gear 1 (100 teeth, m 1.5 mm) = 70.477 mm (3 decimals:
    # +-0.5e-3 mm; see the note on the table text above).
    gear = Gear(100, 1.5 * MM)
    assert gear.base_radius == pytest.approx(70.477 * MM, abs=0.5e-3 * MM)


def test_seed002_table1_radii():
    # Seed 002 Table 1: pinion r_f = 27.12 mm, r_b = 29.11 mm (2 decimals: +-0.005 mm)
    # for z = 19, m_n = 3.175 mm, alpha_n = 20 deg, beta = 0.2443 rad.
    pinion = Gear(19, 3.175 * MM, ALPHA_20, 0.2443)
    assert pinion.root_radius == pytest.approx(27.12 * MM, abs=0.005 * MM)
    assert pinion.base_radius == pytest.approx(29.11 * MM, abs=0.005 * MM)


def test_larger_center_distance_lowers_contact_ratio():
    # Seed 004 sec. 2.5.2: 80.5 mm instead of 80 mm "reduc[es] double-contact duration".
    a = 80.5 * MM
    opened = seed004_table1(center_distance=a)
    nominal = seed004_table1()
    # closed form with alpha_w = acos(a0 cos(alpha) / a)
    expected = iso.transverse_contact_ratio(19, 31, 3.2 * MM, ALPHA_20, center_distance=a)
    assert opened.transverse_contact_ratio == pytest.approx(expected, rel=1e-9)  # round-off
    assert math.cos(opened.working_pressure_angle) == pytest.approx(
        80.0 * MM * math.cos(ALPHA_20) / a, rel=1e-12)  # round-off
    assert opened.transverse_contact_ratio < nominal.transverse_contact_ratio
    # circumferential backlash on the working pitch circle opened by moving unshifted gears
    # apart: j_wt = 2 r_w1 (1 + z_2/z_1) (inv(alpha_wt) - inv(alpha_t)) (ISO 21771 tooth
    # thickness at the working circle), 0.374 mm here; 0.5 %: the measured difference is
    # 0.25 % (the library's zero-backlash reference distance is computed, not set to 80 mm)
    aw = opened.working_pressure_angle
    rw1 = opened.pinion.base_radius / math.cos(aw)
    inv = lambda x: math.tan(x) - x  # noqa: E731
    expected = 2 * rw1 * (1 + 31 / 19) * (inv(aw) - inv(ALPHA_20))
    assert opened.backlash == pytest.approx(expected, rel=0.005)


@pytest.mark.parametrize("x", [(0.0, 0.0), (0.3, 0.1), (0.5, -0.2)])
@pytest.mark.parametrize("beta", [0.0, 0.2443])
def test_zero_backlash_center_distance_and_backlash(x, beta):
    # ISO 21771 closed forms (tests/literature/iso6336.py): zero-backlash distance of
    # shifted gears, and j_wt = 2 a [inv(alpha_wt) - inv(alpha_wt0)] when it is opened.
    z1, z2, m = 19, 31, 3.2 * MM
    aw0 = iso.zero_backlash_center_distance(z1, z2, m, ALPHA_20, beta, x)
    pair = CylindricalPair.from_teeth((z1, z2), m, 38.1 * MM, ALPHA_20, beta, x)
    # the two inverse-involute solvers agree to their tolerances (1e-14 rad): round-off
    assert pair.zero_backlash_center_distance == pytest.approx(aw0, rel=1e-9)
    assert pair.backlash < 1e-12  # zero up to round-off of mm-size arcs (1e-18 m seen)
    a = aw0 + 0.3 * MM  # 0.3 mm opened: our choice, of the order of seed 004's 0.5 mm
    opened = CylindricalPair.from_teeth((z1, z2), m, 38.1 * MM, ALPHA_20, beta, x,
                                        center_distance=a)
    expected = iso.backlash(z1, z2, m, ALPHA_20, beta, x, a)
    # 1e-9 m: a difference of two nearly equal arc lengths of ~5 mm at 1e-15 round-off
    assert opened.backlash == pytest.approx(expected, abs=1e-9)
    assert opened.transverse_contact_ratio == pytest.approx(
        iso.transverse_contact_ratio(z1, z2, m, ALPHA_20, beta, x, center_distance=a),
        rel=1e-9)  # same closed form two ways: round-off


@pytest.mark.parametrize("a_mm", [79.85, 79.95])
def test_center_distance_below_zero_backlash_is_refused(a_mm):
    # Seed 004 sec. 2.5.2 values below the 80 mm reference make the teeth interpenetrate.
    with pytest.raises(ParameterError):
        seed004_table1(center_distance=a_mm * MM)


def test_seed002_table_center_distance_is_refused():
    # Seed 002 Table 1 gives a = 106.3625 mm, below the 109.62 mm zero-backlash distance of
    # its own (unshifted) radii; examples/seed002_helical_breakage.toml documents this.
    with pytest.raises(ParameterError):
        CylindricalPair.from_teeth((19, 48), 3.175 * MM, 16.0 * MM, ALPHA_20, 0.2443,
                                   center_distance=106.3625 * MM)


# --- helical ---------------------------------------------------------------------------

def test_axial_contact_ratio_seed000():
    # eps_beta = b sin(beta) / (pi m_n); seed 000 pair, b = 30 mm (example spec choice).
    beta = math.radians(22.5)
    alpha_n = math.atan(math.tan(ALPHA_20) * math.cos(beta))
    pair = CylindricalPair.from_teeth((25, 31), 3.0 * MM, 30.0 * MM, alpha_n, beta)
    expected = 30.0 * math.sin(beta) / (math.pi * 3.0)
    assert pair.axial_contact_ratio == pytest.approx(expected, rel=1e-12)  # round-off
    # transverse pressure angle of the seed: 20 deg
    assert pair.pinion.transverse_pressure_angle == pytest.approx(ALPHA_20, rel=1e-12)
    eps_a = iso.transverse_contact_ratio(25, 31, 3.0 * MM, alpha_n, beta)
    assert pair.transverse_contact_ratio == pytest.approx(eps_a, rel=1e-9)  # round-off


def test_total_contact_ratio_seed002():
    pair = CylindricalPair.from_teeth((19, 48), 3.175 * MM, 16.0 * MM, ALPHA_20, 0.2443)
    eps_a = iso.transverse_contact_ratio(19, 48, 3.175 * MM, ALPHA_20, 0.2443)
    eps_b = 16.0 * math.sin(0.2443) / (math.pi * 3.175)
    assert pair.total_contact_ratio == pytest.approx(eps_a + eps_b, rel=1e-9)  # round-off
    assert pair.total_contact_ratio < 2.0  # seed-002 pair: eps_gamma about 1.97


# --- bevel -----------------------------------------------------------------------------

def seed001_bevel():
    """Seed 001 parameter table: 18/36, m = 4.25 mm, alpha = 20 deg, L = 27.66 mm."""
    return BevelPair((18, 36), 4.25 * MM, 27.66 * MM, bore_radius=(12.0 * MM, 25.0 * MM))


def test_bevel_cone_angles_and_cone_distance():
    bev = seed001_bevel()
    d1, d2 = bev.pitch_cone_angles
    # Sigma = 90 deg: tan(delta_1) = z1/z2, delta_2 = 90 deg - delta_1.
    assert math.tan(d1) == pytest.approx(18 / 36, rel=1e-12)  # round-off
    assert d1 + d2 == pytest.approx(math.pi / 2, rel=1e-12)  # round-off
    # R_e = m z1 / (2 sin(delta_1)).
    assert bev.outer_cone_distance == pytest.approx(4.25 * MM * 18 / (2 * math.sin(math.atan(0.5))),
                                                    rel=1e-12)  # round-off
    # Tredgold virtual teeth z_v = z / cos(delta).
    assert bev.virtual_teeth[0] == pytest.approx(18 / math.cos(math.atan(0.5)), rel=1e-12)
    assert bev.virtual_teeth[1] == pytest.approx(36 / math.cos(math.atan(2.0)), rel=1e-12)


def test_bevel_face_width_within_design_limit():
    bev = seed001_bevel()
    # b = 27.66 mm < R_e/3 = 28.5 mm: no GeometryWarning from check().
    assert bev.face_width < bev.outer_cone_distance / 3
    with warnings.catch_warnings():
        warnings.simplefilter("error", GeometryWarning)
        bev.check()


# --- tooth form ------------------------------------------------------------------------

@pytest.mark.parametrize("x", [-0.3, 0.0, 0.25, 0.5])
@pytest.mark.parametrize("beta_deg", [0.0, 22.5])
def test_reference_tooth_thickness(x, beta_deg):
    # ISO 21771: transverse thickness at the reference circle s_t = m_t (pi/2 + 2 x tan alpha_n)
    # (spur: m (pi/2 + 2 x tan alpha)); Gear.thickness is the arc thickness 2 r psi(r).
    beta = math.radians(beta_deg)
    g = Gear(30, 3.0 * MM, ALPHA_20, beta, x)
    mt = 3.0 * MM / math.cos(beta)
    expected = mt * (math.pi / 2 + 2 * x * math.tan(ALPHA_20))
    assert float(g.thickness(g.pitch_radius)) == pytest.approx(expected, rel=1e-12)  # round-off


# Gears that are not undercut (for undercut gears the fillet cuts into the involute and
# the two curves cross instead of meeting end to end).
FILLET_GEARS = [(19, 0.0, 0.0), (31, 0.0, 0.0), (36, 0.0, 0.0), (90, 0.0, 0.0),
                (12, 0.5, 0.0), (25, 0.2, 22.5), (40, -0.3, 0.0), (19, 0.0, 22.5)]


@pytest.mark.parametrize("z,x,beta_deg", FILLET_GEARS)
def test_fillet_meets_involute(z, x, beta_deg):
    g = Gear(z, 3.0 * MM, ALPHA_20, math.radians(beta_deg), x)
    assert not g.is_undercut
    fx, fy = g.fillet_points()
    r = g.form_radius
    psi = float(g.half_angle(r))
    # 1e-9 m: the two curves meet at one point; only round-off (1e-17 m) is expected.
    assert abs(fx[-1] - r * math.sin(psi)) < 1e-9
    assert abs(fy[-1] - r * math.cos(psi)) < 1e-9
    assert g.form_radius >= g.base_radius
    # the fillet starts on the root circle
    assert math.hypot(fx[0], fy[0]) == pytest.approx(g.root_radius, rel=1e-12)  # round-off


def test_form_radius_not_below_base_radius_when_undercut():
    g = Gear(14, 3.0 * MM)  # 14 teeth, x = 0: undercut (limit about 17 teeth for 20 deg)
    assert g.is_undercut
    assert g.form_radius >= g.base_radius
