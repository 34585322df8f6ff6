"""Values served by the guard shim from the block it shares with the slave.

The shim answers fmi2Get*/fmi2Set* of Reals, Integers and Booleans from memory it shares
with the slave, and fmi2DoStep of a kind whose step changes nothing (Shaft, Bearing)
without entering Python (docs/architecture.md, "FMU binary: the guard shim").  What must
hold: a host sees exactly what the Python path (every call forwarded, as the shim does
with ``GEARCOSIM_FMI_NO_SHARED=1``) gives it -- before the first step, after steps, after
a refused step, after an out-of-range input, after state restores (in memory and
serialized), after a refused state, after a reset -- and value calls do not reach Python.
"""

from __future__ import annotations

import json
import math
import os
import sys
from pathlib import Path

import pytest

from gearcore.fmi.build import KINDS

HERE = Path(__file__).resolve().parent
OK, WARNING, DISCARD, ERROR = range(4)


def transcript(kind: str, fmu_path: str, scratch: str) -> list:
    """One fixed call sequence on one instance; every status, value and logged error."""
    import ctypes

    sys.path.insert(0, str(HERE))
    from fmpy import extract
    from fuzz import Host, Model

    model = Model(kind, extract(fmu_path, os.path.join(scratch, kind)))
    host = Host(model)
    dll = host.dll
    c = host.instantiate(model.guid, name=f"shared{kind}")
    assert c
    out = []
    by_type = {t: [v for v in model.vars if v[1] == t] for t in ("Real", "Integer", "Boolean")}
    real_inputs = [v for v in by_type["Real"] if v[2] == "input"]

    def log(what, status, values=None):
        errors = [m for s, _, m in host.logged if s >= ERROR]
        host.logged.clear()
        # repr: the values bit for bit (a NaN, were one returned, compares by its text)
        out.append([what, status, None if values is None else [repr(x) for x in values], errors])

    def get_all(what):
        for t, ctype, fn in (("Real", ctypes.c_double, dll.fmi2GetReal), ("Integer", ctypes.c_int, dll.fmi2GetInteger),
                             ("Boolean", ctypes.c_int, dll.fmi2GetBoolean)):
            vrs = [v[0] for v in by_type[t]]
            buf = (ctype * len(vrs))()
            s = fn(c, (ctypes.c_uint * len(vrs))(*vrs), len(vrs), buf)
            log(f"{what}: get {t}", s, list(buf) if s <= WARNING else None)
        # and one output at a time: a compliance computes a force output when it is read
        for v in by_type["Real"]:
            if v[2] == "output":
                buf = (ctypes.c_double * 1)()
                s = dll.fmi2GetReal(c, (ctypes.c_uint * 1)(v[0]), 1, buf)
                log(f"{what}: get {v[5]}", s, list(buf) if s <= WARNING else None)

    def set_inputs(scale):
        # every Real input moved off its start, in its declared range; a body's coupling
        # stiffness and damping (.c, .d) the same every time, as a master sets them: its
        # compiled step runs only while they stay (another value goes through Python)
        vrs = [v[0] for v in real_inputs]
        vals = [(float(v[4] or 0.0) * (1.0 + 1e-3 * scale)) + 1e-9 * scale * (k + 1) for k, v in enumerate(real_inputs)]
        vals = [abs(float(v[4] or 0.0)) + 1e-9 * (k + 1) if v[5].endswith((".c", ".d")) else x
                for k, (x, v) in enumerate(zip(vals, real_inputs))]
        s = dll.fmi2SetReal(c, (ctypes.c_uint * len(vrs))(*vrs), len(vrs), (ctypes.c_double * len(vrs))(*vals))
        log(f"set inputs {scale}", s)

    def step(t, h):
        s = dll.fmi2DoStep(c, ctypes.c_double(t), ctypes.c_double(h), 1)
        log(f"step {t} {h}", s)

    log("setup", dll.fmi2SetupExperiment(c, 0, ctypes.c_double(0.0), ctypes.c_double(0.0), 0, ctypes.c_double(0.0)))
    log("enter", dll.fmi2EnterInitializationMode(c))
    get_all("initialization mode")
    set_inputs(1)
    get_all("initialization mode, inputs set")
    log("exit", dll.fmi2ExitInitializationMode(c))
    get_all("before the first step")
    h = 1.0 / 25600
    state = ctypes.c_void_p()
    for k in range(5):
        set_inputs(2 + k)
        get_all(f"inputs {k} set")
        step(k * h, h)
        get_all(f"after step {k}")
        if k == 0:
            log("get state", dll.fmi2GetFMUstate(c, ctypes.byref(state)))
    step(5 * h, 1.0)  # too long for a body: refused, the instance unchanged
    get_all("after a refused step")
    bad = next((v for v in real_inputs if v[5].endswith(".c")), None)
    if bad is not None:  # below its declared minimum 0: the step is refused by name
        log("set out of range", dll.fmi2SetReal(c, (ctypes.c_uint * 1)(bad[0]), 1, (ctypes.c_double * 1)(-1.0)))
        step(5 * h, h)
        get_all("after an out-of-range input")
    set_inputs(9)  # changed after the capture: the restore puts back the captured inputs
    log("set state", dll.fmi2SetFMUstate(c, state))
    get_all("after restoring the state")
    for k in range(3):  # the first through Python (the restored model is new), then compiled
        step((1 + k) * h, h)
        get_all(f"after step {k} from the restored state")
    size = ctypes.c_size_t()
    log("size", dll.fmi2SerializedFMUstateSize(c, state, ctypes.byref(size)))
    raw = (ctypes.c_char * size.value)()
    log("serialize", dll.fmi2SerializeFMUstate(c, state, raw, size))
    blob = bytearray(raw.raw)
    copy = ctypes.c_void_p()
    log("deserialize", dll.fmi2DeSerializeFMUstate(c, (ctypes.c_char * len(blob)).from_buffer(blob), len(blob),
                                                   ctypes.byref(copy)))
    step(2 * h, h)
    log("set deserialized", dll.fmi2SetFMUstate(c, copy))
    get_all("after restoring the deserialized state")
    # a state whose payload does not fit is refused, and the instance (inputs included) kept
    set_inputs(11)
    from fuzz import frame
    payload = bytes(blob[72:])  # after the frame: magic, length, hash (24 bytes), GUID field (48)
    junk = frame(payload[:-20] + b"0" * 20, model.guid)  # a well-framed payload that is not JSON
    other = ctypes.c_void_p()
    s = dll.fmi2DeSerializeFMUstate(c, (ctypes.c_char * len(junk)).from_buffer(bytearray(junk)), len(junk),
                                    ctypes.byref(other))
    log("deserialize spoiled", s)
    if s <= WARNING:
        log("set spoiled", dll.fmi2SetFMUstate(c, other))
    get_all("after a refused state")
    step(2 * h, h)
    get_all("after a step with the kept inputs")
    for k in range(2):  # a compiled step armed: then another coupling stiffness, and back
        step((3 + k) * h, h)
    stiff = [v for v in real_inputs if v[5].endswith(".c")]
    for scale, k in ((2.0, 5), (1.0, 6)):
        vals = [scale * (abs(float(v[4] or 0.0)) + 1e-9 * (real_inputs.index(v) + 1)) for v in stiff]
        if stiff:
            log(f"set stiffness x{scale}", dll.fmi2SetReal(c, (ctypes.c_uint * len(stiff))(*[v[0] for v in stiff]),
                                                          len(stiff), (ctypes.c_double * len(stiff))(*vals)))
        step(k * h, h)
        get_all(f"after a step at stiffness x{scale}")
    # inputs huge but in range, after compiled steps: a step that diverges or whose outputs
    # overflow is refused or fails the instance, as the Python path does it
    vrs = [v[0] for v in real_inputs if not v[5].endswith((".c", ".d"))]
    log("set huge", dll.fmi2SetReal(c, (ctypes.c_uint * len(vrs))(*vrs), len(vrs),
                                    (ctypes.c_double * len(vrs))(*[1e300] * len(vrs))))
    for k in range(2):
        step((7 + k) * h, h)
        get_all(f"after huge inputs, step {k}")
    log("reset", dll.fmi2Reset(c))
    log("setup again", dll.fmi2SetupExperiment(c, 0, ctypes.c_double(0.0), ctypes.c_double(0.0), 0, ctypes.c_double(0.0)))
    log("enter again", dll.fmi2EnterInitializationMode(c))
    get_all("after a reset")
    log("exit again", dll.fmi2ExitInitializationMode(c))
    step(0.0, h)
    get_all("after a step of the reset instance")
    for s_ in (state, copy):
        dll.fmi2FreeFMUstate(c, ctypes.byref(s_))
    dll.fmi2FreeInstance(c)
    return out


