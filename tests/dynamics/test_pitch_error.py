"""Random per-tooth pitch error: the excitation function against a hand computation, the
seeded deviations, and the shaft-order lines of a run against the deviations' Fourier
coefficients."""

from __future__ import annotations

import math

import numpy as np
import pytest

from gearcore.dynamics import Connection, GearStage, Load, Motor, Shaft, System, TorqueLaw
from gearcore.dynamics.assembly import TE_COLUMNS, mesh_arrays
from gearcore.dynamics.laws import pitch_error
from gearcore.dynamics.reference import ReferenceModel
from gearcore.geometry import CylindricalPair
from gearcore.stiffness import MeshStiffnessModel, TabulatedStiffness
from gearcore.stiffness.material import Material

STEEL = Material(206.8e9, 0.3)
ZP, ZG = 36, 90


def _row(zp, zg, pinion=(), gear=()):
    """A transmission-error row as the kernel holds it, written out by hand."""
    row = np.zeros((1, TE_COLUMNS + zp + zg))
    row[0, 3:5] = zp, zg
    for j, e in pinion:
        row[0, TE_COLUMNS + j] = e
    for j, e in gear:
        row[0, TE_COLUMNS + zp + j] = e
    return row


def test_one_tooth_deviation_is_e_at_that_tooth_over_its_pitch():
    """Pinion of 4 teeth, only tooth 2 off by e = 3 um: tooth j sits at 2 pi j / 4, so
    e(theta) = e (1 - |theta - pi| / (pi / 2)) within a pitch of pi, 0 elsewhere, periodic in
    2 pi; de/dt = e'(theta) omega.  A 6-tooth gear's tooth 5 off by -2 um adds at its own
    angle.  Exact: linear interpolation in a table (round-off only, 1e-18 m)."""
    e, p = 3e-6, math.pi / 2
    row = _row(4, 6, pinion=[(2, e)])
    pe = pitch_error.py_func
    for theta, want, slope in [(math.pi, e, 0.0), (math.pi - p / 3, 2 * e / 3, e / p), (math.pi + p / 4, 0.75 * e, -e / p),
                               (math.pi / 2 + 1e-3, 1e-3 / p * e, e / p), (0.3, 0.0, 0.0), (1.75 * math.pi, 0.0, 0.0),
                               (math.pi + 2 * math.pi * 3, e, 0.0), (-math.pi - p / 3, 2 * e / 3, e / p)]:
        v, vd, vdd = pe(row, 0, theta, 7.0, 2.0, 0.0, 5.0, 0.0)
        assert v == pytest.approx(want, abs=1e-18)
        if theta != math.pi and theta % (2 * math.pi) != math.pi:   # the kink itself: either slope
            assert vd == pytest.approx(slope * 7.0, rel=1e-12, abs=1e-18)
            assert vdd == pytest.approx(slope * 2.0, rel=1e-12, abs=1e-18)
    both = _row(4, 6, pinion=[(2, e)], gear=[(5, -2e-6)])
    v, _, _ = pe(both, 0, math.pi, 0.0, 0.0, 2 * math.pi * 5 / 6, 0.0, 0.0)
    assert v == pytest.approx(e - 2e-6, abs=1e-18)
    v, vd, _ = pe(both, 0, 0.0, 0.0, 0.0, 2 * math.pi * 5 / 6 + 0.5 * math.pi / 3, 4.0, 0.0)
    assert v == pytest.approx(-1e-6, abs=1e-18)
    assert vd == pytest.approx(2e-6 / (math.pi / 3) * 4.0, rel=1e-12)
    assert pe(_row(0, 0), 0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0) == (0.0, 0.0, 0.0)


def _stage(**kw):
    pair = CylindricalPair.from_teeth((ZP, ZG), 1.5e-3, 15e-3, bore_radius=(10e-3, 15e-3))
    return GearStage(MeshStiffnessModel(pair, STEEL), 0.294, 1.79, 1.21e-4, 3.89e-3, **kw)


def test_seeded_deviations_have_the_given_rms_and_reach_the_kernel_row():
    st = _stage(pinion_pitch_error_rms=4e-6, gear_pitch_error_rms=1e-6, pitch_error_seed=7)
    dp, dg = st.pitch_deviations()
    assert (dp.size, dg.size) == (ZP, ZG)
    # the RMS as declared (scaled to it: round-off only) about a zero mean
    assert math.sqrt(np.mean(dp ** 2)) == pytest.approx(4e-6, rel=1e-12) and abs(dp.mean()) < 1e-18
    assert math.sqrt(np.mean(dg ** 2)) == pytest.approx(1e-6, rel=1e-12) and abs(dg.mean()) < 1e-18
    # seeded: the same again, another seed another pattern
    np.testing.assert_array_equal(dp, _stage(pinion_pitch_error_rms=4e-6, pitch_error_seed=7).pitch_deviations()[0])
    assert not np.allclose(dp, _stage(pinion_pitch_error_rms=4e-6, pitch_error_seed=8).pitch_deviations()[0])
    a = mesh_arrays({"mesh": st}, {f"mesh.{g}.phi": i for i, g in enumerate(("pinion", "gear"))})
    np.testing.assert_array_equal(a["m_te"][0, 3:5], [ZP, ZG])
    np.testing.assert_array_equal(a["m_te"][0, TE_COLUMNS:TE_COLUMNS + ZP], dp)
    np.testing.assert_array_equal(a["m_te"][0, TE_COLUMNS + ZP:], dg)
    none = mesh_arrays({"mesh": _stage()}, {"mesh.pinion.phi": 0, "mesh.gear.phi": 1})["m_te"]
    assert none.shape == (1, TE_COLUMNS) and not none[0, 3:].any()   # no pitch error: nothing read


