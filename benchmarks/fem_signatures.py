"""Fault signatures of seed 004's gearbox with both stages' stiffness by the analytical
method and by finite elements (R-FEM): the table of docs/validation.md, "Fault signatures by
both stiffness methods".

    python benchmarks/fem_signatures.py [--duration 1.0] [--engine reference]

Runs two_stage_spur's healthy, chipped, chipped_fem, broken and broken_fem scenarios and
prints, for the stage-2 pinion acceleration (the signal seed 004 measures), each stage's
mean mesh stiffness, the stage-2 GMF2 +/- f_pinion sidebands (dB re GMF2) and the TSA
indicators FM4, NA4 and kurtosis.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from gearcore.signals.analysis import NUMERICAL_FLOOR_DB, result_signature  # noqa: E402
from gearcore.scenario import run_scenario  # noqa: E402

SCENARIOS = ("healthy", "chipped", "chipped_fem", "broken", "broken_fem")


def row(name, result):
    sig = result_signature(result)
    m2 = next(m for m in sig.meshes if m.mesh == "stage2")
    side = {(s.harmonic, s.order): s for s in m2.sidebands}

    def db(k, n):
        # below the analysis table's -45 dB floor a reading is no converged physics
        # (docs/architecture.md, "Noise floor of the printed table")
        s = side.get((k, n))
        if s is None or s.level_dB is None or s.level_dB < NUMERICAL_FLOOR_DB:
            return f"< {NUMERICAL_FLOOR_DB:.0f}"
        return f"{s.level_dB:.1f}"
    ind = m2.indicators
    k1 = result["stage1.stiffness_N_per_m"].mean()
    k2 = result["stage2.stiffness_N_per_m"].mean()
    return (f"| {name} | {k1:.3e} | {k2:.3e} | {db(1, -1)} / {db(1, 1)} | {db(2, -1)} / {db(2, 1)} | "
            f"{ind['fm4']:.3g} | {ind['na4']:.3g} | {ind['kurtosis']:.3g} |")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=1.0)
    ap.add_argument("--engine", default="reference", choices=("reference", "fmi"))
    args = ap.parse_args(argv)
    print("| scenario | stage-1 mean k, N/m | stage-2 mean k, N/m | GMF2 -/+ f_p, dB | "
          "2 GMF2 -/+ f_p, dB | FM4 | NA4 | kurtosis |")
    print("|---|---|---|---|---|---|---|---|")
    for s in SCENARIOS:
        res = run_scenario("two_stage_spur", s, args.engine, args.duration)
        print(row(s, res), flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
