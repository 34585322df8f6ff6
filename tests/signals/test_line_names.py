"""Sidebands read at their own frequency, and lines named by every family they belong to
(gearcore.signals.analysis.signature on closed-form signals)."""

from __future__ import annotations

import numpy as np

from gearcore.signals.analysis import signature
from gearcore.dataset.store import signature_columns

FS, T = 1000.0, 2.0          # 0.5 Hz bins
FM, FR = 100.0, 10.0         # mesh A: 10 teeth on a 10 Hz pinion shaft
# on-bin lines read their amplitude up to the Hann sidelobes of the others, at least 20 bins
# away: 1 / (pi d (d^2 - 1)) < 4e-5 of the strongest
TOL = 4e-5


def _x(lines):
    t = np.arange(int(FS * T)) / FS
    return sum(a * np.cos(2 * np.pi * f * t) for f, a in lines)


def _mesh(fm, fr, faults=()):
    return {"mesh_frequency_Hz": fm, "pinion_shaft_Hz": fr, "gear_shaft_Hz": fr / 2, "teeth": [int(fm / fr), 20],
            "faults": list(faults), "shaft": "pinion"}


def test_a_neighbour_line_is_not_read_as_a_sideband():
    # a line 1.3 bins below GMF1 - 2 x shaft (80 Hz): the old one-bin window read its flank
    # (-6.6 dB of the carrier) as the sideband; the true sideband at +1 (on a bin, Hann:
    # exact amplitude) reads 0.1 of the carrier
    x = _x([(FM, 1.0), (80.0 - 0.65, 0.5), (FM + FR, 0.1)])
    m = signature(x, FS, {"A": _mesh(FM, FR)}).mesh("A")
    assert m.line(1, -2) == 0.0 and not m.resolved(1, -2)
    assert "no line of its own: the peak at 79.3" in m.names[(1, -2)][1]
    assert abs(m.line(1, 1) - 0.1) < TOL      # on-bin Hann line: the amplitude, to rounding
    assert abs(m.line(1, 0) - 1.0) < TOL
    cols = signature_columns(signature(x, FS, {"A": _mesh(FM, FR)}).as_dict())
    assert cols["A.gmf1-2"] == 0.0 and abs(cols["A.gmf1+1"] - 0.1) < TOL  # the same table


def test_a_line_of_two_families_is_reported_once_with_both_names():
    # mesh B's carrier (110 Hz) is mesh A's GMF1 + 1 x shaft; mesh B's pinion (5.5 Hz) is
    # faulty, so 110 Hz is also its 20th harmonic
    x = _x([(FM, 1.0), (110.0, 0.3), (220.0, 0.2), (115.5, 0.01)])
    sig = signature(x, FS, {"A": _mesh(FM, FR), "B": _mesh(110.0, 5.5, [{"gear": "pinion"}])})
    a, b = sig.mesh("A"), sig.mesh("B")
    # reported once, as B's carrier (its sidebands' reference), with A's name too; A's row
    # reads 0 and says where the line is
    assert b.names[(1, 0)] == ["B GMF1", "A GMF1 + 1 x pinion shaft"]
    assert abs(b.line(1, 0) - 0.3) < TOL
    assert a.line(1, 1) == 0.0 and a.names[(1, 1)] == ["A GMF1 + 1 x pinion shaft", "reported as B GMF1"]
    assert a.names[(2, 2)] == ["A GMF2 + 2 x pinion shaft", "reported as B GMF2"]
    # B's own sideband at 115.5 Hz is read (A's GMF1 + 1.55 x shaft is no line of A's)
    assert abs(b.line(1, 1) - 0.01) < TOL
    text = sig.format()
    assert "A GMF1 + 1 x pinion shaft" in text.split("mesh B")[1]
