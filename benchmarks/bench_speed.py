"""Benchmark: every engine on two_stage_spur at 1/25600 s, as ratios to the reference engine.

Runs in one process, one after the other (a shared machine: compare the ratios, not the
seconds): the reference engine (compiled, monolithic), our FMPy master
(``gearcore.fmi.master.CoSimulation``), the plain Jacobi loop of
``system_models/cosim_fmpy.py``, libcosim on the exported SSP (its default thread pool,
then the process bound to one CPU) and ecos on the SSP (loading included).  Then the cost
of one communication step: per body FMU, its fmi2DoStep from Python, the ctypes call in
it and the body's own step in the guard shim (no step enters Python once armed); our
master's step in all and its overhead beyond the bodies' steps.

``--forwarded`` also runs our master with every call forwarded to Python
(``GEARCOSIM_FMI_NO_SHARED=1``: the guard shim as it was before it shared the values and
ran the bodies' compiled steps).

Run: ``python benchmarks/bench_speed.py [--duration 1] [--skip ecos,libcosim,...] [--forwarded]``.
"""

from __future__ import annotations

import argparse
import gc
import os
import sys
import tempfile
import time
import warnings
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent / "system_models"
STEP = 1.0 / 25600


def system_of(scenario: str = "healthy"):
    from gearcore.dynamics.description import load_description

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return load_description(ROOT / "two_stage_spur").build(scenario)


def reference(system, d: float) -> float:
    from gearcore.dynamics.reference import ReferenceModel

    model = ReferenceModel(system)
    model.simulate(0.01)  # compile or load the kernel
    c0, t0 = time.process_time(), time.perf_counter()
    model.simulate(d)
    return (time.perf_counter() - t0) / d, (time.process_time() - c0) / d


def our_master(system, d: float, forwarded: bool = False) -> float:
    from gearcore.fmi.build import DEFAULT_FMU_DIR
    from gearcore.fmi.master import CoSimulation

    if forwarded:
        os.environ["GEARCOSIM_FMI_NO_SHARED"] = "1"  # read by the shim at fmi2Instantiate
    try:
        cs = CoSimulation(system, DEFAULT_FMU_DIR)
    finally:
        os.environ.pop("GEARCOSIM_FMI_NO_SHARED", None)
    c0, t0 = time.process_time(), time.perf_counter()
    cs.run(d, steps_per_sample=1)
    return (time.perf_counter() - t0) / d, (time.process_time() - c0) / d


def plain_loop(d: float) -> float:
    """system_models/cosim_fmpy.py's loop, as a user copies it (its own timing of the loop)."""
    sys.path.insert(0, str(ROOT))
    try:
        from cosim_fmpy import cosimulate
    finally:
        sys.path.remove(str(ROOT))
    from gearcore.dynamics.description import load_description

    desc = load_description(ROOT / "two_stage_spur")
    timing = {}
    cosimulate(desc.build("healthy"), 1.0 / STEP, d, timing=timing)
    return timing["loop_s"] / d, timing["loop_cpu_s"] / d


def ssp_file(system, d: float) -> Path:
    from gearcore.dynamics.reference import ReferenceModel
    from gearcore.fmi.build import DEFAULT_FMU_DIR
    from gearcore.fmi.ssp import export_ssp

    return export_ssp(system, Path(tempfile.mkdtemp(prefix="bench-speed-")) / "two_stage_spur.ssp",
                      DEFAULT_FMU_DIR, max(1.0, d), reference=ReferenceModel(system))


def libcosim(system, ssp: Path, d: float, one_cpu: bool) -> float:
    sys.path.insert(0, str(HERE))
    import fmpy
    from bench_libcosim import libcosim_run

    from gearcore.fmi.build import DEFAULT_FMU_DIR

    md = fmpy.read_model_description(str(DEFAULT_FMU_DIR / "GearcoreGearMesh.fmu"))
    dte_vr = next(v.valueReference for v in md.modelVariables if v.name == "dte")
    cpu = min(os.sched_getaffinity(0)) if one_cpu else None
    wall, cpu_time, _ = libcosim_run(ssp, list(system.stages), d, dte_vr, cpu=cpu)
    return wall / d, cpu_time / d


def ecos(ssp: Path, d: float) -> float:
    """ecos' own loop over d s (one EcosSimulation.step call), loading the SSP included."""
    import ctypes
    import glob

    libs = sorted(glob.glob(os.path.join(sys.prefix, "lib", "libtbb.so.12*"))
                  + glob.glob(os.path.join(sys.base_prefix, "lib", "libtbb.so.12*")))
    if libs:
        ctypes.CDLL(libs[0], mode=ctypes.RTLD_GLOBAL)
    import ecospy
    from ecospy.lib import EcosLib

    EcosLib.set_log_level("err")
    c0, t0 = time.process_time(), time.perf_counter()
    sim = ecospy.EcosSimulation(step_size=STEP, ssp_path=str(ssp))
    if not sim.init(parameter_set="initial"):
        raise RuntimeError("ecos init failed")
    sim.step(int(round(d / STEP)))
    wall, cpu_time = time.perf_counter() - t0, time.process_time() - c0
    sim.terminate()
    sim.free()
    return wall / d, cpu_time / d


