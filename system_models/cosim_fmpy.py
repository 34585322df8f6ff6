"""Co-simulate any seed system from its FMUs in a plain FMPy loop: a master to copy.

    python system_models/cosim_fmpy.py SYSTEM_DIR [SCENARIO] [--gauss-seidel] [--duration S] [--fmu NAME=PATH]
    python system_models/cosim_fmpy.py system_models/two_stage_spur chipped

The loop below uses FMPy's documented low-level API only (FMU2Slave: instantiate,
setupExperiment, enterInitializationMode, set*, exitInitializationMode, terminate,
freeInstance, and in the loop the FMU's FMI functions fmi2GetReal, fmi2SetReal and
fmi2DoStep as FMPy binds them, on arrays made once).  gearcore gives it three lists of data, the same the SSP
and OSP exports write: each component's FMU start values at the operating point
(component_parameters), the connected inputs' values at t = 0 (initial_inputs) and the
connections (fmu_connections, with their role: "far" = the motion of the body across a
shaft, "partials" = a compliance's stiffness and damping, "motion" = a body's motion for a
compliance's monitoring outputs).  Every body computes its shaft and bearing forces itself
(docs/architecture.md, "Coupling"), so Jacobi (every FMU from the values at the step start,
the default) and Gauss-Seidel (each FMU from the newest values) both hold at the sampling
step.  To run your own FMU for a component, pass its path in ``fmu_files`` (``--fmu
NAME=PATH``): it needs the variables of the gearcore FMU it replaces
(documentation/index.html in each FMU).

The loop is :func:`cosimulate`; the tests import it (tests/cosim/test_plain_masters.py), so
what you copy is what is tested.
"""

import argparse
import os
import time
import tempfile
import warnings
from pathlib import Path

import numpy as np
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave, fmi2Real, fmi2True, fmi2ValueReference, fmi2Warning

from gearcore.dynamics.description import load_description
from gearcore.dynamics.reference import ReferenceModel
from gearcore.fmi.build import DEFAULT_FMU_DIR, build_all
from gearcore.fmi.interface import KIND_OF, component_parameters, fmu_connections, initial_inputs, sensor_start


