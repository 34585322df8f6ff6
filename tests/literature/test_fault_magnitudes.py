"""Fault magnitudes: crack, spall, chip and breakage against closed forms and the seeds'
quantitative statements.

The seed texts (``/work/shared/seeds/000``-``004``) give their TVMS results as figures only
(seed 001 sec. 3.1, seed 000 Table 2, seed 002 Fig. 3-4, seed 004 Figs. 6, 29, 32); no
stiffness value in N/m or per cent is printed.  The magnitudes checked here are therefore
those the seeds state in words or in equations:

* seed 000 eq. for the spalled slice, K_s = 1 / (1/K_b + 1/K_hb) with K_hb ~ l_0 - l_b: a
  closed form of the pair stiffness for a spall covering part of a slice;
* seed 001 eq. "dA_x = (h_c + h_x) dl": the cracked cantilever in closed form, and seed 001
  sec. 3.1, "complete tooth breakage (simulated by a very deep crack)";
* seed 004 sec. 3.3.2, broken tooth: "only one tooth is engaged, effectively halving" the
  double-contact stiffness;
* seed 004 sec. 3.3.1, chip of "one-third of the tooth".
"""

import math

import numpy as np
import pytest

from gearcore.geometry import CylindricalPair
from gearcore.stiffness.material import Material
from gearcore.stiffness import Chipping, RootCrack, Spall, ToothBreakage, mesh_stiffness
from gearcore.stiffness.energy import ToothSection, structural_compliance

from . import pe_oracle as oracle
from .test_stiffness_terms import LENGTH, H, contact_at, uniform_section

MM = 1e-3
NU = 0.3
STEEL = Material(206.8e9, NU)  # seed 004 Table 1 / Table 3
PPM = 50


def seed004_table1():
    """Seed 004 Table 1: 19/31, m 3.2 mm, b 38.1 mm; bores 17.5 mm (sec. 2.5.4)."""
    return CylindricalPair.from_teeth((19, 31), 3.2 * MM, 38.1 * MM,
                                      bore_radius=(17.5 * MM, 17.5 * MM))


def seed004_stage2():
    """Seed 004 Table 2, second stage: 36/90, m 1.5 mm, b 15 mm, bores 10/15 mm."""
    return CylindricalPair.from_teeth((36, 90), 1.5 * MM, 15.0 * MM,
                                      bore_radius=(10.0 * MM, 15.0 * MM))


def _pair0(pair, faults, slices=None):
    """Pinion roll from T1, healthy and faulty stiffness of pair 0 where it is in contact."""
    healthy = mesh_stiffness(pair, STEEL, slices=slices, points_per_mesh=PPM)
    faulty = mesh_stiffness(pair, STEEL, faults, slices=slices, points_per_mesh=PPM)
    rows, cols = np.nonzero(healthy.pair_index == 0)
    k_h = healthy.pair_stiffness[rows, cols]
    on = k_h > 0.0
    roll = pair.contact_start + pair.pinion.base_radius * healthy.pinion_angle[rows][on]
    return roll, k_h[on], faulty.pair_stiffness[rows, cols][on]


# --- root crack --------------------------------------------------------------------------

@pytest.mark.parametrize("hq_frac,uq_frac", [(0.5, 0.3), (-0.4, 0.2), (0.9, 0.0)])
def test_cracked_cantilever_closed_form(hq_frac, uq_frac):
    """Crack limiting-line cut on a uniform cantilever vs its piecewise closed form.

    Source: seed 001 "dA_x = (h_c + h_x) dl, dI_x = (h_c + h_x)^3 dl / 12" for the sections
    above the crack tip (Chen & Shao 2011 limiting line), axial, Hertz and foundation
    "assumed unaffected" (seed 001 sec. 2); ``pe_oracle.cracked_uniform_cantilever``.
    Tip half-thickness h_q of both signs (a crack past the centre line, h_q < 0, leaves
    h + h_q < h).  The crack-tip height is put on a grid node with a node 1e-12 m below it
    so that the step of the section falls between two nodes; tolerance as in the healthy
    cantilever (the u^2 moment's trapezoid error du^2 / (2 u_c^2) = 3e-8, times 20).
    """
    base = uniform_section(H, LENGTH)
    uq = uq_frac * LENGTH
    u = np.union1d(base.u, [uq - 1e-12, uq]) if uq > 0 else base.u
    sec = uniform_section(H, LENGTH, n=u.size)
    sec.u, sec.y, sec.h = u, sec.y_root + u, np.full(u.size, H)
    hq = hq_frac * H
    rtol = 20.0 * (LENGTH / 6000) ** 2 / (2 * LENGTH ** 2) + 1e-12
    for beta in (-0.3, 0.25, 0.5):
        got = structural_compliance(sec, contact_at(sec, LENGTH, H, beta), NU,
                                    crack_tip=(np.array([hq]), np.array([uq])))
        want = oracle.cracked_uniform_cantilever(H, hq, uq, LENGTH, H, beta, NU)
        for g, w in zip(got, want):
            assert float(g[0]) == pytest.approx(w, rel=rtol)
        healthy = oracle.uniform_cantilever(2 * H, LENGTH, H, beta, NU)
        assert want[0] > healthy[0] and want[1] > healthy[1]  # the crack softens the tooth


