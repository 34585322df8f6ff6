"""Seeded fuzzing of the gearcore FMUs through FMPy's raw FMI 2.0 calls.

Each sequence is a random series of FMI calls on one instance, generated from a seed
(``random.Random(f"{seed}/{kind}/{index}")``, so any sequence replays exactly), by
``index % 3`` *conformant* (the FMI 2.0 co-simulation state machine followed, valid
references and plausible values, the statuses returned steering the next call),
*perturbed* (such a walk with one call in four replaced by a random one) or *random* (any
call in any state).  Random calls use unknown or mistyped value references, NaN/inf/huge
values, zero, negative and 10 s steps, foreign, freed and corrupted FMU states, and go on
after an error, a fatal and fmi2FreeInstance.

Every sequence runs in its own child process, forked from a driver that has loaded and
warmed up the FMUs: a child killed by a signal is a *crash*, one that gives no result
within the timeout a *hang*.  Per call the FMI status is recorded; a getReal that returns
fmi2OK/fmi2Warning with a non-finite value is a *NaN output*; an fmi2Error or fmi2Fatal
return during which the FMU logged nothing at status >= fmi2Error is *unlogged*.

Run it as a program (the driver must be a fresh process: forking pytest is not safe)::

    python tests/fmus/fuzz.py --fmus DIR --kinds Shaft,Motor --sequences 30 --seed 1 --json
    python tests/fmus/fuzz.py --fmus DIR --replay GearMesh 17     # one sequence, call by call

``benchmarks/fuzz_fmus.py`` builds the FMUs and prints the table.
"""

from __future__ import annotations

import argparse
import collections
import ctypes
import json
import math
import multiprocessing
import multiprocessing.connection
import os
import random
import shutil
import sys
import time
from pathlib import Path

MODES = ("conformant", "perturbed", "random")
STATUS = {0: "OK", 1: "Warning", 2: "Discard", 3: "Error", 4: "Fatal", 5: "Pending"}
FMI_TYPES = ("Real", "Integer", "Boolean", "String")
GOOD_STEPS = (1.0 / 25600, 1e-4, 5e-4)
WILD_STEPS = (0.0, -1e-4, 10.0, 1e-12, float("nan"), float("inf"), -float("inf"), 1e300, 1e-14, 5e-324, 1e-10)
#: edge sequences (every sixth, conformant): a first doStep this short, or a sensor_cutoff this
#: low set before initialization (each once gave NaN outputs for ever with fmi2OK), or every
#: Real input at a huge finite value before the first step (once inf outputs with fmi2OK)
EDGE_STEPS = (1e-13, 1e-14, 1e-15, 5e-324)
EDGE_CUTOFFS = (1e-3, 1e-4, 1e-9, 5e-324)
EDGE_HUGE = (1e308, -1.7e308, 1e300)
WILD_REALS = (float("nan"), float("inf"), -float("inf"), 1e300, -1e300, 1e-300, 0.0, -0.0, 1e308, -1.7e308,
              5e-324)
WILD_INTS = (0, -1, 1, 2**31 - 1, -2**31, 7)
WILD_STRINGS = ("", "turbo", "curve", "x" * 5000, "none", "spur", "crack", "\u00e9\u00e8", "%s%n%s%x",
                "spur%s", "%" * 3000, b"\xff\xfe%s", b"\xc0\x80", b"sp\xedur", "\U0001f600" * 1500)
#: instance names: '%' conversions (the guard's log relay once formatted them), long, non-ASCII
WILD_NAMES = ("st%sage2", "%s%s%s%n", "n" * 900 + "%s", "\u00e9%d", b"bad\xff%s")
STRING_WORDS = ("none", "spur", "helical", "bevel", "crack", "spall", "chipping", "breakage",
                "torsional", "lateral", "constant_torque", "speed_control", "induction", "polynomial")


#: bytes of the guard's frame before the payload (magic, length, checksum, GUID field)
FRAME = 72


def frame(payload: bytes, guid: str) -> bytes:
    """The guard's frame of a serialized state: magic, LE length, LE FNV-1a-64 of the GUID
    field and the payload, the writing FMU's GUID (48 bytes, NUL-padded), payload."""
    field = guid.encode()[:47].ljust(48, b"\0")
    h = 0xCBF29CE484222325
    for byte in field + payload:
        h = ((h ^ byte) * 0x100000001B3) & 0xFFFFFFFFFFFFFFFF
    return b"GCSTATE2" + len(payload).to_bytes(8, "little") + h.to_bytes(8, "little") + field + payload


