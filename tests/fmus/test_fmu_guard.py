"""The FMI 2.0 guard shim in front of pythonfmu's binary.

Every scenario runs on every kind of ``gearcore.fmi.build.KINDS`` (a new kind cannot
arrive untested), in its own forked process of a fresh interpreter (``main`` below, run by
``run_script``), so that a crash or a hang fails that scenario instead of the session.  The
calls are FMPy's raw ``dll.fmi2*`` functions, statuses as returned (0 OK ... 4 Fatal).

What must hold: calls in the wrong state, host mistakes (unknown or mistyped value
references, outputs set, fixed parameters set after initialisation, NULL arrays,
non-finite values, foreign or corrupted FMU states, a wrong GUID) give fmi2Error with one
logged line (or NULL from fmi2Instantiate) and leave the instance usable; no call returns
fmi2Fatal; after pythonfmu fails inside, every call is refused without touching it.
"""

from __future__ import annotations

import ctypes
import gc
import json
import math
import os
import signal
import subprocess
import sys
import traceback
import zipfile
from pathlib import Path

import pytest

from gearcore.fmi.build import KINDS

HERE = Path(__file__).resolve().parent
OK, WARNING, DISCARD, ERROR, FATAL = range(5)
SCENARIOS: dict = {}


def scenario(fn):
    """Register a scenario ``fn(g)`` (``g`` a fresh :class:`Guarded` instance)."""
    SCENARIOS[fn.__name__] = fn
    return fn


class Guarded:
    """One instance of one FMU, raw calls, the log since the last :meth:`mark`."""

    def __init__(self, model, guid=None):
        from fuzz import Host
        self.model = model
        self.host = Host(model)
        self.dll = self.host.dll
        self.c = self.host.instantiate(model.guid if guid is None else guid, name=f"guard{model.kind}")
        self._mark = 0

    def __call__(self, name, *args):
        return getattr(self.dll, f"fmi2{name}")(self.c, *args)

    def mark(self):
        self._mark = len(self.host.logged)

    def errors(self):
        """Messages logged at fmi2Error or worse since the last mark."""
        return [m for s, cat, m in self.host.logged[self._mark:] if s >= ERROR]

    def refused(self, name, *args, text=""):
        """Call ``name``; it must give fmi2Error with one logStatusError line containing text."""
        self.mark()
        status = self(name, *args)
        assert status == ERROR, (name, status)
        entries = [(s, cat, m) for s, cat, m in self.host.logged[self._mark:] if s >= ERROR]
        assert len(entries) == 1 and entries[0][1] == "logStatusError", entries
        assert f"guard{self.model.kind}" in entries[0][2] and text in entries[0][2], entries[0][2]
        return entries[0][2]

    def var(self, causality, variability=None, type_="Real"):
        for vr, t, c, v, start, name in self.model.vars:
            if c == causality and t == type_ and (variability is None or v == variability):
                return vr, name
        return None

    def vrs(self, *values):
        from fmpy.fmi2 import fmi2ValueReference
        return (fmi2ValueReference * len(values))(*values)

    @staticmethod
    def reals(*values):
        return (ctypes.c_double * len(values))(*values)

    def init(self):
        assert self("SetupExperiment", 0, 0.0, 0.0, 0, 0.0) == OK
        assert self("EnterInitializationMode") == OK
        assert self("ExitInitializationMode") == OK

    def step(self, t=0.0, h=1e-4):
        return self("DoStep", t, h, 1)

    def get_state(self):
        from fmpy.fmi2 import fmi2FMUstate
        s = fmi2FMUstate()
        return self("GetFMUstate", ctypes.byref(s)), s

    def serialize(self, state):
        size = ctypes.c_size_t()
        assert self("SerializedFMUstateSize", state, ctypes.byref(size)) == OK
        buf = ctypes.create_string_buffer(size.value)
        assert self("SerializeFMUstate", state, buf, size.value) == OK
        return buf.raw

    def deserialize(self, blob):
        from fmpy.fmi2 import fmi2FMUstate
        s = fmi2FMUstate()
        buf = ctypes.create_string_buffer(blob, max(1, len(blob)))
        return self("DeSerializeFMUstate", buf, len(blob), ctypes.byref(s)), s

    def free(self):
        self.dll.fmi2FreeInstance(self.c)