def counted_calls(kind: str, fmu_path: str, scratch: str, steps: int = 20) -> dict:
    """How often the slave's Python methods ran while a host made ``steps`` communication
    steps, each with a get of every output and a set of every input."""
    import ctypes
    import gc

    sys.path.insert(0, str(HERE))
    from fmpy import extract
    from fuzz import Host, Model
    from pythonfmu import Fmi2Slave

    model = Model(kind, extract(fmu_path, os.path.join(scratch, kind)))
    host = Host(model)
    dll = host.dll
    c = host.instantiate(model.guid, name=f"count{kind}")
    dll.fmi2SetupExperiment(c, 0, ctypes.c_double(0.0), ctypes.c_double(0.0), 0, ctypes.c_double(0.0))
    dll.fmi2EnterInitializationMode(c)
    dll.fmi2ExitInitializationMode(c)
    slave = next(o for o in gc.get_objects() if isinstance(o, Fmi2Slave) and o.instance_name == f"count{kind}")
    calls = {}
    for name in ("do_step", "get_real", "set_real", "get_integer", "get_boolean", "set_integer", "set_boolean"):
        def wrap(fn, name=name):
            def counted(*args):
                calls[name] = calls.get(name, 0) + 1
                return fn(*args)
            return counted
        setattr(slave, name, wrap(getattr(slave, name)))  # pythonfmu looks the method up on the instance
    outs = [v[0] for v in model.vars if v[1] == "Real" and v[2] == "output"]
    ins = [(v[0], float(v[4] or 0.0)) for v in model.vars if v[1] == "Real" and v[2] == "input"]
    flag = [v[0] for v in model.vars if v[5] == "failed"]
    h = 1.0 / 25600
    for k in range(steps):
        buf = (ctypes.c_double * len(outs))()
        assert dll.fmi2GetReal(c, (ctypes.c_uint * len(outs))(*outs), len(outs), buf) == OK
        b = (ctypes.c_int * 1)()
        assert dll.fmi2GetBoolean(c, (ctypes.c_uint * 1)(*flag), 1, b) == OK and b[0] == 0
        assert dll.fmi2SetReal(c, (ctypes.c_uint * len(ins))(*[vr for vr, _ in ins]), len(ins),
                               (ctypes.c_double * len(ins))(*[x for _, x in ins])) == OK
        assert dll.fmi2DoStep(c, ctypes.c_double(k * h), ctypes.c_double(h), 1) == OK
    return {"calls": calls, "steps": steps}


