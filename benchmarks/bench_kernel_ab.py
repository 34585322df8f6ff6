"""Benchmark: the compiled kernel of another git revision against this checkout's, interleaved.

The machine this project is measured on is shared and changes speed (about 1.7 times)
within a run, so two kernels are only compared in one process, run after run alternately,
each figure the best (and the median) of many runs.  The other revision's
``gearcore/dynamics/kernel.py`` and ``laws.py`` (with ``gearcore/base/jit.py`` and
``errors.py``) are written into a scratch package and imported under another name.

* the reference engine: ``ReferenceModel(system).simulate(duration)`` on two_stage_spur
  healthy at 1/25600 s, wall s per simulated second, both kernels on the same model's arrays;
* the body FMUs' compiled step: ``port_step_packed`` on each armed slave of our master after
  20 steps (both kernels on copies of the same model), the least over ``--rounds`` runs of
  2000 calls, µs per communication step (the numba dispatcher's own cost for these eight
  arguments, about 1 µs here, is in both).

Run: ``python benchmarks/bench_kernel_ab.py [--base main] [--rounds 16] [--duration 0.25]
[--skip ref|body]``.
"""

from __future__ import annotations

import argparse
import copy
import gc
import importlib
import statistics
import subprocess
import sys
import tempfile
import time
import warnings
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
FILES = ("gearcore/base/jit.py", "gearcore/base/errors.py", "gearcore/dynamics/kernel.py", "gearcore/dynamics/laws.py")


def other_kernel(rev: str):
    """The kernel module of git revision ``rev`` as package ``gearcore_base``."""
    top = Path(tempfile.mkdtemp(prefix="kernel-ab-")) / "gearcore_base"
    for sub in ("", "base", "dynamics"):
        (top / sub).mkdir(parents=True, exist_ok=True)
        (top / sub / "__init__.py").write_text("")
    for f in FILES:
        text = subprocess.run(["git", "show", f"{rev}:{f}"], cwd=ROOT, capture_output=True, text=True,
                              check=True).stdout
        if f.endswith("kernel.py"):  # its cache stamp is this checkout's: the copy compiles without it
            text = text.replace("\n_invalidate_stale_cache()\n", "\n")
        (top / f.split("/", 1)[1]).write_text(text)
    sys.path.insert(0, str(top.parent))
    return importlib.import_module("gearcore_base.dynamics.kernel")


def kernel_like(module, kernel):
    """``module``'s Kernel on the arrays of ``kernel`` (this checkout's), filter states in its layout."""
    fz = kernel.f_z
    if not hasattr(module, "KERNEL_DERIVED"):  # before: the filter states channel-major
        fz = np.ascontiguousarray(fz.transpose(2, 0, 1))
    return module.Kernel(**{f: (fz if f == "f_z" else getattr(kernel, f)) for f in module.KERNEL_FIELDS})


def reference(base, system, rounds: int, duration: float) -> None:
    from gearcore.dynamics.reference import ReferenceModel

    new = ReferenceModel(system)
    old = ReferenceModel(system)
    old.kernel = base.Kernel(**{f: getattr(old, f) for f in base.KERNEL_FIELDS if not f.startswith("f_")})
    runs = {"base": [], "this": []}
    for m in (old, new):
        m.simulate(0.01)  # compile or load
    for r in range(rounds):
        for tag, m in ((("base", old), ("this", new)) if r % 2 == 0 else (("this", new), ("base", old))):
            t0 = time.perf_counter()
            m.simulate(duration)
            runs[tag].append((time.perf_counter() - t0) / duration)
    b, t = runs["base"], runs["this"]
    print(f"reference engine, s per simulated s: base best {min(b):.3f} median {statistics.median(b):.3f}; "
          f"this best {min(t):.3f} median {statistics.median(t):.3f}; ratio of the bests {min(t) / min(b):.3f}, "
          f"of the medians {statistics.median(t) / statistics.median(b):.3f}", flush=True)


def bodies(base, system, rounds: int) -> None:
    sys.path.insert(0, str(HERE))
    from bench_speed import STEP
    from pythonfmu import Fmi2Slave

    from gearcore.dynamics import kernel as this
    from gearcore.fmi.build import DEFAULT_FMU_DIR, build_all
    from gearcore.fmi.master import CoSimulation

    build_all(DEFAULT_FMU_DIR)
    cs = CoSimulation(system, DEFAULT_FMU_DIR)
    cs.initialize()
    t = 0.0
    for _ in range(20):
        cs.step(t, STEP)
        t += STEP
    slaves = {o.instance_name: o for o in gc.get_objects() if isinstance(o, Fmi2Slave)}
    calls = 2000
    print("body FMU step (port_step_packed), µs, least of the runs (median):", flush=True)
    for name in cs.bodies:
        _, _, (_, ls, filt, step, h, sub, n), m, keep, *_ = next(iter(slaves[name]._fast.values()))
        arrays = keep[0]  # port_entry.Armed.keep: (port_step's arguments, the packed scalars)
        runs = {}
        for tag, module in (("base", base), ("this", this)):
            mc = copy.deepcopy(m)  # each kernel on its own copy of the state
            kr = kernel_like(module, mc.kernel)
            args = (arrays[0].copy(), *arrays[1:5], ls, filt, mc.y, mc.time, step, h, sub, *kr._args,
                    *mc._sensor.view(0), *mc._rec.view(0), np.empty_like(mc.y), np.empty_like(kr.f_z))
            packed = module.pack_port_arrays([a for a in args if isinstance(a, np.ndarray)])
            # args, kr and mc keep the memory the packed addresses point to alive
            runs[tag] = (module.port_step_packed, (packed, ls, filt, mc.time, step, h, sub, n), mc.y.copy(),
                         kr.f_z.copy(), mc, kr, args, [])
        for r in range(rounds * 2):
            for tag in (("base", "this") if r % 2 == 0 else ("this", "base")):
                f, a, y0, z0, mc, kr, _, out = runs[tag]
                mc.y[:] = y0   # the same state at every run: the same work
                kr.f_z[:] = z0
                t0 = time.perf_counter()
                for _ in range(calls):
                    status = f(*a)
                out.append((time.perf_counter() - t0) / calls * 1e6)
                assert status in (this.PORT_OK, this.PORT_NONFINITE), (name, tag, status)
        b, t = runs["base"][-1], runs["this"][-1]
        print(f"  {name:8s} base {min(b):6.2f} ({statistics.median(b):6.2f})  this {min(t):6.2f} "
              f"({statistics.median(t):6.2f})  ratio {min(t) / min(b):.3f}", flush=True)


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--base", default="main", help="git revision of the kernel to compare with")
    parser.add_argument("--rounds", type=int, default=16)
    parser.add_argument("--duration", type=float, default=0.25, help="simulated s of a reference-engine run")
    parser.add_argument("--skip", default="", help="ref and/or body, comma-separated")
    args = parser.parse_args(argv)
    warnings.simplefilter("ignore")
    sys.path.insert(0, str(HERE))
    from bench_speed import system_of

    base = other_kernel(args.base)
    system = system_of()
    skip = set(args.skip.split(","))
    if "ref" not in skip:
        reference(base, system, args.rounds, args.duration)
    if "body" not in skip:
        bodies(base, system, args.rounds)


if __name__ == "__main__":
    main()
