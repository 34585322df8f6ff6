"""FMU co-simulation (gearcore.fmi.master) against the monolithic reference engine.

Both engines start from the same operating point and integrate the same component laws at
the same RK4 sub-step; the co-simulation couples the FMUs through the compliances (each body
computes its shaft and bearing forces from its own state and the far end's extrapolated
motion) at a 1/25600 s communication step, in a Jacobi master.  Both record through the same
sensor filter (a causal Butterworth low-pass run at every sub-step), so their default
outputs are compared as they are.  Errors are normalised by the dynamic part (the standard
deviation), never by an RMS that contains the static mean.
"""

from __future__ import annotations

import functools
import warnings
from pathlib import Path

import numpy as np
import pytest

from gearcore.dynamics.description import load_description
from gearcore.dynamics.reference import ReferenceModel
from gearcore.fmi.master import CoSimulation
from gearcore.signals import amplitude_spectrum, peak_near

SYSTEMS = Path(__file__).resolve().parents[2] / "system_models"
FS = 25600.0


@functools.lru_cache(maxsize=None)
def both(fmu_dir, system, scenario, duration, steps_per_sample=1):
    desc = load_description(SYSTEMS / system)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        s = desc.build(scenario)
    cos = CoSimulation(s, fmu_dir).run(duration, FS, steps_per_sample)
    assert not cos.partial, cos.message
    ref = ReferenceModel(s).simulate(duration, FS)
    return ref.after(0.1), cos.after(0.1)


def dynamic_error(ref, other) -> float:
    """RMS difference over the reference's standard deviation (the dynamic part)."""
    return float(np.sqrt(np.mean((ref - other) ** 2)) / np.std(ref))


def _cases():
    # durations: long enough to resolve the faulty gear's shaft-order sidebands after 0.1 s
    duration = {"two_stage_spur": 0.6, "helical_spall": 0.8, "helical_breakage": 0.5, "bevel_crack": 0.6}
    for system, d in duration.items():
        for scenario in load_description(SYSTEMS / system).scenarios:
            # a broken tooth in the eps_alpha < 2 spur stage loses contact and re-engages with
            # an impact; it needs the 1/51200 s step to stay within 2 % (benchmarks/cosim_step_accuracy.py prints the error at each step)
            steps = 2 if (system, scenario) == ("two_stage_spur", "broken") else 1
            yield system, scenario, d, steps


@pytest.mark.parametrize("system,scenario,duration,steps_per_sample", list(_cases()))
def test_dte_agrees_with_the_reference_engine(fmu_dir, system, scenario, duration, steps_per_sample):
    ref, cos = both(fmu_dir, system, scenario, duration, steps_per_sample)
    meshes = [c[:-6] for c in ref.signals if c.endswith(".dte_m")]
    for m in meshes:
        a, b = ref[f"{m}.dte_m"], cos[f"{m}.dte_m"]
        rel = dynamic_error(a, b)
        # at most 2 % of the dynamic part after the first 0.1 s
        assert rel < 0.02, (m, rel)
        sa, sb = amplitude_spectrum(a, FS), amplitude_spectrum(b, FS)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            kin = ReferenceModel(load_description(SYSTEMS / system).build(scenario))
        stage = kin.system.stages[m]
        fp = kin.operating_speed[kin.index[f"{m}.pinion.phi"]] / (2 * np.pi)
        fm = stage.teeth[0] * fp
        # the mesh line within 0.5 dB; measured within 0.03 dB
        x = peak_near(sa, fm, sa.resolution_Hz)[1]
        y = peak_near(sb, fm, sb.resolution_Hz)[1]
        assert abs(20 * np.log10(y / x)) < 0.5, (m, fm)
        if scenario != "healthy":
            for f in (fm - fp, fm + fp):
                x = peak_near(sa, f, sa.resolution_Hz)[1]
                y = peak_near(sb, f, sb.resolution_Hz)[1]
                # first sidebands of the faulty gear within 0.5 dB; measured < 0.05 dB
                # (chipped stage 1 carries no fault, its sidebands are numerical noise: skipped)
                if stage.stiffness.faults:
                    assert abs(20 * np.log10(y / x)) < 0.5, (m, f)


def test_fmu_error_stops_the_run_as_partial(fmu_dir):
    # an absurdly light pinion on a stiff bearing: the GearMesh FMU refuses the step as too
    # stiff for it (naming the coupling); the run stops with that message, keeping the samples
    desc = load_description(SYSTEMS / "two_stage_spur")
    s = desc.build("healthy", ["stage2.pinion_mass_kg=1e-6"])
    r = CoSimulation(s, fmu_dir).run(0.05)
    assert r.partial and "stage2" in r.message and "too stiff for this step" in r.message
    assert "pinion.y" in r.message and 0 < r.time.size < 1280
    assert all(np.all(np.isfinite(v)) for v in r.signals.values())


def _line(x, f):
    spec = amplitude_spectrum(x, FS)
    return peak_near(spec, f, spec.resolution_Hz)[1]


def _case(system, scenario):
    return next(c for c in _cases() if c[:2] == (system, scenario))