def breakdown(system, chunks: int = 20, steps: int = 100) -> dict:
    """Microseconds per communication step: per body FMU, its compiled step (the function
    the guard shim calls, gearcore.dynamics.port_entry) called from Python through ctypes on
    a copy of the body's model and values, the cost of such a call (fmi2DoStep of a Shaft
    FMU, which the shim answers at once), and their difference, the compiled step itself;
    then our master's step in all (its compiled loop of FMI calls, gearcore.fmi.steploop)
    and what it costs beyond the bodies' compiled steps (the shim's work, the gets and sets,
    the compliances' steps).  Each figure is the least over ``chunks`` runs of ``steps``
    steps (a shared machine: the least is the least disturbed)."""
    import copy

    import numpy as np
    from pythonfmu import Fmi2Slave

    from gearcore.dynamics import port_entry
    from gearcore.fmi.build import DEFAULT_FMU_DIR
    from gearcore.fmi.master import CoSimulation

    cs = CoSimulation(system, DEFAULT_FMU_DIR)
    cs.initialize()
    t = 0.0
    for _ in range(20):  # arm the compiled steps (the first step of each size goes through Python)
        cs.step(t, STEP)
        t += STEP
    slaves = {o.instance_name: o for o in gc.get_objects() if isinstance(o, Fmi2Slave)}
    shaft = cs.instances[next(n for n in cs.compliances if cs.instances[n].kind == "Shaft")].fmu
    best = {}

    def least(key, value):
        best[key] = min(best.get(key, value), value)

    for _ in range(chunks):
        t0 = time.perf_counter()
        for _ in range(steps):
            cs.step(t, STEP)
            t += STEP
        least("master step", (time.perf_counter() - t0) / steps * 1e6)
        t0 = time.perf_counter()
        for _ in range(steps):
            shaft.dll.fmi2DoStep(shaft.component, t, STEP, 1)
        least("call", (time.perf_counter() - t0) / steps * 1e6)
        for name in cs.bodies:
            # a copy: the body stepped alone under its last inputs, the co-simulation untouched
            fast = slaves[name]._fast[STEP]
            args = fast[4][0]
            model = copy.deepcopy(fast[3])
            armed = port_entry.arm(model, np.array(args[0]), args[1], args[2], STEP)
            run = port_entry.run
            t0 = time.perf_counter()
            for _ in range(steps):
                run(armed.block)
            least(name, (time.perf_counter() - t0) / steps * 1e6)
    call = best.pop("call")
    rows = {name: (best[name], call, best[name] - call) for name in cs.bodies}
    rows["master step"] = best["master step"]
    rows["host overhead"] = best["master step"] - sum(r[2] for r in rows.values() if isinstance(r, tuple))
    cs.terminate()
    return rows


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=1.0, help="simulated seconds per engine")
    parser.add_argument("--skip", default="", help="comma-separated: master, plain, libcosim, ecos, breakdown")
    parser.add_argument("--forwarded", action="store_true", help="also our master with every value call forwarded")
    args = parser.parse_args(argv)
    d, skip = args.duration, set(filter(None, args.skip.split(",")))

    from gearcore.fmi.build import DEFAULT_FMU_DIR, build_all

    build_all(DEFAULT_FMU_DIR)
    system = system_of()
    our_master(system, 0.01)  # FMU extraction, the FMUs' kernels loaded
    load = os.getloadavg()
    rows = [("reference engine (compiled, monolithic)", reference(system, d))]
    if "master" not in skip:
        rows.append(("our FMPy master (gearcore.fmi.master)", our_master(system, d)))
        if args.forwarded:
            rows.append(("  the same, every value call through Python", our_master(system, d, forwarded=True)))
    if "plain" not in skip:
        rows.append(("plain Jacobi loop (system_models/cosim_fmpy.py)", plain_loop(d)))
    if not {"libcosim", "ecos"} <= skip:
        ssp = ssp_file(system, d)
        if "libcosim" not in skip:
            rows.append(("libcosim on the SSP, default thread pool", libcosim(system, ssp, d, False)))
            rows.append(("libcosim on the SSP, bound to one CPU", libcosim(system, ssp, d, True)))
        if "ecos" not in skip:
            rows.append(("ecos on the SSP (loading included)", ecos(ssp, d)))
    rows.append(("reference engine, again", reference(system, d)))
    ref = min(rows[0][1][0], rows[-1][1][0])
    ref_cpu = min(rows[0][1][1], rows[-1][1][1])
    print(f"two_stage_spur healthy, {d:g} s simulated at 1/25600 s, {len(system.components)} FMUs; "
          f"load average {load[0]:.2f} before, {os.getloadavg()[0]:.2f} after, {os.cpu_count()} CPUs")
    print("wall and process CPU time (all threads) per simulated second; on a busy machine the CPU time is")
    print("the steadier figure (it leaves out the time others' processes ran)")
    print(f"{'engine':52s} {'wall s':>8s} {'/ ref':>6s} {'CPU s':>8s} {'/ ref':>6s}")
    for name, (x, c) in rows:
        print(f"{name:52s} {x:8.3f} {x / ref:6.1f} {c:8.3f} {c / ref_cpu:6.1f}")
    if "breakdown" not in skip:
        b = breakdown(system)
        print("cost per communication step, microseconds (least of 20 runs of 100 steps):")
        print(f"  {'body FMU':10s} {'compiled step via ctypes':>24s} {'a ctypes call':>14s} "
              f"{'compiled step':>14s}")
        for name in system.components:
            if name in b and isinstance(b[name], tuple):
                print(f"  {name:10s} " + " ".join(f"{x:{w}.2f}" for x, w in zip(b[name], (24, 14, 14))))
        print(f"  our master's step in all (its compiled loop of FMI calls): {b['master step']:.2f}; beyond the "
              f"bodies' compiled steps: {b['host overhead']:.2f} (the shim, the gets and sets, the compliances' steps)")
        print("  no step enters Python once armed: the guard shim runs the bodies' compiled step and answers "
              "the compliances' at once")
    sys.stdout.flush()


if __name__ == "__main__":
    main()
