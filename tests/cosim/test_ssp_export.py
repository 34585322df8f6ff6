"""SSP export: a standard SystemStructure.ssd that libcosim (OSP) loads with its FMUs."""

from __future__ import annotations

import ctypes
import glob
import os
import sys
import warnings
import zipfile
from pathlib import Path
from xml.etree import ElementTree as ET

import numpy as np
import pytest

from gearcore.app.cli import main
from gearcore.dynamics.description import load_description
from gearcore.fmi.build import build_all
from gearcore.fmi.interface import fmu_connections
from gearcore.fmi.ssp import SSD, SSV, export_ssp
from lines import assert_lines_agree

SYSTEMS = Path(__file__).resolve().parents[2] / "system_models"
#: seed 004's chipped stage-2 pinion: the mesh line and its first sidebands (GMF2 -/+ the
#: pinion's 14.0 Hz) need 0.4 s after the settling time to be resolved (2.5 Hz bins)
DURATION = 0.5


@pytest.fixture(scope="module")
def exported(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("ssp")
    build_all(tmp / "fmus")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        system = load_description(SYSTEMS / "two_stage_spur").build("chipped")
    return system, export_ssp(system, tmp / "two_stage_spur.ssp", tmp / "fmus", 0.1)


def test_archive_holds_the_structure_and_the_fmus(exported):
    system, path = exported
    names = zipfile.ZipFile(path).namelist()
    assert "SystemStructure.ssd" in names
    assert {f"resources/Gearcore{k}.fmu" for k in ("Motor", "Shaft", "GearMesh", "Bearing", "Load")} <= set(names)
    root = ET.fromstring(zipfile.ZipFile(path).read("SystemStructure.ssd"))
    comps = root.findall(f".//{{{SSD}}}Component")
    assert {c.get("name") for c in comps} == set(system.components)
    assert len(root.findall(f".//{{{SSD}}}Connection")) == len(fmu_connections(system))
    # one parameter-set name for every component: ecos applies the set of that name
    sets = {ps.get("name") for ps in root.iter(f"{{{SSV}}}ParameterSet")}
    assert sets == {"initial"}
    # the scenario's fault reaches the GearMesh parameter set
    stage2 = next(c for c in comps if c.get("name") == "stage2")
    params = {p.get("name"): p[0].get("value") for p in stage2.iter(f"{{{SSV}}}Parameter")}
    # a fault's kind is an Integer choice (5: chipping), which every SSP host applies
    assert params["fault[0].kind"] == "5" and float(params["fault[0].face_end"]) == pytest.approx(5e-3)


def test_libcosim_loads_the_exported_system(exported):
    from libcosimpy.CosimExecution import CosimExecution

    system, path = exported
    ex = CosimExecution.from_ssp_file(str(path), step_size=39063)
    assert ex.num_slaves() == len(system.components)
    assert {s.name.decode() for s in ex.slave_infos()} == set(system.components)
    del ex


def test_export_ssp_command(tmp_path, capsys):
    out = tmp_path / "h.ssp"
    assert main(["export-ssp", str(SYSTEMS / "helical_breakage"), "--scenario", "broken", "--out", str(out)]) == 0
    assert zipfile.is_zipfile(out) and "5 components" in capsys.readouterr().out


def test_libcosim_runs_the_exported_ssp_at_the_sampling_step(tmp_path):
    """libcosim's fixed-step (Jacobi) algorithm runs the exported two-stage gearbox at the
    seed 004 sampling step and agrees with the reference engine.

    libcosim counts time in integer nanoseconds, so 1/25600 s is taken as 39063 ns; the
    reference engine runs at that same rate (and the FMUs' sensor cutoff, 7680 Hz).  Every
    connection reaches its input one step late in libcosim; the bodies compute their shaft
    and bearing forces themselves from the far end's motion extrapolated over that step, so
    the only error is the extrapolation's, O(h^3) in the far-end position.  2 % of the
    dynamic part is the bound; measured 0.35 % (stage 1) and 0.10 % (stage 2).  The
    mesh lines and the chipped stage-2 pinion's first sidebands within 0.5 dB.
    """
    import fmpy
    from libcosimpy.CosimEnums import CosimVariableType
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimObserver import CosimObserver

    from gearcore.dynamics.reference import ReferenceModel

    fmus = tmp_path / "fmus"
    build_all(fmus)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        system = load_description(SYSTEMS / "two_stage_spur").build("chipped")
    duration, step_ns = DURATION, 39063
    ssp = export_ssp(system, tmp_path / "ts.ssp", fmus, duration)
    ex = CosimExecution.from_ssp_file(str(ssp), step_size=step_ns)
    idx = {s.name.decode(): s.index for s in ex.slave_infos()}
    vr = {v.name: v.valueReference for v in fmpy.read_model_description(str(fmus / "GearcoreGearMesh.fmu")).modelVariables}
    n = int(round(duration * 1e9 / step_ns))
    series = CosimObserver.create_time_series(buffer_size=n + 10)
    ex.add_observer(series)
    for st in ("stage1", "stage2"):
        series.start_time_series(idx[st], vr["dte"], CosimVariableType.REAL)
    assert ex.simulate_until(n * step_ns)
    fs = 1e9 / step_ns
    ref = ReferenceModel(system).simulate(duration, fs, sensor_cutoff=0.3 * 25600)
    k0 = int(0.1 * fs)  # after the start-up (system.settle_s)
    for st in ("stage1", "stage2"):
        _, _, values = series.time_series_real_samples(idx[st], vr["dte"], from_step=0, sample_count=n + 5)
        lib = np.asarray(values)
        a = ref[f"{st}.dte_m"]
        m = min(lib.size, a.size)
        assert m >= n - 1
        err = np.sqrt(np.mean((lib[k0:m] - a[k0:m]) ** 2)) / np.std(a[k0:m])
        assert err < 0.02, (st, err)
        assert_lines_agree(system, st, a[k0:m], lib[k0:m], fs)
    del ex


def _ecospy():
    """Import ecospy: its binary needs libtbb.so.12, which the PyPI package tbb (a test
    dependency) installs into <prefix>/lib, outside the loader's search path."""
    # a venv made with --system-site-packages has the package in its base prefix
    libs = sorted(glob.glob(os.path.join(sys.prefix, "lib", "libtbb.so.12*"))
                  + glob.glob(os.path.join(sys.base_prefix, "lib", "libtbb.so.12*")))
    assert libs, "libtbb.so.12 not found under sys.prefix/lib: pip install tbb (a test dependency)"
    ctypes.CDLL(libs[0], mode=ctypes.RTLD_GLOBAL)
    import ecospy
    from ecospy.lib import EcosLib

    EcosLib.set_log_level("warn")
    return ecospy


def test_ecos_applies_the_parameter_set_and_runs_at_the_sampling_step(tmp_path):
    """ecos (ecospy) loads the exported SSP, applies the parameter set named ``initial`` (the
    stage-1 pinion reads back 29 teeth, not the FMU default 36), and its fixed-step (Jacobi)
    algorithm at exactly 1/25600 s agrees with the reference engine within the 2 % of
    the DTE's dynamic part after the start-up (measured 0.35 % and 0.10 %), and the mesh
    lines and the chipped stage-2 pinion's first sidebands within 0.5 dB."""
    from gearcore.dynamics.reference import ReferenceModel

    ecospy = _ecospy()
    fmus = tmp_path / "fmus"
    build_all(fmus)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        system = load_description(SYSTEMS / "two_stage_spur").build("chipped")
    duration, h = DURATION, 1.0 / 25600
    ssp = export_ssp(system, tmp_path / "ts.ssp", fmus, duration)
    sim = ecospy.EcosSimulation(step_size=h, ssp_path=str(ssp))
    assert sim.init(parameter_set="initial")
    assert sim.get_integer("stage1::pinion.teeth") == 29
    assert sim.get_integer("stage2::pinion.teeth") == 36
    assert sim.get_integer("stage2::fault[0].kind") == 5  # chipping
    n = int(round(duration / h))
    dte = {m: np.empty(n) for m in ("stage1", "stage2")}
    for k in range(n):
        for m in dte:
            dte[m][k] = sim.get_real(f"{m}::dte")
        sim.step(1)
    sim.terminate()
    sim.free()  # free the FMU instances now, not at interpreter exit
    ref = ReferenceModel(system).simulate(duration, 25600.0)
    k0 = int(0.1 / h)
    for m, x in dte.items():
        a = ref[f"{m}.dte_m"][k0:]
        err = np.sqrt(np.mean((a - x[k0:]) ** 2)) / np.std(a)
        assert err < 0.02, (m, err)
        assert_lines_agree(system, m, a, x[k0:], 25600.0)


def test_libcosim_applies_the_parameter_set(exported):
    """libcosim applies every component's inline parameter set: the GearMesh teeth read back."""
    from libcosimpy.CosimEnums import CosimExecutionState  # noqa: F401 - the package is there
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimObserver import CosimObserver
    import fmpy

    system, path = exported
    ex = CosimExecution.from_ssp_file(str(path), step_size=39063)
    obs = CosimObserver.create_last_value()
    ex.add_observer(obs)
    assert ex.step(1)
    idx = {s.name.decode(): s.index for s in ex.slave_infos()}
    with zipfile.ZipFile(path) as zf:
        zf.extract("resources/GearcoreGearMesh.fmu", path.parent)
    md = fmpy.read_model_description(str(path.parent / "resources" / "GearcoreGearMesh.fmu"))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    assert obs.last_integer_values(idx["stage1"], [vr["pinion.teeth"], vr["gear.teeth"]]) == [29, 100]
    assert obs.last_integer_values(idx["stage2"], [vr["pinion.teeth"], vr["gear.teeth"]]) == [36, 90]
    del ex  # free the FMU instances now, not at interpreter exit


def test_libcosim_runs_the_osp_system_structure(tmp_path):
    """libcosim loads the exported OspSystemStructure.xml natively and runs it at the
    sampling step within the 2 % of the reference engine's DTE dynamic part.

    OSP's BaseStepSize is 1/25600 s in seconds; libcosim truncates it to 39062 ns, the rate
    the reference engine runs at here (measured 0.12 % for the chipped stage 2); its mesh line
    and first sidebands within 0.5 dB."""
    import fmpy
    from libcosimpy.CosimEnums import CosimVariableType
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimObserver import CosimObserver

    from gearcore.dynamics.reference import ReferenceModel
    from gearcore.fmi.osp import export_osp

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        system = load_description(SYSTEMS / "two_stage_spur").build("chipped")
    xml = export_osp(system, tmp_path / "osp", tmp_path / "fmus")
    ex = CosimExecution.from_osp_config_file(str(xml.parent))
    idx = {s.name.decode(): s.index for s in ex.slave_infos()}
    assert set(idx) == set(system.components)
    vr = {v.name: v.valueReference for v in fmpy.read_model_description(str(xml.parent / "GearcoreGearMesh.fmu")).modelVariables}
    duration = DURATION
    n = int(duration * 25600)
    series = CosimObserver.create_time_series(buffer_size=n + 10)
    ex.add_observer(series)
    series.start_time_series(idx["stage2"], vr["dte"], CosimVariableType.REAL)
    assert ex.step(n)
    _, _, values = series.time_series_real_samples(idx["stage2"], vr["dte"], from_step=0, sample_count=n + 5)
    del ex
    fs = 1e9 / 39062
    ref = ReferenceModel(system).simulate(duration, fs, sensor_cutoff=0.3 * 25600)
    a, b = ref["stage2.dte_m"], np.asarray(values)
    m, k0 = min(a.size, b.size), int(0.1 * fs)
    err = np.sqrt(np.mean((a[k0:m] - b[k0:m]) ** 2)) / np.std(a[k0:m])
    assert err < 0.02, err
    assert_lines_agree(system, "stage2", a[k0:m], b[k0:m], fs)