# --- scenarios --------------------------------------------------------------------------
@scenario
def do_step_before_initialization(g):
    g.refused("DoStep", 0.0, 1e-4, 1, text="fmi2DoStep is not allowed in state instantiated")
    assert g("SetupExperiment", 0, 0.0, 0.0, 0, 0.0) == OK
    assert g("EnterInitializationMode") == OK
    g.refused("DoStep", 0.0, 1e-4, 1, text="state initializationMode")
    assert g("ExitInitializationMode") == OK
    assert g.step() == OK                    # refusals left the instance usable
    g.free()


@scenario
def fixed_parameter_set_after_initialization(g):
    vr, name = g.var("parameter", "fixed")
    g.init()
    g.refused("SetReal", g.vrs(vr), 1, g.reals(1.0), text=f"{name} is a fixed parameter")
    assert g.step() == OK
    g.free()


@scenario
def terminate_twice_and_exit_initialization_twice(g):
    g.refused("Terminate", text="fmi2Terminate is not allowed in state instantiated")
    g.init()
    g.refused("ExitInitializationMode", text="state stepComplete")
    g.refused("EnterInitializationMode", text="state stepComplete")
    g.refused("SetupExperiment", 0, 0.0, 0.0, 0, 0.0, text="state stepComplete")
    assert g.step() == OK
    assert g("Terminate") == OK
    g.refused("Terminate", text="state terminated")
    g.refused("DoStep", 1e-4, 1e-4, 1, text="state terminated")
    assert g("Reset") == OK                  # and the instance starts over
    g.init()
    assert g.step() == OK
    g.free()


@scenario
def wrong_guid_gives_null(g):
    g.free()
    from fuzz import Host
    host = Host(g.model)
    assert host.instantiate("{00000000-0000-0000-0000-000000000000}", name="guardwrong") is None
    assert any("GUID" in m for s, _, m in host.logged if s == ERROR), host.logged


@scenario
def unknown_and_mistyped_value_references(g):
    g.init()
    bad = g.model.max_vr + 1
    out = g.reals(0.0)
    g.refused("GetReal", g.vrs(bad), 1, out, text=f"unknown value reference {bad}")
    g.refused("SetReal", g.vrs(2**32 - 1), 1, g.reals(1.0), text="unknown value reference")
    g.refused("GetInteger", g.vrs(g.var("output")[0]), 1, (ctypes.c_int * 1)(), text="is of type Real, not Integer")
    g.refused("GetReal", g.vrs(0), 1, None, text="NULL value array")
    g.refused("SetReal", None, 3, g.reals(1, 2, 3), text="NULL value reference array")
    assert g.step() == OK
    g.free()


@scenario
def outputs_cannot_be_set_and_inputs_must_be_finite(g):
    vr, name = g.var("output")
    g.refused("SetReal", g.vrs(vr), 1, g.reals(1.0), text=f"{name} (value reference {vr}) is an output")
    g.init()
    g.refused("SetReal", g.vrs(vr), 1, g.reals(1.0), text="is an output")
    inp = g.var("input")
    if inp:
        for x in (math.nan, math.inf, -math.inf):
            g.refused("SetReal", g.vrs(inp[0]), 1, g.reals(x), text=f"input {inp[1]}")
        assert g("SetReal", g.vrs(inp[0]), 1, g.reals(0.0)) == OK
    for bad_step in (0.0, -1e-4, math.nan, math.inf):
        g.refused("DoStep", 0.0, bad_step, 1, text="communicationStepSize")
    assert g.step() == OK
    out = g.reals(math.nan)
    assert g("GetReal", g.vrs(vr), 1, out) == OK and math.isfinite(out[0])
    g.free()


