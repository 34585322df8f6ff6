"""The finite-element mesh stiffness: convergence, independence of its numerical choices,
seed 004's reported trends (secs. 2.4-2.5), faults as geometry, caching and refusals.

The pair is seed 004's Table 1 pair (19/31 teeth, m 3.2 mm, b 38.1 mm, bores 17.5 mm, steel),
on which the seed compares R-FEM, C-FEM and the analytical method at 100 N.m (sec. 2.4).
One mesh period is enough for a healthy pair (its curve is periodic); 16 points a period.
"""

import math

import numpy as np
import pytest

from gearcore.base.errors import ParameterError
from gearcore.geometry import BevelPair, CylindricalPair
from gearcore.stiffness.material import Material
from gearcore.stiffness import Chipping, RootCrack, Spall, ToothBreakage, mesh_stiffness
from gearcore.stiffness.fem import FemOptions, FemStiffnessModel

MM = 1e-3
STEEL = Material(206.8e9, 0.3)
PPM = 16


def table1(bore=(17.5 * MM, 17.5 * MM), **kw):
    return CylindricalPair.from_teeth((19, 31), 3.2 * MM, 38.1 * MM, bore_radius=bore, **kw)


@pytest.fixture(scope="module")
def cache(tmp_path_factory):
    return tmp_path_factory.mktemp("fem-cache")


def fem(pair, faults=(), cache_dir=None, periods=1, ppm=PPM, **opts):
    opts.setdefault("torque", 100.0)
    model = FemStiffnessModel(pair, STEEL, faults, FemOptions(**opts), cache_dir=cache_dir)
    return model.compute(ppm, periods)


def single_contact_min(res):
    return float(res.stiffness.min())


def test_halving_the_element_size_changes_mean_and_single_contact_minimum_below_1_percent(cache):
    coarse = fem(table1(), cache_dir=cache)
    h = 3.2 * MM / 30
    fine = fem(table1(), cache_dir=cache, element_size=h / 2)
    # issue target 1 %; measured 0.05-0.08 % on seed 004's stage 2 (docs/validation.md)
    assert fine.mean == pytest.approx(coarse.mean, rel=0.01)
    assert single_contact_min(fine) == pytest.approx(single_contact_min(coarse), rel=0.01)


def test_the_patch_width_does_not_change_the_stiffness(cache):
    """The Hertz term carries the bodies' patch width a_ref to the physical contact width: a
    wrong constant in it would make the result depend on a_ref (2 % for a factor of 2)."""
    h = 3.2 * MM / 30
    a = fem(table1(), cache_dir=cache, patch_half_width=3 * h)
    b = fem(table1(), cache_dir=cache, patch_half_width=5 * h)
    # measured 0.13 % on seed 004's stage 2 for the same pair of widths; 0.5 % margin
    assert b.mean == pytest.approx(a.mean, rel=0.005)
    assert single_contact_min(b) == pytest.approx(single_contact_min(a), rel=0.005)


def test_cfem_is_stiffer_than_rfem_and_close_to_the_analytical_method(cache):
    """Seed 004 sec. 2.4 / Fig. 13: C-FEM above R-FEM (the body's torsion between rim and hub
    is left out) and, in the seed's words, in 'good correlation with the analytical method'."""
    r = fem(table1(), cache_dir=cache, load="rfem")
    c = fem(table1(), cache_dir=cache, load="cfem")
    pe = mesh_stiffness(table1(), STEEL, points_per_mesh=PPM, mesh_periods=1)
    assert c.mean > r.mean and single_contact_min(c) > single_contact_min(r)
    # the seed reports up to 11.23 % between its methods (3-D, its own bodies); here the
    # single-contact minimum of C-FEM and the analytical method agree within 15 %
    assert single_contact_min(c) == pytest.approx(pe.minimum, rel=0.15)


def test_a_larger_gear_bore_stiffens_rfem_but_not_cfem(cache):
    """Seed 004 sec. 2.5.4 / Fig. 20: R-FEM's stiffness rises with the gear's bore radius
    (pinion bore held at 17.5 mm); C-FEM ignores the hub."""
    small = table1((17.5 * MM, 17.5 * MM))
    large = table1((17.5 * MM, 30.0 * MM))
    r1, r2 = fem(small, cache_dir=cache), fem(large, cache_dir=cache)
    assert r2.mean > r1.mean * 1.01
    c1, c2 = fem(small, cache_dir=cache, load="cfem"), fem(large, cache_dir=cache, load="cfem")
    assert c2.mean == pytest.approx(c1.mean, rel=1e-9)


