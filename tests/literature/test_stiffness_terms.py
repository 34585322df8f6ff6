"""Every potential-energy stiffness term on its own, against closed forms.

The oracle formulas are written out independently in :mod:`tests.literature.pe_oracle`;
gearcore's functions are fed either its real involute tooth or a stand-in section of
known shape (a uniform cantilever), so the check covers the integration and the formula
without the involute geometry.
"""

import math
from types import SimpleNamespace

import numpy as np
import pytest

from gearcore.geometry import CylindricalPair
from gearcore.stiffness.material import Material
from gearcore.stiffness import mesh_stiffness
from gearcore.stiffness.energy import (ContactState, ToothSection, fillet_foundation_compliance,
                                       hertz_compliance, sainsot_coefficients,
                                       structural_compliance)

from . import pe_oracle as oracle

MM = 1e-3
NU = 0.3
STEEL = Material(206.8e9, NU)  # seed 004 Table 1


def seed004_table1():
    """Seed 004 Table 1: 19/31, m 3.2 mm, b 38.1 mm, alpha 20 deg; bores 17.5 mm (sec. 2.5.4)."""
    return CylindricalPair.from_teeth((19, 31), 3.2 * MM, 38.1 * MM,
                                      bore_radius=(17.5 * MM, 17.5 * MM))


def uniform_section(half_thickness, length, n=6001, y_root=50.0 * MM):
    """A stand-in for :class:`ToothSection`: a uniform cantilever of thickness 2 h.

    It exposes what ``structural_compliance`` and ``ToothSection.integrals`` read (``u``,
    ``h``, ``y_root``, ``gear.normal_module``) so that gearcore's own cumulative integrals
    run on a section whose energy integrals have closed forms.
    """
    sec = object.__new__(ToothSection)
    sec.gear = SimpleNamespace(normal_module=1.0 * MM)
    sec.y_root = y_root
    sec.u = np.linspace(0.0, length, n)
    sec.y = y_root + sec.u
    sec.h = np.full(n, half_thickness)
    sec.h_root = half_thickness
    return sec


def contact_at(section, uc, xc, beta):
    """ContactState at heights uc above the clamp (arrays of equal shape)."""
    uc, xc, beta = np.broadcast_arrays(*(np.asarray(v, dtype=float) for v in (uc, xc, beta)))
    y = section.y_root + uc
    return ContactState(np.hypot(xc, y), beta, xc, y)


# --- Hertz -------------------------------------------------------------------------------

@pytest.mark.parametrize("nu", [0.25, 0.3, 0.35])
def test_hertz_normalised_compliance(nu):
    """E L / k_h = 4 (1 - nu^2) / pi (seed 004 eq. 3: k_h = pi E L / (4 (1 - nu^2)))."""
    assert hertz_compliance(nu) == pytest.approx(oracle.hertz(nu), rel=1e-15)  # same closed form


# --- bending, shear, axial on a uniform cantilever ---------------------------------------

H = 2.0 * MM          # half-thickness: t = 4 mm
LENGTH = 6.0 * MM     # tooth height above the clamp
UC = np.array([3.0, 4.5, 6.0]) * MM  # load heights on grid nodes (spacing 1 um)
BETAS = np.array([-0.35, 0.0, 0.2, 0.5])


def _grid_error_bound(uc, n=6001):
    """Relative trapezoid error of the u^2 moment on a uniform grid: du^2 / (2 u_c^2).

    The section is uniform, so F0, F1 and G0 (integrands constant and linear in u) are
    exact under the trapezoid rule; only F2 = int u^2 / t^3 du errs, by u_c du^2 / 6 against
    u_c^3 / 3.
    """
    du = LENGTH / (n - 1)
    return du ** 2 / (2.0 * np.min(uc) ** 2)


