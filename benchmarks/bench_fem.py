"""Speed and memory of the finite-element mesh stiffness (targets: 60 s, 4 GB on 2 cores).

    python benchmarks/bench_fem.py

Each case runs in a fresh process with an empty cache (so the meshes are generated and the
bodies factorised), at the default (converged) mesh, on seed 004's stage-2 pair at its
operating torque; it prints the wall time, the peak resident memory and where the time went,
and then the same case again with the cache warm (what a dynamic run pays).
"""

from __future__ import annotations

import json
import subprocess
import sys
import tempfile

CASES = {
    "healthy, one mesh period": ("[]", 1),
    "root crack 1 mm on the pinion, a pinion revolution (36 mesh periods)":
        ('[RootCrack("pinion", 0, 1e-3)]', None),
    "broken gear tooth, a gear revolution (90 mesh periods)": ('[ToothBreakage("gear", 0)]', None),
}

CHILD = r"""
import json, resource, sys, time
from gearcore.geometry import CylindricalPair
from gearcore.stiffness.material import Material
from gearcore.stiffness import RootCrack, ToothBreakage
from gearcore.stiffness.fem import FemOptions, FemStiffnessModel
faults, periods, cache = eval(sys.argv[1]), json.loads(sys.argv[2]), sys.argv[3]
pair = CylindricalPair.from_teeth((36, 90), 1.5e-3, 15e-3, bore_radius=(10e-3, 15e-3))
t0 = time.perf_counter()
m = FemStiffnessModel(pair, Material(206.8e9, 0.3), faults, FemOptions(torque=11.379), cache_dir=cache)
r = m.compute(64, periods)
dt = time.perf_counter() - t0
print(json.dumps({"s": dt, "peak_MB": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
                  "tables_s": m.timings["tables_s"], "positions_s": m.timings["positions_s"],
                  "positions": m.timings["positions"], "mean": r.mean,
                  "bodies": {str(k): v for k, v in m.bodies_info.items()}}))
"""


def run(faults, periods, cache):
    out = subprocess.run([sys.executable, "-c", CHILD, faults, json.dumps(periods), cache],
                         capture_output=True, text=True, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> int:
    print(f"{'case':<72} {'cold s':>7} {'peak MB':>8} {'warm s':>7}")
    for name, (faults, periods) in CASES.items():
        with tempfile.TemporaryDirectory() as cache:
            cold = run(faults, periods, cache)
            warm = run(faults, periods, cache)
        print(f"{name:<72} {cold['s']:7.1f} {cold['peak_MB']:8.0f} {warm['s']:7.1f}")
        for body, info in cold["bodies"].items():
            print(f"    body {body[:60]:<60} {info['dofs']:>7} DOFs, factor {info['factor_MB']:.0f} MB, "
                  f"mesh+factorise {info['mesh_and_factor_s']:.1f} s, loads {info['loads_s']:.1f} s")
        print(f"    {cold['positions']} positions solved in {cold['positions_s']:.1f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