def _run(run_script, call: str, shared: bool) -> object:
    env = "" if shared else "import os\nos.environ['GEARCOSIM_FMI_NO_SHARED'] = '1'\n"
    res = run_script(env + "import json, test_fmu_shared_values as t\n"
                     f"print('RESULT' + json.dumps({call}))", timeout=300)
    assert res.returncode == 0, res.stderr[-3000:]
    line = next(x for x in res.stdout.splitlines() if x.startswith("RESULT"))
    return json.loads(line[6:])


@pytest.mark.parametrize("kind", KINDS)
def test_a_host_gets_what_the_python_path_gives(run_script, kind):
    call = f"t.transcript({kind!r}, FMU_PATHS[{kind!r}], SCRATCH)"
    shared, forwarded = _run(run_script, call, True), _run(run_script, call, False)
    assert len(shared) == len(forwarded)
    for a, b in zip(shared, forwarded):
        assert a == b, (a, b)
    statuses = {tuple(r[:2]) for r in shared}
    # the sequence reached what it is meant to compare: values after steps and restores
    assert ("set state", OK) in statuses and ("set deserialized", OK) in statuses
    assert any(r[0].startswith("after restoring the state: get Real") and r[1] == OK for r in shared)


@pytest.mark.parametrize("kind", KINDS)
def test_value_calls_and_stepless_steps_stay_out_of_python(run_script, kind):
    call = f"t.counted_calls({kind!r}, FMU_PATHS[{kind!r}], SCRATCH)"
    shared, forwarded = _run(run_script, call, True), _run(run_script, call, False)
    steps = shared["steps"]
    # the Python path: every value call and every step enters the slave (the counting works)
    assert forwarded["calls"].get("get_real", 0) >= steps and forwarded["calls"].get("do_step", 0) == steps
    calls = shared["calls"]
    if kind in ("Shaft", "Bearing"):
        # a step changes nothing; its force outputs are computed when read after an input
        # changed: one get_real per step but the first (right after initialization, which
        # computed them), nothing else
        assert calls.get("do_step", 0) == 0, calls
        assert calls.get("get_real", 0) == steps - 1, calls
        assert set(calls) <= {"get_real"}, calls
    else:
        # a body enters Python for its first step of a size, which checks it and arms the
        # compiled step (gearcore.dynamics.port_entry); the shim runs the others itself
        assert calls == {"do_step": 1}, calls