@scenario
def corrupted_serialized_state_is_refused(g):
    g.init()
    assert g.step() == OK
    status, state = g.get_state()
    assert status == OK
    blob = g.serialize(state)
    from fuzz import FRAME, frame
    assert blob == frame(blob[FRAME:], g.model.guid)  # the guard's frame around pythonfmu's bytes
    flipped = bytearray(blob)
    flipped[len(blob) // 2] ^= 0x10
    for bad in (bytes(flipped), blob[:-1], blob[:10], b"", b"\x00" * 64, blob + b"x"):
        g.mark()
        status, _ = g.deserialize(bad)
        assert status == ERROR and any("not a serialized state" in m for m in g.errors()), (status, g.errors())
    status, restored = g.deserialize(blob)  # the intact one still works
    assert status == OK
    assert g("SetFMUstate", restored) == OK
    assert g.step(1e-4) == OK
    for h in (restored, state):
        assert g("FreeFMUstate", ctypes.byref(h)) == OK and not h.value
    g.free()


@scenario
def foreign_and_freed_state_handles_are_refused(g):
    from fmpy.fmi2 import fmi2FMUstate
    g.init()
    status, state = g.get_state()
    assert status == OK
    value = state.value
    g.refused("SetFMUstate", fmi2FMUstate(0xDEADBEEF), text="not a state of this FMU")
    assert g("FreeFMUstate", ctypes.byref(state)) == OK
    g.refused("SetFMUstate", fmi2FMUstate(value), text="not a state of this FMU")
    g.refused("FreeFMUstate", ctypes.byref(fmi2FMUstate(value)), text="not a state of this FMU")
    g.refused("SerializedFMUstateSize", fmi2FMUstate(value), ctypes.byref(ctypes.c_size_t()),
              text="not a state of this FMU")
    assert g.step() == OK
    g.free()


@scenario
def state_of_another_instance_of_the_same_fmu(g):
    # a master may restore one instance's state into another (same FMU); once the instance
    # that made it is freed, its states are gone and refused
    g.init()
    for k in range(3):
        assert g.step(k * 1e-4) == OK
    status, state = g.get_state()
    assert status == OK
    other = Guarded(g.model)
    status = other("SetFMUstate", state)
    assert status in (OK, ERROR), status   # STRICTER (the Python-side restore): OK
    if status == OK:
        assert other.step(3e-4) == OK      # it continues in stepComplete, as g was
    g.free()
    dead = any("the instance is dead" in m for _, _, m in other.host.logged)
    other.refused("SetFMUstate", state, text="state fatal" if dead else "not a state of this FMU")
    other.free()
    return {"setFMUstate": status, "dead": dead}


@scenario
def fmu_state_right_after_instantiation(g):
    # Legal (FMI 2.0: fmi2GetFMUstate in instantiated).  STRICTER EXPECTATION, pending the
    # Python side (gearcore/fmi/framework/slave.py): status OK for every kind.  Today the
    # body slaves (Motor, Load, GearMesh) raise there (no body before initialisation), which
    # pythonfmu turns into fmi2Fatal; the shim makes that a dead instance and fmi2Error.
    status, state = g.get_state()
    assert status in (OK, WARNING, ERROR), status
    observed = {"getFMUstate": status}
    if status == OK:
        observed["setFMUstate"] = g("SetFMUstate", state)
        observed["freeFMUstate"] = g("FreeFMUstate", ctypes.byref(state))
        assert max(observed.values()) <= ERROR
    return {**observed, "dead": _usable_or_dead(g)}


@scenario
def fmu_state_on_a_reset_instance(g):
    g.init()
    for k in range(3):
        assert g.step(k * 1e-4) == OK
    status, state = g.get_state()
    assert status == OK
    assert g("Reset") == OK
    # Legal.  STRICTER EXPECTATION (Python side pending): OK, and the instance continues
    # where the state was taken; at least no fmi2Fatal and no crash.
    status = g("SetFMUstate", state)
    assert status in (OK, WARNING, ERROR), status
    if status == OK:
        assert g.step(3e-4) == OK         # back in stepComplete, as when it was taken
    return {"setFMUstate": status, "dead": _usable_or_dead(g)}


def _usable_or_dead(g):
    """After a call that may have failed inside pythonfmu: no Fatal, and a dead instance
    refuses everything (logged) without touching pythonfmu; freeing it does not crash."""
    dead = any("the instance is dead" in m for s, _, m in g.host.logged)
    out = g.reals(0.0)
    for _ in range(3):
        gc.collect()  # the use-after-free showed after a garbage collection
        statuses = [g("SetupExperiment", 0, 0.0, 0.0, 0, 0.0), g("DoStep", 0.0, 1e-4, 1),
                    g("GetReal", g.vrs(0), 1, out), g("Reset"), g("Terminate")]
        assert all(s <= ERROR for s in statuses), statuses
        if dead:
            assert statuses == [ERROR] * 5, statuses
    g.free()
    return dead


@scenario
def calls_after_an_inner_failure_are_refused(g):
    # A well-framed state whose payload is not pythonfmu's: pythonfmu's deserializer raised,
    # which pythonfmu 0.7 reports as fmi2Fatal after releasing the instance's Python objects.
    # The slaves' deserializer no longer raises (fmi2SetFMUstate refuses such a state), so the
    # dead path is checked here only if pythonfmu fails inside after all.
    from fuzz import frame
    blob = frame(b"this is not a pythonfmu state", g.model.guid)
    g.init()
    assert g.step() == OK
    g.mark()
    status, state = g.deserialize(blob)
    assert status in (OK, ERROR, DISCARD), status    # never fmi2Fatal
    if status == OK:
        g.refused("SetFMUstate", state, text="not a state of this FMU")
    if any("the instance is dead" in m for m in g.errors()):
        msg = g.refused("DoStep", 1e-4, 1e-4, 1, text="state fatal")
        assert "only fmi2FreeInstance" in msg
        g.refused("Reset", text="state fatal")
    return {"deSerializeFMUstate": status, "dead": _usable_or_dead(g)}


@scenario
def many_fatal_instances_then_free_in_one_process(g):
    # pythonfmu 0.7's use-after-free needed several fatal instances and a garbage
    # collection: 30 rounds of (inner failure, calls, gc, free) must not crash.
    g.free()
    from fuzz import frame
    blob = frame(b"\x00not json", g.model.guid)
    for _ in range(30):
        x = Guarded(g.model)
        x.init()
        assert x.deserialize(blob)[0] <= ERROR
        gc.collect()
        assert x.step() <= ERROR and x("Terminate") <= ERROR
        x.free()
    y = Guarded(g.model)                          # the host carries on
    y.init()
    assert y.step() == OK
    y.free()


@scenario
def call_after_free_instance_is_refused(g):
    g.init()
    g.free()
    assert g.step() == ERROR                     # a stale pointer: refused, nothing to log through
    assert g("Reset") == ERROR


@scenario
def instances_outlive_a_dlclose_of_the_binary(g):
    # ecos (fmi4c) dlcloses and reloads an FMU's binary while its instances live: the shim
    # is linked -z nodelete, so its instance table survives (else every call would be refused)
    import shutil
    import tempfile
    from fuzz import Model
    g.free()
    copy = Path(tempfile.mkdtemp(prefix="guard-reload-")) / g.model.kind
    shutil.copytree(g.model.unzipdir, copy)   # a binary this process has not loaded yet
    model = Model(g.model.kind, str(copy))
    first = Guarded(model)
    first.init()
    assert first.step() == OK
    first.host.fmu.freeLibrary()               # the host's only handle: dlclose
    again = Guarded(model)                     # loads the binary anew, a second instance
    again.c, c2 = first.c, again.c
    assert again.step(1e-4) == OK              # the first instance, through the new handle
    again.free()
    again.c = c2
    again.init()
    assert again.step() == OK
    again.free()


@scenario
def instances_driven_from_several_threads(g):
    # libcosim and ecos step different instances from different threads: the shim's
    # bookkeeping is per instance, its process-wide lists under one mutex
    import threading
    g.free()
    failures = []

    def drive(k):
        try:
            x = Guarded(g.model)
            x.init()
            t = 0.0
            for n in range(60):
                assert x.step(t) == OK
                t += 1e-4
                if n % 10 == 0:
                    status, state = x.get_state()
                    assert status == OK and x("SetFMUstate", state) == OK
                    assert x("FreeFMUstate", ctypes.byref(state)) == OK
                x.refused("EnterInitializationMode", text="state stepComplete")
            x.free()
        except BaseException as exc:
            failures.append(f"thread {k}: {exc!r}")

    threads = [threading.Thread(target=drive, args=(k,)) for k in range(4)]
    for th in threads:
        th.start()
    for th in threads:
        th.join()
    assert not failures, failures


def _outputs(g):
    """(status, values) of fmi2GetReal over every Real output."""
    vrs = [vr for vr, t, c, v, start, name in g.model.vars if t == "Real" and c == "output"]
    out = g.reals(*[0.0] * len(vrs))
    return g("GetReal", g.vrs(*vrs), len(vrs), out), list(out)


@scenario
def percent_conversions_in_names_and_strings_are_data(g):
    # an FMU message holding the instance name or a String value once reached vsnprintf as
    # its format in the guard's log relay: '%s' read arguments that were not there (SIGSEGV)
    from fuzz import Host
    g.free()
    for name in ("st%sage2%n%s%s%s%s", "%" * 500 + "s" * 500):
        host = Host(g.model)
        c = host.instantiate(g.model.guid, name=name)
        assert c
        dll = host.dll
        assert dll.fmi2SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0) == OK
        assert dll.fmi2EnterInitializationMode(c) == OK
        # a parameter below its declared minimum: every kind logs "<kind> <name>: <param> = ..."
        bad = next((vr, nm) for vr, t, caus, v, start, nm in g.model.vars
                   if t == "Real" and caus == "parameter" and nm in MINIMUMS)
        assert dll.fmi2SetReal(c, g.vrs(bad[0]), 1, g.reals(MINIMUMS[bad[1]])) == OK
        strings = [vr for vr, t, caus, v, start, nm in g.model.vars if t == "String" and caus == "parameter"]
        from fmpy.fmi2 import fmi2String
        for vr in strings:
            assert dll.fmi2SetString(c, g.vrs(vr), 1, (fmi2String * 1)(b"%s%n%s%p")) == OK
        assert dll.fmi2ExitInitializationMode(c) == OK
        assert dll.fmi2DoStep(c, 0.0, 1e-4, 1) != OK  # refused, and logged with the name
        text = "\n".join(m for s, _, m in host.logged if s >= ERROR)
        assert name.replace("%", "?")[:40] in text, text[:500]
        dll.fmi2FreeInstance(c)