def test_uniform_cantilever_closed_forms():
    """Bending, shear and axial compliances of a uniform cantilever vs their closed forms.

    Source: the energy integrals of a cantilever (``pe_oracle`` docstring, seed 004 eqs. 4-6)
    integrated in closed form for constant thickness.  Contact on the surface (x_c = h) and
    off it, beta of both signs.  Tolerance: the trapezoid error of the only non-exact
    moment (``_grid_error_bound``, 6e-8) with a factor 20 margin for round-off.
    """
    sec = uniform_section(H, LENGTH)
    uc, beta = np.meshgrid(UC, BETAS, indexing="ij")
    rtol = 20.0 * _grid_error_bound(UC)
    for xc in (H, 0.6 * H):
        bnd, shr, axl = structural_compliance(sec, contact_at(sec, uc, xc, beta), NU)
        for i, j in np.ndindex(uc.shape):
            b, s, a = oracle.uniform_cantilever(2 * H, uc[i, j], xc, beta[i, j], NU)
            assert bnd[i, j] == pytest.approx(b, rel=rtol)
            assert shr[i, j] == pytest.approx(s, rel=rtol)
            if beta[i, j] == 0.0:
                assert axl[i, j] == 0.0  # sin(0) = 0
            else:
                assert axl[i, j] == pytest.approx(a, rel=rtol)


def test_bending_cross_term_sign():
    """The odd part in beta of the bending compliance is the cross term -24 cb sb x_c u_c^2/t^3.

    Source: closed form of the uniform cantilever; with M = F [cb (u_c - u) - sb x_c] the
    axial component's moment opposes the transverse one, so a load tilted toward the root
    (beta > 0) bends the tooth *less* than the mirrored load.  Tolerance as in
    ``test_uniform_cantilever_closed_forms`` (the difference is 20-40 % of the value, so
    the relative error bound carries over with a factor below 5).
    """
    sec = uniform_section(H, LENGTH)
    beta = 0.35
    for uc in UC:
        plus, _, _ = structural_compliance(sec, contact_at(sec, uc, H, beta), NU)
        minus, _, _ = structural_compliance(sec, contact_at(sec, uc, H, -beta), NU)
        odd = float(plus - minus)
        expected = -24.0 * math.cos(beta) * math.sin(beta) * H * uc ** 2 / (2 * H) ** 3
        assert odd < 0.0
        assert odd == pytest.approx(expected, rel=100.0 * _grid_error_bound(UC))


def test_shear_and_axial_laws():
    """Shear ~ 1.2 * 2 (1 + nu) cos^2(beta) and axial ~ sin^2(beta), both times int dy/t.

    Source: G = E / (2 (1 + nu)) and the shear correction 1.2 of a rectangular section
    (seed 004 eq. 6, Yang & Lin 1987); axial: seed 004 eq. 4.  The ratios isolate each factor:
    shear(nu_1)/shear(nu_2) = (1 + nu_1)/(1 + nu_2) does not involve 1.2; shear / (2(1 + nu)
    int dy/t) = 1.2 cos^2(beta) and axial / int dy/t = sin^2(beta), with int dy/t = u_c/t
    exact for a uniform section.  Tolerance 1e-12: the integrand is constant, the trapezoid
    rule is exact, only round-off remains.
    """
    sec = uniform_section(H, LENGTH)
    uc = LENGTH
    g0 = uc / (2 * H)
    for beta in BETAS:
        _, s3, a3 = structural_compliance(sec, contact_at(sec, uc, H, beta), 0.3)
        _, s2, _ = structural_compliance(sec, contact_at(sec, uc, H, beta), 0.2)
        assert float(s3 / s2) == pytest.approx(1.3 / 1.2, rel=1e-12)
        assert float(s3) / (2.0 * 1.3 * g0) == pytest.approx(1.2 * math.cos(beta) ** 2, rel=1e-12)
        assert float(a3) == pytest.approx(math.sin(beta) ** 2 * g0, rel=1e-12, abs=1e-300)


def test_real_tooth_integrals_match_unexpanded_integrand():
    """On the real seed-004 pinion tooth, gearcore's expansion of the squared moment into
    cumulative moments equals the unexpanded integrand integrated on the same nodes.

    Source: the energy integrals themselves (``pe_oracle.direct_integrals``), on gearcore's
    own section nodes, so only the expansion and the beta, x_c of the contact differ; the
    contact points cover the whole profile, where beta changes sign.  Tolerance 1e-5:
    gearcore interpolates the cumulative integrals linearly at u_c while the oracle cuts the
    last panel at u_c; the difference is of the order of one panel's curvature term,
    (du/u_c)^2 <~ 1e-5 on the clustered 1500-node grid (measured below 1e-6).
    """
    pair = seed004_table1()
    g = pair.pinion
    sec = ToothSection(g)
    s = np.linspace(pair.contact_start, pair.contact_end, 9)
    r1, _ = pair.contact_radii(s)
    contact = ContactState.on_involute(g, r1)
    assert contact.beta.min() < 0.0 < contact.beta.max()  # both signs of the cross term
    bnd, shr, axl = structural_compliance(sec, contact, NU)
    for k in range(s.size):
        uc = contact.y[k] - sec.y_root
        b, sh, a = oracle.direct_integrals(sec.u, 2.0 * sec.h, uc, contact.x[k], contact.beta[k], NU)
        assert bnd[k] == pytest.approx(b, rel=1e-5)
        assert shr[k] == pytest.approx(sh, rel=1e-5)
        assert axl[k] == pytest.approx(a, rel=1e-5, abs=1e-5 * sh)