def test_stiffness_rises_with_torque_and_more_in_single_contact(cache):
    """Seed 004 sec. 2.5.1 / Fig. 14 (6-100 N.m): 'higher torque levels yield marginally
    elevated stiffness magnitudes' in single contact, double contact nearly unchanged.  Here
    it comes from the contact's log law (the Hertz width grows with the load)."""
    lo = fem(table1(), cache_dir=cache, torque=6.0)
    hi = fem(table1(), cache_dir=cache, torque=100.0)
    rise_single = single_contact_min(hi) / single_contact_min(lo) - 1
    rise_double = hi.stiffness.max() / lo.stiffness.max() - 1
    # the log law's rise for a 16.7-fold load: 4 F'/(pi E') ln(4.1) against the pair's
    # compliance, about 7 % of it; measured 10.3 % single, 6.6 % double
    assert 0.0 < rise_double < rise_single < 0.15


def test_a_root_crack_is_a_cut_no_element_bridges():
    from gearcore.stiffness.fem.outline import GearOutline

    pair = table1()
    o = GearOutline(pair.pinion, "pinion", 17.5 * MM, 0.2 * MM, 0.3 * MM, 3 * MM, crack=(1.5 * MM, math.pi / 2))
    p, t = o.triangulate()
    c = o.crack_cut
    s0, d = np.array(c.start), np.array(c.direction)
    rel = p - s0
    on = (np.abs(rel[:, 0] * d[1] - rel[:, 1] * d[0]) < 1e-9) & (rel @ d > -1e-12) \
        & (rel @ d < c.length - 1e-9)
    crack_nodes = np.nonzero(on)[0]
    # every crack node but the tip exists twice (the two faces of the cut) ...
    coords = {tuple(np.round(x, 12)) for x in p[crack_nodes]}
    assert len(crack_nodes) == 2 * len(coords) and len(coords) >= 4
    # ... and no triangle holds nodes of both faces
    side = {}
    for k in crack_nodes:
        side[k] = tuple(np.round(p[k], 12))
    for tri in t:
        nodes = [k for k in tri if k in side]
        assert len({side[k] for k in nodes}) == len(nodes)  # never the same point twice
    faces = [set(), set()]
    for tri in t:
        cen = p[tri].mean(axis=0) - s0
        s = int(cen[0] * d[1] - cen[1] * d[0] > 0)
        faces[s].update(k for k in tri if k in side)
    assert not (faces[0] & faces[1])