#: a value below the declared minimum of one parameter of each kind (the modelDescription's)
MINIMUMS = {"inertia": -1.0, "stiffness": -1.0, "module": -1.0}


@scenario
def tiny_and_subnormal_steps_never_give_nan(g):
    # a first step of 1e-13 s made the sensor filter 0/0 (NaN outputs for ever, status OK);
    # a subnormal one failed the filter design and left the instance unusable
    g.init()
    for h in (1e-14, 5e-324, 1e-13, 1e-10):
        g.mark()
        status = g.step(0.0, h)
        assert status != OK or _outputs(g)[0] != OK or all(map(math.isfinite, _outputs(g)[1])), h
        if status != OK:
            assert g.errors(), h
    assert g.step(0.0, 1e-4) == OK                 # still usable
    status, values = _outputs(g)
    assert status == OK and all(map(math.isfinite, values)), values
    g.free()


@scenario
def sensor_cutoff_below_its_bound_is_refused(g):
    vr = next((v[0] for v in g.model.vars if v[5] == "sensor_cutoff"), None)
    if vr is None:  # a compliance has no sensor filter
        return {"sensor": False}
    assert g("SetupExperiment", 0, 0.0, 0.0, 0, 0.0) == OK
    assert g("EnterInitializationMode") == OK
    assert g("SetReal", g.vrs(vr), 1, g.reals(1e-3)) == OK
    g.mark()
    assert g("ExitInitializationMode") == OK
    assert any("sensor_cutoff = 0.001" in m and ">= 1 Hz" in m for m in g.errors()), g.errors()
    assert g.step() != OK                          # refused (the reason logged), never NaN with OK
    status, values = _outputs(g)
    assert status != OK or all(map(math.isfinite, values))
    g.free()