def test_crack_tip_position():
    """Crack tip from the 30-deg tangent point: h_q = x_0 - q sin(gamma), u_q = y_0 -
    q cos(gamma) - y_root (seed 001 sec. 2: straight crack of length q at angle gamma).

    gamma = 60 deg so that sin and cos differ; x_0, y_0 from the geometry (ISO 6336-3
    critical section point).  Tolerance 1e-12: plain trigonometry, round-off only.
    """
    g = seed004_table1().pinion
    sec = ToothSection(g)
    x0, y0 = g.critical_section_point()
    q = np.array([0.5, 1.0, 2.0]) * MM
    gamma = math.radians(60.0)
    hq, uq = sec.crack_tip(q, gamma)
    np.testing.assert_allclose(hq, x0 - q * math.sin(gamma), rtol=1e-12)
    np.testing.assert_allclose(uq, y0 - q * math.cos(gamma) - g.root_radius
                               * math.cos(g.root_half_angle), rtol=1e-12, atol=1e-15)


def test_very_deep_crack_approaches_breakage():
    """Seed 001 sec. 3.1 simulates "complete tooth breakage" by "a very deep crack": the
    cracked curve must converge to the broken-tooth curve as the crack deepens.

    Pair: seed 004 stage 2 (36/90, m 1.5 mm), crack perpendicular to the centre line at 50,
    90 and 97 % of the deepest crack gearcore accepts (98 % of the root thickness).  Source
    of the limit: seed 001's statement; our values: the largest gap to the broken curve is
    55 %, 33 % and 0.42 % of the healthy mean.  Checked: the gap shrinks monotonically and
    at 97 % the faulty pair keeps under 1 % of its healthy stiffness (the 3 % ligament is
    thinner than the tooth by 30^3 in bending), and the curve is within 1 % of the mean
    from the broken-tooth curve.
    """
    pair = seed004_stage2()
    x0 = pair.pinion.critical_section_point()[0]
    healthy = mesh_stiffness(pair, STEEL, points_per_mesh=PPM)
    broken = mesh_stiffness(pair, STEEL, [ToothBreakage("pinion", 0)], points_per_mesh=PPM)
    gaps = []
    for frac in (0.5, 0.9, 0.97):
        crack = RootCrack("pinion", 0, frac * 2.0 * x0 * 0.98, math.pi / 2)
        ms = mesh_stiffness(pair, STEEL, [crack], points_per_mesh=PPM)
        gaps.append(np.max(np.abs(ms.stiffness - broken.stiffness)) / healthy.mean)
    assert gaps[0] > gaps[1] > gaps[2]
    assert gaps[2] < 0.01
    _, k_h, k_c = _pair0(pair, [crack])
    assert np.max(k_c / k_h) < 0.01


# --- spall -------------------------------------------------------------------------------

def test_spall_partly_covering_slices_follows_seed000_hertz_law():
    """Pair stiffness with a spall covering 1/2, 1, 1/2 of three of ten slices.

    Source: seed 000, "Incorporating the Spalling Defect": in a spalled slice the Hertz
    stiffness falls with the remaining contact length, K_hb = pi E l_gb / (4 (1 - nu^2)),
    l_gb = l_0 - l_b, while bending, shear, axial and foundation stay (K_s = 1/(1/K_b +
    1/K_hb)).  Spur pair (seed 004 Table 1, b = 38.1 mm, 10 slices of 3.81 mm), spall
    A = 7.62 mm along the face centred at 17.145 mm (slices 3 and 5 half covered, slice 4
    wholly), B = 2 mm (seed 000) along the profile centred on the pitch point.  With the
    healthy pair compliance E b / k = H + C (H = 4 (1 - nu^2)/pi, C the rest) a half-covered
    slice has E w / k = 2 H + C, so k_spall / k_healthy = [7 + 2 (H + C)/(2 H + C)] / 10
    while the contact is on the spall and 1 elsewhere.  Tolerance 1e-9: exact algebra on
    the same tables, round-off only.
    """
    pair = seed004_table1()
    spall = Spall("pinion", 0, 2.0 * MM, 7.62 * MM, face_center=17.145 * MM)
    roll, k_h, k_f = _pair0(pair, [spall], slices=10)
    rb = pair.pinion.base_radius
    arc_pitch = (rb * math.tan(pair.working_pressure_angle)) ** 2 / (2 * rb)
    lo = math.sqrt(2 * rb * (arc_pitch - 1.0 * MM))  # involute arc s^2/(2 r_b) from the base
    hi = math.sqrt(2 * rb * (arc_pitch + 1.0 * MM))
    inside = (roll > lo + 1e-12) & (roll < hi - 1e-12)
    outside = (roll < lo - 1e-12) | (roll > hi + 1e-12)
    assert np.count_nonzero(inside) > 5
    hz = oracle.hertz(NU)
    total = STEEL.youngs_modulus * pair.face_width / k_h[inside]  # H + C
    want = (7.0 + 2.0 * total / (total + hz)) / 10.0
    np.testing.assert_allclose(k_f[inside] / k_h[inside], want, rtol=1e-9)
    np.testing.assert_allclose(k_f[outside], k_h[outside], rtol=1e-12)
    # the half-covered slices keep more than half their stiffness: Hertz is only part of C
    assert np.all(want > 0.8)