def test_faults_lower_the_stiffness_in_the_order_of_their_severity(cache):
    pair = table1()
    kw = {"cache_dir": cache, "periods": 3, "element_size": 3.2 * MM / 20}  # ordering only
    healthy = fem(pair, **kw)
    crack1 = fem(pair, [RootCrack("pinion", 0, 1 * MM)], **kw)
    crack2 = fem(pair, [RootCrack("pinion", 0, 2 * MM)], **kw)
    chip = fem(pair, [Chipping("pinion", 0, (pair.pinion.tip_radius - pair.pinion.root_radius) / 3)],
               **kw)
    broken = fem(pair, [ToothBreakage("pinion", 0)], **kw)
    m = [single_contact_min(x) for x in (healthy, crack1, crack2, broken)]
    assert m[0] > m[1] > m[2] > m[3] == 0.0  # a broken tooth alone in contact carries nothing
    assert chip.stiffness.min() == 0.0 or chip.mean < healthy.mean
    assert healthy.mean > chip.mean > broken.mean
    # the healthy reference of a faulty run is the healthy curve
    np.testing.assert_allclose(crack1.healthy_stiffness, healthy.stiffness, rtol=1e-12)
    # away from the faulty tooth (the third mesh period, teeth 2 and 3 in mesh) the curve is healthy
    far = slice(2 * PPM + PPM // 2, 3 * PPM)
    np.testing.assert_allclose(crack2.stiffness[far], healthy.stiffness[far], rtol=1e-9)


def test_a_partial_face_chip_costs_its_share_of_the_face(cache):
    pair = table1()
    h = (pair.pinion.tip_radius - pair.pinion.root_radius) / 3
    b = pair.face_width
    full = fem(pair, [Chipping("pinion", 0, h)], cache_dir=cache, periods=2)
    half = fem(pair, [Chipping("pinion", 0, h, face_end=b / 2)], cache_dir=cache, periods=2)
    healthy = fem(pair, cache_dir=cache, periods=2)
    lost_full = healthy.stiffness - full.stiffness
    lost_half = healthy.stiffness - half.stiffness
    assert lost_half.max() > 0
    # the slices act in parallel: half the face chipped loses between a third and two thirds
    # of what the whole face loses, at every position where the chip matters
    hit = lost_full > 0.02 * healthy.stiffness
    ratio = lost_half[hit] / lost_full[hit]
    assert np.all((ratio > 0.3) & (ratio < 0.7))


def test_a_spall_removes_contact_only_over_its_extent(cache):
    pair = table1()
    spall = Spall("pinion", 0, profile_extent=1.0 * MM, face_extent=10 * MM)
    res = fem(pair, [spall], cache_dir=cache, periods=2)
    healthy = fem(pair, cache_dir=cache, periods=2)
    lost = healthy.stiffness - res.stiffness
    assert lost.max() > 0.0 and np.count_nonzero(lost > 1e-9 * healthy.mean) < PPM


def test_tables_are_cached_by_their_inputs(tmp_path, monkeypatch):
    import gearcore.stiffness.fem.body as body

    first = fem(table1(), cache_dir=tmp_path)
    assert len(list(tmp_path.glob("*.npz"))) == 2  # one table per healthy gear body

    def no_mesh(*a, **k):
        raise AssertionError("a cached table was recomputed")

    monkeypatch.setattr(body.GearBody, "__init__", no_mesh)
    again = fem(table1(), cache_dir=tmp_path)
    np.testing.assert_array_equal(first.stiffness, again.stiffness)
    # the torque enters only the contact solution: the same tables serve every torque
    fem(table1(), cache_dir=tmp_path, torque=20.0)


@pytest.mark.parametrize("faults, opts, name, words", [
    ([RootCrack("pinion", 0, 1 * MM, depth_profile="parabolic")], {}, "fault[0].depth_profile",
     "uniform depth only"),
    ([RootCrack("pinion", 0, 1 * MM), ToothBreakage("pinion", 3)], {}, "fault",
     "at most one per gear"),
    ([], {"element_size": 0.5 * MM}, "element_size", "resolve the tooth flank"),
    ([], {"element_size": 0.1 * MM, "fillet_size": 0.45 * MM}, "fillet_size", "root fillet"),
    ([], {"patch_half_width": 0.05 * MM, "element_size": 0.1 * MM}, "patch_half_width", "resolve"),
])
def test_what_the_finite_elements_cannot_represent_is_refused_in_one_line(faults, opts, name, words):
    with pytest.raises(ParameterError) as err:
        FemStiffnessModel(table1(), STEEL, faults, FemOptions(**opts), cache_dir=False)
    assert err.value.name == name and words in str(err.value) and "\n" not in str(err.value)


def test_a_bevel_pair_by_its_virtual_spur_slices(cache):
    """Seed 001's pair (18/36, m 4.25 mm, b 27.66 mm): the slices are the mean section's
    virtual spur pair scaled by R_i / R_m, referred to the mean section as the potential-energy
    model refers them ((R_i / R_m)^2).  Single contact within 10 % of the analytical method and
    double contact below it, as for the spur pairs (docs/validation.md); a broken tooth alone
    in contact carries nothing; a crack, whose size does not scale with the slices, is refused."""
    bevel = BevelPair((18, 36), 4.25 * MM, 27.66 * MM, bore_radius=(12.0 * MM, 25.0 * MM))
    model = FemStiffnessModel(bevel, STEEL, options=FemOptions(torque=50.0), slices=10,
                              cache_dir=cache)
    fe = model.compute(PPM, 1)
    pe = mesh_stiffness(bevel, STEEL, points_per_mesh=PPM, mesh_periods=1)
    assert fe.minimum == pytest.approx(pe.minimum, rel=0.10)
    assert fe.maximum < pe.maximum
    broken = FemStiffnessModel(bevel, STEEL, [ToothBreakage("pinion", 0)],
                               FemOptions(torque=50.0), slices=10, cache_dir=cache).compute(PPM, 2)
    assert broken.stiffness.min() == 0.0 and broken.mean < fe.mean
    with pytest.raises(ParameterError, match="breakage and spalls on a bevel pair"):
        FemStiffnessModel(bevel, STEEL, [RootCrack("pinion", 0, 1 * MM)], cache_dir=False)


def test_missing_bores_are_refused():
    with pytest.raises(ParameterError, match="hub bore"):
        FemStiffnessModel(table1((0.0, 17.5 * MM)), STEEL, cache_dir=False).table(0)


def test_a_mesh_larger_than_the_memory_is_refused_before_meshing():
    model = FemStiffnessModel(table1(), STEEL, options=FemOptions(element_size=0.002 * MM),
                              cache_dir=False)
    with pytest.raises(ParameterError, match="GB for the finite-element factorisation"):
        model.check_memory(available=4e9)