@scenario
def huge_finite_inputs_never_give_inf_with_ok(g):
    g.init()
    inputs = [vr for vr, t, c, v, start, name in g.model.vars if t == "Real" and c == "input"]
    for x in (1e308, -1e308, 1e200):
        for vr in inputs:
            assert g("SetReal", g.vrs(vr), 1, g.reals(x)) == OK
        g.mark()
        stepped = g.step()
        status, values = _outputs(g)
        assert status != OK or all(map(math.isfinite, values)), (x, values)
        if status != OK or stepped != OK:
            assert g.errors(), x                   # every refusal says why
    g.free()


@scenario
def states_of_another_fmu_or_with_unusable_payloads_are_refused(g):
    import json
    from fuzz import FRAME, frame
    g.init()
    assert g.step() == OK
    status, state = g.get_state()
    blob = g.serialize(state)
    before = _outputs(g)
    payload = json.loads(blob[FRAME:])
    other_guid = "{00000000-1111-2222-3333-444444444444}"
    bad = {"another kind or build": frame(blob[FRAME:], other_guid)}
    wrong = dict(payload, values={**payload["values"], "no.such.variable": 1.0})
    bad["foreign variables"] = frame(json.dumps(wrong).encode(), g.model.guid)
    for text in (b"null", b"[1, 2]", b"\xff\xfe", b"{}", json.dumps({**payload, "initialized": "yes"}).encode()):
        bad[repr(text[:20])] = frame(text, g.model.guid)
    huge = dict(payload, values={k: 1e308 if isinstance(v, float) else v for k, v in payload["values"].items()})
    bad["huge values"] = frame(json.dumps(huge).encode(), g.model.guid)
    if payload.get("internal"):
        def poisoned(x):  # every number of the internal state NaN
            if isinstance(x, float):
                return math.nan
            if isinstance(x, list):
                return [poisoned(y) for y in x]
            return {k: poisoned(y) for k, y in x.items()} if isinstance(x, dict) else x
        nan = dict(payload, internal=poisoned(payload["internal"]))
        bad["NaN internal state"] = frame(json.dumps(nan).encode(), g.model.guid)
    seen = {}
    for what, b in bad.items():
        g.mark()
        status, restored = g.deserialize(b)
        if status == OK:  # pythonfmu's bytes: only the slave tells, at fmi2SetFMUstate
            status = g("SetFMUstate", restored)
            assert g("FreeFMUstate", ctypes.byref(restored)) == OK
        seen[what] = status
        if what == "huge values" and status == OK:  # finite and in range: a state it may take,
            out = _outputs(g)                       # but never an infinite output with OK
            assert out[0] != OK or all(map(math.isfinite, out[1])), out
            continue
        assert status == ERROR and g.errors(), (what, status)
        assert _outputs(g) == before, what        # the instance unchanged
    assert g.step(1e-4) == OK
    status, restored = g.deserialize(blob)       # its own state still restores
    assert status == OK and g("SetFMUstate", restored) == OK
    g.free()
    return seen


