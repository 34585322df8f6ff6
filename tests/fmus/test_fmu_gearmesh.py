"""GearMesh FMU against gearcore's StageModel (same engine) and a quasi-static closed form.

Pairs: seed 004 stage 2 spur 36/90 (lateral), seed 000 helical 25/31 (helical6), seed 001
straight bevel 18/36 (bevel8), each healthy and with its seed's fault, as in examples/*.toml.
The FMU is driven for 0.1 s at the seed-004 sampling rate (1/25600 s) with constant
balanced torques (pinion.tau = T r_b1 / r_b2, gear.tau = -T) and bearings computed by the
test, f = -(k x + c v), passed with their partials (center.c = k, center.d = c: exact
linear-implicit coupling).  The reference StageModel, built here from the same GearStage,
is advanced with the same inputs; both run the same compiled kernel on the same numbers.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from gearcore.dynamics.components import GearStage
from gearcore.dynamics.coupled import StageModel
from gearcore.geometry import BevelPair, CylindricalPair
from gearcore.stiffness.material import Material
from gearcore.stiffness import MeshStiffnessModel, RootCrack, Spall, ToothBreakage

MM = 1e-3
DEG = math.pi / 180
H = 1.0 / 25600          # seed 004 sampling rate
STEPS = 2560             # 0.1 s
K_B, C_B = 6.56e8, 1.8e3  # seed 004 Table 3 bearing stiffness and damping
RHO = 7850.0             # steel density, kg/m^3 (solid-disc masses of the seed 000/001 gears)


def _disc(d, b):
    """Mass and polar inertia of a solid steel disc of diameter d and width b."""
    m = RHO * math.pi * (d / 2) ** 2 * b
    return m, m * (d / 2) ** 2 / 2


def _spur():
    # seed 004 Table 2 stage 2 and the FMU's declared seed-004 masses/inertias
    return dict(params={"kind": "spur", "module": 1.5 * MM, "face_width": 15 * MM,
                        "pressure_angle": 20 * DEG, "helix_angle": 0.0,
                        "pinion.teeth": 36, "gear.teeth": 90,
                        "pinion.bore_radius": 10 * MM, "gear.bore_radius": 15 * MM,
                        "youngs_modulus": 206.8e9, "dof": "lateral",
                        "pinion.mass": 0.294, "gear.mass": 1.79,
                        "pinion.inertia": 1.21e-4, "gear.inertia": 3.89e-3},
                pair=lambda: CylindricalPair.from_teeth((36, 90), 1.5 * MM, 15 * MM, 20 * DEG, 0.0, (0.0, 0.0),
                                                        1.0, 1.25, 0.38, (10 * MM, 15 * MM)),
                material=Material(206.8e9, 0.3), torque=28.448, w1=87.947)  # seed 004 operating point


def _helical():
    beta = 22.5 * DEG
    alpha_n = math.atan(math.tan(20 * DEG) * math.cos(beta))  # seed 000: transverse 20 deg
    (m1, j1), (m2, j2) = _disc(25 * 3 * MM / math.cos(beta), 30 * MM), _disc(31 * 3 * MM / math.cos(beta), 30 * MM)
    return dict(params={"kind": "helical", "module": 3 * MM, "face_width": 30 * MM,
                        "pressure_angle": alpha_n, "helix_angle": beta,
                        "pinion.teeth": 25, "gear.teeth": 31,
                        "pinion.bore_radius": 15 * MM, "gear.bore_radius": 15 * MM,
                        "youngs_modulus": 210e9, "dof": "helical6",
                        "pinion.mass": m1, "gear.mass": m2, "pinion.inertia": j1, "gear.inertia": j2},
                pair=lambda: CylindricalPair.from_teeth((25, 31), 3 * MM, 30 * MM, alpha_n, beta, (0.0, 0.0),
                                                        1.0, 1.25, 0.38, (15 * MM, 15 * MM)),
                material=Material(210e9, 0.3), torque=100.0, w1=100.0)


def _bevel():
    (m1, j1), (m2, j2) = _disc(18 * 4.25 * MM, 27.66 * MM), _disc(36 * 4.25 * MM, 27.66 * MM)
    return dict(params={"kind": "bevel", "module": 4.25 * MM, "face_width": 27.66 * MM,
                        "pressure_angle": 20 * DEG, "shaft_angle": 90 * DEG,
                        "pinion.teeth": 18, "gear.teeth": 36,
                        "pinion.bore_radius": 12 * MM, "gear.bore_radius": 25 * MM,
                        "youngs_modulus": 206.8e9, "dof": "bevel8",
                        "pinion.mass": m1, "gear.mass": m2, "pinion.inertia": j1, "gear.inertia": j2},
                pair=lambda: BevelPair((18, 36), 4.25 * MM, 27.66 * MM, 20 * DEG, 90 * DEG, (0.0, 0.0),
                                       (1.0, 1.0), (1.25, 1.25), (0.38, 0.38), (12 * MM, 25 * MM)),
                material=Material(206.8e9, 0.3), torque=100.0, w1=100.0)


PAIRS = {"spur": _spur, "helical": _helical, "bevel": _bevel}
FAULTS = {  # the seeds' faults, FMU parameters and the same gearcore objects
    "spur": ({"fault[0].kind": "breakage", "fault[0].gear": "pinion", "fault[0].tooth": 0},
             lambda: [ToothBreakage("pinion", 0)]),
    "helical": ({"fault[0].kind": "spall", "fault[0].gear": "pinion", "fault[0].tooth": 0,
                 "fault[0].profile_extent": 2 * MM, "fault[0].face_extent": 22 * MM, "fault[0].profile_center": 0.0},
                lambda: [Spall("pinion", 0, 2 * MM, 22 * MM, 0.0)]),
    "bevel": ({"fault[0].kind": "crack", "fault[0].gear": "pinion", "fault[0].tooth": 0,
               "fault[0].depth": 1.5 * MM, "fault[0].angle": 45 * DEG},
              lambda: [RootCrack("pinion", 0, 1.5 * MM, 45 * DEG)]),
}
def _case(pair: str, faulty: bool, w1: float | None = None):
    spec = PAIRS[pair]()
    params = dict(spec["params"])
    # every parameter that the reference also receives, set explicitly on the FMU
    params.update({"poisson_ratio": 0.3, "pinion.addendum_coefficient": 1.0,
                   "gear.addendum_coefficient": 1.0, "pinion.dedendum_coefficient": 1.25,
                   "gear.dedendum_coefficient": 1.25, "pinion.rack_tip_radius_coefficient": 0.38,
                   "gear.rack_tip_radius_coefficient": 0.38, "pinion.profile_shift": 0.0,
                   "gear.profile_shift": 0.0, "slices": 0, "points_per_mesh": 64, "mesh_damping": 0.0,
                   "mesh_damping_ratio": 0.05, "mesh_damping_factor": 0.0, "backlash": 0.0,
                   "te_amplitude": 0.0, "friction": 0.0, "fault[0].kind": "none",
                   "sensor_cutoff": 0.0})  # plain values: StageModel here runs without a sensor
    faults = []
    if faulty:
        params.update(FAULTS[pair][0])
        faults = FAULTS[pair][1]()
    model = MeshStiffnessModel(spec["pair"](), spec["material"], faults, None)
    stage = GearStage(model, params["pinion.mass"], params["gear.mass"], params["pinion.inertia"],
                      params["gear.inertia"], dof=params["dof"], mesh_damping=0.0, mesh_damping_ratio=0.05,
                      mesh_damping_factor=0.0, backlash=0.0, te_amplitude=0.0, friction=0.0,
                      points_per_mesh=64)
    z1, z2 = stage.teeth
    w1 = spec["w1"] if w1 is None else w1
    params.update({"pinion.w_start": w1, "gear.w_start": w1 * z1 / z2, "pinion.phi_start": 0.0,
                   "gear.phi_start": 0.0})
    for g in ("pinion", "gear"):
        params.update({f"{g}_center.{a}_start": 0.0 for a in "xyz"})
    return params, stage, spec["torque"]


def _run(slave, params, stage, T, compare=True):
    """Drive the FMU (and the reference) 0.1 s; returns FMU dte, force, stiffness per step."""
    rb1, rb2 = stage.base_radii
    fmu = slave("GearMesh")
    inputs = {"pinion.tau": T * rb1 / rb2, "gear.tau": -T}
    ref = StageModel(stage)
    trans = [d.name.split(".")[1:] for d in ref.dofs[2:]]  # [gear, axis] of each translation
    if trans:  # the bearings as compliances: the FMU computes their force inside the step
        inputs.update({f"{g}_center.{x}": v for g in ("pinion", "gear") for x, v in (("c", K_B), ("d", C_B))})
    fmu.initialize({**params, **inputs})
    q0, v0 = np.zeros(ref.n), np.zeros(ref.n)
    v0[0], v0[1] = params["pinion.w_start"], params["gear.w_start"]
    ref.set_state(q0, v0)
    out_mesh = [fmu.vr(n) for n in ("dte", "force", "stiffness")]
    f = np.zeros(ref.n)
    f[0], f[1] = T * rb1 / rb2, -T
    kk = np.zeros(ref.n)
    cc = np.zeros(ref.n)
    kk[2:], cc[2:] = K_B, C_B
    got = np.empty((STEPS, 3))
    want = np.empty((STEPS, 3))
    for i in range(STEPS):
        fmu.step(H)
        got[i] = fmu.fmu.getReal(out_mesh)
        if compare:
            ref.advance(H, f, kk, cc)
            want[i] = ref.mesh[[0, 1, 2]]
    return got, (want if compare else None)


def _rel_rms(a, b):
    return float(np.sqrt(np.mean((a - b) ** 2)) / np.sqrt(np.mean(b ** 2)))


@pytest.mark.parametrize("faulty", [False, True], ids=["healthy", "faulty"])
@pytest.mark.parametrize("pair", list(PAIRS))
def test_gearmesh_fmu_equals_stage_model(slave, pair, faulty):
    params, stage, T = _case(pair, faulty)
    got, want = _run(slave, params, stage, T)
    assert np.all(np.isfinite(got))
    assert want[:, 1].mean() > 0  # a loaded mesh, not a trivial run
    if (pair, faulty) == ("spur", True):
        # contact ratio 36/90 < 2: where the broken tooth alone would carry, no tooth touches
        assert np.any(want[:, 2] == 0)
    # same engine, same inputs, same arithmetic: only accidental non-determinism could differ
    assert _rel_rms(got[:, 0], want[:, 0]) < 1e-9   # DTE
    assert _rel_rms(got[:, 1], want[:, 1]) < 1e-9   # mesh force
    assert _rel_rms(got[:, 2], want[:, 2]) < 1e-9   # mesh stiffness


@pytest.mark.parametrize("pair", list(PAIRS))
def test_gearmesh_quasi_static_dte(slave, pair):
    # At a mesh frequency far below the mesh resonance the DTE follows the static
    # deflection lambda = F / k(theta) with F = T / r_b2 (torque balance of the gear).
    # 0.1 s spans exactly two mesh periods (z1 w1 t = 2 * 2 pi) at constant speed, so the
    # mean over the steps is the mean over the mesh cycle: mean(DTE) = F mean(1/k), which
    # exceeds F / mean(k) by the Jensen gap mean(k) mean(1/k) - 1 (6 % spur, < 1 % helical).
    spec = PAIRS[pair]()
    z1 = spec["params"]["pinion.teeth"]
    w1 = 2 * (2 * math.pi / z1) / (STEPS * H)   # 3.5, 5.0, 7.0 rad/s
    params, stage, T = _case(pair, faulty=False, w1=w1)
    got, _ = _run(slave, params, stage, T, compare=False)
    dte, k = got[:, 0], got[:, 2]
    F = T / stage.base_radii[1]
    mean_dte = dte.mean()
    jensen = k.mean() * np.mean(1 / k) - 1
    # the start-up transient (zeta = 0.05 at a few kHz) decays within ~2 ms and oscillates
    # about the static line: 1 % covers its share of the mean
    assert mean_dte == pytest.approx(F * np.mean(1 / k), rel=0.01)
    assert abs(mean_dte / (F / k.mean()) - 1) <= jensen + 0.01
    assert 0 <= jensen < 0.08
