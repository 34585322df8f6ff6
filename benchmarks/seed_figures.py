"""Print every seed-signature figure of docs/validation.md, "What the seeds reported".

    python benchmarks/seed_figures.py

The runs and the signal processing are those of tests/literature/test_seed_dynamics.py
(imported from there, so the docs, the tests and this script read the same numbers):
each scenario over its description's duration with the engine's default sampling,
after its settling time.  Units are printed with every figure.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from tests.literature.test_seed_dynamics import (  # noqa: E402
    BEVEL_SIGNAL, F_M0, F_M2, F_MID, F_R0, FS, GMF1, GMF2, SPUR_SIGNAL, floor_ratio,
    impulse_intervals, line, run)


def seed000():
    print("seed 000 (helical_spall)")
    h = run("helical_spall", "healthy")["mesh.dte_m"]
    gaps = impulse_intervals(run("helical_spall", "spall_A22")["mesh.dte_m"] - h, FS, 0.2)
    print(f"  spall impulse interval: {np.mean(gaps):.3f} s")
    band = {}
    for s in ("spall_A6", "spall_A22"):
        x = run("helical_spall", s)["mesh.dte_m"]
        band[s] = math.sqrt(sum(line(x, FS, F_M0 + n * F_R0) ** 2 for n in range(-12, 13) if n))
    print(f"  sideband family (orders 1..12) A22 / A6: {band['spall_A22'] / band['spall_A6']:.2f}x")


def seed001():
    print("seed 001 (bevel_crack)")
    healthy = run("bevel_crack", "healthy")[BEVEL_SIGNAL]
    for scen in ("crack_q0.5", "crack_q1.5", "crack_q2.5"):
        res = run("bevel_crack", scen)[BEVEL_SIGNAL] - healthy
        gaps = impulse_intervals(res, FS, 0.15)
        print(f"  {scen}: impulse interval {np.mean(gaps):.3f} s, visibility "
              f"(max impulse / healthy std) {np.abs(res).max() / np.std(healthy):.2f}")


def seed002():
    print("seed 002/003 (helical_breakage)")
    for rpm in (3785, 5785):
        sets = (f"system.input_speed_rpm={rpm}",)
        h = run("helical_breakage", "healthy", 0.5, sets)["mesh.dte_m"]
        b = run("helical_breakage", "broken", 0.5, sets)["mesh.dte_m"]
        print(f"  impact interval at {rpm} rpm: {np.mean(impulse_intervals(b - h, FS, 0.6 * 60 / rpm)):.5f} s")
    h = run("helical_breakage", "healthy")["mesh.dte_acceleration_m_per_s2"]
    b = run("helical_breakage", "broken")["mesh.dte_acceleration_m_per_s2"]
    ph, pb = np.abs(h).max(), np.abs(b).max()
    print(f"  peak DTE acceleration: healthy {ph:.4g} m/s^2, broken {pb:.4g} m/s^2, ratio {pb / ph:.2f}x")
    print("  (seed 002 Fig. 14: 4124 mm/s^2 = 4.124 m/s^2 healthy, 6748 mm/s^2 = 6.748 m/s^2 broken, ratio 1.64x)")
    print(f"  mesh frequency {F_M2:.1f} Hz")


def seed004():
    print("seed 004 (two_stage_spur)")
    x = run("two_stage_spur", "healthy")[SPUR_SIGNAL]
    for name, f in (("GMF1", GMF1), ("GMF2", GMF2), ("2 GMF2", 2 * GMF2)):
        print(f"  {name} {f:.2f} Hz over the spectral floor: {floor_ratio(x, FS, f):.0f}x")
    sb = {}
    for scen in ("healthy", "chipped", "broken"):
        x = run("two_stage_spur", scen)[SPUR_SIGNAL]
        sb[scen] = line(x, FS, GMF2 - F_MID) + line(x, FS, GMF2 + F_MID)
    print(f"  sidebands GMF2 +/- {F_MID:.1f} Hz: chipped {sb['chipped'] / sb['healthy']:.1f}x healthy, "
          f"broken {sb['broken'] / sb['healthy']:.0f}x healthy")


if __name__ == "__main__":
    import warnings

    warnings.simplefilter("ignore")
    for f in (seed000, seed001, seed002, seed004):
        f()
        sys.stdout.flush()