# --- the FMU as the child sees it ---------------------------------------------------------
class Model:
    """What a sequence needs to know of one unzipped FMU (picklable)."""

    def __init__(self, kind: str, unzipdir: str):
        from fmpy import read_model_description

        md = read_model_description(unzipdir)
        self.kind, self.unzipdir = kind, unzipdir
        self.guid = md.guid
        self.identifier = md.coSimulation.modelIdentifier
        self.vars = [(v.valueReference, v.type, v.causality, v.variability, v.start, v.name)
                     for v in md.modelVariables]
        self.max_vr = max(v[0] for v in self.vars)
        self.foreign = []  # serialized states of the other kinds (warm_up fills it)


class Host:
    """One instance driven through the raw ``dll.fmi2*`` functions of FMPy's FMU2Slave."""

    def __init__(self, model: Model):
        from fmpy import calloc, free
        from fmpy.fmi2 import (FMU2Slave, fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,
                               fmi2CallbackFunctions, fmi2CallbackLoggerTYPE)
        self.model = model
        self.logged = []  # (status, category, message) as the FMU logged them
        self.cb = fmi2CallbackFunctions()
        self.cb.logger = fmi2CallbackLoggerTYPE(
            lambda env, name, status, cat, msg: self.logged.append((status, (cat or b"").decode(errors="replace"),
                                                                    (msg or b"").decode(errors="replace"))))
        self.cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        self.cb.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        # no fmpy.logging.addLoggerProxy: it keeps one process-wide target logger, so with
        # several instances (threads) messages would reach the last one registered.  The
        # guard passes its messages unformatted (no % arguments), so they arrive whole.
        self.fmu = FMU2Slave(guid=model.guid, unzipDirectory=model.unzipdir,
                             modelIdentifier=model.identifier, instanceName=f"fuzz{model.kind}")
        self.dll = self.fmu.dll
        self.c = None

    def instantiate(self, guid: str, name=None):
        """fmi2Instantiate (co-simulation, logging on); the component or None."""
        uri = Path(self.model.unzipdir, "resources").as_uri()
        name = name or f"fuzz{self.model.kind}"
        self.c = self.dll.fmi2Instantiate(name if isinstance(name, bytes) else name.encode(), 1, guid.encode(),
                                          uri.encode(),
                                          ctypes.byref(self.cb), 0, 1)
        return self.c