# --- chipping ----------------------------------------------------------------------------

@pytest.mark.parametrize("face_end_frac", [None, 0.5])
def test_chip_of_one_third_removes_contact_above_the_chip_radius(face_end_frac):
    """Seed 004 sec. 3.3.1: a pinion tooth with "one-third of the tooth" chipped (height a
    third of the whole depth r_a - r_f, seed 004 stage 2 pair).

    gearcore's chip (faults.Chipping): contact above r_chip = r_a - height is lost on the
    chipped part of the face, below it the tooth is whole.  The pinion contact radius of
    pair 0 is sqrt(r_b^2 + s^2) at roll s from T1 (involute), so pair 0 keeps exactly
    1 - (chipped share of the face) of its healthy stiffness where that radius exceeds
    r_chip, and all of it below.  Chip over the whole face and over its first half (100
    slices, the edge at b/2 is a slice edge).  Tolerance 1e-9: slice sums, round-off.
    """
    pair = seed004_stage2()
    g = pair.pinion
    height = (g.tip_radius - g.root_radius) / 3.0
    b = pair.face_width
    if face_end_frac is None:
        chip, keep, slices = Chipping("pinion", 0, height), 0.0, None
    else:
        chip, keep, slices = Chipping("pinion", 0, height, 0.0, face_end_frac * b), 0.5, 100
    roll, k_h, k_f = _pair0(pair, [chip], slices=slices)
    radius = np.hypot(g.base_radius, roll)
    r_chip = g.tip_radius - height
    above, below = radius > r_chip * (1 + 1e-12), radius < r_chip * (1 - 1e-12)
    assert np.count_nonzero(above) > 3 and np.count_nonzero(below) > 3
    np.testing.assert_allclose(k_f[above], keep * k_h[above], rtol=1e-9, atol=1e-9 * k_h.max())
    np.testing.assert_allclose(k_f[below], k_h[below], rtol=1e-12)


# --- breakage ----------------------------------------------------------------------------

def test_broken_tooth_halves_the_double_contact_stiffness():
    """Seed 004 sec. 3.3.2: with a broken tooth, "during the double-tooth contact phase,
    only one tooth is engaged, effectively halving the load-bearing capacity".

    Seed 004 stage 2 pair (36/90), whole pinion tooth 0 broken.  Published value: 1/2 of
    the healthy double-contact stiffness.  Ours: k_other / (k_0 + k_other), the two pairs
    sitting p_bt apart on the path; it equals 1/2 only where they are equally stiff, and
    lies between k_min/(k_min + k_max) and k_max/(k_min + k_max) with k_min, k_max the
    extremes of one healthy pair over its path of contact (-19 % and +10 % of its mean
    here, so the ratio spans 0.42-0.58).  Checked: every double-contact sample of pair 0
    within that bound, and the mean over both double zones equal to 1/2: a sample at
    roll s in the first zone, ratio k_-1/(k_-1 + k_0), is matched one base pitch later by
    k_1/(k_0 + k_1) with pair 1 at the roll pair 0 had, and the two sum to 1; tolerance
    one unmatched sample out of the zone samples (1/78).
    """
    pair = seed004_stage2()
    healthy = mesh_stiffness(pair, STEEL, points_per_mesh=PPM)
    broken = mesh_stiffness(pair, STEEL, [ToothBreakage("pinion", 0)], points_per_mesh=PPM)
    single = healthy.pair_stiffness[healthy.pair_stiffness > 0.0]
    k_min, k_max = single.min(), single.max()
    rows, cols = np.nonzero(healthy.pair_index == 0)
    engaged = healthy.pair_stiffness[rows, cols] > 0.0
    double = np.count_nonzero(healthy.pair_stiffness[rows] > 0.0, axis=1) == 2
    sel = rows[engaged & double]
    assert sel.size > 10
    ratio = broken.stiffness[sel] / healthy.stiffness[sel]
    assert np.all(ratio >= k_min / (k_min + k_max) - 1e-12)
    assert np.all(ratio <= k_max / (k_min + k_max) + 1e-12)
    assert float(np.mean(ratio)) == pytest.approx(0.5, abs=1.0 / sel.size)
