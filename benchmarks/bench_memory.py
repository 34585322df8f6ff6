"""Benchmark: `gearcosim run` keeps constant memory however long the run.

Runs two_stage_spur healthy for 10 s and for 100 s with the reference engine in child
processes and prints each one's peak RSS and CSV size; the samples are streamed to disk as
they are computed, so the peak stays flat while the CSV grows tenfold.
Run: ``python benchmarks/bench_memory.py [--long S]``.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def peak_rss_mb(duration: float, out: Path) -> tuple:
    code = ("import resource, sys; from gearcore.app.cli import main; s = main(sys.argv[1:]); "
            "print(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss); sys.exit(s)")
    t0 = time.perf_counter()
    res = subprocess.run([sys.executable, "-c", code, "run", str(ROOT / "system_models" / "two_stage_spur"),
                          "--duration", str(duration), "--out", str(out)], capture_output=True, text=True,
                         env={**os.environ, "PYTHONPATH": str(ROOT)})
    if res.returncode != 0:
        raise SystemExit(res.stderr)
    return int(res.stdout.strip().splitlines()[-1]) / 1024.0, out.stat().st_size / 1e6, time.perf_counter() - t0


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--long", type=float, default=100.0)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        print("two_stage_spur healthy, reference engine, gearcosim run (streamed CSV)")
        for d in (10.0, args.long):
            rss, size, wall = peak_rss_mb(d, Path(tmp) / f"r{int(d)}.csv")
            print(f"  {d:6.0f} s simulated: peak RSS {rss:7.1f} MB, CSV {size:8.1f} MB, {wall:6.1f} s wall")
            (Path(tmp) / f"r{int(d)}.csv").unlink()


if __name__ == "__main__":
    main()
