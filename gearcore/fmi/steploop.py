"""A master's communication steps as one compiled loop of FMI calls.

Each communication step of :class:`gearcore.fmi.master.CoSimulation` is the same sequence
of FMI 2.0 calls: the transfers to a user's own FMUs, one ``fmi2GetReal`` per body of
everything read from it, one ``fmi2SetReal`` per body of everything it takes, and
``fmi2DoStep`` of every FMU that steps.  From Python each is a ctypes call, 1.6-2 us on our
test machine whatever the FMU does, about 16 of them a step of two_stage_spur: as much as
the bodies' own compiled work.  This module runs the sequence in numba-compiled code that
calls the FMUs' functions through their addresses (a C call each), and records the sampled
outputs, so a step costs what the FMUs do.  FMPy loads, instantiates and initialises the
FMUs; the calls here are the FMI functions of the FMUs' own binaries, made exactly as the
Python loop made them (same order, same arguments).

A plan is four tables of int64 rows (addresses as integers; the ctypes arrays they point
to are kept alive by the master):

* ``transfers``: ``[get, source, vrs, n, buffer, set, destination, vrs]``: a get into a
  buffer and a set of it;
* ``gets``: ``[get, component, vrs, n, values]``: into the gathered buffer ``g``;
* ``sets``: ``[set, component, vrs, n, values, index]``: ``values[i] = g[index[i]]``, then
  the set;
* ``steps``: ``[doStep, component]``.

A call that returns more than fmi2Warning stops the loop; it returns which table and row,
and the master raises the error with the instance named, as before.
"""

from __future__ import annotations

import numba as nb
import numpy as np
from numba.core import types

from ..base.jit import CACHE, pointer

_JIT = dict(cache=CACHE)

#: Which call failed (the loop's ``kind``).
NONE, TRANSFER, GET, SET, STEP = range(5)


@nb.extending.intrinsic
def _values_call(typingctx, fn, comp, vrs, n, values):
    """``fn(comp, vrs, n, values)``: fmi2GetReal or fmi2SetReal through its address."""
    from llvmlite import ir

    def codegen(context, builder, sig, args):
        i8p, u32p, f64p = ir.IntType(8).as_pointer(), ir.IntType(32).as_pointer(), ir.DoubleType().as_pointer()
        fnty = ir.FunctionType(ir.IntType(32), [i8p, u32p, ir.IntType(64), f64p])
        f = builder.inttoptr(args[0], fnty.as_pointer())
        return builder.call(f, [builder.inttoptr(args[1], i8p), builder.inttoptr(args[2], u32p), args[3],
                                builder.inttoptr(args[4], f64p)])

    return types.int32(types.int64, types.int64, types.int64, types.int64, types.int64), codegen


@nb.extending.intrinsic
def _step_call(typingctx, fn, comp, t, h):
    """``fn(comp, t, h, fmi2True)``: fmi2DoStep through its address (noSetFMUStatePriorToCurrentPoint)."""
    from llvmlite import ir

    def codegen(context, builder, sig, args):
        i8p, i32 = ir.IntType(8).as_pointer(), ir.IntType(32)
        fnty = ir.FunctionType(i32, [i8p, ir.DoubleType(), ir.DoubleType(), i32])
        f = builder.inttoptr(args[0], fnty.as_pointer())
        return builder.call(f, [builder.inttoptr(args[1], i8p), args[2], args[3], ir.Constant(i32, 1)])

    return types.int32(types.int64, types.int64, types.float64, types.float64), codegen


@nb.njit(**_JIT)
def _gather(gets):
    """Every get of the plan; the failing row, or -1."""
    for r in range(gets.shape[0]):
        if _values_call(gets[r, 0], gets[r, 1], gets[r, 2], gets[r, 3], gets[r, 4]) > 1:
            return r
    return -1


@nb.njit(**_JIT)
def _step(transfers, gets, sets, steps, g, t, h, gathered):
    """One communication step from ``t`` (Jacobi: every FMU from the values at ``t``);
    ``gathered``: the gets were made at ``t`` already.  Returns (kind, row) of a failed call."""
    for r in range(transfers.shape[0]):
        if _values_call(transfers[r, 0], transfers[r, 1], transfers[r, 2], transfers[r, 3], transfers[r, 4]) > 1 \
                or _values_call(transfers[r, 5], transfers[r, 6], transfers[r, 7], transfers[r, 3],
                                transfers[r, 4]) > 1:
            return TRANSFER, r
    if not gathered:
        r = _gather(gets)
        if r >= 0:
            return GET, r
    for r in range(sets.shape[0]):
        n = sets[r, 3]
        values = nb.carray(pointer(sets[r, 4]), (n,), np.float64)
        index = nb.carray(pointer(sets[r, 5]), (n,), np.int64)
        for i in range(n):
            values[i] = g[index[i]]
        if _values_call(sets[r, 0], sets[r, 1], sets[r, 2], n, sets[r, 4]) > 1:
            return SET, r
    for r in range(steps.shape[0]):
        if _step_call(steps[r, 0], steps[r, 1], t, h) > 1:
            return STEP, r
    return NONE, 0


@nb.njit(**_JIT)
def run_samples(transfers, gets, sets, steps, g, t, h, samples, per_sample, data, row, record):
    """``samples`` output samples of ``per_sample`` steps ``h`` each from ``t``: per sample,
    the gets, ``data[row + s] = g[record]``, then the steps (the first one on those gets).

    Returns (samples recorded, the time reached, kind, row of a failed call): a sample is
    recorded before its steps, so a failed step leaves its sample recorded.
    """
    for s in range(samples):
        r = _gather(gets)
        if r >= 0:
            return s, t, GET, r
        for c in range(record.shape[0]):
            data[row + s, c] = g[record[c]]
        for j in range(per_sample):
            kind, r = _step(transfers, gets, sets, steps, g, t, h, j == 0)
            if kind != NONE:
                return s + 1, t, kind, r
            t += h
    return samples, t, NONE, 0


def table(rows, width: int) -> np.ndarray:
    """The rows (tuples of ints) as one C-contiguous int64 table of ``width`` columns."""
    return np.array(rows, dtype=np.int64).reshape(-1, width)
