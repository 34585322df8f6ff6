"""Instantiate/step/free cycles of one FMU kind, with RSS and sys.path sampled.

Run in a fresh interpreter (one per kind), by ``tests/fmus/test_fmu_leak.py`` and
``benchmarks/bench_leak.py``::

    python tests/fmus/leak.py FMU KIND CYCLES [--warmup N] [--tracemalloc]

Each cycle is the FMI sequence a master runs for one instance, through FMPy's low-level
``FMU2Slave``: fmi2Instantiate, fmi2SetupExperiment, fmi2EnterInitializationMode,
(parameters), fmi2ExitInitializationMode, three fmi2DoStep, fmi2Terminate, fmi2FreeInstance.
The per-cycle parameters are cheap (a spur GearMesh with one slice and 8 table points), so
1000 cycles measure what an instantiation costs, not the physics.  After ``--warmup``
cycles (the first ones import numpy, numba and gearcore and fill caches) and at the end it
collects garbage and samples VmRSS (/proc/self/status), len(sys.path), the number of
gc-tracked objects and the number of classes named like the slave class; it prints them
as one JSON line, then exits normally, so that the interpreter's and pythonfmu's exit
handlers run (a crash or abort there shows in the exit status).
"""

from __future__ import annotations

import argparse
import gc
import json
import sys
import tempfile
import time

#: Parameters set in initialization mode: the cheapest valid instance of each kind.
CHEAP = {
    "GearMesh": {"kind": 1, "slices": 1, "points_per_mesh": 8},  # kind 1: spur
}


def rss_kb() -> int:
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1])
    raise RuntimeError("no VmRSS in /proc/self/status")


def sample(kind: str) -> dict:
    gc.collect()
    name = f"Gearcore{kind}"
    classes = sum(1 for o in gc.get_objects() if isinstance(o, type) and o.__name__ == name)
    return {"rss_kb": rss_kb(), "sys_path": len(sys.path), "gc_objects": len(gc.get_objects()),
            "slave_classes": classes}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("fmu")
    ap.add_argument("kind")
    ap.add_argument("cycles", type=int)
    ap.add_argument("--warmup", type=int, default=200)
    ap.add_argument("--tracemalloc", action="store_true", help="also report the top allocation sites")
    args = ap.parse_args(argv)

    import gearcore.dynamics.coupled  # noqa: F401  the host's gearcore, as in the test session
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave

    md = read_model_description(args.fmu)
    variables = {v.name: v for v in md.modelVariables}
    params = CHEAP.get(args.kind, {})
    h = 1.0 / 25600
    with tempfile.TemporaryDirectory() as tmp:
        unzipdir = extract(args.fmu, tmp)
        path0 = len(sys.path)
        out = {"kind": args.kind, "cycles": args.cycles, "warmup": args.warmup, "sys_path_start": path0}
        t0 = time.perf_counter()
        for i in range(args.cycles):
            if i == args.warmup:
                out["at_warmup"] = sample(args.kind)
                out["t_warmup"] = time.perf_counter() - t0
                if args.tracemalloc:
                    import tracemalloc
                    tracemalloc.start(5)
                    snap0 = tracemalloc.take_snapshot()
            fmu = FMU2Slave(guid=md.guid, unzipDirectory=unzipdir, modelIdentifier=md.coSimulation.modelIdentifier,
                            instanceName=f"leak{i}")
            fmu.instantiate(loggingOn=False)
            fmu.setupExperiment(startTime=0.0)
            fmu.enterInitializationMode()
            for name, value in params.items():
                var = variables[name]
                setter = {"Real": fmu.setReal, "Integer": fmu.setInteger, "String": fmu.setString}[var.type]
                setter([var.valueReference], [value])
            fmu.exitInitializationMode()
            for k in range(3):  # the first through Python, which arms the compiled step the shim runs next
                fmu.doStep(currentCommunicationPoint=k * h, communicationStepSize=h)
            fmu.terminate()
            fmu.freeInstance()
            del fmu  # FMPy's freeInstance also dlcloses the binary: a host that loads per instance
        out["t_total"] = time.perf_counter() - t0
        out["at_end"] = sample(args.kind)
        if args.tracemalloc:
            stats = tracemalloc.take_snapshot().compare_to(snap0, "lineno")
            out["tracemalloc_top"] = [str(s) for s in stats[:8]]
            tracemalloc.stop()
    a, b = out["at_warmup"], out["at_end"]
    n = args.cycles - args.warmup
    out["rss_growth_kb"] = b["rss_kb"] - a["rss_kb"]
    out["rss_kb_per_cycle"] = out["rss_growth_kb"] / n
    out["sys_path_growth"] = b["sys_path"] - a["sys_path"]
    print(json.dumps(out), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