def test_seed_signatures_hold_under_the_fmi_engine(fmu_dir):
    """The seed fault signatures of tests/literature/test_seed_dynamics.py, from the FMUs."""
    run = lambda system, scen: both(fmu_dir, *_case(system, scen))[1]
    # seed 004: sidebands at GMF2 +/- the intermediate-shaft frequency, broken > chipped > healthy
    gmf2, fmid = 1399.74 * 36 / 100, 1399.74 / 100
    sig = "stage2.pinion.y_acceleration_m_per_s2"
    sb = {s: _line(run("two_stage_spur", s)[sig], gmf2 - fmid) + _line(run("two_stage_spur", s)[sig], gmf2 + fmid)
          for s in ("healthy", "chipped", "broken")}
    assert sb["broken"] > sb["chipped"] > sb["healthy"]
    # seed 000: f_r and its harmonics grow from A6 to A22 (shaft-order lines absent when healthy)
    fr = 200 / 60
    amp = {s: _line(run("helical_spall", s)["mesh.dte_m"], fr) for s in ("healthy", "spall_A6", "spall_A22")}
    assert amp["spall_A22"] > 2 * amp["spall_A6"] > 1e3 * amp["healthy"]
    # seed 001: the 450 +/- 5 Hz sidebands grow with the crack depth
    bev = [_line(run("bevel_crack", s)["mesh.pinion.y_acceleration_m_per_s2"], 445.0)
           + _line(run("bevel_crack", s)["mesh.pinion.y_acceleration_m_per_s2"], 455.0)
           for s in ("healthy", "crack_q0.5", "crack_q1.5", "crack_q2.5", "broken")]
    assert all(b > a for a, b in zip(bev, bev[1:])), bev
    # seed 002: the broken tooth raises the peak DTE acceleration over healthy
    acc = {s: abs(run("helical_breakage", s)["mesh.dte_acceleration_m_per_s2"]).max() for s in ("healthy", "broken")}
    assert acc["broken"] > 1.5 * acc["healthy"]


def _two_stage_with(tmp_path, extra: str) -> Path:
    folder = tmp_path / "two_stage_spur"
    folder.mkdir()
    (folder / "system.toml").write_text((SYSTEMS / "two_stage_spur" / "system.toml").read_text() + extra)
    return folder


def test_fmu_engine_takes_several_faults_and_a_fem_table(fmu_dir, tmp_path):
    """the GearMesh FMU carries what the library carries for a stage: two
    faults on different gears (a crack on the pinion, an off-centre spall on the gear) and a
    tabulated stiffness read from a CSV; both engines agree within 2 % of the DTE's dynamic
    part (as the seed scenarios)."""
    from gearcore.stiffness import RootCrack

    desc0 = load_description(SYSTEMS / "two_stage_spur")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        stage = desc0.build("healthy").stages["stage2"]
    # a FEM-like table: the stage-2 curve of a cracked pinion scaled by 0.8 (a stiffness the
    # potential-energy model cannot give), one revolution, from its CSV
    from gearcore.stiffness import MeshStiffnessModel
    curve = MeshStiffnessModel(stage.pair, stage.stiffness.material, [RootCrack("pinion", 3, 1.0e-3)]).compute(64)
    table = tmp_path / "fem_stage2.csv"
    np.savetxt(table, np.column_stack([curve.pinion_angle, 0.8 * curve.stiffness]), delimiter=",",
               header="pinion_angle_rad,mesh_stiffness_N_per_m", comments="")
    folder = _two_stage_with(tmp_path, f"""
[scenarios.two_faults]
description = "crack on stage-2 pinion tooth 0 and an off-centre spall on gear tooth 5"
[[scenarios.two_faults.fault]]
component = "stage2"
kind = "crack"
gear = "pinion"
tooth = 0
depth_mm = 1.0
[[scenarios.two_faults.fault]]
component = "stage2"
kind = "spall"
gear = "gear"
tooth = 5
profile_extent_mm = 1.0
face_extent_mm = 4.0
face_center_mm = 4.0

[scenarios.fem_table]
description = "stage 2 from a tabulated (FEM) stiffness curve"
[[scenarios.fem_table.fault]]
component = "stage2"
kind = "table"
file = "{table.as_posix()}"
span = "revolution"
""")
    desc = load_description(folder)
    for scen in ("two_faults", "fem_table"):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            system = desc.build(scen)
        cos = CoSimulation(system, fmu_dir).run(0.3, FS)
        assert not cos.partial, cos.message
        ref = ReferenceModel(system).simulate(0.3, FS)
        for m in ("stage1", "stage2"):
            err = dynamic_error(ref.after(0.1)[f"{m}.dte_m"], cos.after(0.1)[f"{m}.dte_m"])
            assert err < 0.02, (scen, m, err)
        if scen == "fem_table":  # the FMU ran the table, not the potential-energy curve:
            # its mean stiffness is 0.8 x the cracked curve's (1 % for the sampled mean)
            k = cos["stage2.stiffness_N_per_m"]
            assert abs(k.mean() / (0.8 * curve.stiffness.mean()) - 1) < 0.01
