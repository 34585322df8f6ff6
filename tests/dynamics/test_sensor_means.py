"""The sensor filter's input: each channel's mean over the RK4 sub-step, delay-compensated.

Checked against a hand computation that shares no code with the kernel: for a linear
oscillator J phi'' = -k phi, one RK4 step is the matrix polynomial
P = I + hA + (hA)^2/2 + (hA)^3/6 + (hA)^4/24 (exact for a linear system), so the discrete
states are P^n x0.  From them the test forms the means the kernel must feed its filter
(docs/architecture.md, "Sensor model"): the acceleration's mean over step n is
(w_n - w_n-1) / h, the angle's is the cubic Hermite integral
(phi_n-1 + phi_n) / 2 + h / 12 (w_n-1 - w_n); the filter takes
11/6 M_n - 7/6 M_n-1 + 1/3 M_n-2.  An identity "filter" (one section b = a = [1, 0, 0])
makes the recorded output that input itself.  h w = 1 is far from small, so a point value
(the former input) differs from the compensated mean by about 10 %, and each coefficient
matters.
"""

from __future__ import annotations

import math
import warnings
from pathlib import Path

import numpy as np

from gearcore.signals.analysis import result_signature
from gearcore.dynamics.components import TorqueLaw
from gearcore.dynamics.coupled import RotorModel
from gearcore.dynamics.description import load_description
from gearcore.dynamics.kernel import Recording
from gearcore.dynamics.reference import ReferenceModel
from gearcore.scenario import mesh_kinematics

J, K = 0.01, 400.0            # kg.m^2, N.m/rad: w = 200 rad/s
W = math.sqrt(K / J)
H = 1.0 / W                   # h w = 1
STEPS = 40


def _kernel_run(identity_filter: bool):
    """The oscillator's recorded outputs, one per RK4 step, through an identity filter or
    with the filter off."""
    rotor = RotorModel(J, TorqueLaw(kind="constant_torque", torque=0.0))
    rotor.set_state([1.0], [0.0])
    rotor.couple(stiffness=np.array([K]), damping=np.array([0.0]), anchor=np.zeros((1, 4)))
    kr = rotor.kernel
    if identity_filter:
        kr.set_sensor(np.array([[1.0, 0.0, 0.0, 1.0, 0.0, 0.0]]), kr.channels_of(rotor._rec, 0))
    rec = Recording(kr, STEPS)
    count, status = kr.run(rotor.y, 0.0, H, 1, STEPS, rec, 0, math.inf)
    assert (count, status) == (STEPS, 0)
    return rec


def _hand_computed():
    a = np.array([[0.0, 1.0], [-K / J, 0.0]])
    ha = H * a
    p = np.eye(2) + ha + ha @ ha / 2 + ha @ ha @ ha / 6 + ha @ ha @ ha @ ha / 24
    x = [np.array([1.0, 0.0])]
    for _ in range(STEPS):
        x.append(p @ x[-1])
    x = np.array(x)                       # rows: [phi_n, w_n], n = 0..STEPS
    phi, w = x[:, 0], x[:, 1]
    acc_mean = np.diff(w) / H              # step n = 1..STEPS
    phi_mean = 0.5 * (phi[:-1] + phi[1:]) + H / 12.0 * (w[:-1] - w[1:])
    start_acc, start_phi = -K / J * phi[0], phi[0]   # the filter starts at rest at the start values

    def compensated(m, start):
        m = np.concatenate([[start, start], m])
        return 11.0 / 6.0 * m[2:] - 7.0 / 6.0 * m[1:-1] + 1.0 / 3.0 * m[:-2]
    return compensated(acc_mean, start_acc), compensated(phi_mean, start_phi), -K / J * phi[1:], phi[1:]


def test_sensor_input_is_the_compensated_sub_step_mean():
    rec = _kernel_run(identity_filter=True)
    acc, phi, acc_point, phi_point = _hand_computed()
    scale = K / J
    # round-off only: the kernel and the hand computation do the same arithmetic in another order
    np.testing.assert_allclose(rec.acc[:, 0], acc, rtol=0, atol=1e-9 * scale)
    np.testing.assert_allclose(rec.y[:, 0], phi, rtol=0, atol=1e-9)
    # and the point values, the former input, are far from it at h w = 1
    assert np.max(np.abs(rec.acc[:, 0] - acc_point)) > 0.05 * scale
    assert np.max(np.abs(rec.y[:, 0] - phi_point)) > 0.05


def test_sensor_off_records_point_values():
    """With sensor_cutoff = 0 (no sections) the outputs are the state's values, no means."""
    rec = _kernel_run(identity_filter=False)
    _, _, acc_point, phi_point = _hand_computed()
    np.testing.assert_allclose(rec.acc[:, 0], acc_point, rtol=0, atol=1e-9 * K / J)
    np.testing.assert_allclose(rec.y[:, 0], phi_point, rtol=0, atol=1e-9)


def _broken_tooth_signature(substeps: int):
    desc = load_description(Path(__file__).resolve().parents[2] / "system_models" / "two_stage_spur")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        model = ReferenceModel(desc.build("broken"))
    r = model.simulate(desc.defaults["duration"], substeps=substeps)
    r.info.update({"default_signal": desc.defaults["signal"], "settle_s": desc.defaults["settle"],
                   "meshes": mesh_kinematics(model)})
    sig = {m.mesh: m for m in result_signature(r).meshes}
    # the spectrum's values in the sideband windows, whether or not the line there is the
    # sideband's own (the analysis reads 0 for those): this checks the spectrum converges
    lines = {(row.harmonic, row.order): row.level_dB for row in sig["stage1"].raw_sidebands}
    return lines, sig["stage2"].indicators["fm4"]


def test_broken_tooth_spectrum_is_converged_at_the_default_sub_step():
    """The lost contact's stiffness jumps no longer fold onto the spectrum at the sub-step
    rate (docs/architecture.md, "RK4 step"): the default 1.65 us (24 per sample) against
    0.275 us (144).  Measured: stage-1 2 x GMF1 -/+ 48 Hz -42.8 / -44.9 dB against -43.4 /
    -45.5 dB, the -37 dB 2 x GMF1 + 3 x 48 Hz 0.24 dB apart, FM4 of stage 2 0.07 % apart; with
    point input to the filter the first two read -25.1 / -25.4 dB (14 and 17 dB off) and with
    uncompensated means FM4 was 3.2 % off.  Bounds: 1 dB (about twice the measured 0.57 dB,
    for lines 2 dB above the -45 dB floor) and 0.5 % (7 x the measured, 1/6 of the delay's)."""
    coarse, fm4_coarse = _broken_tooth_signature(24)
    fine, fm4_fine = _broken_tooth_signature(144)
    for key in ((2, -1), (2, 1), (2, 3)):
        assert abs(coarse[key] - fine[key]) < 1.0, (key, coarse[key], fine[key])
    assert abs(fm4_coarse / fm4_fine - 1.0) < 5e-3, (fm4_coarse, fm4_fine)