def _order_amplitudes(dev, orders):
    """Single-sided amplitudes of the shaft orders n of the linear interpolation of ``dev``
    over a revolution (closed form): 2 |(1/z) sum_j e_j exp(-i 2 pi n j / z)| sinc^2(pi n / z),
    the DFT of the nodes times the hat function's transform."""
    z = dev.size
    j = np.arange(z)
    out = []
    for n in orders:
        c = np.sum(dev * np.exp(-2j * np.pi * n * j / z)) / z
        x = math.pi * n / z
        out.append(2 * abs(c) * (math.sin(x) / x) ** 2)
    return np.array(out)


def test_run_shows_shaft_order_lines_of_the_deviations_fourier_coefficients():
    """A torsional stage at 60 rpm (pinion 1 Hz, gear 0.4 Hz), constant mesh stiffness, both
    gears with a random pitch error.  Far below every mode (the lowest, the mesh mode, is at
    kHz) the mesh force stays at the load's, so lambda = F / k is constant and the
    kinematic transmission error's rate r_bp w_p - r_bg w_g = lambda_dot + e_dot carries
    e_dot alone: at the pinion's order n a line of amplitude n w_p A_n, at the gear's order m
    one of m w_g A'_m, A the deviations' Fourier amplitudes (closed form above).

    Over 5 s (5 pinion and 2 gear revolutions, so every order is on a bin of the rectangular
    window) the lines match to 1e-3 (measured: 3.3e-4 on the weakest line, pinion order 2,
    1e-4 on the others): the residue is the mesh deflection's own rate, the inertial change
    of the force, (w / w_mode)^2 small.  The speeds go through the sensor's low-pass
    (300 Hz): each tooth's kink in e(theta) rings the kHz mesh mode, which plain 1 kHz
    samples alias onto the shaft orders (1.4 % off measured).  Without the pitch error
    those bins are below 1e-6 of the lines."""
    w = 2 * math.pi
    table = TabulatedStiffness(np.linspace(0, 2 * math.pi / ZP, 16, endpoint=False), np.full(16, 3e8))

    def run(**kw):
        pair = CylindricalPair.from_teeth((ZP, ZG), 1.5e-3, 15e-3, bore_radius=(10e-3, 15e-3))
        st = GearStage(MeshStiffnessModel(pair, STEEL, [table]), 0.294, 1.79, 1.21e-4, 3.89e-3,
                       mesh_damping_ratio=0.05, **kw)
        comps = {"motor": Motor(6.63e-3, TorqueLaw("speed_control", speed=w, kp=1.0, ki=20.0)),
                 "c_in": Shaft(2e4, 0.1), "mesh": st, "c_out": Shaft(2e4, 0.1),
                 "load": Load(0.05, TorqueLaw("constant_torque", torque=20.0))}
        cons = [("motor.flange", "c_in.flange_a"), ("c_in.flange_b", "mesh.pinion"),
                ("mesh.gear", "c_out.flange_a"), ("c_out.flange_b", "load.flange")]
        system = System("single", comps, tuple(Connection(a, b) for a, b in cons), w)
        r = ReferenceModel(system).simulate(6.0, sample_rate=1000.0).after(1.0)
        rb1, rb2 = st.base_radii
        v = rb1 * r["mesh.pinion.speed_rad_per_s"] - rb2 * r["mesh.gear.speed_rad_per_s"]
        spec = np.abs(np.fft.rfft(v - v.mean())) * 2 / v.size
        return st, spec, np.fft.rfftfreq(v.size, 1e-3)

    st, spec, f = run(pinion_pitch_error_rms=5e-6, gear_pitch_error_rms=3e-6, pitch_error_seed=3)
    dp, dg = st.pitch_deviations()
    wp, wg = w, w * ZP / ZG
    for dev, rate, orders in ((dp, wp, (1, 2, 3, 4)), (dg, wg, (1, 2, 3, 4))):
        if dev is dp:
            orders = (1, 3)          # pinion orders 2, 4 fall on gear orders 5, 10
        want = _order_amplitudes(dev, orders) * np.array(orders) * rate
        bins = [int(round(n * rate / (2 * math.pi) / (f[1] - f[0]))) for n in orders]
        np.testing.assert_allclose(spec[bins], want, rtol=1e-3)
    _, clean, _ = run()
    assert clean[bins].max() < 1e-6 * want.min()