# --- sequence generation and execution -------------------------------------------------------
class Sequence:
    """Generate and run one seeded sequence in this process; ``records`` is [(op, status, note)]."""

    def __init__(self, model: Model, seed, index: int, length: int | None = None, emit=None):
        self.model = model
        self.rng = random.Random(f"{seed}/{model.kind}/{index}")
        self.mode = MODES[index % 3]
        self.conformant = self.mode == "conformant"
        self.length = length or self.rng.randint(8, 50)
        self.emit = emit or (lambda rec: None)
        self.records = []
        self.state = "instantiated"   # the harness's own idea of the FMI state
        self.time = 0.0
        self.handles = []             # (ctypes state, call state at capture)
        self.freed = []               # freed handle values: reused by non-conformant calls
        self.blobs = []               # serialized states
        self.setup_done = False
        self._before = "instantiated"
        # every sixth sequence (a conformant one) starts at an edge: in turn a tiny sensor
        # cutoff, a tiny first step and huge inputs (see EDGE_STEPS), its outputs read right after
        self.edge = None if index % 6 else ("cutoff", "step", "huge")[(index // 6) % 3]
        self.first_step = True

    # --- argument generators -------------------------------------------------------------
    def _var(self, kinds=None, settable_in=None):
        vs = self.model.vars
        if kinds:
            vs = [v for v in vs if v[1] in kinds]
        if settable_in:
            vs = [v for v in vs if self._settable(v, settable_in)]
        return self.rng.choice(vs) if vs else None

    @staticmethod
    def _settable(v, state):
        _, _, causality, variability, _, _ = v
        if causality == "input":
            return state in ("instantiated", "initialization", "stepComplete")
        if causality == "parameter":
            return state in ("instantiated", "initialization") or (state == "stepComplete" and variability == "tunable")
        return False

    def _sane(self, v):
        vr, typ, _, _, start, _ = v
        r = self.rng
        if typ == "Real":
            x = float(start or 0.0)
            return x * (1 + 0.05 * r.gauss(0, 1)) if x else 0.01 * r.gauss(0, 1)
        if typ == "Integer":
            return int(start or 0)
        if typ == "Boolean":
            return start in (True, "true", 1, "1")
        return start if r.random() < 0.8 else r.choice(STRING_WORDS)

    def _wild(self, typ):
        r = self.rng
        if typ == "Real":
            return r.choice(WILD_REALS) if r.random() < 0.6 else r.choice((-1, 1)) * 10 ** r.uniform(-20, 20)
        if typ == "Integer":
            return r.choice(WILD_INTS) if r.random() < 0.7 else r.randint(-1000, 1000)
        if typ == "Boolean":
            return r.choice((0, 1, 2, -1))
        return r.choice(WILD_STRINGS + STRING_WORDS)

    def _wild_vrs(self, typ, n):
        r, out = self.rng, []
        for _ in range(n):
            u = r.random()
            if u < 0.5:
                v = self._var((typ,)) or self._var()
                out.append(v[0])
            elif u < 0.8:
                out.append(self._var()[0])  # any type
            else:
                out.append(r.choice((self.model.max_vr + 1, 9999, 2**32 - 1, 2**31)))
        return out

    # --- the calls ------------------------------------------------------------------------
    def _record(self, op, status, note=""):
        rec = (op, status, note, self._before)
        self.records.append(rec)
        self.emit(rec)

    def _call(self, op, fn, *args):
        self._before = self.state
        before = len(self.host.logged)
        status = fn(*args)
        logged = any(entry[0] >= 3 for entry in self.host.logged[before:])
        note = "unlogged" if status >= 3 and not logged and op != "after_free" else ""
        return status, note

    def _array(self, typ, values):
        from fmpy.fmi2 import fmi2Boolean, fmi2Integer, fmi2Real, fmi2String
        if typ == "Real":
            return (fmi2Real * len(values))(*values)
        if typ == "Integer":
            return (fmi2Integer * len(values))(*[max(-2**31, min(2**31 - 1, int(x))) for x in values])
        if typ == "Boolean":
            return (fmi2Boolean * len(values))(*[int(x) for x in values])
        return (fmi2String * len(values))(*[x if isinstance(x, bytes) else str(x).encode() for x in values])

    def op_set(self, wild):
        r = self.rng
        if wild:
            typ = r.choice(FMI_TYPES)
            n = r.randint(0, 4)
            vrs = self._wild_vrs(typ, n)
            values = [self._wild(typ) if r.random() < 0.7 else 0 for _ in vrs]
            if typ == "String":
                values = [x if isinstance(x, (str, bytes)) else str(x) for x in values]
        else:
            v = self._var(settable_in=self.state)
            if v is None:
                return self.op_get(False)
            typ, vrs, values = v[1], [v[0]], [self._sane(v)]
        from fmpy.fmi2 import fmi2ValueReference
        vr = (fmi2ValueReference * len(vrs))(*vrs)
        null = wild and vrs and r.random() < 0.1
        status, note = self._call(f"set{typ}", getattr(self.host.dll, f"fmi2Set{typ}"), self.host.c, vr,
                                  len(vrs), None if null else self._array(typ, values))
        self._record(f"set{typ}", status, note)
        self._after(status)

    def op_get(self, wild, typ=None):
        r = self.rng
        if wild:
            typ = r.choice(FMI_TYPES)
            vrs = self._wild_vrs(typ, r.randint(0, 4))
        else:
            typ = typ or self._var()[1]
            vrs = [x[0] for x in self.model.vars if x[1] == typ]
        from fmpy.fmi2 import fmi2Boolean, fmi2Integer, fmi2Real, fmi2String, fmi2ValueReference
        out = ({"Real": fmi2Real, "Integer": fmi2Integer, "Boolean": fmi2Boolean, "String": fmi2String}[typ]
               * max(1, len(vrs)))()
        vr = (fmi2ValueReference * len(vrs))(*vrs)
        status, note = self._call(f"get{typ}", getattr(self.host.dll, f"fmi2Get{typ}"), self.host.c, vr,
                                  len(vrs), out)
        if typ == "Real" and status <= 1 and any(not math.isfinite(out[k]) for k in range(len(vrs))):
            note = "nan_output"
        self._record(f"get{typ}", status, note)
        self._after(status)

    def op_setup(self, wild):
        t0 = self.rng.choice((0.0, 0.0, 1.5, float("nan"))) if wild else 0.0
        status, note = self._call("setupExperiment", self.host.dll.fmi2SetupExperiment, self.host.c, 0, 0.0,
                                  t0, 0, 0.0)
        self._record("setupExperiment", status, note)
        if status <= 1:
            self.time, self.setup_done = t0, True
        self._after(status)

    def _simple(self, name, fn, new_state):
        status, note = self._call(name, fn, self.host.c)
        self._record(name, status, note)
        if status <= 1 and new_state:
            self.state = new_state
        self._after(status)
        return status

    def op_enter(self, wild):
        self._simple("enterInitializationMode", self.host.dll.fmi2EnterInitializationMode, "initialization")

    def op_exit(self, wild):
        cutoff = next((v for v in self.model.vars if v[5] == "sensor_cutoff"), None)
        if self.edge == "cutoff" and cutoff is not None and self.state == "initialization":
            from fmpy.fmi2 import fmi2Real, fmi2ValueReference
            status, note = self._call("setReal", self.host.dll.fmi2SetReal, self.host.c,
                                      (fmi2ValueReference * 1)(cutoff[0]), 1,
                                      (fmi2Real * 1)(self.rng.choice(EDGE_CUTOFFS)))
            self._record("setReal", status, note)
            self.emit(("edge", "cutoff"))
        self._simple("exitInitializationMode", self.host.dll.fmi2ExitInitializationMode, "stepComplete")

    def op_terminate(self, wild):
        self._simple("terminate", self.host.dll.fmi2Terminate, "terminated")

    def op_reset(self, wild):
        if self._simple("reset", self.host.dll.fmi2Reset, "instantiated") <= 1:
            self.time, self.setup_done = 0.0, False

    def op_step(self, wild):
        r = self.rng
        h = r.choice(WILD_STEPS) if wild and r.random() < 0.6 else r.choice(GOOD_STEPS)
        first = self.first_step
        edge = self.edge == "step" and first and not wild
        if edge:
            h = r.choice(EDGE_STEPS)
            self.emit(("edge", "step"))
        if self.edge == "huge" and first and not wild:
            from fmpy.fmi2 import fmi2Real, fmi2ValueReference
            ins = [v[0] for v in self.model.vars if v[1] == "Real" and v[2] == "input"]
            if ins:
                status, note = self._call("setReal", self.host.dll.fmi2SetReal, self.host.c,
                                          (fmi2ValueReference * len(ins))(*ins), len(ins),
                                          (fmi2Real * len(ins))(*[r.choice(EDGE_HUGE) for _ in ins]))
                self._record("setReal", status, note)
                self.emit(("edge", "huge"))
        self.first_step = False
        t = self.time if not wild or r.random() < 0.8 else r.choice((0.0, -1.0, float("nan")))
        status, note = self._call("doStep", self.host.dll.fmi2DoStep, self.host.c, t, h, 1)
        self._record("doStep", status, note)
        if status <= 1:
            self.time = t + h
        elif status == 2:
            self.state = "stepFailed"
        self._after(status)
        if first and self.edge and not wild:
            self.op_get(False, typ="Real")  # the outputs right after: never NaN with fmi2OK

    def op_get_state(self, wild):
        from fmpy.fmi2 import fmi2FMUstate
        s = fmi2FMUstate()
        status, note = self._call("getFMUstate", self.host.dll.fmi2GetFMUstate, self.host.c, ctypes.byref(s))
        self._record("getFMUstate", status, note)
        if status <= 1:
            self.handles.append((s, self.state, self.time))
        self._after(status)

    def _pick_handle(self, wild):
        from fmpy.fmi2 import fmi2FMUstate
        r = self.rng
        if wild and (not self.handles or r.random() < 0.3):
            choice = r.random()
            if self.freed and choice < 0.5:
                return None, fmi2FMUstate(r.choice(self.freed))
            return None, fmi2FMUstate(r.choice((0, 8, 0xdeadbeef)))  # never issued
        if not self.handles:
            return None, None
        k = r.randrange(len(self.handles))
        return k, self.handles[k][0]

    def op_set_state(self, wild):
        k, s = self._pick_handle(wild)
        if s is None:
            return self.op_get_state(wild)
        status, note = self._call("setFMUstate", self.host.dll.fmi2SetFMUstate, self.host.c, s)
        self._record("setFMUstate", status, note)
        if status <= 1 and k is not None and self.handles[k][1] is not None:
            self.state, self.time = self.handles[k][1], self.handles[k][2]
        self._after(status)

    def op_free_state(self, wild):
        k, s = self._pick_handle(wild)
        if s is None:
            return self.op_get_state(wild)
        value = s.value
        status, note = self._call("freeFMUstate", self.host.dll.fmi2FreeFMUstate, self.host.c, ctypes.byref(s))
        self._record("freeFMUstate", status, note)
        if k is not None and status <= 1:
            self.handles.pop(k)
            self.freed.append(value)
        self._after(status)

    def op_serialize(self, wild):
        k, s = self._pick_handle(wild)
        if s is None:
            return self.op_get_state(wild)
        size = ctypes.c_size_t()
        status, note = self._call("serializedFMUstateSize", self.host.dll.fmi2SerializedFMUstateSize,
                                  self.host.c, s, ctypes.byref(size))
        self._record("serializedFMUstateSize", status, note)
        self._after(status)
        if status > 1:
            return
        n = size.value
        if wild and self.rng.random() < 0.3:
            n = self.rng.choice((0, max(0, n - 1), n + 7))
        buf = ctypes.create_string_buffer(max(n, 1))
        status, note = self._call("serializeFMUstate", self.host.dll.fmi2SerializeFMUstate, self.host.c, s,
                                  buf, n)
        self._record("serializeFMUstate", status, note)
        if status <= 1:
            self.blobs.append((buf.raw[:n], self.handles[k][1] if k is not None else None,
                               self.handles[k][2] if k is not None else self.time))
        self._after(status)

    def op_deserialize(self, wild):
        from fmpy.fmi2 import fmi2FMUstate
        r = self.rng
        if self.blobs:
            blob, _, t = r.choice(self.blobs)
        elif not wild:  # nothing serialized yet: a conformant host has nothing to restore
            return self.op_get_state(wild)
        else:
            blob, t = frame(b"{}", self.model.guid), self.time
            wild = True
        foreign = False
        if wild:
            b = bytearray(blob)
            how = r.randrange(6)
            if how == 0 and b:
                b[r.randrange(len(b))] ^= 1 << r.randrange(8)           # one bit flipped
            elif how == 1:
                b = b[: r.randrange(len(b) + 1)]                          # truncated
            elif how == 2:
                b = bytearray(r.getrandbits(8) for _ in range(r.randint(0, 64)))  # noise
            elif how == 3 and len(b) > FRAME:
                b[FRAME:] = b"{\"not\": \"a state\"}"                      # payload swapped
            elif how == 4:  # a well-framed payload that is not a state of this kind
                b = bytearray(frame(r.choice((b"{}", b"[1, 2]", b"\xff\xfe", b"null", blob[FRAME:][::-1],
                                              _huge_values(blob[FRAME:]))), self.model.guid))
            elif how == 5 and self.model.foreign:  # another kind's state, framed as it wrote it
                b = bytearray(r.choice(self.model.foreign))
                foreign = True
            blob = bytes(b)
        s = fmi2FMUstate()
        buf = ctypes.create_string_buffer(blob, max(len(blob), 1))
        status, note = self._call("deSerializeFMUstate", self.host.dll.fmi2DeSerializeFMUstate, self.host.c,
                                  buf, len(blob), ctypes.byref(s))
        if foreign and status <= 1:
            note = "foreign_accepted"  # a state of another kind must be refused
        self._record("deSerializeFMUstate", status, note)
        if status <= 1 and not foreign:
            self.handles.append((s, None, t))
        self._after(status)

    def op_debug(self, wild):
        cats = (ctypes.c_char_p * 2)(b"logAll", b"nonsense" if wild else b"logStatusError")
        status, note = self._call("setDebugLogging", self.host.dll.fmi2SetDebugLogging, self.host.c, 1, 2, cats)
        self._record("setDebugLogging", status, note)
        self._after(status)

    def op_status(self, wild):
        v = ctypes.c_double()
        status, note = self._call("getRealStatus", self.host.dll.fmi2GetRealStatus, self.host.c, 2,
                                  ctypes.byref(v))
        self._record("getRealStatus", status, note)

    def _after(self, status):
        if status == 3 and self.conformant:  # FMI 2.0: fmi2Error enters the error state
            self.state = "error"
        elif status >= 4:
            self.state = "fatal"

    # --- the walk -------------------------------------------------------------------------
    #: FMI 2.0 co-simulation: the calls a conformant host may make in each state, weighted
    #: so that a walk gets through initialisation into stepping ("fstate": one FMU-state call)
    LEGAL = {
        "instantiated": {"set": 3, "fstate": 1, "reset": 0.3, "debug": 0.3},
        "initialization": {"set": 3, "get": 2, "exit": 4, "fstate": 0.5, "reset": 0.2},
        "stepComplete": {"step": 8, "set": 3, "get": 3, "terminate": 0.3, "fstate": 2, "reset": 0.2,
                         "status": 0.3},
        "stepFailed": {"get": 1, "terminate": 1, "set_state": 1, "reset": 1, "get_state": 0.3, "status": 0.3},
        "terminated": {"get": 1, "reset": 2, "fstate": 1},
        "error": {"get": 1, "reset": 1},
        "fatal": {},
    }
    FSTATE = ("get_state", "set_state", "free_state", "serialize", "deserialize")
    ANY = ("setup", "enter", "exit", "step", "step", "step", "set", "set", "get", "get", "terminate", "reset",
           "get_state", "set_state", "free_state", "serialize", "deserialize", "debug", "status", "after_free")

    def _legal(self):
        options = dict(self.LEGAL[self.state])
        if self.state == "instantiated":  # fmi2SetupExperiment, then fmi2EnterInitializationMode
            options["enter" if self.setup_done else "setup"] = 4
        if not options:
            return None
        name = self.rng.choices(list(options), weights=list(options.values()))[0]
        return self.rng.choice(self.FSTATE) if name == "fstate" else name

    def run(self):
        """Run the sequence: conformant, perturbed (a legal walk with one call in four
        replaced by any call with wild arguments) or random, by ``index % 3``."""
        r = self.rng
        self.host = Host(self.model)
        guid = self.model.guid
        if self.mode == "random" and r.random() < 0.1:
            guid = "{00000000-0000-0000-0000-000000000000}"
        name = r.choice(WILD_NAMES) if self.mode != "conformant" and r.random() < 0.3 else None
        c = self.host.instantiate(guid, name)
        self._record("instantiate", 0 if c else 3, "" if c else "NULL")
        if not c:
            return self.records
        for _ in range(self.length):
            if self.mode == "random" or (self.mode == "perturbed" and r.random() < 0.25):
                name, wild = r.choice(self.ANY), r.random() < 0.7
            else:
                name, wild = self._legal(), False
                if name is None:
                    break
            if name == "after_free":
                break
            getattr(self, f"op_{name}")(wild)
        if any("the instance is dead" in m for _, _, m in self.host.logged):
            self.emit(("dead",))  # the guard shim saw pythonfmu fail inside and cut it off
        self._before = self.state
        self.host.dll.fmi2FreeInstance(self.host.c)
        self._record("freeInstance", 0)
        if self.mode != "conformant" and r.random() < 0.3:  # the host keeps calling a freed instance
            status = self.host.dll.fmi2DoStep(self.host.c, self.time, 1e-4, 1)
            self._record("after_free", status)
        return self.records


# --- the driver: one forked child per sequence ------------------------------------------------
def _child(model, seed, index, conn):
    import warnings
    warnings.simplefilter("ignore")  # the slaves' GeometryWarnings on random gear data: noise here

    def emit(rec):
        conn.send(rec)
    try:
        Sequence(model, seed, index, emit=emit).run()
        conn.send(("done",))
    except BaseException as exc:  # a Python-side harness error: reported, not a crash
        conn.send(("harness_error", repr(exc)))
    conn.close()
    os._exit(0)  # no interpreter teardown: the verdict is the sequence's, not the exit's


def _huge_values(payload: bytes) -> bytes:
    """A state payload with every number of its variables at 1e308 (finite, absurd)."""
    try:
        state = json.loads(payload)
        state["values"] = {k: 1e308 if isinstance(v, float) else v for k, v in state["values"].items()}
        return json.dumps(state).encode()
    except Exception:
        return payload


def warm_up(models: dict) -> None:
    """A legal run of every kind in the driver, so forked children inherit compiled kernels;
    each model gets the serialized states of the other kinds (``Model.foreign``)."""
    blobs = {}
    for model in models.values():
        host = Host(model)
        c = host.instantiate(model.guid)
        assert c, model.kind
        host.dll.fmi2SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0)
        host.dll.fmi2EnterInitializationMode(c)
        host.dll.fmi2ExitInitializationMode(c)
        for k in range(3):
            host.dll.fmi2DoStep(c, k * 1e-4, 1e-4, 1)
        from fmpy.fmi2 import fmi2FMUstate
        s, size = fmi2FMUstate(), ctypes.c_size_t()
        if host.dll.fmi2GetFMUstate(c, ctypes.byref(s)) == 0 and \
                host.dll.fmi2SerializedFMUstateSize(c, s, ctypes.byref(size)) == 0:
            buf = ctypes.create_string_buffer(size.value)
            if host.dll.fmi2SerializeFMUstate(c, s, buf, size.value) == 0:
                blobs[model.kind] = buf.raw
        host.dll.fmi2Terminate(c)
        host.dll.fmi2FreeInstance(c)
    for model in models.values():
        model.foreign = [b for k, b in blobs.items() if k != model.kind]


def fuzz(models: dict, sequences: int, seed=0, timeout: float = 20.0, jobs: int = 2, progress=None) -> dict:
    """Run ``sequences`` sequences per kind, ``jobs`` children at a time; returns the summary.

    Summary: per kind ``sequences``, ``stepped`` (sequences with a successful fmi2DoStep), ``dead`` (sequences whose
    instance the shim cut off after pythonfmu failed inside), ``crashes`` [(index, signal, last op)], ``hangs``
    [(index, last op)], ``statuses`` {status name: count}, ``by_op`` {op: {status: count}},
    ``conformant_errors`` {op: count} (fmi2Error/Fatal from calls the standard allows),
    ``first_conformant_error`` {"op in state": count} (the first such call of a sequence),
    ``nan_outputs``, ``unlogged_errors``, ``foreign_states_accepted`` (another kind's serialized state
    given fmi2OK), ``fatal``, ``harness_errors``.
    """
    ctx = multiprocessing.get_context("fork")
    todo = [(kind, i) for i in range(sequences) for kind in models]
    running = {}  # conn -> [process, kind, index, deadline, records]
    summary = {kind: {"sequences": 0, "crashes": [], "hangs": [], "statuses": collections.Counter(),
                      "by_op": collections.defaultdict(collections.Counter),
                      "conformant_errors": collections.Counter(), "first_conformant_error": collections.Counter(),
                      "stepped": 0, "dead": 0, "nan_outputs": 0, "unlogged_errors": 0, "foreign_states_accepted": 0,
                      "fatal": 0, "harness_errors": [], "edge": collections.Counter()} for kind in models}

    def finish(conn, verdict, detail=None):
        proc, kind, index, _, records = running.pop(conn)
        s = summary[kind]
        s["sequences"] += 1
        s["dead"] += any(r[0] == "dead" for r in records)
        for r in records:
            if r[0] == "edge":
                s["edge"][r[1]] += 1
        records = [r for r in records if r[0] not in ("done", "dead", "edge")]
        first = True
        for op, status, *note in records:
            name = STATUS.get(status, str(status))
            s["statuses"][name] += 1
            s["by_op"][op][name] += 1
            s["fatal"] += status == 4
            if note and note[0] == "nan_output":
                s["nan_outputs"] += 1
            if note and note[0] == "unlogged":
                s["unlogged_errors"] += 1
            if note and note[0] == "foreign_accepted":
                s["foreign_states_accepted"] += 1
            if MODES[index % 3] == "conformant" and status >= 3 and op != "instantiate":
                s["conformant_errors"][op] += 1
                if first:  # the call that failed first; the rest may be its consequence
                    s["first_conformant_error"][f"{op} in {note[1] if len(note) > 1 else '?'}"] += 1
                    first = False
        s["stepped"] += any(op == "doStep" and status <= 1 for op, status, *_ in records)
        last = records[-1][0] if records else "start"
        if verdict == "crash":
            s["crashes"].append((index, detail, last))
        elif verdict == "hang":
            s["hangs"].append((index, last))
        elif verdict == "harness_error":
            s["harness_errors"].append((index, detail))
        conn.close()
        if progress:
            progress(kind, index, verdict)

    while todo or running:
        while todo and len(running) < jobs:
            kind, index = todo.pop(0)
            parent, child = ctx.Pipe(duplex=False)
            p = ctx.Process(target=_child, args=(models[kind], seed, index, child), daemon=True)
            p.start()
            child.close()
            running[parent] = [p, kind, index, time.monotonic() + timeout, []]
        now = time.monotonic()
        wait = max(0.0, min(v[3] for v in running.values()) - now)
        for conn in multiprocessing.connection.wait(list(running), timeout=wait):
            entry = running[conn]
            try:
                while conn.poll():
                    rec = conn.recv()
                    if rec[0] == "harness_error":
                        entry[0].join()
                        finish(conn, "harness_error", rec[1])
                        break
                    entry[4].append(rec)
                    if rec[0] == "done":
                        entry[0].join()
                        finish(conn, "ok")
                        break
            except (EOFError, OSError):  # the child died without finishing
                entry[0].join()
                code = entry[0].exitcode
                finish(conn, "crash", -code if code and code < 0 else code)
        now = time.monotonic()
        for conn, entry in list(running.items()):
            if now > entry[3]:
                entry[0].kill()
                entry[0].join()
                finish(conn, "hang")
    return summary


def load_models(fmu_dir, kinds, unzip_root, unguarded: bool = False) -> dict:
    """{kind: Model} from the FMUs ``Gearcore<kind>.fmu`` in ``fmu_dir``.

    ``unguarded``: replace the guard shim by pythonfmu's own binary (the FMUs as they were
    before the guard shim), for comparison.
    """
    from fmpy import extract

    models = {}
    for kind in kinds:
        unzipdir = extract(str(Path(fmu_dir) / f"Gearcore{kind}.fmu"), str(Path(unzip_root) / kind))
        if unguarded:
            shutil.copy(Path(unzipdir, "resources", "pythonfmu-export.so"),
                        Path(unzipdir, "binaries", "linux64", f"Gearcore{kind}.so"))
        models[kind] = Model(kind, unzipdir)
    return models


def table(summary: dict) -> str:
    """The benchmark's table, one row per kind and a total."""
    cols = ("kind", "sequences", "stepped", "dead", "calls", "crashes", "hangs", "OK", "Warning", "Discard", "Error", "Fatal",
            "NaN outputs", "unlogged errors", "conformant Error")
    rows, total = [], collections.Counter()
    for kind, s in summary.items():
        row = {"kind": kind, "sequences": s["sequences"], "stepped": s["stepped"], "dead": s["dead"],
               "calls": sum(s["statuses"].values()),
               "crashes": len(s["crashes"]), "hangs": len(s["hangs"]), "NaN outputs": s["nan_outputs"],
               "unlogged errors": s["unlogged_errors"], "conformant Error": sum(s["conformant_errors"].values())}
        for name in ("OK", "Warning", "Discard", "Error", "Fatal"):
            row[name] = s["statuses"].get(name, 0)
        rows.append(row)
        total.update({k: v for k, v in row.items() if k != "kind"})
    rows.append({"kind": "total", **total})
    widths = [max(len(c), *(len(str(r.get(c, 0))) for r in rows)) for c in cols]
    fmt = lambda vals: "  ".join(str(v).rjust(w) for v, w in zip(vals, widths))  # noqa: E731
    lines = [fmt(cols), fmt("-" * w for w in widths)]
    lines += [fmt(r.get(c, 0) for c in cols) for r in rows]
    firsts = collections.Counter()
    for kind, s in summary.items():
        firsts.update({f"{kind}: {k}": v for k, v in s["first_conformant_error"].items()})
    if firsts:
        lines += ["", "first fmi2Error/fmi2Fatal of the conformant sequences (call in state: sequences):"]
        lines += [f"  {k}: {v}" for k, v in sorted(firsts.items(), key=lambda kv: -kv[1])]
    for kind, s in summary.items():
        for index, sig, last in s["crashes"]:
            lines.append(f"crash: {kind} sequence {index}, signal {sig}, after {last}")
        for index, last in s["hangs"]:
            lines.append(f"hang: {kind} sequence {index}, after {last}")
        for index, err in s["harness_errors"]:
            lines.append(f"harness error: {kind} sequence {index}: {err}")
    return "\n".join(lines)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--fmus", required=True, help="folder holding Gearcore<Kind>.fmu")
    ap.add_argument("--kinds", default="Motor,Shaft,GearMesh,Bearing,Load")
    ap.add_argument("--sequences", type=int, default=30, help="per kind")
    ap.add_argument("--seed", default="0")
    ap.add_argument("--timeout", type=float, default=20.0)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--unguarded", action="store_true", help="pythonfmu's binary without the shim")
    ap.add_argument("--json", action="store_true", help="print the summary as JSON")
    ap.add_argument("--replay", nargs=2, metavar=("KIND", "INDEX"), help="run one sequence here, verbosely")
    args = ap.parse_args(argv)
    import tempfile

    kinds = [args.replay[0]] if args.replay else args.kinds.split(",")
    root = tempfile.mkdtemp(prefix="gearcosim-fuzz-")
    try:
        models = load_models(args.fmus, kinds, root, args.unguarded)
        if args.replay:
            seq = Sequence(models[kinds[0]], args.seed, int(args.replay[1]),
                           emit=lambda rec: print(*rec, flush=True))
            seq.run()
            return 0
        warm_up(models)
        summary = fuzz(models, args.sequences, args.seed, args.timeout, args.jobs)
        if args.json:
            print(json.dumps(summary, default=dict))
        else:
            print(table(summary))
    finally:
        shutil.rmtree(root, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
