"""The potential-energy refinement found by the finite elements: pairs in contact share each
body's torsion (``pe_foundation = "coupled"``).

* the torsion term against a finite-element annulus (no shared code: scikit-fem on a
  Triangle mesh, loaded by a tangential traction);
* the coupled load sharing against the hand solution for two pairs;
* the effect measured against R-FEM on seed 004's stage 2 (docs/validation.md): the
  double-contact maximum moves from 49 % above R-FEM to 20 % above it.
"""

import numpy as np
import pytest

from gearcore.geometry import CylindricalPair
from gearcore.stiffness.material import Material
from gearcore.stiffness import mesh_stiffness
from gearcore.stiffness.mesh import _share_body, body_torsion_compliance

MM = 1e-3
STEEL = Material(206.8e9, 0.3)


def test_body_torsion_is_the_finite_element_annulus():
    from gearcore.stiffness.fem.body import PlaneBody

    from .test_fem_closed_form import A_IN, B_OUT, annulus, rim_rotation

    pair = CylindricalPair.from_teeth((20, 30), 2 * MM, 10 * MM, bore_radius=(A_IN, A_IN))
    gear = pair.pinion
    p, t = annulus(0.5e-3)
    # the annulus of the closed form is bore to root circle: scale the test mesh onto it
    scale = gear.root_radius / B_OUT
    inner = A_IN * scale
    body = PlaneBody(p * scale, t, inner, STEEL.youngs_modulus, STEEL.poisson_ratio, "stress")
    phi = rim_rotation(body, gear.root_radius)    # rad per N.m of torque per m of thickness
    b = 10 * MM
    fe = gear.base_radius ** 2 * phi / b          # m per N along the line of action
    closed = body_torsion_compliance(
        CylindricalPair.from_teeth((20, 30), 2 * MM, b, bore_radius=(inner, inner)).pinion, STEEL, b)
    # the FE annulus is 0.04 % off its closed form (test_fem_closed_form); 0.2 % margin
    assert closed == pytest.approx(fe, rel=2e-3)


def test_two_pairs_sharing_a_body_by_hand():
    k1, k2, c = 3e8, 2e8, 1e-9
    # (1/k1) F1 + c F2 = u, c F1 + (1/k2) F2 = u  ->  F = u C^-1 1
    cmat = np.array([[1 / k1, c], [c, 1 / k2]])
    f = np.linalg.solve(cmat, np.ones(2))
    got = _share_body(np.array([[k1, k2, 0.0], [k1, 0.0, 0.0]]), c)
    np.testing.assert_allclose(got[0, :2], f, rtol=1e-12)
    assert got[0, 2] == 0.0
    assert got[1, 0] == pytest.approx(k1, rel=1e-12)  # a pair alone shares nothing


def test_coupled_foundations_bring_double_contact_toward_the_finite_elements():
    pair = CylindricalPair.from_teeth((36, 90), 1.5 * MM, 15 * MM, bore_radius=(10 * MM, 15 * MM))
    ind = mesh_stiffness(pair, STEEL, points_per_mesh=64, mesh_periods=1)
    cpl = mesh_stiffness(pair, STEEL, points_per_mesh=64, mesh_periods=1, foundation="coupled")
    rfem_double = 2.1508e8   # docs/validation.md, R-FEM at 11.379 N.m
    assert cpl.minimum == pytest.approx(ind.minimum, rel=1e-12)   # one pair: nothing shared
    assert ind.maximum / rfem_double - 1 > 0.45                    # independent: +49 %
    assert 0.15 < cpl.maximum / rfem_double - 1 < 0.25            # coupled: +20 %
