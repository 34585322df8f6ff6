"""The ``gearcosim`` command line: thin calls into the library.

Bad input ends with one line on stderr naming the key, the value and what is allowed,
and exit status 2.
"""

from __future__ import annotations

import argparse
import contextlib
import errno
import os
import sys
import time
import warnings
from pathlib import Path

from .. import __version__
from ..base import interrupt
from ..base.choices import COUPLINGS, ENGINES, KINDS
from ..base.errors import GearcoreError, InputError, ParameterError
from ..base.fields import check_number
from ..stiffness.model_fields import POINTS_PER_MESH
from ..base.outputs import PLOT_SUFFIXES, check_file, check_folder, deferred_signals

EXIT_USAGE = 2


def _positive_int(text: str) -> int:
    try:
        return check_number("N", int(text), min=1, integer=True)
    except (ValueError, ParameterError):  # argparse prefixes the option's name
        raise argparse.ArgumentTypeError(f"{text!r}: must be an integer > 0") from None


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``gearcosim`` and its subcommands."""
    parser = argparse.ArgumentParser(
        prog="gearcosim", description="Fault-aware gear mesh stiffness and gearbox dynamics.")
    parser.add_argument("--version", action="version", version=f"gearcosim {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    t = sub.add_parser("tvms", help="time-varying mesh stiffness of a gear pair from a TOML spec",
                       description="Compute the time-varying mesh stiffness over a full "
                                   "revolution and write it as CSV (and a PNG plot).")
    t.add_argument("spec", metavar="SPEC.toml", help="pair, material and fault specification")
    t.add_argument("--out", required=True, metavar="CSV", help="output CSV file")
    t.add_argument("--plot", metavar="PNG", help="also write a plot (healthy vs faulty)")
    t.add_argument("--points-per-mesh", type=_positive_int, metavar="N",
                   help=f"samples per mesh period (default: the spec's, else {POINTS_PER_MESH.default})")
    t.add_argument("--slices", type=_positive_int, metavar="N",
                   help="face-width slices (default: the spec's, else 100 for helical and "
                        "bevel pairs, 1 for spur pairs unless a fault covers part of the face)")
    t.add_argument("--method", choices=("pe", "fem", "both"), default=None,
                   help="potential energy (pe), finite elements of both bodies (fem, seed 004's "
                        "R-FEM/C-FEM), or both side by side (default: the spec's, else pe)")
    t.add_argument("--fem-load", choices=("rfem", "cfem"), default=None,
                   help="finite-element load application (default: the spec's, else rfem)")
    t.add_argument("--torque", type=float, default=None, metavar="N_M",
                   help="pinion torque of the finite-element solution, N.m (default: the "
                        "spec's torque_N_m, else 10)")
    t.set_defaults(func=_cmd_tvms)

    st = sub.add_parser("tvms-study", help="seed 004's mesh-stiffness studies by finite elements",
                        description="Reproduce seed 004's sensitivity analyses of the mesh "
                                    "stiffness (torque, centre distance, hub bore radius, mesh "
                                    "size) and its comparison of R-FEM, C-FEM and the analytical "
                                    "method on the seed's Table 1 pair: a table each, and a figure "
                                    "each in --out.")
    st.add_argument("--study", choices=("torque", "center", "bore", "mesh", "methods", "all"),
                    default="all", help="which study (default all)")
    st.add_argument("--out", required=True, metavar="DIR", help="folder for the figures")
    st.add_argument("--points-per-mesh", type=_positive_int, default=POINTS_PER_MESH.default, metavar="N",
                    help=f"samples per mesh period (default {POINTS_PER_MESH.default})")
    st.set_defaults(func=_cmd_tvms_study)

    r = sub.add_parser("run", help="simulate a system scenario",
                       description="Simulate a scenario of a system description and write the "
                                   "signals as CSV (with a .json provenance sidecar).")
    r.add_argument("system", metavar="SYSTEM", help="folder holding system.toml, or a shipped "
                   "system's name (two_stage_spur, helical_spall, helical_breakage, bevel_crack)")
    r.add_argument("--scenario", default="healthy", help="scenario name (default healthy)")
    r.add_argument("--engine", default="reference", choices=ENGINES,
                   help="reference: the monolithic compiled engine; fmi: co-simulation of the "
                        "system's FMUs (built first when missing or stale)")
    r.add_argument("--steps-per-sample", type=_positive_int, default=None, metavar="N",
                   help="fmi engine: communication steps per output sample (default 2: a 1/51200 s "
                        "step at 25.6 kHz, for spectra and indicators within 0.5 dB of the "
                        "reference engine)")
    r.add_argument("--duration", type=float, metavar="S", help="simulated time, s")
    r.add_argument("--sample-rate", type=float, metavar="HZ", help="output rate (default 25600)")
    r.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="override a parameter, e.g. load.torque_N_m=75 or fault[0].depth_mm=2")
    r.add_argument("--out", required=True, metavar="CSV", help="output CSV file")
    r.add_argument("--plot", metavar="DIR", help="write time and spectrum plots into DIR")
    r.set_defaults(func=_cmd_run)

    a = sub.add_parser("analyze", help="spectrum lines, sidebands and condition indicators of a result",
                       description="Print the mesh-harmonic and sideband table and the gear "
                                   "condition indicators of one signal of a result CSV.")
    a.add_argument("result", metavar="RESULT.csv")
    a.add_argument("--signal", help="column to analyse (default: the system's measured signal)")
    a.add_argument("--mesh", action="append", help="mesh to report (default: all)")
    a.add_argument("--settle", type=float, metavar="S", help="start-up time to leave out (default: the system's)")
    a.add_argument("--harmonics", type=_positive_int, default=3, help="mesh harmonics (default 3)")
    a.add_argument("--orders", type=_positive_int, default=3, help="sideband orders (default 3)")
    a.add_argument("--json", action="store_true", help="print JSON instead of text")
    a.set_defaults(func=_cmd_analyze)

    p = sub.add_parser("report", help="healthy-against-faulty diagnostic report of a result (HTML)",
                       description="Write one self-contained HTML page: provenance, the spectrum-line "
                                   "and condition-indicator table against a baseline, and the time, "
                                   "spectrum, TSA, envelope and mesh-stiffness figures.")
    p.add_argument("result", metavar="RESULT.csv", help="result written by gearcosim run")
    p.add_argument("--baseline", metavar="HEALTHY.csv", help="healthy run of the same system")
    p.add_argument("--out", required=True, metavar="HTML", help="output HTML file")
    p.add_argument("--signal", help="column to analyse (default: the system's measured signal)")
    p.add_argument("--settle", type=float, metavar="S", help="start-up time to leave out (default: the system's)")
    p.add_argument("--figures", metavar="DIR", help="also save every figure as PNG and SVG into DIR")
    p.set_defaults(func=_cmd_report)

    b = sub.add_parser("build-fmus", help="build the Motor, Shaft, GearMesh, Bearing and Load FMUs",
                       description="Build the FMI 2.0 co-simulation FMUs with pythonfmu (gearcore "
                                   "bundled in resources/); FMUs that are up to date are skipped.")
    b.add_argument("--out", default="build/fmus", metavar="DIR", help="output folder (default build/fmus)")
    b.add_argument("--force", action="store_true", help="rebuild even when up to date")
    b.add_argument("--kind", action="append", choices=KINDS,
                   help="build only this kind (repeatable)")
    b.set_defaults(func=_cmd_build_fmus)

    e = sub.add_parser("export-ssp", help="export a system scenario as an SSP archive",
                       description="Write SystemStructure.ssd (FMUs, connections, parameter "
                                   "bindings with the operating-point start values) and the FMUs "
                                   "into one .ssp archive for other SSP tools.")
    e.add_argument("system", metavar="SYSTEM_DIR")
    e.add_argument("--scenario", default="healthy")
    e.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    e.add_argument("--out", required=True, metavar="SSP")
    e.add_argument("--coupling", default="compliance", choices=COUPLINGS,
                   help="compliance (default): each body computes its shaft and bearing forces "
                        "from the compliance's stiffness and damping and the far end's motion, "
                        "stable in any master at the sampling step; explicit: the plain physical "
                        "ports (torque and force fed back), stable only for soft elements")
    e.set_defaults(func=_cmd_export_ssp)

    o = sub.add_parser("export-osp", help="export a system scenario as an OSP system structure",
                       description="Write OspSystemStructure.xml (simulators with their initial "
                                   "values at the operating point, the compliance-coupling "
                                   "connections, fixed-step algorithm) and the FMUs it names into "
                                   "one folder, which libcosim loads natively.")
    o.add_argument("system", metavar="SYSTEM_DIR")
    o.add_argument("--scenario", default="healthy")
    o.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    o.add_argument("--out", required=True, metavar="DIR", help="output folder (created)")
    o.add_argument("--step", type=float, default=None, metavar="S",
                   help="base step, s (default: 1 / the system's sample rate)")
    o.set_defaults(func=_cmd_export_osp)

    d = sub.add_parser("demo", help="co-simulate the two-stage gearbox healthy and chipped from its FMUs",
                       description="Build the FMUs, co-simulate the seed 004 two-stage gearbox healthy "
                                   "and with a chipped stage-2 pinion tooth, print the fault-signature "
                                   "table, write plots and the healthy-against-chipped report.")
    d.add_argument("--duration", type=float, default=1.0, metavar="S")
    d.add_argument("--out", default="demo", metavar="DIR", help="folder for CSVs and plots (default demo)")
    d.set_defaults(func=_cmd_demo)

    w = sub.add_parser("sweep", help="run a scenario grid on Dask into a labelled Parquet dataset",
                       description="Run every run of a sweep file (grids and seeded random draws of "
                                   "--set keys and scenarios) on a Dask cluster and write a labelled, "
                                   "resumable dataset: runs.parquet, signals/<run_id>.parquet, "
                                   "manifest.json. A rerun computes only missing or failed runs.")
    w.add_argument("sweep", metavar="SWEEP.toml", help="sweep file")
    w.add_argument("--out", required=True, metavar="DATASET", help="dataset folder (created or resumed)")
    w.add_argument("--scheduler", metavar="ADDRESS", help="use this Dask scheduler (default: a local "
                                                           "cluster of processes, one thread each)")
    w.add_argument("--workers", type=_positive_int, metavar="N",
                   help="worker processes of the local cluster (default: the cores)")
    w.add_argument("--no-progress", action="store_true", help="no progress bar")
    w.add_argument("--mat", metavar="FILE.mat", help="also write the dataset as one MATLAB file "
                                                     "(runs table, signals, card)")
    w.set_defaults(func=_cmd_sweep)
    return parser


def _cmd_tvms(args) -> int:
    from ..stiffness.spec import load_spec, with_fem_overrides

    out = check_file(args.out, "--out", inputs=[args.spec])
    if args.plot:
        check_file(args.plot, "--plot", inputs=[args.spec, args.out], suffixes=PLOT_SUFFIXES)
    spec = with_fem_overrides(load_spec(args.spec), args.fem_load, args.torque)
    method = args.method or spec.method
    methods = ("pe", "fem") if method == "both" else (method,)
    ppm = args.points_per_mesh or spec.points_per_mesh
    POINTS_PER_MESH.check(ppm, "--points-per-mesh")
    results, models, times = {}, {}, {}
    for m in methods:
        t0 = time.perf_counter()
        models[m] = spec.model(args.slices, method=m)
        results[m] = models[m].compute(ppm, spec.mesh_periods, spec.smoothing_sigma)
        times[m] = time.perf_counter() - t0
    with deferred_signals():
        if len(methods) == 1:
            results[method].to_csv(out)
        else:
            from ..stiffness.compare import write_methods_csv
            write_methods_csv(results, out)
    if args.plot:
        from .plotting import plot_mesh_stiffness, plot_mesh_stiffness_methods
        title = spec.name or Path(args.spec).stem
        if len(methods) == 1:
            plot_mesh_stiffness(results[method], args.plot, title=title)
        else:
            plot_mesh_stiffness_methods(results, args.plot, title=title)
    for m in methods:
        r = results[m]
        print(f"{Path(args.spec).name} [{m}: {r.source}]: {r.summary()}; {r.pinion_angle.size} "
              f"samples, {models[m].layout.count if m == 'pe' else len(models[m].fem_model.groups)} "
              f"slices, {times[m]:.3f} s")
    if len(methods) > 1:
        from ..stiffness.compare import comparison_table
        print(comparison_table(results))
    return 0


def _cmd_tvms_study(args) -> int:
    from .studies import STUDIES, plot_study, run_study, study_table
    from ..base.progress import Progress

    out = check_folder(args.out, "--out")
    POINTS_PER_MESH.check(args.points_per_mesh, "--points-per-mesh")
    names = list(STUDIES) if args.study == "all" else [args.study]
    for name in names:
        bar = Progress(f"tvms-study {name}", None, after=0.0)
        try:
            results = run_study(name, args.points_per_mesh, progress=bar)
        finally:
            bar.close()
        print(study_table(name, results))
        out.mkdir(parents=True, exist_ok=True)
        for f in plot_study(name, results, out / f"tvms_{name}.png"):
            print(f"  wrote {f}")
    return 0


def _system_file(system) -> Path:
    from ..scenario.systems import system_dir

    p = system_dir(system)
    return p / "system.toml" if p.is_dir() else p


def _fmu_inputs() -> list:
    """The FMU files an fmi run or an export reads (an output must not replace one)."""
    from ..fmi.build import DEFAULT_FMU_DIR

    return [DEFAULT_FMU_DIR / f"Gearcore{k}.fmu" for k in KINDS]


def _cmd_run(args) -> int:
    from ..scenario import run_scenario
    from ..base.progress import Progress

    out = check_file(args.out, "--out", inputs=[_system_file(args.system),
                                                *(_fmu_inputs() if args.engine == "fmi" else [])])
    if args.plot:
        check_folder(args.plot, "--plot", inputs=[args.system])
    duration = args.duration
    if duration is not None:
        check_number("--duration", duration, "s", min=0.0, min_open=True)
    if args.sample_rate is not None:
        check_number("--sample-rate", args.sample_rate, "Hz", min=0.0, min_open=True)
    from ..dynamics.description import load_description
    from ..dynamics.result import CsvStream, SimulationResult
    from ..scenario import check_run_size

    defaults = load_description(_system_file(args.system)).defaults_for(args.scenario, args.set)
    samples = check_run_size(defaults["duration"] if duration is None else duration,
                             defaults["sample_rate"] if args.sample_rate is None else args.sample_rate)
    bar = Progress(f"{Path(args.system).name}/{args.scenario}", duration)
    # rows reach the disk as they are computed: memory stays flat; it checks they will fit
    stream = CsvStream(out, samples)
    try:
        try:
            result = run_scenario(args.system, args.scenario, args.engine, duration, args.set,
                                  args.sample_rate, progress=bar, steps_per_sample=args.steps_per_sample,
                                  sink=stream)
        finally:
            bar.close()
        with deferred_signals():
            stream.finish(result)
    except BaseException:  # a second Ctrl-C, a full disk: no temporary file stays
        stream.abandon()
        raise
    if args.plot:
        from .report import plot_result
        plot_result(SimulationResult.from_csv(out), args.plot)
    info = result.info
    line = (f"{info['system']}/{info['scenario']} ({info['engine']}): {stream.samples} samples, "
            f"{stream.samples / stream.sample_rate:.4g} s simulated in {info['run_time_s']:.3g} s")
    for name in info["meshes"]:
        col = f"{name}.dte_m"
        line += f"; {name} DTE mean {stream.mean(col):.4g} m, rms {stream.std(col):.3g} m"
    print(line)
    if result.partial:
        return _partial_status(out, result.message)
    return 0


def _partial_status(out, message: str) -> int:
    """Report a partial result: interrupted (exit 130 / 143) or failed (exit 1)."""
    sig = interrupt.requested()
    if sig:
        print(f"gearcosim: interrupted by {sig}: partial result written to {out}: {message}", file=sys.stderr)
        return 143 if sig == "SIGTERM" else 130
    print(f"gearcosim: error: partial result written to {out}: {message}", file=sys.stderr)
    return 1


def _cmd_analyze(args) -> int:
    import json

    from ..signals.analysis import result_signature
    from ..dynamics.result import SimulationResult

    result = SimulationResult.from_csv(args.result)
    sig = result_signature(result, args.signal, args.settle, args.mesh, args.harmonics, args.orders)
    if args.json:
        print(json.dumps(sig.as_dict(), indent=2))
    else:
        if result.partial:
            print(f"(partial result: {result.message})")
        print(sig.format())
    return 0


def _cmd_report(args) -> int:
    from .report import write_report

    if args.figures is not None and not Path(args.figures).parent.is_dir():
        raise ParameterError("--figures", args.figures, "its parent folder does not exist")
    view = write_report(args.result, args.out, args.baseline, args.signal, args.settle, args.figures)
    print(f"{args.out}: report of {view.title} ({view.label.text})")
    return 0


def _cmd_build_fmus(args) -> int:
    from ..fmi.build import KINDS, build_fmu

    out = check_folder(args.out, "--out")
    t0 = time.perf_counter()
    for kind in args.kind or KINDS:
        path, built = build_fmu(kind, out, args.force)
        print(f"{path}: {'built' if built else 'up to date'}")
    print(f"{len(args.kind or KINDS)} FMUs in {out} ({time.perf_counter() - t0:.2f} s)")
    return 0


def _cmd_export_ssp(args) -> int:
    from ..dynamics.description import load_description
    from ..fmi.build import DEFAULT_FMU_DIR
    from ..fmi.ssp import export_ssp

    out = check_file(args.out, "--out", inputs=[_system_file(args.system), *_fmu_inputs()])
    desc = load_description(_system_file(args.system))
    system = desc.build(args.scenario, args.set)
    path = export_ssp(system, out, DEFAULT_FMU_DIR, desc.defaults_for(args.scenario, args.set)["duration"],
                      args.coupling)
    print(f"{path}: {len(system.components)} components, scenario {args.scenario}")
    return 0


def _cmd_export_osp(args) -> int:
    from ..dynamics.description import load_description
    from ..fmi.build import DEFAULT_FMU_DIR
    from ..fmi.osp import export_osp

    out = check_folder(args.out, "--out", inputs=[args.system])
    desc = load_description(_system_file(args.system))
    system = desc.build(args.scenario, args.set)
    fs = desc.defaults_for(args.scenario, args.set)["sample_rate"]
    step = 1.0 / fs if args.step is None else check_number("--step", args.step, "s", min=0.0,
                                                           min_open=True)
    path = export_osp(system, out, DEFAULT_FMU_DIR, step, sample_rate=fs)
    print(f"{path}: {len(system.components)} simulators, scenario {args.scenario}, base step {step:.6g} s")
    return 0


@contextlib.contextmanager
def _too_short_for_analysis(duration: float):
    """The demo's analysis refuses a run too short for it: the message names --duration, the
    option the user gave, not the analysis parameter it ran out of."""
    try:
        yield
    except InputError as err:
        raise ParameterError("--duration", duration, f"too short for the demo's analysis (default "
                             f"1 s): {err}") from None


def _cmd_demo(args) -> int:
    from ..signals.analysis import result_signature
    from ..scenario import run_scenario
    from .report import plot_result
    from ..base.progress import Progress

    from ..scenario.systems import system_dir

    root = system_dir("two_stage_spur")
    check_number("--duration", args.duration, "s", min=0.0, min_open=True)
    out = check_folder(args.out, "--out")
    out.mkdir(parents=True, exist_ok=True)
    sigs = {}
    for scen in ("healthy", "chipped"):
        bar = Progress(f"two_stage_spur/{scen} (FMU co-simulation)", args.duration, after=0.0)
        try:
            result = run_scenario(root, scen, "fmi", args.duration, progress=bar)
        finally:
            bar.close()
        with deferred_signals():
            result.to_csv(out / f"{scen}.csv")
        if result.partial:
            return _partial_status(out / f"{scen}.csv", result.message)
        with _too_short_for_analysis(args.duration):
            plot_result(result, out / scen)
            sigs[scen] = result_signature(result)
        print(f"  {scen}: {result.duration:.3g} s co-simulated in {result.info['run_time_s']:.1f} s")
    print()
    print(_signature_table(sigs))
    from .report import write_report
    report = out / "report.html"
    with _too_short_for_analysis(args.duration):
        write_report(out / "chipped.csv", report, out / "healthy.csv", figures_dir=out / "report")
    print(f"\nCSV, JSON and plots in {out}/")
    print(f"report (healthy against chipped): {report}")
    return 0


def _cmd_sweep(args) -> int:
    from ..dataset import load_sweep, run_sweep

    spec = load_sweep(args.sweep)
    res = run_sweep(spec, args.out, args.scheduler, args.workers, progress=not args.no_progress)
    print(f"{spec.name}: {res.total} runs, {res.skipped} already done, {res.computed} computed "
          f"({res.failed} failed) in {res.wall_time_s:.1f} s; dataset {res.path}")
    if args.mat:
        from ..dataset import export_mat

        print(f"MATLAB file {export_mat(res.path, args.mat)}")
    if res.failed:
        print(f"gearcosim: error: {res.failed} run(s) failed; their status and message are in "
              f"{res.path}/runs.parquet, and a rerun retries them", file=sys.stderr)
        return 1
    return 0


def _signature_table(sigs: dict) -> str:
    """Healthy vs faulty: mesh lines, first sidebands and indicators, side by side."""
    names = list(sigs)
    first = sigs[names[0]]
    lines = [f"fault signature of {first.signal} (two-stage gearbox, seed 004)",
             f"{'line / indicator':44s}" + "".join(f"{n:>14s}" for n in names)]
    for m in first.meshes:
        for k in (1, 2):
            for n_ in (0, -1, 1):
                label = f"{m.mesh} {k} x GMF {n_:+d} x {m.shaft} shaft"
                if n_ == 0:
                    label = f"{m.mesh} {k} x GMF ({k * m.mesh_frequency_Hz:.2f} Hz)"
                vals = [s.mesh(m.mesh).line_text(k, n_) for s in sigs.values()]
                lines.append(f"{label:44s}" + "".join(f"{v:>14s}" for v in vals))
    for key in ("rms", "crest_factor", "kurtosis", "fm0", "fm4", "m6a", "na4", "er", "ser"):
        m = first.meshes[-1].mesh
        vals = [s.mesh(m).indicator_text(key) for s in sigs.values()]
        lines.append(f"{m + ' ' + key:44s}" + "".join(f"{v:>14s}" for v in vals))
    lines.append("(< N dB: a sideband below its floor, N dB under its mesh line; < x: SER below what "
                 "sidebands at the floor give; see docs/validation.md, \"The demo's table\")")
    return "\n".join(lines)


def main(argv=None) -> int:
    """Run ``gearcosim`` with ``argv`` (default: the process arguments); return the exit status.

    Input errors print one line and return 2; library warnings are printed once each.
    """
    parser = build_parser()
    args = parser.parse_args(argv)
    with warnings.catch_warnings(record=True) as caught, interrupt.handled():
        warnings.simplefilter("always")
        try:
            status = args.func(args)
        except InputError as err:
            print(f"gearcosim: error: {err}", file=sys.stderr)
            status = EXIT_USAGE
        except GearcoreError as err:
            print(f"gearcosim: error: {err}", file=sys.stderr)
            status = 1
        except KeyboardInterrupt:
            print("gearcosim: interrupted", file=sys.stderr)
            status = 130
        except BrokenPipeError:  # e.g. gearcosim analyze ... | head: the reader has gone
            try:
                devnull = os.open(os.devnull, os.O_WRONLY)
                os.dup2(devnull, sys.stdout.fileno())
            except OSError:
                pass
            status = 0
        except OSError as err:  # a full disk, a folder that went away: one line, no traceback
            where = f"{err.filename}: " if err.filename else ""
            print(f"gearcosim: error: {where}{err.strerror or err}", file=sys.stderr)
            status = EXIT_USAGE if err.errno in (errno.ENOSPC, errno.EDQUOT, errno.EROFS) else 1
    seen = set()
    for w in caught:
        text = str(w.message)
        if text not in seen and issubclass(w.category, UserWarning):
            seen.add(text)
            print(f"gearcosim: warning: {text}", file=sys.stderr)
    return status


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
