"""Benchmark companion: every signal of the reference engine against another git revision's.

Runs ``ReferenceModel(system).simulate(duration)`` on every scenario of every system model
in system_models/, with the sensor filter on (``"auto"``) and off (``0``), once with this
checkout and once with the files of git revision ``--base`` (``git archive`` into a scratch
directory, run in a subprocess so the two never share a module), and prints per filter
setting how many signals differ at all and the largest difference of any signal relative
to its range and relative to its largest magnitude, naming the signal.

A change that keeps every bit prints ``0 differ``.  A change of the last bits is not small
against the range of every signal: a near-constant one (a motor's torque, a load's speed,
whose range is 1e-7 to 1e-6 of its value) sees the differences of its value's last bits,
amplified by the sensor filter's sections, as 1e-7 of its range.

Run: ``python benchmarks/kernel_agreement.py [--base main] [--duration 0.04]``.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent

DUMP = r"""
import sys, warnings
from pathlib import Path
import numpy as np
from gearcore.dynamics.description import load_description
from gearcore.dynamics.reference import ReferenceModel
root, target, duration = Path(sys.argv[1]), sys.argv[2], float(sys.argv[3])
out = {}
warnings.simplefilter("ignore")
for d in sorted((root / "system_models").iterdir()):
    if not (d / "system.toml").is_file():
        continue
    desc = load_description(d)
    for scenario in desc.scenarios:
        system = desc.build(scenario)
        for cutoff in ("auto", 0.0):
            r = ReferenceModel(system).simulate(duration, sensor_cutoff=cutoff)
            for k, v in r.signals.items():
                out[f"{d.name}|{scenario}|{cutoff}|{k}"] = np.asarray(v)
np.savez(target, **out)
"""


def signals(tree: Path, target: Path, duration: float) -> dict:
    """The signals of the code in ``tree`` (its gearcore imported first)."""
    env = dict(os.environ, PYTHONPATH=str(tree))
    subprocess.run([sys.executable, "-c", DUMP, str(tree), str(target), str(duration)], cwd=tree, env=env,
                   check=True)
    with np.load(target) as z:
        return {k: z[k] for k in z.files}


def _rel(d: float, den: float) -> float:
    return d / den if den > 0 else (0.0 if d == 0 else np.inf)


def compare(base: dict, this: dict) -> None:
    if sorted(base) != sorted(this):
        raise SystemExit("the two revisions record different signals")
    for cutoff in ("auto", "0.0"):
        keys = [k for k in base if k.split("|")[2] == cutoff and base[k].size]
        differ = sum(not np.array_equal(base[k], this[k]) for k in keys)
        by_range = max((_rel(np.max(np.abs(base[k] - this[k])), np.ptp(base[k])), k) for k in keys)
        by_value = max((_rel(np.max(np.abs(base[k] - this[k])), np.max(np.abs(base[k]))), k) for k in keys)
        print(f"sensor {'on ' if cutoff == 'auto' else 'off'}: {len(keys)} signals, {differ} differ; largest "
              f"difference / range {by_range[0]:.3g} ({by_range[1]}), / largest magnitude {by_value[0]:.3g} "
              f"({by_value[1]})")


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--base", default="main", help="git revision to compare with")
    parser.add_argument("--duration", type=float, default=0.04, help="simulated s of each run")
    args = parser.parse_args(argv)
    with tempfile.TemporaryDirectory(prefix="kernel-agreement-") as tmp:
        tmp = Path(tmp)
        tree = tmp / "base"
        tree.mkdir()
        archive = subprocess.run(["git", "archive", args.base], cwd=ROOT, capture_output=True, check=True).stdout
        subprocess.run(["tar", "-x", "-C", str(tree)], input=archive, check=True)
        base = signals(tree, tmp / "base.npz", args.duration)
        this = signals(ROOT, tmp / "this.npz", args.duration)
    compare(base, this)


if __name__ == "__main__":
    main()