def test_contact_state_on_involute_matches_trigonometry():
    """Load angle and contact point from textbook involute trigonometry.

    Source: beta = alpha_r - psi(r) with psi(r) = pi/(2z) + inv(alpha_0) - inv(alpha_r)
    (ISO 21771 tooth thickness), x_c = r sin psi, y_c = r cos psi; and the load line
    crosses the centre line at r_b / cos(beta) (``pe_oracle.involute_contact``).
    Tolerance 1e-12: the same closed forms in another arrangement, round-off only.
    """
    pair = seed004_table1()
    for g in (pair.pinion, pair.gear):
        radii = np.linspace(math.hypot(g.base_radius, 0.3 * MM), g.tip_radius, 7)
        cs = ContactState.on_involute(g, radii)
        for k, r in enumerate(radii):
            beta, x, y, d = oracle.involute_contact(g.teeth, math.radians(20.0), g.base_radius, r)
            assert cs.beta[k] == pytest.approx(beta, rel=1e-12, abs=1e-14)
            assert cs.x[k] == pytest.approx(x, rel=1e-12)
            assert cs.y[k] == pytest.approx(y, rel=1e-12)
            assert cs.y[k] - cs.x[k] * math.tan(cs.beta[k]) == pytest.approx(d, rel=1e-12)


# --- fillet foundation (Sainsot, Velex & Duverger 2004) ----------------------------------

@pytest.mark.parametrize("theta_f", [0.08, 0.12, 0.18, 0.25])
def test_sainsot_coefficients_against_table_1(theta_f):
    """L*, M*, P*, Q* against Sainsot et al. (2004) Table 1 written out in the test's oracle.

    Source: Sainsot, Velex & Duverger, J. Mech. Des. 126 (2004) 748-752, Table 1 and the
    published polynomial X* = A/theta_f^2 + B h_fi^2 + C h_fi/theta_f + D/theta_f + E h_fi + F.
    theta_f spans the root half-angles of 19- to 90-tooth gears; h_fi from 1.4 to the
    fit's upper end 7.  Tolerance 1e-12: identical arithmetic, round-off only.
    """
    h_fi = np.array([1.4, 2.0, 3.5, 5.0, 7.0])
    got = sainsot_coefficients(theta_f, h_fi)
    for name, values in zip("LMPQ", got):
        for k, h in enumerate(h_fi):
            assert values[k] == pytest.approx(oracle.sainsot(name, theta_f, h), rel=1e-12)


def test_fillet_foundation_hand_evaluation():
    """Fillet-foundation compliance on the seed-004 Table 1 pair vs a hand evaluation.

    Source: Sainsot et al. (2004) formula E L / k_f = cos^2(beta) [L* (u_f/S_f)^2 +
    M* u_f/S_f + P* (1 + Q* tan^2 beta)] with S_f = 2 r_f theta_f and u_f = r_b / cos(beta)
    - r_f, the distance along the centre line from the root circle to where the load line
    crosses it (the crossing at r_b / cos beta is plain trigonometry of the line of action,
    ``pe_oracle.involute_contact``); h_fi = r_f / r_int with r_int = 17.5 mm (seed 004
    sec. 2.5.4).  r_f and theta_f come from the gear geometry (tested in
    test_contact_geometry).  Tolerance 1e-10: closed forms, round-off only.
    """
    pair = seed004_table1()
    s = np.linspace(pair.contact_start, pair.contact_end, 7)
    radii = pair.contact_radii(s)
    for g, r in zip((pair.pinion, pair.gear), radii):
        cs = ContactState.on_involute(g, r)
        got = fillet_foundation_compliance(g, cs)  # default h_fi from the bore radius
        h_fi = g.root_radius / (17.5 * MM)
        for k, rk in enumerate(r):
            beta, _, _, d = oracle.involute_contact(g.teeth, math.radians(20.0), g.base_radius, rk)
            want = oracle.fillet_foundation(g.root_half_angle, g.root_radius,
                                            d - g.root_radius, beta, h_fi)
            assert got[k] == pytest.approx(want, rel=1e-10)