@scenario
def a_stale_handle_never_names_a_newer_instance(g):
    # the shim once found instances by address: malloc gives a freed instance's address to
    # the next one, and a host's stale double free freed that newer live instance
    from fuzz import Host
    stale = g.c
    g.free()
    hosts = []
    for _ in range(50):
        host = Host(g.model)
        assert host.instantiate(g.model.guid, name="newer")
        hosts.append(host)
        assert host.c != stale                    # never the same handle twice
    g.dll.fmi2FreeInstance(stale)                 # the host's mistake: a double free
    for host in hosts:
        assert host.dll.fmi2SetupExperiment(host.c, 0, 0.0, 0.0, 0, 0.0) == OK
        host.dll.fmi2FreeInstance(host.c)
    return {"handles": len(hosts)}


@scenario
def invalid_utf8_and_overlong_strings_are_refused(g):
    from fmpy.fmi2 import fmi2String
    strings = [vr for vr, t, c, v, start, name in g.model.vars if t == "String"]
    if not strings:
        return {"strings": False}
    for text in (b"\xff\xfe", b"sp\xc0\x80ur", b"\xed\xa0\x80", b"x" * 5000):
        g.refused("SetString", g.vrs(strings[0]), 1, (fmi2String * 1)(text), text="must be UTF-8 text")
    g.init()                                      # the instance is alive and unchanged
    assert g.step() == OK
    g.free()


