"""The monolithic reference engine against closed forms and conservation laws."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from gearcore.dynamics import Bearing, Connection, GearStage, Load, Motor, Shaft, System, TorqueLaw
from gearcore.dynamics.description import load_description
from gearcore.dynamics.reference import ReferenceModel
from gearcore.geometry import CylindricalPair
from gearcore.stiffness.material import Material
from gearcore.signals import amplitude_spectrum
from gearcore.stiffness import MeshStiffnessModel, TabulatedStiffness


SYSTEM_MODELS = Path(__file__).resolve().parents[2] / "system_models"
STEEL = Material(206.8e9, 0.3)


def spur_pair():
    # seed 004 second stage (Table 2)
    return CylindricalPair.from_teeth((36, 90), 1.5e-3, 15e-3, bore_radius=(10e-3, 15e-3))


def single_stage(speed_rpm=300.0, torque=20.0, dof="torsional", stiffness=None, damping_ratio=0.05,
                 coupling=2e4):
    """Motor - coupling - pinion/gear - coupling - load, the building block of the seeds."""
    model = stiffness or MeshStiffnessModel(spur_pair(), STEEL)
    w = speed_rpm * math.pi / 30
    comps = {
        "motor": Motor(6.63e-3, TorqueLaw("speed_control", speed=w, kp=1.0, ki=20.0)),
        "c_in": Shaft(coupling, 0.1),
        "mesh": GearStage(model, 0.294, 1.79, 1.21e-4, 3.89e-3, dof=dof, mesh_damping_ratio=damping_ratio),
        "c_out": Shaft(coupling, 0.1),
        "load": Load(0.05, TorqueLaw("constant_torque", torque=torque)),
    }
    cons = [("motor.flange", "c_in.flange_a"), ("c_in.flange_b", "mesh.pinion"),
            ("mesh.gear", "c_out.flange_a"), ("c_out.flange_b", "load.flange")]
    if dof == "lateral":
        comps["bp"] = Bearing(6.56e8, 1.8e3)
        comps["bg"] = Bearing(6.56e8, 1.8e3)
        cons += [("mesh.pinion_center", "bp.body"), ("mesh.gear_center", "bg.body")]
    return System("single", comps, tuple(Connection(a, b) for a, b in cons), w)


def test_static_deflection_is_load_over_mean_stiffness():
    system = single_stage(torque=20.0)
    model = ReferenceModel(system)
    rb1, rb2 = system.stages["mesh"].base_radii
    force = 20.0 / rb2  # closed form: load torque over the gear base radius
    assert model.static_mesh_force[0] == pytest.approx(force, rel=1e-9)  # linear solve, round-off only
    lam = model.m_coef[0, :2] @ model.static_q[model.m_idx[0, :2]]
    assert lam == pytest.approx(force / model.m_mean_k[0], rel=1e-9)
    # the speed-controlled motor supplies the load torque referred to the pinion: T rb1/rb2
    assert model.static_source_torque[0] == pytest.approx(20.0 * rb1 / rb2, rel=1e-9)


def test_quasi_static_dte_follows_load_over_stiffness():
    # At 5 rpm the mesh frequency (3 Hz) is far below every mode, so the DTE is the
    # static deflection F / k(theta) at each instant (closed form of a quasi-static spring).
    system = single_stage(speed_rpm=5.0, torque=20.0)
    r = ReferenceModel(system).simulate(0.5, sample_rate=2000.0).after(0.2)
    force = 20.0 / system.stages["mesh"].base_radii[1]
    expected = force / r["mesh.stiffness_N_per_m"]
    # 1 %: the sampled stiffness steps at contact changes are followed within a few ms
    # by the lightly damped torsional mode, whose transient is the only deviation
    core = np.abs(np.diff(r["mesh.stiffness_N_per_m"], prepend=np.nan)) < 1e3
    assert np.median(np.abs(r["mesh.dte_m"][core] / expected[core] - 1.0)) < 0.01


def test_eigenfrequency_of_a_torsional_pair_closed_form():
    # Constant stiffness k and two rotors joined only by the mesh: the non-rigid mode is
    # w^2 = k (rb1^2/J1 + rb2^2/J2).  Build a pair with no couplings by making the
    # couplings extremely soft, so their modes sit near 0 Hz.
    k = 3.0e8
    table = TabulatedStiffness(np.linspace(0, 2 * math.pi / 36, 16, endpoint=False), np.full(16, k))
    model = MeshStiffnessModel(spur_pair(), STEEL, [table])
    system = single_stage(stiffness=model, coupling=1e-3)
    ref = ReferenceModel(system)
    rb1, rb2 = system.stages["mesh"].base_radii
    expected = math.sqrt(k * (rb1 ** 2 / 1.21e-4 + rb2 ** 2 / 3.89e-3)) / (2 * math.pi)
    assert ref.linearized_modes()[-1] == pytest.approx(expected, rel=1e-6)  # eigensolver round-off


def test_free_vibration_rings_at_the_eigenfrequencies():
    # Constant mesh stiffness, started from the static state with a speed kick on the
    # pinion: the response rings at the modes of the mean-stiffness linear system
    # (torsional variant, light damping, so every mode rings through the record).
    from scipy.signal import find_peaks

    k = 3.0e8
    table = TabulatedStiffness(np.linspace(0, 2 * math.pi / 36, 16, endpoint=False), np.full(16, k))
    system = single_stage(stiffness=MeshStiffnessModel(spur_pair(), STEEL, [table]),
                          damping_ratio=0.002)
    ref = ReferenceModel(system)
    ref.operating_speed[ref.index["mesh.pinion.phi"]] += 0.5  # rad/s kick
    r = ref.simulate(0.5)
    spec = amplitude_spectrum(r["mesh.dte_m"], r.sample_rate)
    peaks, _ = find_peaks(spec.amplitude, prominence=1e-4 * spec.amplitude.max())
    found = spec.frequency_Hz[peaks]
    for mode in ref.linearized_modes():
        # 1 % + 2 bins: damped frequencies of <= 2 % damped modes lie within 0.02 % of
        # w_n; the rest is the 2 Hz spectral resolution
        assert np.min(np.abs(found - mode)) <= 0.01 * mode + 2 * spec.resolution_Hz, (mode, found)


@pytest.fixture(scope="module")
def two_stage():
    return load_description(SYSTEM_MODELS / "two_stage_spur")


@pytest.mark.parametrize("scenario,tolerance", [
    # healthy: smooth parametric excitation; 0.5 % of the dissipated energy is RK4 round-off
    # over the stiffness table's kinks (measured 0.18 %)
    ("healthy", 0.005),
    # broken: after the gap of the missing tooth (k = 0, the DTE grows to ~25x its static
    # value) the next pair re-engages with k stepping 0 -> 1.3e8 N/m inside one 31 us
    # table interval, an impact that RK4 at 3.9 us resolves to ~1.3 % (0.4 % at 1 us)
    ("broken", 0.02),
])
@pytest.mark.filterwarnings("ignore:stage2. no tooth pair is in contact")
def test_energy_balance_over_a_run(two_stage, scenario, tolerance):
    # plain samples: the energy integrals are states, while the sensor filter would smooth the
    # velocities and deflections the mechanical energy is computed from
    r = ReferenceModel(two_stage.build(scenario)).simulate(0.3, sensor_cutoff=0)
    e = r["energy.mechanical_J"]
    budget = r["energy.source_J"] - r["energy.dissipated_J"] + r["energy.excitation_J"]
    error = np.abs((e - e[0]) - budget).max()
    assert error < tolerance * r["energy.dissipated_J"][-1]


def test_step_convergence(two_stage):
    system = two_stage.build("chipped")
    fine = ReferenceModel(system).simulate(0.2, substeps=40).after(0.1)
    coarse = ReferenceModel(system).simulate(0.2).after(0.1)
    for mesh in ("stage1", "stage2"):
        a, b = fine[f"{mesh}.dte_m"], coarse[f"{mesh}.dte_m"]
        rel = np.sqrt(np.mean((a - b) ** 2)) / np.sqrt(np.mean((a - a.mean()) ** 2))
        # 1 % of the dynamic part: default step 3.26 us vs 0.98 us (RK4, error ~ h^4 where
        # the stiffness is smooth, ~h at its contact-change kinks)
        assert rel < 0.01, (mesh, rel)


def test_divergence_stops_with_a_partial_result(two_stage):
    # One RK4 step per 1 kHz sample: h w = 1e-3 * 8e4 >> 2.8, the RK4 stability limit
    r = ReferenceModel(two_stage.build("healthy")).simulate(0.2, sample_rate=1000.0, substeps=1)
    assert r.partial and "diverged" in r.message
    assert r.time.size < 200
    for v in r.signals.values():
        assert np.all(np.isfinite(v))
