"""Regenerate the golden TVMS curves in tests/regression/golden/.

    cd /work/main && python tests/regression/make_golden.py

This script is the only way the golden files are made; tests/regression/test_golden_tvms.py
compares the library's curves against them to 1e-9 relative.

When to regenerate
------------------
Only after an *intended* change of the stiffness model (a physics fix, a new formula, a
changed default such as the slice count or the fillet coefficients) has been reviewed and
its effect on the curves understood and accepted.  Regenerate, look at the diff of the CSV
files (``git diff --stat`` and a plot of old vs new), and say in the commit message which
change moved the curves and by how much.  Never regenerate just to make a failing
regression test pass: a failure with no intended model change is a bug to find.

The four pinned cases (parameters as in examples/*.toml, written out here so that edits of
the examples do not move the goldens), each over one revolution of the faulty gear at 20
samples per mesh period:

* seed004_table1_healthy: seed 004 Table 1 spur 19/31, m 3.2 mm, b 38.1 mm, bores 17.5 mm.
* seed004_stage2_chipped: seed 004 stage 2 spur 36/90, m 1.5 mm, b 15 mm, bores 10/15 mm,
  pinion tooth 0 chipped over a third of the whole depth (seed 004 sec. 3.3.1).
* seed000_spall_A22: seed 000 helical 25/31, m_n 3 mm, alpha_t 20 deg, beta 22.5 deg,
  b 30 mm, bores 15 mm, E 210 GPa; spall A = 22 mm along the face, B = 2 mm along the
  profile, centred on the pitch line, pinion tooth 0; 100 slices.
* seed001_crack_q1.5: seed 001 straight bevel 18/36, m_e 4.25 mm, b 27.66 mm, bores
  12/25 mm; pinion tooth 0 root crack q = 1.5 mm at 45 deg; 100 slices.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from gearcore.geometry import BevelPair, CylindricalPair
from gearcore.stiffness.material import Material
from gearcore.stiffness import Chipping, RootCrack, Spall, mesh_stiffness

MM = 1e-3
POINTS_PER_MESH = 20
GOLDEN_DIR = Path(__file__).resolve().parent / "golden"
COLUMNS = ("pinion_angle_rad", "mesh_stiffness_N_per_m", "healthy_mesh_stiffness_N_per_m")


def _seed004_table1_healthy():
    pair = CylindricalPair.from_teeth((19, 31), 3.2 * MM, 38.1 * MM,
                                      bore_radius=(17.5 * MM, 17.5 * MM))
    return mesh_stiffness(pair, Material(206.8e9, 0.3), points_per_mesh=POINTS_PER_MESH)


def _seed004_stage2_chipped():
    pair = CylindricalPair.from_teeth((36, 90), 1.5 * MM, 15.0 * MM,
                                      bore_radius=(10.0 * MM, 15.0 * MM))
    g = pair.pinion
    chip = Chipping("pinion", 0, 0.3333 * (g.tip_radius - g.root_radius))
    return mesh_stiffness(pair, Material(206.8e9, 0.3), [chip], points_per_mesh=POINTS_PER_MESH)


def _seed000_spall_a22():
    beta = math.radians(22.5)
    alpha_n = math.atan(math.tan(math.radians(20.0)) * math.cos(beta))
    pair = CylindricalPair.from_teeth((25, 31), 3.0 * MM, 30.0 * MM, alpha_n, beta,
                                      bore_radius=(15.0 * MM, 15.0 * MM))
    spall = Spall("pinion", 0, profile_extent=2.0 * MM, face_extent=22.0 * MM,
                  profile_center=0.0)
    return mesh_stiffness(pair, Material(210e9, 0.3), [spall], slices=100,
                          points_per_mesh=POINTS_PER_MESH)


def _seed001_crack_q15():
    bev = BevelPair((18, 36), 4.25 * MM, 27.66 * MM, bore_radius=(12.0 * MM, 25.0 * MM))
    crack = RootCrack("pinion", 0, 1.5 * MM, math.radians(45.0))
    return mesh_stiffness(bev, Material(206.8e9, 0.3), [crack], slices=100,
                          points_per_mesh=POINTS_PER_MESH)


#: name -> function computing the curve (a gearcore MeshStiffness)
CASES = {
    "seed004_table1_healthy": _seed004_table1_healthy,
    "seed004_stage2_chipped": _seed004_stage2_chipped,
    "seed000_spall_A22": _seed000_spall_a22,
    "seed001_crack_q1.5": _seed001_crack_q15,
}


def golden_path(name: str) -> Path:
    return GOLDEN_DIR / f"{name}.csv"


def curve_columns(ms) -> np.ndarray:
    """The columns stored in a golden file, shape (samples, 3)."""
    return np.column_stack([ms.pinion_angle, ms.stiffness, ms.healthy_stiffness])


def read_golden(name: str) -> np.ndarray:
    return np.loadtxt(golden_path(name), delimiter=",", comments="#", skiprows=0, ndmin=2)


def write_golden(name: str) -> Path:
    ms = CASES[name]()
    path = golden_path(name)
    header = (f"golden TVMS '{name}' written by tests/regression/make_golden.py; "
              f"{POINTS_PER_MESH} points per mesh, {ms.mesh_periods} mesh periods\n"
              + ",".join(COLUMNS))
    np.savetxt(path, curve_columns(ms), delimiter=",", fmt="%.17e", header=header, comments="# ")
    return path


def main() -> None:
    GOLDEN_DIR.mkdir(parents=True, exist_ok=True)
    for name in CASES:
        path = write_golden(name)
        print(f"wrote {path}")


if __name__ == "__main__":
    main()