def _thread_states() -> int:
    """Thread states of this interpreter (walked with the GIL held: ctypes.pythonapi)."""
    api = ctypes.pythonapi
    api.PyInterpreterState_Head.restype = ctypes.c_void_p
    api.PyInterpreterState_ThreadHead.restype = ctypes.c_void_p
    api.PyInterpreterState_ThreadHead.argtypes = [ctypes.c_void_p]
    api.PyThreadState_Next.restype = ctypes.c_void_p
    api.PyThreadState_Next.argtypes = [ctypes.c_void_p]
    n, ts = 0, api.PyInterpreterState_ThreadHead(api.PyInterpreterState_Head())
    while ts:
        n, ts = n + 1, api.PyThreadState_Next(ts)
    return n


@scenario
def a_host_calling_from_new_threads_keeps_no_thread_state_each(g):
    # the shim gives a native host thread a lasting Python thread state; one stayed for every
    # thread that ever called (a C host stepping from a new thread each time grew for ever)
    import shutil
    import tempfile
    if shutil.which("cc") is None:
        return {"compiler": False}
    lib = Path(tempfile.mkdtemp()) / "threads.so"
    subprocess.run(["cc", "-shared", "-fPIC", "-pthread", "-o", str(lib), str(HERE / "native" / "threads.c")],
                   check=True)
    helper = ctypes.CDLL(str(lib)).calls_from_new_threads
    helper.argtypes = [ctypes.c_void_p, ctypes.c_void_p, ctypes.c_int]
    g.init()
    before = _thread_states()
    assert helper(ctypes.cast(g.dll.fmi2DoStep, ctypes.c_void_p), g.c, 200) == 0
    g.mark()
    assert g.step(0.0, -1.0) == ERROR            # any later call deletes the ended threads' states
    after = _thread_states()
    assert after - before <= 2, (before, after)
    assert g.step() == OK
    g.free()
    return {"thread_states": after - before}


# --- the driver (a fresh interpreter; each scenario in a forked child) -------------------
def main(kind: str, fmu_path: str, scratch: str, names=None) -> None:
    """Print one JSON line per scenario: {"scenario", "ok", "error"}."""
    sys.path.insert(0, str(HERE))
    from fuzz import Model, warm_up
    from fmpy import extract

    model = Model(kind, extract(fmu_path, os.path.join(scratch, kind)))
    warm_up({kind: model})
    for name in names or SCENARIOS:
        r, w = os.pipe()
        pid = os.fork()
        if pid == 0:  # child
            os.close(r)
            signal.alarm(60)  # a hang becomes SIGALRM, a failed scenario
            try:
                g = Guarded(model)
                assert g.c, "fmi2Instantiate returned NULL"
                out = {"ok": True, "observed": SCENARIOS[name](g)}
            except BaseException:
                out = {"ok": False, "error": traceback.format_exc()[-1500:]}
            os.write(w, json.dumps(out).encode())
            os.close(w)
            os._exit(0)
        os.close(w)
        data = b""
        while chunk := os.read(r, 65536):
            data += chunk
        os.close(r)
        _, status = os.waitpid(pid, 0)
        if os.WIFSIGNALED(status):
            out = {"ok": False, "error": f"killed by signal {os.WTERMSIG(status)}"}
        else:
            out = json.loads(data or b'{"ok": false, "error": "no result"}')
        print(json.dumps({"scenario": name, **out}), flush=True)


