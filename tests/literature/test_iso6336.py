"""Potential-energy mesh stiffness against ISO 6336-1:2019 method B.

ISO's single stiffness c' and mesh stiffness c_gamma_alpha are empirical: the theoretical
value c'_th is multiplied by C_M = 0.8, a factor fitted to measurements, and published
comparisons of potential-energy (PE) and ISO values differ by 10-20 %.  So the PE curve
is asked to agree within +-15 % (spur) and +-20 % (helical, where the slicing model adds
its own approximations), not better.

ISO's values are for solid disc gears (C_R = 1).  The PE fillet-foundation term needs a
hub bore radius; the tests take r_int = r_f / 3 (h_fi = r_f / r_int = 3), a thick rim
that behaves like a solid disc, and say so in every pair.

Both stiffnesses are per unit face width and independent of the module in ISO; the PE
model's normalised compliances are size independent too, so module and face width of
the non-seed pairs (3 mm, 20 mm) do not change the ratios: they are our choice.
"""

import math

import numpy as np
import pytest

from gearcore.geometry import CylindricalPair
from gearcore.stiffness.material import Material
from gearcore.stiffness import mesh_stiffness

from . import iso6336 as iso

MM = 1e-3
ALPHA_20 = math.radians(20.0)
#: Seed 004 Table 1 / Table 3: E = 2.068e5 MPa, nu = 0.3.
STEEL = Material(206.8e9, 0.3)
#: h_fi = r_f / r_int = 3: thick-rimmed, solid-like hub (ISO C_R = 1 is a solid disc).
SOLID_LIKE_BORE_RATIO = 3.0

# (name, z1, z2, module m, face width b); seeds where given, otherwise our choice.
SPUR_PAIRS = [
    ("seed004-table1-19/31", 19, 31, 3.2 * MM, 38.1 * MM),   # seed 004 Table 1
    ("seed004-stage1-29/100", 29, 100, 1.5 * MM, 15.0 * MM),  # seed 004 Table 2
    ("seed004-stage2-36/90", 36, 90, 1.5 * MM, 15.0 * MM),    # seed 004 Table 2
    ("20/40", 20, 40, 3.0 * MM, 20.0 * MM),
    ("40/40", 40, 40, 3.0 * MM, 20.0 * MM),
    ("25/60", 25, 60, 3.0 * MM, 20.0 * MM),
]


def _spur_pair(z1, z2, m, b, bore_ratio=SOLID_LIKE_BORE_RATIO):
    plain = CylindricalPair.from_teeth((z1, z2), m, b)
    bores = (plain.pinion.root_radius / bore_ratio, plain.gear.root_radius / bore_ratio)
    return CylindricalPair.from_teeth((z1, z2), m, b, bore_radius=bores)


def _iso_spur(z1, z2, b, youngs_modulus):
    eps = iso.transverse_contact_ratio(z1, z2, 1.0, ALPHA_20)
    c_single = iso.single_stiffness(z1, z2, ALPHA_20, youngs_modulus=youngs_modulus)
    c_mesh = iso.mesh_stiffness_alpha(c_single, eps)
    return iso.per_width_to_N_per_m(c_single, b), iso.per_width_to_N_per_m(c_mesh, b)


def test_helper_closed_forms():
    # The helper itself: z -> infinity, x = 0 leaves q' = C1 (ISO 6336-1), so
    # c'_th = 1/0.04723; with C_M = 0.8, C_B = 0.975 (h_fP = 1.25 m_n), beta = 0.
    big = 1e12
    assert iso.single_stiffness(big, big, ALPHA_20) == pytest.approx(
        0.8 * 0.975 / 0.04723, rel=1e-9)  # only the 1/z terms (1e-12) differ
    # c_gamma_alpha = c' (0.75 eps + 0.25): eps = 1 gives c' itself.
    assert iso.mesh_stiffness_alpha(14.0, 1.0) == pytest.approx(14.0, rel=1e-15)  # exact arithmetic
    # 1 N/(mm.um) over 10 mm is 10 N/um = 1e7 N/m.
    assert iso.per_width_to_N_per_m(1.0, 10 * MM) == pytest.approx(1e7, rel=1e-12)  # round-off


