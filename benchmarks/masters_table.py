"""Every scenario of the four seed systems in third-party FMI masters, against the reference engine.

For each system and scenario, the exported SSP runs in ecos (ecospy) and libcosim (libcosimpy)
with their fixed-step algorithm for the system's whole duration, at 1/25600 s (libcosim: 39063
ns, its nanosecond clock's nearest; 2 steps per sample where a mesh loses contact, as our master
picks); prints, per mesh, the RMS difference of the DTE over the reference engine's standard
deviation after the settling time, the mesh line's difference in dB and, on a stage carrying a
fault, the largest difference of its first sidebands (mesh line -/+ the faulty gear's
rotation frequency, :func:`gearcore.signals.mesh_sideband_table`), all of the DTE.  The
bounds: 2 % and 0.5 dB.  ``--steps`` also
probes the largest stable communication step of each master on every system
(0.1 s runs at 1/25600, 1/12800, 1/6400, 1/3200 s; stable = finishes with a DTE within 3x the
reference's range).

Run: ``python benchmarks/masters_table.py [--masters ecos,libcosim] [--steps]``.
"""

from __future__ import annotations

import argparse
import ctypes
import glob
import os
import sys
import tempfile
import time
import warnings
from pathlib import Path

import numpy as np

from gearcore.signals.analysis import faulty_shaft
from gearcore.dynamics.description import load_description
from gearcore.dynamics.reference import ReferenceModel
from gearcore.fmi.build import DEFAULT_FMU_DIR, build_all
from gearcore.fmi.master import default_steps_per_sample
from gearcore.fmi.ssp import export_ssp
from gearcore.base.errors import InputError
from gearcore.scenario import mesh_kinematics
from gearcore.signals import amplitude_spectrum, mesh_sideband_table

ROOT = Path(__file__).resolve().parents[1] / "system_models"
SYSTEMS = ("two_stage_spur", "helical_spall", "helical_breakage", "bevel_crack")


def _ecospy():
    libs = sorted(glob.glob(os.path.join(sys.prefix, "lib", "libtbb.so.12*")))
    if libs:
        ctypes.CDLL(libs[0], mode=ctypes.RTLD_GLOBAL)
    import ecospy
    from ecospy.lib import EcosLib

    EcosLib.set_log_level("err")
    return ecospy


def run_ecos(ssp, meshes, duration, h):
    ecospy = _ecospy()
    sim = ecospy.EcosSimulation(step_size=h, ssp_path=str(ssp))
    if not sim.init(parameter_set="initial"):
        raise RuntimeError("ecos init failed")
    n = int(round(duration / h))
    out = {m: np.full(n, np.nan) for m in meshes}
    try:
        for k in range(n):
            for m in meshes:
                out[m][k] = sim.get_real(f"{m}::dte")
            sim.step(1)
    except Exception as exc:  # a refused step: keep what ran
        print(f"    ecos stopped: {exc}", file=sys.stderr)
    sim.terminate()
    sim.free()
    return out, 1.0 / h


def run_libcosim(ssp, meshes, duration, h, gearmesh_md):
    from libcosimpy.CosimEnums import CosimVariableType
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimObserver import CosimObserver

    log_output_level(CosimLogLevel.WARNING)  # libcosim logs every FMI call at debug level
    step_ns = int(round(h * 1e9))
    ex = CosimExecution.from_ssp_file(str(ssp), step_size=step_ns)
    idx = {s.name.decode(): s.index for s in ex.slave_infos()}
    vr = {v.name: v.valueReference for v in gearmesh_md.modelVariables}
    n = int(round(duration * 1e9 / step_ns))
    series = CosimObserver.create_time_series(buffer_size=n + 10)
    ex.add_observer(series)
    for m in meshes:
        series.start_time_series(idx[m], vr["dte"], CosimVariableType.REAL)
    ex.step(n)
    out = {}
    for m in meshes:
        _, _, values = series.time_series_real_samples(idx[m], vr["dte"], from_step=0, sample_count=n + 5)
        out[m] = np.asarray(values, dtype=float)
    del ex
    return out, 1e9 / step_ns


def line_differences(a, b, fs, mesh_Hz, shaft_Hz=None):
    """dB differences of ``b`` against ``a`` at the mesh line and, with ``shaft_Hz``, its first
    sidebands (mesh line -/+ shaft_Hz), read by :func:`gearcore.signals.mesh_sideband_table`
    within one bin; returns (mesh line dB, {order: dB}) or raises InputError when the record
    cannot resolve the sidebands."""
    sa, sb = amplitude_spectrum(a, fs), amplitude_spectrum(b, fs)
    orders = 0 if shaft_Hz is None else 1
    fr = mesh_Hz if shaft_Hz is None else shaft_Hz
    ra, rb = (mesh_sideband_table(s, mesh_Hz, fr, harmonics=1, orders=orders, tol_Hz=s.resolution_Hz)
              for s in (sa, sb))
    db = {x.order: 20 * np.log10(y.amplitude / x.amplitude) for x, y in zip(ra, rb)}
    return db.pop(0), db


