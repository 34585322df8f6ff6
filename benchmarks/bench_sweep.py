"""Benchmark: the throughput of ``gearcosim sweep``.

Reports, for a sweep of ``--runs`` (default 40) two_stage_spur reference runs of
``--duration`` s (healthy and chipped, load torques):

1. the fixed cost: the local cluster's start-up (``make_client``) and the check that every
   worker reaches the dataset;
2. the sweep end to end with 1 and with 2 workers (:func:`gearcore.dataset.run_sweep`,
   validation, start-up, runs, commits, table and card), and the scaling between them;
3. the per-run cost inside the sweep, (end to end - fixed cost) / runs with 1 worker, the
   fixed cost counting the worker's own start-up (imports, the compiled kernels' cache, a
   1 ms healthy run), against the same runs through ``gearcosim run`` less that command's
   start-up (the elapsed time of a ``gearcosim run`` of a 1 ms healthy run): the sweep's
   run must cost no more.

Run: ``PYTHONPATH=. python benchmarks/bench_sweep.py [--runs 40] [--duration 0.1]``.  The
other engineers' processes share the 2 cores: figures vary by some percent between runs.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from gearcore.dataset import load_sweep, run_sweep
from gearcore.dataset.run import check_workers_reach, make_client

SWEEP = """
[sweep]
name = "{name}"
system = "two_stage_spur"
duration_s = {duration}
[grid]
scenario = ["healthy", "chipped"]
"load.torque_N_m" = {torques}
"""


def _spec(tmp: Path, name: str, runs: int, duration: float):
    torques = [round(20.0 + 0.01 * i, 4) for i in range((runs + 1) // 2)]
    p = tmp / f"{name}.toml"
    p.write_text(SWEEP.format(name=name, duration=duration, torques=torques))
    return load_sweep(p)


def _load() -> str:
    return "load average %.2f %.2f %.2f" % os.getloadavg()


def _cli_run(tmp: Path, duration: float, torque: float, scenario: str) -> float:
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-m", "gearcore", "run", "two_stage_spur", "--scenario", scenario,
                    "--duration", repr(duration), "--set", f"load.torque_N_m={torque}",
                    "--out", str(tmp / "cli.csv")], check=True, stderr=subprocess.DEVNULL,
                   stdout=subprocess.DEVNULL, env={**os.environ, "PYTHONPATH": str(Path(__file__).parents[1])})
    return time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--runs", type=int, default=40, help="runs of the sweep (default 40)")
    ap.add_argument("--duration", type=float, default=0.1, help="simulated s per run (default 0.1)")
    args = ap.parse_args()
    tmp = Path(tempfile.mkdtemp(prefix="bench_sweep_"))
    print(f"{args.runs}-run sweep of {args.duration:g} s two_stage_spur runs; {_load()}")

    def warm():  # what every process pays once: imports, the compiled kernels' cache, a system
        from gearcore.scenario import run_scenario
        run_scenario(Path(__file__).resolve().parents[1] / "system_models" / "two_stage_spur", "healthy",
                     duration=0.001)

    starts = []
    for _ in range(2):
        t0 = time.perf_counter()
        client, cluster = make_client(workers=1)
        check_workers_reach(client, tmp)
        client.run(warm)
        starts.append(time.perf_counter() - t0)
        client.close()
        cluster.close()
    fixed = min(starts)
    print(f"  fixed cost: cluster start-up, reach check and the worker's start-up (imports, a 1 ms run) "
          f"{fixed:6.2f} s")

    ends = {}
    for n in (1, 2):
        spec = _spec(tmp, f"w{n}", args.runs, args.duration)
        t0 = time.perf_counter()
        s = run_sweep(spec, tmp / f"w{n}", workers=n, progress=False)
        ends[n] = time.perf_counter() - t0
        assert s.failed == 0 and s.computed == args.runs
        print(f"  {n} worker(s): end to end {ends[n]:7.2f} s = {ends[n] / args.runs * 1e3:7.1f} ms/run; {_load()}")
    print(f"  scaling: 2 workers {ends[1] / ends[2]:.2f} x the throughput of 1")
    per_run = (ends[1] - fixed) / args.runs

    # the sweep's runs are half healthy, half chipped: so is the command's, each the best of 2
    cli_full = sum(min(_cli_run(tmp, args.duration, 20.0, sc) for _ in range(2)) for sc in ("healthy", "chipped")) / 2
    cli_start = min(_cli_run(tmp, 0.001, 20.0, "healthy") for _ in range(2))
    cli = cli_full - cli_start
    print(f"  gearcosim run of one such run {cli_full:6.2f} s, of a 1 ms healthy run (start-up) "
          f"{cli_start:6.2f} s: the run itself {cli * 1e3:7.1f} ms")
    print(f"  per run inside the sweep, 1 worker (end to end - fixed) / runs: {per_run * 1e3:7.1f} ms "
          f"= {per_run / cli:.2f} x the run through gearcosim run (target <= 1)")
    print(f"(datasets in {tmp})")


if __name__ == "__main__":
    main()
