"""Co-simulation error against the reference engine as the communication step grows.

For the two-stage gearbox (healthy and broken) and the helical pair with a broken tooth,
prints the relative RMS difference of every mesh DTE between the FMU co-simulation and the
monolithic reference engine (plainly sampled at the same instants), after 0.1 s, for
communication steps 1/51200 to 1/6400 s, and the wall time:
``python benchmarks/cosim_step_accuracy.py``.
"""

from __future__ import annotations

import time
import warnings
from pathlib import Path

import numpy as np

from gearcore.dynamics.description import load_description
from gearcore.dynamics.reference import ReferenceModel
from gearcore.fmi.build import DEFAULT_FMU_DIR, build_all
from gearcore.fmi.master import CoSimulation

ROOT = Path(__file__).resolve().parents[1] / "system_models"
STEPS = [(25600, 2), (25600, 1), (12800, 1), (6400, 1)]  # (record rate, steps per sample)


def main(duration: float = 0.5) -> None:
    build_all(DEFAULT_FMU_DIR)
    print(f"{'system/scenario':30s} {'mesh':8s} " + " ".join(f"{'1/' + str(fs * k):>12s}" for fs, k in STEPS))
    for system, scenario in (("two_stage_spur", "healthy"), ("two_stage_spur", "broken"),
                             ("helical_breakage", "broken")):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            s = load_description(ROOT / system).build(scenario)
        rows, walls = {}, []
        for fs, k in STEPS:
            t0 = time.perf_counter()
            cos = CoSimulation(s, DEFAULT_FMU_DIR).run(duration, fs, k).after(0.1)
            walls.append(time.perf_counter() - t0)
            ref = ReferenceModel(s).simulate(duration, fs).after(0.1)
            for col in (c for c in ref.signals if c.endswith(".dte_m")):
                a, b = ref[col], cos[col]
                rows.setdefault(col[:-6], []).append(np.sqrt(np.mean((a - b) ** 2)) / np.sqrt(np.mean(a ** 2)))
        for mesh, errs in rows.items():
            print(f"{system + '/' + scenario:30s} {mesh:8s} " + " ".join(f"{100 * e:11.3f}%" for e in errs))
        print(f"{'':30s} {'wall s':8s} " + " ".join(f"{w:12.2f}" for w in walls) + f"  ({duration} s simulated)")


if __name__ == "__main__":
    main()
