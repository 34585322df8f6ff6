"""A body's communication step as a C function, for the guard shim to call without Python.

The body FMUs (Motor, Load, GearMesh) step through :func:`gearcore.dynamics.kernel.port_step`:
inputs read from the FMU's shared value block, RK4 sub-steps, outputs written back.  The
guard shim (gearcore/fmi/native/fmi2guard.c, "values without Python") calls that step as
the C function at :func:`entry_address`, with one argument: the address of a block that
:func:`entry_block` makes once per step size.  The block's rows are

* row 0: the result cell (set to the kernel's code + 1 at the end, 0 while running), then
  ``law_sources``, ``filtered``, ``sub``;
* row 1: ``n``, the address of the model's clock (its time, one float64, advanced here by
  the step when the step succeeds), the address of ``[step, h]`` (float64);
* rows 2 on: :func:`gearcore.dynamics.kernel.pack_port_arrays`' rows.

So the arithmetic is the Python fast step's, operation for operation: the same compiled
``port_step_packed`` on the same arrays, and ``time + step`` in double precision.

>>> import numpy as np
>>> block = entry_block(np.zeros((3, 4), dtype=np.int64), 2, True, 24, 4, np.zeros(1), np.zeros(2))
>>> block.shape, block[0].tolist()
((5, 4), [0, 2, 1, 24])
"""

from __future__ import annotations

from pathlib import Path

import numba as nb
import numpy as np

from ..base.jit import CACHE, drop_stale_cache, pointer
from . import kernel as K

_HERE = Path(__file__).resolve().parent
drop_stale_cache(__file__, _HERE / "kernel.py", _HERE / "laws.py")

#: Rows of the block before the port arrays.
HEAD = 2
_PORTS = len(K.PORT_ARRAYS)


def _entry(address):
    head = nb.carray(pointer(address), (HEAD, 4), np.int64)
    head[0, 0] = 0
    p = nb.carray(pointer(address + HEAD * 32), (_PORTS, 4), np.int64)
    clock = nb.carray(pointer(head[1, 1]), (1,), np.float64)
    par = nb.carray(pointer(head[1, 2]), (2,), np.float64)
    code = K.port_step_packed(p, head[0, 1], head[0, 2] != 0, clock[0], par[0], par[1], head[0, 3], head[1, 0])
    if code == K.PORT_OK:
        clock[0] += par[0]
    head[0, 0] = code + 1
    return code + 1


_compiled = None


def entry_address() -> int:
    """Address of the compiled step ``int64 step(int64 block)`` (compiled, or loaded from
    numba's cache, on the first call in a process)."""
    global _compiled
    if _compiled is None:
        _compiled = nb.cfunc(nb.int64(nb.int64), cache=CACHE)(_entry)
    return _compiled.address


def entry_block(packed, law_sources: int, filtered: bool, sub: int, n: int, clock, params) -> np.ndarray:
    """The block of one armed step: ``packed`` (pack_port_arrays' rows) behind the two head
    rows.  ``clock`` (float64, 1) and ``params`` (float64, ``[step, h]``) must stay alive
    and in place as long as the block is used, as must the arrays ``packed`` points to."""
    for a, size in ((clock, 1), (params, 2)):
        if not (isinstance(a, np.ndarray) and a.dtype == np.float64 and a.shape == (size,)
                and a.flags.c_contiguous):
            raise ValueError("clock and params must be float64 arrays of 1 and 2 numbers")
    block = np.zeros((HEAD + packed.shape[0], 4), dtype=np.int64)
    block[0] = (0, law_sources, int(bool(filtered)), sub)
    block[1] = (n, clock.ctypes.data, params.ctypes.data, 0)
    block[HEAD:] = packed
    return block


class Armed:
    """A body's communication step of one size, ready to run (:func:`arm`).

    Attributes
    ----------
    function, call_args : the Python fast step: ``port_step_packed(*call_args[:3], time,
        *call_args[3:])`` on the packed rows, with the model's time; or, when the arrays
        cannot be packed, ``port_step`` on ``call_args`` with the time at position 8.
    block, entry : the C step's block and the address of the C function (None: no C step).
    keep : whatever the addresses point to, kept alive with this object.
    """

    __slots__ = ("function", "call_args", "block", "entry", "keep")


def arm(model, values, in_map, out_map, step: float) -> Armed:
    """The compiled step of ``model`` (a :class:`gearcore.dynamics.coupled.CoupledModel`
    whose sub-step count for ``step`` is set) from and to the value block ``values``.

    ``in_map`` and ``out_map`` are :func:`gearcore.dynamics.kernel.port_step`'s: per port
    DOF the value references of its inputs, per Real output its value reference, what it
    is and its index.  The C step is left out (``entry`` None) where numba cannot make it.
    """
    kr, sub, n = model.kernel, model._sub, in_map.shape[0]
    h = step / sub
    args = (values, in_map, out_map, kr.spr_k[:n].copy(), kr.spr_c[:n].copy(), model.law_sources,
            bool(model.sensor_cutoff), model.y, model.time, step, h, sub, *kr._args,
            *model._sensor.view(0), *model._rec.view(0), np.empty_like(model.y), np.empty_like(kr.f_z))
    a = Armed()
    a.block = a.entry = None
    # the arrays as one argument (kernel.port_step_packed): numba then unboxes one array a
    # call instead of 46
    packed = K.pack_port_arrays([x for x in args if isinstance(x, np.ndarray)])
    if packed is None:
        a.function, a.call_args, a.keep = K.port_step, args, None
        return a
    a.function = K.port_step_packed
    a.call_args = (packed, args[5], args[6], step, h, sub, kr.n)
    params = np.array([step, h])
    a.keep = (args, params)
    try:
        a.entry = entry_address()
        a.block = entry_block(packed, args[5], args[6], sub, kr.n, model.clock, params)
    except Exception:  # numba cannot make C functions here: the step stays a Python call
        a.block = a.entry = None
    return a


_caller = None


def run(block) -> int:
    """Call the compiled step on ``block`` from Python (tests, benchmarks): its code + 1."""
    global _caller
    if _caller is None:
        import ctypes

        _caller = ctypes.CFUNCTYPE(ctypes.c_int64, ctypes.c_int64)(entry_address())
    return _caller(block.ctypes.data)
