"""Tabulated stiffness (seed 004 sec. 3.2: FEM table resampled and GWMA-smoothed)."""

import math

import numpy as np
import pytest

from gearcore.base.errors import ParameterError
from gearcore.geometry import CylindricalPair
from gearcore.stiffness.material import Material
from gearcore.stiffness import MeshStiffnessModel, TabulatedStiffness, gwma

MM = 1e-3
Z1 = 19  # seed 004 Table 1 pinion
MESH = 2.0 * math.pi / Z1  # mesh period in pinion angle


def _synthetic_mesh_table(n=40):
    """One mesh period: a smooth part plus a single/double-contact step (our synthetic)."""
    angle = np.arange(n) * MESH / n
    k = 3.0e8 + 1.0e8 * np.sin(2 * np.pi * np.arange(n) / n) + 2.0e8 * (np.arange(n) < 0.6 * n)
    return angle, k


def _write_csv(path, header, rows):
    with open(path, "w") as fh:
        fh.write(",".join(header) + "\n")
        for r in rows:
            fh.write(",".join(f"{v:.17e}" for v in r) + "\n")


def test_mesh_table_from_csv_is_tiled(tmp_path):
    angle, k = _synthetic_mesh_table()
    path = tmp_path / "fem_mesh.csv"
    _write_csv(path, ["pinion_angle_rad", "mesh_stiffness_N_per_m"], zip(angle, k))
    table = TabulatedStiffness.from_csv(path)
    assert table.resolved_span(Z1) == "mesh"  # covers one mesh period
    n = angle.size
    theta = np.arange(Z1 * n) * MESH / n  # one revolution at the table's own step
    out = table.resample(theta, Z1)
    # 1e-12: %.17e text round-trips the doubles; interpolation at the nodes is exact
    np.testing.assert_allclose(out, np.tile(k, Z1), rtol=1e-12)
    np.testing.assert_allclose(out[n:], out[:-n], rtol=1e-12)  # periodic, mesh period


def test_mesh_table_units_deg_and_N_per_um(tmp_path):
    angle, k = _synthetic_mesh_table()
    path = tmp_path / "fem_deg_um.csv"
    _write_csv(path, ["angle_deg", "stiffness_N_per_um"],
               zip(np.degrees(angle), k / 1e6))
    table = TabulatedStiffness.from_csv(path, span="mesh")
    np.testing.assert_allclose(table.angle, angle, rtol=1e-12, atol=1e-15)  # deg->rad round-off
    np.testing.assert_allclose(table.stiffness, k, rtol=1e-12)  # N/um -> N/m: x 1e6 round-off


def test_table_replaces_the_curve_in_the_model(tmp_path):
    angle, k = _synthetic_mesh_table()
    path = tmp_path / "fem.csv"
    _write_csv(path, ["pinion_angle_rad", "mesh_stiffness_N_per_m"], zip(angle, k))
    table = TabulatedStiffness.from_csv(path)
    pair = CylindricalPair.from_teeth((19, 31), 3.2 * MM, 38.1 * MM,
                                      bore_radius=(17.5 * MM, 17.5 * MM))  # seed 004 Table 1
    ms = MeshStiffnessModel(pair, Material(206.8e9, 0.3), [table]).compute(
        points_per_mesh=angle.size)
    np.testing.assert_allclose(ms.stiffness, np.tile(k, Z1), rtol=1e-12)  # exact nodes
    assert ms.has_faults  # the PE curve stays as the healthy reference
    assert np.all(ms.healthy_stiffness > 0.0)


def test_gwma_preserves_mean_of_periodic_signal():
    n = 400
    t = np.arange(n) / n
    x = 5.0 + np.sin(2 * np.pi * 3 * t) + 0.3 * np.sign(np.sin(2 * np.pi * 7 * t))
    for sigma in (0.5, 2.0, 7.5):
        y = gwma(x, sigma, periodic=True)
        # closed form: the wrapped Gaussian weights sum to 1, so the sum is kept; round-off
        assert y.mean() == pytest.approx(x.mean(), rel=1e-12)


def test_gwma_softens_square_wave_jump():
    n = 200
    x = np.where(np.arange(n) < n // 2, 2.0e8, 4.0e8)  # double/single contact step
    y = gwma(x, 3.0, periodic=True)
    assert np.max(np.abs(np.diff(y))) < 0.5 * np.max(np.abs(np.diff(x)))
    # a weighted mean with positive weights stays within the signal's range
    assert y.min() >= x.min() * (1 - 1e-12) and y.max() <= x.max() * (1 + 1e-12)
    # sigma = 0 leaves the signal as it is
    np.testing.assert_array_equal(gwma(x, 0.0), x)


def test_gwma_rejects_negative_sigma():
    with pytest.raises(ParameterError):
        gwma(np.ones(10), -1.0)


def test_revolution_table_at_its_own_nodes():
    n = 19 * 12
    angle = np.arange(n) * 2 * math.pi / n
    k = 4.0e8 + 1.0e8 * np.cos(3 * angle) + 5.0e7 * np.sin(19 * angle)
    table = TabulatedStiffness(angle, k, span="revolution")
    # linear interpolation at the nodes returns the node values: round-off only
    np.testing.assert_allclose(table.resample(angle, Z1), k, rtol=1e-12)
    # and the table is periodic over one revolution; 1e-9: the shifted angles lose
    # ~1e-15 rad to the mod 2 pi, which the curve's slope turns into < 1e-12 relative
    np.testing.assert_allclose(table.resample(angle + 2 * math.pi, Z1), k, rtol=1e-9)


def test_table_covering_neither_a_mesh_nor_a_revolution_is_refused():
    # The documented span is one mesh period or one revolution; 3 mesh periods is neither.
    n = 20
    angle = np.arange(3 * n) * MESH / n
    k = 3.0e8 + 1.0e8 * np.sin(2 * np.pi * np.arange(3 * n) / n)
    theta = np.arange(Z1 * n) * MESH / n
    with pytest.raises(ParameterError):  # at construction or at resampling
        TabulatedStiffness(angle, k).resample(theta, Z1)