@pytest.mark.parametrize("name,z1,z2,m,b", SPUR_PAIRS, ids=[p[0] for p in SPUR_PAIRS])
def test_spur_pe_against_iso(name, z1, z2, m, b):
    pair = _spur_pair(z1, z2, m, b)  # bores r_f/3: h_fi = 3, solid-like hub
    ms = mesh_stiffness(pair, STEEL, points_per_mesh=50)
    single, mesh = _iso_spur(z1, z2, b, STEEL.youngs_modulus)
    # +-15 %: ISO's C_M = 0.8 is itself an empirical theory-to-measurement factor and
    # published PE-vs-ISO comparisons differ by 10-20 %.
    assert ms.mean == pytest.approx(mesh, rel=0.15)
    # c' is ISO's maximum single-pair stiffness; same +-15 % for the same reason.
    assert float(ms.pair_stiffness.max()) == pytest.approx(single, rel=0.15)


@pytest.mark.parametrize("which", ["gear", "both"])
def test_pe_mean_rises_with_bore_radius(which):
    # Seed 004 sec. 2.5.4 (Table 1 pair): pinion bore fixed at 17.5 mm, gear bore varied;
    # "increasing the gear bore radius significantly elevates the stiffness magnitudes".
    # "both": both bores at the same ratio.  Range r_f/5 .. r_f/1.5: h_fi 5 .. 1.5,
    # inside the range of Sainsot's fit.
    plain = CylindricalPair.from_teeth((19, 31), 3.2 * MM, 38.1 * MM)
    rf1, rf2 = plain.pinion.root_radius, plain.gear.root_radius
    ratios = np.linspace(5.0, 1.5, 8)
    means = []
    for h in ratios:
        bores = (17.5 * MM if which == "gear" else rf1 / h, rf2 / h)
        pair = CylindricalPair.from_teeth((19, 31), 3.2 * MM, 38.1 * MM, bore_radius=bores)
        means.append(mesh_stiffness(pair, STEEL, points_per_mesh=50).mean)
    means = np.array(means)
    assert np.all(np.diff(means) > 0.0)  # strictly monotonic: larger bore -> stiffer
    change = means[-1] / means[0] - 1.0
    # "tens of percent": at least 10 % and less than doubling over the range.
    assert 0.10 <= change < 1.0


def test_helical_seed000_against_iso():
    # Seed 000 Table 1: 25/31, m_n = 3 mm, transverse pressure angle 20 deg, helix 22.5 deg,
    # E = 210 GPa, nu = 0.3; face width 30 mm as in examples/seed000_helical_spall.toml.
    beta = math.radians(22.5)
    alpha_n = math.atan(math.tan(ALPHA_20) * math.cos(beta))
    b = 30.0 * MM
    mat = Material(210e9, 0.3)
    plain = CylindricalPair.from_teeth((25, 31), 3.0 * MM, b, alpha_n, beta)
    bores = (plain.pinion.root_radius / 3.0, plain.gear.root_radius / 3.0)  # h_fi = 3, solid-like
    pair = CylindricalPair.from_teeth((25, 31), 3.0 * MM, b, alpha_n, beta, bore_radius=bores)
    ms = mesh_stiffness(pair, mat, points_per_mesh=50)
    eps = iso.transverse_contact_ratio(25, 31, 1.0, alpha_n, beta)
    c_single = iso.single_stiffness(25, 31, alpha_n, beta, youngs_modulus=mat.youngs_modulus)
    c_mesh = iso.per_width_to_N_per_m(iso.mesh_stiffness_alpha(c_single, eps), b)
    # +-20 %: the +-15 % of the spur case plus the helical approximations (ISO's virtual
    # z/cos^3(beta) and cos(beta) factor; the slices' independence in the PE model).
    assert ms.mean == pytest.approx(c_mesh, rel=0.20)
