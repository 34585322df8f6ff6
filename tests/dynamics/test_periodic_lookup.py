"""The periodic table lookup of the mesh stiffness (gearcore.dynamics.laws), compiled.

Closed forms: a table of n nodes ``step`` apart over ``period = n step``, read at an angle
between two nodes, gives those nodes and the fraction between them, the same one period
(or any whole number of periods) on, before and behind.  A non-finite angle (a state that
has left the finite numbers inside an RK4 step, before the kernel's end-of-step check sees
it) must give a node of the table, not an index outside it (a read of other memory).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from gearcore.dynamics.laws import periodic_lookup, periodic_position

N, STEP = 8, 0.25
PERIOD = N * STEP


@pytest.mark.parametrize("turns", [0, 1, 7, -1, -3])
def test_position_and_value(turns):
    i, j, f = periodic_position(N, STEP, PERIOD, 2.3 * STEP + turns * PERIOD)
    assert (i, j) == (2, 3)
    assert f == pytest.approx(0.3, abs=1e-12)  # rounding of angle and period only
    i, j, f = periodic_position(N, STEP, PERIOD, 7.5 * STEP + turns * PERIOD)
    assert (i, j) == (7, 0)                  # the last segment wraps to the first node
    tab = np.arange(1.0, N + 1.0)[None, :] * 10.0
    value, slope = periodic_lookup(tab, 0, N, PERIOD, 2.5 * STEP + turns * PERIOD)
    assert value == pytest.approx(35.0, abs=1e-9)
    assert slope == pytest.approx(10.0 / STEP, abs=1e-9)


@pytest.mark.parametrize("angle", [math.nan, math.inf, -math.inf])
def test_non_finite_angle_stays_in_the_table(angle):
    i, j, _ = periodic_position(N, STEP, PERIOD, angle)
    assert 0 <= i < N and 0 <= j < N