def faulty_shaft_Hz(kin_stage: dict):
    """Rotation frequency of the gear carrying a fault in a stage (mesh_kinematics entry), or None."""
    shaft = faulty_shaft(kin_stage)
    return None if shaft is None else kin_stage[f"{shaft}_shaft_Hz"]


def compare(system, kin, got, fs, duration, settle):
    ref = ReferenceModel(system).simulate(duration, fs, sensor_cutoff=0.3 * 25600.0)
    lines = mesh_kinematics(kin)
    rows = []
    for m, x in got.items():
        a = ref[f"{m}.dte_m"]
        n = min(a.size, x.size)
        k0 = int(settle * fs)
        if n <= k0 + 16 or not np.all(np.isfinite(x[:n])):
            rows.append((m, float("nan"), float("nan"), "n/a", n / fs))
            continue
        err = np.sqrt(np.mean((a[k0:n] - x[k0:n]) ** 2)) / np.std(a[k0:n])
        fm, fr = lines[m]["mesh_frequency_Hz"], faulty_shaft_Hz(lines[m])
        db, _ = line_differences(a[k0:n], x[k0:n], fs, fm)
        side = "-"
        if fr is not None:
            try:
                _, sides = line_differences(a[k0:n], x[k0:n], fs, fm, fr)
                side = " / ".join(f"{sides[o]:+.3f}" for o in sorted(sides)) + f" (+/- {fr:.3g} Hz)"
            except InputError:  # the record cannot resolve this shaft's sidebands
                side = f"n/a (f_r {fr:.3g} Hz)"
        rows.append((m, err, db, side, n / fs))
    return rows


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--masters", default="ecos,libcosim")
    parser.add_argument("--systems", default=",".join(SYSTEMS))
    parser.add_argument("--steps", action="store_true")
    parser.add_argument("--steps-only", action="store_true", help="only the largest-stable-step probe")
    args = parser.parse_args()
    import fmpy

    build_all(DEFAULT_FMU_DIR)
    md = fmpy.read_model_description(str(DEFAULT_FMU_DIR / "GearcoreGearMesh.fmu"))
    tmp = Path(tempfile.mkdtemp(prefix="masters-"))
    print("| master | system / scenario | step | mesh | DTE error / std | mesh line dB | first sidebands dB | wall s |")
    print("|---|---|---|---|---|---|---|---|")
    for name in ([] if args.steps_only else args.systems.split(",")):
        desc = load_description(ROOT / name)
        duration, settle = desc.defaults["duration"], desc.defaults["settle"]
        for scen in desc.scenarios:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                system = desc.build(scen)
            kin = ReferenceModel(system)
            h = 1.0 / (25600.0 * default_steps_per_sample(system))
            ssp = export_ssp(system, tmp / f"{name}_{scen}.ssp", DEFAULT_FMU_DIR, duration, reference=kin)
            for master in args.masters.split(","):
                t0 = time.perf_counter()
                if master == "ecos":
                    got, fs = run_ecos(ssp, list(system.stages), duration, h)
                else:
                    got, fs = run_libcosim(ssp, list(system.stages), duration, h, md)
                wall = time.perf_counter() - t0
                step = f"1/{round(1 / h)} s" if master == "ecos" else f"{round(h * 1e9)} ns"
                for m, err, db, side, ran in compare(system, kin, got, fs, duration, settle):
                    ran_txt = "" if ran >= duration - 2 / fs else f" (stopped at {ran:.3g} s)"
                    print(f"| {master} | {name} / {scen} | {step} | {m} | {100 * err:.2f} %{ran_txt} | "
                          f"{db:+.3f} | {side} | {wall:.1f} |", flush=True)
    if args.steps or args.steps_only:
        print()
        print("| master | system | largest stable step (of 1/25600, 1/12800, 1/6400, 1/3200 s) |")
        print("|---|---|---|")
        for name in SYSTEMS:
            desc = load_description(ROOT / name)
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                system = desc.build("healthy")
            kin = ReferenceModel(system)
            ref = kin.simulate(0.1, 25600.0)
            ssp = export_ssp(system, tmp / f"{name}_steps.ssp", DEFAULT_FMU_DIR, 0.1, reference=kin)
            for master in args.masters.split(","):
                best = "none"
                for rate in (25600, 12800, 6400, 3200):
                    h = 1.0 / rate
                    try:
                        got, _ = (run_ecos(ssp, list(system.stages), 0.1, h) if master == "ecos"
                                  else run_libcosim(ssp, list(system.stages), 0.1, h, md))
                    except Exception:
                        break
                    ok = all(np.all(np.isfinite(x)) and x.size >= int(0.1 * rate) - 1
                             and np.ptp(x) < 3 * np.ptp(ref[f"{m}.dte_m"]) for m, x in got.items())
                    if not ok:
                        break
                    best = f"1/{rate} s"
                print(f"| {master} | {name} | {best} |", flush=True)


if __name__ == "__main__":
    main()