def test_fillet_foundation_solid_disc_cap():
    """A zero bore is a solid disc: h_fi capped at 7, the upper end of Sainsot's fit range
    (Sainsot et al. 2004, fits for 1.4 <= h_fi <= 7).  Tolerance: round-off."""
    g = CylindricalPair.from_teeth((19, 31), 3.2 * MM, 38.1 * MM).pinion
    assert g.bore_radius == 0.0
    r = np.array([g.pitch_radius])
    cs = ContactState.on_involute(g, r)
    beta, _, _, d = oracle.involute_contact(g.teeth, math.radians(20.0), g.base_radius, r[0])
    want = oracle.fillet_foundation(g.root_half_angle, g.root_radius, d - g.root_radius, beta, 7.0)
    assert fillet_foundation_compliance(g, cs)[0] == pytest.approx(want, rel=1e-10)


# --- assembly: series within a pair, parallel across slices and pairs --------------------

def _pair_stiffness_from_terms(pair, s, material):
    """k of one tooth pair at roll s from T1: E b / (1/k_h + sum over both teeth of
    bending + shear + axial + foundation), with the oracle's Hertz term and the contact
    radii from s and T1T2 = sqrt(a^2 - (r_b1 + r_b2)^2)."""
    rb1, rb2 = pair.pinion.base_radius, pair.gear.base_radius
    t1t2 = math.sqrt(pair.operating_center_distance ** 2 - (rb1 + rb2) ** 2)
    total = oracle.hertz(material.poisson_ratio)
    for g, r in ((pair.pinion, np.hypot(rb1, s)), (pair.gear, np.hypot(rb2, t1t2 - s))):
        cs = ContactState.on_involute(g, r)
        bnd, shr, axl = structural_compliance(ToothSection(g), cs, material.poisson_ratio)
        total = total + bnd + shr + axl + fillet_foundation_compliance(g, cs)
    return material.youngs_modulus * pair.face_width / total


@pytest.mark.parametrize("slices", [1, 4])
def test_mesh_stiffness_is_series_within_pairs_and_parallel_across(slices):
    """Mesh stiffness = sum over the pairs in contact of E b / (sum of the compliances).

    Source: seed 004 eq. 8 (1/k_t = 1/k_h + sum over pinion and gear of 1/k_a + 1/k_b +
    1/k_s + 1/k_f), seed 001 eq. 1/k_slice and "summing them along the face width"; pair n
    in contact at s_n = s_A + r_b1 theta - n p_bt (seed 000 slicing).  The pair compliances
    are evaluated here at the exact rolls; gearcore interpolates them linearly in a
    401-point table over the path of contact, whose error is bounded by 1/8 of the table's
    largest second difference: the tolerance is that bound relative to the compliance
    (1e-5 here), doubled.
    """
    pair = seed004_table1()
    ms = mesh_stiffness(pair, STEEL, slices=slices, points_per_mesh=40, mesh_periods=2)
    sa, se, pb = pair.contact_start, pair.contact_end, pair.transverse_base_pitch
    grid = np.linspace(sa, se, 401)
    comp = 1.0 / _pair_stiffness_from_terms(pair, grid, STEEL)
    rtol = 2.0 * np.max(np.abs(np.diff(comp, 2))) / 8.0 / comp.min() + 1e-12
    assert rtol < 1e-4
    travel = pair.pinion.base_radius * ms.pinion_angle
    counts = set()
    for row, tr in enumerate(travel):
        n = np.arange(math.floor(tr / pb) - 3, math.floor(tr / pb) + 2)
        s = sa + tr - n * pb
        on = (s >= sa) & (s <= se)
        k_pairs = _pair_stiffness_from_terms(pair, s[on], STEEL)
        counts.add(int(on.sum()))
        assert ms.stiffness[row] == pytest.approx(k_pairs.sum(), rel=rtol)
        tracked = {int(p): k for p, k in zip(ms.pair_index[row], ms.pair_stiffness[row]) if k > 0}
        assert sorted(tracked) == sorted(int(v) for v in n[on])
        for p, k in zip(n[on], k_pairs):
            assert tracked[int(p)] == pytest.approx(k, rel=rtol)
    assert counts == {1, 2}  # both single- and double-contact zones were checked
