"""The master's compiled loop of FMI calls (gearcore.fmi.steploop), against fake FMUs.

Each "FMU function" here is a ctypes callback that records its call, so the test sees the
exact sequence a communication step makes: the transfers (a get and a set each), the
gets into the gathered buffer, the sets from it (each value from its index), the steps
with their times; and that a call returning more than fmi2Warning stops the loop at that
call and names it.  The same loop against the real FMUs gives our master's results bit
for bit as the Python loop gave them (compared once over every system model's scenarios);
tests/cosim pins those results against the reference engine.
"""

from __future__ import annotations

import ctypes

import numpy as np
import pytest

from gearcore.fmi import steploop as L

VALUES = ctypes.CFUNCTYPE(ctypes.c_int, ctypes.c_void_p, ctypes.POINTER(ctypes.c_uint), ctypes.c_size_t,
                          ctypes.POINTER(ctypes.c_double))
STEP = ctypes.CFUNCTYPE(ctypes.c_int, ctypes.c_void_p, ctypes.c_double, ctypes.c_double, ctypes.c_int)


class Fake:
    """A few fake FMUs: component c's output vr v is 100 c + v + the steps it made."""

    def __init__(self, fail=None):
        self.calls, self.fail, self.steps = [], fail, {}

        def get(c, vr, n, values):
            for i in range(n):
                values[i] = 100.0 * c + vr[i] + self.steps.get(c, 0)
            self.calls.append(("get", c, tuple(vr[i] for i in range(n))))
            return self.status("get", c)

        def put(c, vr, n, values):
            self.calls.append(("set", c, tuple((vr[i], values[i]) for i in range(n))))
            return self.status("set", c)

        def step(c, t, h, no_prior):
            self.steps[c] = self.steps.get(c, 0) + 1
            self.calls.append(("step", c, t, h, no_prior))
            return self.status("step", c)

        self.get, self.put, self.step = VALUES(get), VALUES(put), STEP(step)
        self.keep = []

    def status(self, what, c):
        return 2 if self.fail == (what, c) else (1 if what == "get" and c == 3 else 0)  # 1: fmi2Warning

    def address(self, fn):
        return ctypes.cast(fn, ctypes.c_void_p).value

    def vrs(self, *v):
        a = (ctypes.c_uint * len(v))(*v)
        self.keep.append(a)
        return ctypes.addressof(a)

    def buffer(self, n):
        b = (ctypes.c_double * n)()
        self.keep.append(b)
        return b

    def plan(self):
        """Component 1 feeds a user's FMU 9 (a transfer); bodies 2 and 3 are read into g
        (2 values, then 1), and each takes the other's values; all three step."""
        g = np.zeros(3)
        tb = self.buffer(1)
        transfers = L.table([(self.address(self.get), 1, self.vrs(5), 1, ctypes.addressof(tb),
                              self.address(self.put), 9, self.vrs(6))], 8)
        gets = L.table([(self.address(self.get), 2, self.vrs(1, 2), 2, g.ctypes.data),
                        (self.address(self.get), 3, self.vrs(4), 1, g.ctypes.data + 16)], 5)
        idx2, idx3 = np.array([2], dtype=np.int64), np.array([1, 0], dtype=np.int64)
        self.keep += [idx2, idx3]
        b2, b3 = self.buffer(1), self.buffer(2)
        sets = L.table([(self.address(self.put), 2, self.vrs(7), 1, ctypes.addressof(b2), idx2.ctypes.data),
                        (self.address(self.put), 3, self.vrs(8, 9), 2, ctypes.addressof(b3), idx3.ctypes.data)], 6)
        steps = L.table([(self.address(self.step), c) for c in (2, 3, 9)], 2)
        return transfers, gets, sets, steps, g


def test_a_step_makes_the_jacobi_sequence_of_calls():
    f = Fake()
    kind, row = L._step(*f.plan(), 0.5, 0.25, False)
    assert (kind, row) == (L.NONE, 0)
    assert f.calls == [
        ("get", 1, (5,)), ("set", 9, ((6, 105.0),)),           # the transfer
        ("get", 2, (1, 2)), ("get", 3, (4,)),                  # g = [201, 202, 304]
        ("set", 2, ((7, 304.0),)), ("set", 3, ((8, 202.0), (9, 201.0))),
        ("step", 2, 0.5, 0.25, 1), ("step", 3, 0.5, 0.25, 1), ("step", 9, 0.5, 0.25, 1)]


def test_samples_record_the_gets_and_step_from_them():
    f = Fake()
    data = np.zeros((4, 2))
    # 2 samples of 3 steps from row 1, recording g[2] and g[0]
    got, t, kind, _ = L.run_samples(*f.plan(), 0.0, 0.125, 2, 3, data, 1, np.array([2, 0], dtype=np.int64))
    assert (got, kind) == (2, L.NONE) and t == 0.75
    # a sample's gets come before its steps: body 2 had stepped 0 times, then 3
    assert data.tolist() == [[0, 0], [304, 201], [307, 204], [0, 0]]
    steps = [c for c in f.calls if c[0] == "step" and c[1] == 2]
    assert [c[2] for c in steps] == [0.0, 0.125, 0.25, 0.375, 0.5, 0.625]
    # the first step of a sample uses the sample's gets; the others get anew
    assert sum(1 for c in f.calls if c[:2] == ("get", 2)) == 2 * 3


@pytest.mark.parametrize("fail, kind, row", [(("get", 1), L.TRANSFER, 0), (("set", 9), L.TRANSFER, 0),
                                             (("set", 3), L.SET, 1), (("step", 3), L.STEP, 1)])
def test_a_refused_call_stops_the_loop_there(fail, kind, row):
    f = Fake(fail)
    assert L._step(*f.plan(), 0.0, 0.1, False) == (kind, row)
    assert f.calls[-1][:2] == fail  # nothing after the refused call


def test_a_refused_get_stops_a_sample_before_it_is_recorded():
    f = Fake(("get", 3))
    data = np.zeros((2, 1))
    got, t, kind, row = L.run_samples(*f.plan(), 0.0, 0.1, 2, 1, data, 0, np.array([0], dtype=np.int64))
    assert (got, t, kind, row) == (0, 0.0, L.GET, 1) and not data.any()
    assert not any(c[0] == "step" for c in f.calls)


def test_a_refused_step_keeps_its_sample_and_time():
    f = Fake(("step", 9))
    data = np.zeros((2, 1))
    got, t, kind, row = L.run_samples(*f.plan(), 0.5, 0.1, 2, 1, data, 0, np.array([0], dtype=np.int64))
    assert (got, t, kind, row) == (1, 0.5, L.STEP, 2) and data[0, 0] == 201.0