@pytest.mark.parametrize("kind", KINDS)
def test_guard_scenarios_each_in_a_fresh_process(run_script, fmu_paths, kind):
    res = run_script(f"import test_fmu_guard\ntest_fmu_guard.main({kind!r}, FMU_PATHS[{kind!r}], SCRATCH)",
                     timeout=600)
    results = {}
    for line in res.stdout.splitlines():
        if line.startswith("{"):
            r = json.loads(line)
            results[r["scenario"]] = r
    assert res.returncode == 0, res.stderr[-3000:]
    assert sorted(results) == sorted(SCENARIOS), res.stderr[-3000:]
    failed = {n: r["error"] for n, r in results.items() if not r["ok"]}
    assert not failed, "\n\n".join(f"{n}:\n{e}" for n, e in failed.items())


def test_fuzz_subset_no_crash_hang_fatal_or_nan(fmu_paths, tmp_path):
    # the seeded subset of benchmarks/fuzz_fmus.py: 30 sequences per kind (conformant, perturbed, random)
    folder = Path(next(iter(fmu_paths.values()))).parent
    res = subprocess.run([sys.executable, str(HERE / "fuzz.py"), "--fmus", str(folder), "--kinds",
                          ",".join(KINDS), "--sequences", "30", "--seed", "11", "--json"],
                         capture_output=True, text=True, timeout=600, cwd=tmp_path,
                         env={**os.environ, "TMPDIR": str(tmp_path)})
    assert res.returncode == 0, res.stderr[-3000:]
    summary = json.loads(res.stdout.strip().splitlines()[-1])
    assert sorted(summary) == sorted(KINDS)
    for kind, s in summary.items():
        assert s["sequences"] == 30, kind
        assert s["crashes"] == [] and s["hangs"] == [] and s["harness_errors"] == [], (kind, s)
        assert s["statuses"].get("Fatal", 0) == 0, (kind, s["by_op"])
        assert s["nan_outputs"] == 0 and s["unlogged_errors"] == 0, (kind, s)
        assert s["foreign_states_accepted"] == 0, (kind, s)  # another kind's state is refused
        assert s["statuses"].get("Error", 0) > 0  # the non-conformant calls were refused
        assert s["stepped"] > 0                   # and some sequences got as far as stepping
        # the edges that once gave NaN or inf outputs with fmi2OK were reached: a first step
        # of h <= 1e-13 s, (the bodies) a sensor_cutoff <= 1e-3 Hz, and huge finite inputs,
        # outputs read right after
        assert s["edge"].get("step", 0) >= 2 and s["edge"].get("huge", 0) >= 1, (kind, s["edge"])
        if kind in ("GearMesh", "Motor", "Load"):
            assert s["edge"].get("cutoff", 0) >= 2, (kind, s["edge"])


def test_fmus_ship_the_shim_and_the_variable_table(fmu_paths):
    from fmpy import read_model_description

    from gearcore.fmi.build import guard_binary
    shim = guard_binary().read_bytes()
    for kind in KINDS:
        md = read_model_description(str(fmu_paths[kind]))
        with zipfile.ZipFile(fmu_paths[kind]) as zf:
            assert zf.read(f"binaries/linux64/Gearcore{kind}.so") == shim
            assert zf.read("resources/pythonfmu-export.so")[:4] == b"\x7fELF"
            lines = zf.read("resources/guard.txt").decode().splitlines()
        assert lines[0] == md.guid
        table = {int(line.split()[0]): line.split()[1:] for line in lines[1:]}
        assert table == {v.valueReference: [v.type, v.causality, v.variability, v.name]
                         for v in md.modelVariables}


def test_source_hash_covers_the_shim(monkeypatch, tmp_path):
    from gearcore.fmi import build

    before = build.source_hash("Shaft")
    fake = tmp_path / "_fmi2guard.so"
    fake.write_bytes(build.guard_binary().read_bytes() + b"\0")
    monkeypatch.setattr(build, "guard_binary", lambda: fake)
    assert build.source_hash("Shaft") != before
