"""The demo's and analyze's quantities from both engines: every mesh line, sideband
and condition indicator that ``gearcosim demo`` and ``gearcosim analyze`` print, for the
acceleration, DTE and force, within 0.5 dB between the FMU co-simulation and the reference
engine, healthy and chipped.

A sideband below its floor (:func:`gearcore.signals.analysis.sideband_floor_dB`: 45 dB under its
mesh line, or the line's own window leakage) prints as ``< floor`` in both tables and is no
converged physics (docs/architecture.md, "Noise floor of the printed table"); there both
engines must print the floor.  SLF and SER likewise.  0.5 s runs (0.4 s after the settling
time) show the same effects as the demo's 1 s: at one communication step per sample the
healthy ER is 0.8 dB off, and with the former 3.3 us RK4 step the chipped GMF2 +/- 14 Hz
sidebands are 3-6 dB off the converged value in both engines alike.
"""

from __future__ import annotations

import functools
import math

import pytest

from gearcore.signals.analysis import result_signature
from gearcore.app.cli import _signature_table
from gearcore.scenario import run_scenario

DURATION = 0.5
SIGNALS = ("stage2.pinion.y_acceleration_m_per_s2", "stage1.dte_m", "stage2.dte_m", "stage2.force_N")


@functools.lru_cache(maxsize=None)
def _runs(fmu_dir, scenario):
    ref = run_scenario("two_stage_spur", scenario, "reference", DURATION)
    cos = run_scenario("two_stage_spur", scenario, "fmi", DURATION, fmu_dir=fmu_dir)
    assert not cos.partial, cos.message
    return ref, cos


def _db(a, b):
    return 20.0 * math.log10(abs(b) / abs(a))


@pytest.mark.parametrize("scenario", ["healthy", "chipped"])
def test_demo_and_analyze_quantities_agree_within_half_a_dB(fmu_dir, scenario):
    ref, cos = _runs(fmu_dir, scenario)
    for signal in SIGNALS:
        a, b = result_signature(ref, signal), result_signature(cos, signal)  # analyze's defaults
        for ma in a.meshes:
            mb = b.mesh(ma.mesh)
            for r in ma.sidebands:
                k, n = r.harmonic, r.order
                where = (signal, ma.mesh, k, n)
                # the same floor (the same record), and both above it or both below
                assert ma.floor_dB(n) == mb.floor_dB(n), where
                if ma.resolved(k, n) and mb.resolved(k, n):
                    assert abs(_db(ma.line(k, n), mb.line(k, n))) < 0.5, where
                elif ma.resolved(k, n) or mb.resolved(k, n):  # only a reading at the floor may flip
                    for s in (ma, mb):
                        assert _db(s.line(k, 0), s.line(k, n)) < s.floor_dB(n) + 0.5, (where, r.level_dB)
            for key, v in ma.indicators.items():
                where = (signal, ma.mesh, key)
                w = mb.indicators[key]
                if ma.indicator_resolved(key) and mb.indicator_resolved(key):
                    assert abs(_db(v, w)) < 0.5, (where, v, w)
                elif ma.indicator_resolved(key) or mb.indicator_resolved(key):
                    floor = ma.indicator_floors[key]
                    assert max(_db(floor, v), _db(floor, w)) < 0.5, (where, v, w, floor)


def test_demo_table_prints_the_fault_and_floors_the_rest(fmu_dir):
    sig = {s: result_signature(_runs(fmu_dir, s)[1]) for s in ("healthy", "chipped")}
    table = _signature_table(sig)
    rows = {line[:44].strip(): line[44:].split("  ") for line in table.splitlines()[2:-1]}
    cells = {k: [c.strip() for c in v if c.strip()] for k, v in rows.items()}
    # healthy: no first sideband stands above the floor; chipped: the stage-2 pinion's do
    for side in ("-1", "+1"):
        for k in (1, 2):
            h, c = cells[f"stage2 {k} x GMF {side} x pinion shaft"]
            assert h.startswith("< ") and h.endswith(" dB"), (k, side, h)
            assert not c.startswith("<"), (k, side, c)
    # SER: the chipped tooth's sidebands stand above the floor (the healthy SER of this short
    # record, 5 revolutions, holds what the TSA has not yet averaged out; floored at 1 s)
    assert not cells["stage2 ser"][1].startswith("<")