def cosimulate(system, fs, duration, fmu_dir=DEFAULT_FMU_DIR, fmu_files=None, gauss_seidel=False,
               verbose=False, timing=None):
    """Run ``system`` from its FMUs in a plain loop at the communication step 1/``fs``.

    Parameters
    ----------
    system : gearcore.dynamics.system.System
    fs : float
        Sample rate and communication rate, Hz.
    duration : float
        Simulated time, s.
    fmu_dir : path
        Folder of the built gearcore FMUs (``Gearcore<Kind>.fmu``).
    fmu_files : dict, optional
        Component name -> an FMU file of your own for that component.
    gauss_seidel : bool
        Step the FMUs one after the other, each from the newest outputs (default Jacobi).
    verbose : bool
        Print the FMU of each component and the wiring.
    timing : dict, optional
        Filled with the loop's wall and CPU time, s (``loop_s``, ``loop_cpu_s``).

    Returns
    -------
    reference : gearcore.dynamics.reference.ReferenceModel
        The model whose operating point the FMUs start from.
    dte : dict
        Mesh name -> its DTE at every communication point, m.
    """
    fmu_files = fmu_files or {}
    reference = ReferenceModel(system)          # the operating point the FMUs start from
    starts = initial_inputs(reference)
    fmus, vr, unzipped = {}, {}, {}
    with tempfile.TemporaryDirectory() as tmp:
        for name, comp in system.components.items():
            path = str(fmu_files.get(name, Path(fmu_dir) / f"Gearcore{KIND_OF[type(comp)]}.fmu"))
            if path not in unzipped:                # one extraction per FMU file
                unzipped[path] = extract(path, os.path.join(tmp, str(len(unzipped))))
            md = read_model_description(path)
            fmu = FMU2Slave(guid=md.guid, unzipDirectory=unzipped[path],
                            modelIdentifier=md.coSimulation.modelIdentifier, instanceName=name)
            fmu.instantiate()
            fmu.setupExperiment(startTime=0.0)
            fmu.enterInitializationMode()
            vr[name] = {v.name: v.valueReference for v in md.modelVariables}
            values = {**component_parameters(reference, name, comp), **starts.get(name, {}),
                      **sensor_start(KIND_OF[type(comp)], fs)}   # anti-aliasing for sampling at fs
            for key, value in values.items():
                if isinstance(value, str):
                    fmu.setString([vr[name][key]], [value])
                elif isinstance(value, bool):
                    fmu.setBoolean([vr[name][key]], [value])
                elif isinstance(value, (int, np.integer)):
                    fmu.setInteger([vr[name][key]], [int(value)])
                else:
                    fmu.setReal([vr[name][key]], [float(value)])
            fmus[name] = fmu
            if verbose:
                print(f"{name:14s} {Path(path).name}")
        for fmu in fmus.values():
            fmu.exitInitializationMode()

        wires = [(s, vr[s][sv], d, vr[d][dv]) for s, sv, d, dv, _ in fmu_connections(system)]
        if verbose:
            for s, sv, d, dv, role in fmu_connections(system):
                print(f"  {s}.{sv} -> {d}.{dv}  ({role})")
        # the wires grouped: one getReal per source FMU and one setReal per destination FMU
        # a step (every FMI call costs the host a few microseconds, a call per wire many more)
        reads = {}  # source -> its output value references, in order (the DTE first for a mesh)
        for m in system.stages:
            reads[m] = [vr[m]["dte"]]
        for s, sv, d, dv in wires:
            if sv not in reads.setdefault(s, []):
                reads[s].append(sv)
        # every source's outputs side by side in one buffer, each destination's inputs as
        # positions in it.  FMPy's getReal/setReal build their ctypes arrays anew at every
        # call, and its wrappers of the FMI functions add about 0.3 us a call; a loop that
        # makes a million calls a simulated second keeps the arrays and calls the FMU's own
        # FMI functions (fmu.dll, with FMPy's ctypes signatures), checking each status
        offset, total = {}, 0
        for s, v in reads.items():
            offset[s], total = total, total + len(v)
        values = (fmi2Real * total)()
        buffer = np.ctypeslib.as_array(values)
        gets = {s: (fmus[s].dll.fmi2GetReal, fmus[s].component, (fmi2ValueReference * len(v))(*v), len(v),
                    (fmi2Real * len(v)).from_buffer(values, 8 * offset[s]))
                for s, v in reads.items()}
        # every destination's inputs side by side in a second buffer, gathered from the first
        # in one numpy call a Jacobi step (Gauss-Seidel: each destination's just before its set)
        pairs = {d: [(dv, s, offset[s] + reads[s].index(sv)) for s, sv, dd, dv in wires if dd == d]
                 for d in dict.fromkeys(d for _, _, d, _ in wires)}
        inputs = (fmi2Real * sum(map(len, pairs.values())))()
        inbuffer = np.ctypeslib.as_array(inputs)
        everywhere = np.array([i for p in pairs.values() for _, _, i in p])  # inbuffer = buffer[everywhere]
        sets = {}  # destination -> (fmi2SetReal, component, its input vrs, count, values, their view,
        #                            their positions in the buffer)
        sources = {}  # destination -> the FMUs it reads from (Gauss-Seidel reads them just before)
        start = 0
        for d, p in pairs.items():
            m = len(p)
            sets[d] = (fmus[d].dll.fmi2SetReal, fmus[d].component, (fmi2ValueReference * m)(*[dv for dv, _, _ in p]),
                       m, (fmi2Real * m).from_buffer(inputs, 8 * start), inbuffer[start:start + m],
                       np.array([i for _, _, i in p]))
            sources[d] = list(dict.fromkeys(s for _, s, _ in p))
            start += m
        steps = {name: (fmu.dll.fmi2DoStep, fmu.component) for name, fmu in fmus.items()}

        def failed(call, name, status):
            raise RuntimeError(f"{name}: {call} returned status {status} (see the FMU's log)")

        def read(s):
            get, c, vrs, count, into = gets[s]
            status = get(c, vrs, count, into)
            if status > fmi2Warning:
                failed("fmi2GetReal", s, status)

        def write(d):
            put, c, vrs, count, into, view, where = sets[d]
            np.take(buffer, where, out=view)
            status = put(c, vrs, count, into)
            if status > fmi2Warning:
                failed("fmi2SetReal", d, status)

        def step(name, t):
            do_step, c = steps[name]
            status = do_step(c, t, h, fmi2True)
            if status > fmi2Warning:
                failed(f"fmi2DoStep at t = {t:.6g} s", name, status)

        n, h = int(round(duration * fs)), 1.0 / fs
        dte = {m: np.empty(n) for m in system.stages}
        first = {m: offset[m] for m in system.stages}  # each mesh's DTE, in the buffer
        t0, c0 = time.perf_counter(), time.process_time()
        for k in range(n):
            if gauss_seidel:
                for m in dte:
                    read(m)
                    dte[m][k] = buffer[first[m]]
                for name in fmus:
                    if name in sets:
                        for s in sources[name]:
                            read(s)
                        write(name)
                    step(name, k * h)
            else:  # read(), write() and step() written out: a million calls a simulated second
                for s, (get, c, vrs, count, into) in gets.items():
                    status = get(c, vrs, count, into)
                    if status > fmi2Warning:
                        failed("fmi2GetReal", s, status)
                for m in dte:
                    dte[m][k] = buffer[first[m]]
                np.take(buffer, everywhere, out=inbuffer)
                for d, (put, c, vrs, count, into, _, _) in sets.items():
                    status = put(c, vrs, count, into)
                    if status > fmi2Warning:
                        failed("fmi2SetReal", d, status)
                t = k * h
                for name, (do_step, c) in steps.items():
                    status = do_step(c, t, h, fmi2True)
                    if status > fmi2Warning:
                        failed(f"fmi2DoStep at t = {t:.6g} s", name, status)
        if timing is not None:
            timing.update(loop_s=time.perf_counter() - t0, loop_cpu_s=time.process_time() - c0)
        for fmu in fmus.values():
            fmu.terminate()
            fmu.freeInstance()
    return reference, dte


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("system", help="folder holding system.toml")
    parser.add_argument("scenario", nargs="?", default="healthy")
    parser.add_argument("--gauss-seidel", action="store_true", help="step the FMUs one after the other")
    parser.add_argument("--duration", type=float, help="simulated time, s (default: the system's)")
    parser.add_argument("--fmu", action="append", default=[], metavar="NAME=PATH",
                        help="an FMU of your own for component NAME")
    args = parser.parse_args(argv)

    desc = load_description(args.system)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        system = desc.build(args.scenario)
    fs = desc.defaults["sample_rate"]
    build_all(DEFAULT_FMU_DIR)
    own = dict(item.split("=", 1) for item in args.fmu)
    timing = {}
    _, dte = cosimulate(system, fs, args.duration or desc.defaults["duration"], DEFAULT_FMU_DIR, own,
                        args.gauss_seidel, verbose=True, timing=timing)
    meshes = list(dte)
    n = len(dte[meshes[0]])
    out = Path(f"cosim_{system.name}_{args.scenario}.csv")
    np.savetxt(out, np.column_stack([np.arange(n) / fs, *dte.values()]), delimiter=",", comments="",
               header=",".join(["time_s", *[f"{m}.dte_m" for m in meshes]]))
    print(f"{n} samples of {', '.join(meshes)} DTE written to {out} ({timing['loop_s']:.2f} s for the loop)")


if __name__ == "__main__":
    main()
