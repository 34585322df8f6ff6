"""FMI life cycle of the five FMUs in one host process: many instances, reset, free,
FMU state, and failures that must leave the host running.

With pythonfmu 0.7 a true fmi2Error (3) return is impossible: every Python exception
becomes cppfmu::FatalError in its C++ handle_py_exception, so a failing
fmi2ExitInitializationMode returns fmi2Fatal (4); a failing step returns fmi2Discard (2)
because GearcoreSlave.do_step logs and returns False instead of raising.  Our slaves log the
reason with status fmi2Error under logStatusError; the tests check the failing status,
that the message names the offending variable, and that the host carries on.  After
fmi2Fatal an instance is abandoned (FMI 2.0: no further call; pythonfmu 0.7 has released
its Python objects, see conftest.py); a discarded instance is freed.
"""

from __future__ import annotations

import math

import pytest
from fmpy.fmi1 import FMICallException

H = 1e-4
SPUR = {"kind": "spur", "dof": "torsional", "pinion.teeth": 36, "gear.teeth": 90, "module": 1.5e-3,
        "face_width": 15e-3, "pinion.w_start": 87.947, "gear.w_start": 87.947 * 36 / 90,
        "pinion.tau": 11.379, "gear.tau": -28.448, "fault[0].kind": "none"}  # seed 004 stage 2
START = {  # a valid, moving configuration of each kind
    "Motor": {"law": "speed_control", "speed": 303.27, "kp": 1.0, "ki": 10.0, "torque": 0.0,
              "flange.w_start": 300.0, "flange.tau": -2.0},
    "Load": {"law": "constant_torque", "torque": 28.448, "inertia": 0.05, "flange.w_start": 35.19,
             "flange.tau": 10.0},
    "Shaft": {"stiffness": 1e4, "damping": 1.0, "flange_a.phi": 1e-3, "flange_a.w": 2.0,
              "flange_b.phi": 0.0, "flange_b.w": 1.0},
    "Bearing": {"stiffness": 6.56e8, "damping": 1.8e3, "body.x": 1e-6, "body.vy": 1e-3},
    "GearMesh": SPUR,
}
OUTPUT = {"Motor": "flange.w", "Load": "flange.w", "Shaft": "tau", "Bearing": "body.f_x", "GearMesh": "dte"}


def test_every_fmu_kind_has_a_lifecycle_case():
    # the library's list of kinds drives the cases: a new kind cannot arrive untested
    from gearcore.fmi.build import KINDS
    assert set(START) == set(OUTPUT) == set(KINDS)


def _run(s, n=5):
    s.initialize(START[s.kind])
    for _ in range(n):
        s.step(H)
    return s.get(OUTPUT[s.kind])


def test_all_kinds_three_instances_reset_free_reinstantiate(slave):
    expected = {}
    for round_ in range(2):
        instances = [slave(kind, name=f"{kind}-{round_}-{i}") for kind in START for i in range(3)]
        for s in instances:                      # all 15 alive at once
            got = _run(s)
            assert math.isfinite(got) and got != 0.0
            assert expected.setdefault(s.kind, got) == got   # instances do not share state
        for s in instances:                      # fmi2Reset, then a full re-initialisation
            s.reset()
            assert _run(s) == expected[s.kind]
        for s in instances:
            s.free()


LIFECYCLE_SCRIPT = """
import math
dirs = load_fmus({k: FMU_PATHS[k] for k in KINDS}, SCRATCH)
for round_ in range(3):
    live = []
    for kind in KINDS:
        for i in range(3):
            s = Slave(kind, dirs, name=f"{kind}{round_}{i}")
            s.initialize(START[kind])
            for _ in range(3):
                s.step(1e-4)
            assert math.isfinite(s.get(OUTPUT[kind]))
            live.append(s)
            print("ok", kind, round_, i, flush=True)
    for s in live:
        s.reset()
        s.initialize(START[s.kind])
        s.step(1e-4)
        s.free()
print("DONE", flush=True)
"""


@pytest.mark.parametrize("kinds", [("Shaft", "Bearing", "GearMesh"), ("Motor",), ("Load",),
                                   ("Motor", "Shaft", "GearMesh", "Bearing", "Load")],
                         ids=["compliances+mesh", "Motor", "Load", "all"])
def test_reinstantiation_in_a_fresh_process(run_script, kinds):
    # No harness workaround here (conftest pin_slave_modules is not applied): pythonfmu 0.7's
    # findClass over-releases the slave module's __dict__ at every fmi2Instantiate; a slave
    # script without functions of its own (as Motor/Load were once) then loses its
    # module dict at the first instance and crashes the host at the second.
    body = f"KINDS = {kinds!r}\nSTART = {START!r}\nOUTPUT = {OUTPUT!r}\n" + LIFECYCLE_SCRIPT
    res = run_script(body)
    assert res.returncode == 0 and "DONE" in res.stdout, (res.returncode, res.stdout[-800:], res.stderr[-2000:])


@pytest.mark.parametrize("kind, n1, n2", [("GearMesh", 40, 60), ("Motor", 300, 200)])
def test_get_set_fmu_state_replays_exactly(slave, kind, n1, n2):
    s = slave(kind)
    s.initialize(START[kind])
    names = [v.name for v in s.md.modelVariables if v.causality == "output"]
    for _ in range(n1):
        s.step(H)
    t1 = s.time
    state = s.fmu.getFMUstate()
    for _ in range(n2):
        s.step(H)
    first = s.get(*names)
    s.fmu.setFMUstate(state)
    s.time = t1
    assert s.get(OUTPUT[kind]) != first[names.index(OUTPUT[kind])]  # really back at t1
    for _ in range(n2):
        s.step(H)
    assert s.get(*names) == first                                    # bit for bit
    # the serialized state (canSerializeFMUstate) replays the same way
    blob = s.fmu.serializeFMUstate(state)
    restored = s.fmu.deSerializeFMUstate(blob)
    s.fmu.setFMUstate(restored)
    s.time = t1
    for _ in range(n2):
        s.step(H)
    assert s.get(*names) == first
    s.fmu.freeFMUstate(restored)
    s.fmu.freeFMUstate(state)


def _assert_logged(s, name: str, text: str = ""):
    errors = [m for st, cat, m in s.log if st == 3 and cat == "logStatusError"]
    assert len(errors) == 1, s.log
    msg = errors[0]
    assert s.name in msg and name in msg and text in msg, msg
    assert "\n" not in msg          # one line


def _host_still_works(slave):
    s = slave("Shaft")
    s.initialize({"stiffness": 100.0, "flange_a.phi": 0.01, "flange_b.phi": 0.0, "flange_a.w": 0.0,
                  "flange_b.w": 0.0})
    s.step(H)
    assert s.get("tau") == pytest.approx(1.0, rel=1e-15)


@pytest.mark.parametrize("kind, values, name", [
    ("GearMesh", {**SPUR, "pinion.teeth": 3}, "pinion.teeth = 3"),
    ("Shaft", {"stiffness": -1.0}, "stiffness = -1.0"),
    ("Motor", {"law": 6}, "law = 6: must be one of 1 (constant_torque), 2 (speed_control), 3 (curve)"),
    ("Motor", {"law": "curve"}, "law = 3: the FMU offers"),
    # the one String, the table's file name, is guarded by the Integer table.source: a host
    # that drops it (OMSimulator drops every String) is refused, never run on the computed curve
    ("GearMesh", {**SPUR, "table.source": "table"}, "table.file = '': table.source = 2 (table) needs"),
    ("GearMesh", {**SPUR, "table.file": "k.csv"}, "table.file = 'k.csv': given but table.source = 1"),
    # 1.5 mm module: the root thickness is ~3.2 mm, a 5 mm crack cannot fit
    ("GearMesh", {**SPUR, "fault[0].kind": "crack", "fault[0].depth": 5e-3, "fault[0].angle": math.pi / 2},
     "fault[0].depth = 0.005"),
])
def test_invalid_parameter_is_logged_and_the_instance_refuses_to_step(slave, fails, kind, values, name):
    # pythonfmu 0.7 can only return fmi2Fatal from a raising exitInitializationMode, after
    # which the instance is unusable and libcosim aborts the host; the slaves therefore log
    # the error (status fmi2Error) at initialisation and refuse every step (fmi2Discard)
    s = slave(kind)
    s.fmu.setupExperiment(startTime=0.0)
    s.fmu.enterInitializationMode()
    s.set(values)
    s._call(s.fmu.exitInitializationMode)
    _assert_logged(s, name)
    assert fails(s._call, s.fmu.doStep, 0.0, H) >= 2   # fmi2Discard
    _host_still_works(slave)


@pytest.mark.parametrize("kind, values, bad", [
    ("Shaft", START["Shaft"], {"flange_a.phi": float("nan")}),
    ("GearMesh", SPUR, {"pinion.tau": float("nan")}),
])
def test_nan_input_is_refused_with_a_named_message(slave, fails, kind, values, bad):
    # the guard shim (gearcore/fmi/native/fmi2guard.c) refuses a non-finite Real at
    # fmi2SetReal with fmi2Error and leaves the value unchanged, so the instance steps on;
    # the Python side would refuse it at the next step (fmi2Discard) if it got through
    s = slave(kind)
    s.initialize(values)
    s.step(H)
    assert fails(s.set, bad) == 3                          # fmi2Error, not fmi2Fatal
    _assert_logged(s, f"input {next(iter(bad))} = nan")
    s.step(H)                                              # still usable
    _host_still_works(slave)


@pytest.mark.parametrize("values, inputs", [
    # a 1e-9 kg pinion on a 1e12 N/m support: sqrt(k/m) h ~ 3e6 per sub-step, RK4 explodes
    ({**SPUR, "dof": "lateral", "pinion.mass": 1e-9}, {"pinion_center.c": 1e12}),
    # 1e9 N.m on a 36-tooth pinion: the mesh deflection passes 1 mm within the first step
    (SPUR, {"pinion.tau": 1e9}),
], ids=["tiny-mass", "huge-torque"])
def test_diverging_gear_stage_fails_the_step(slave, values, inputs):
    s = slave("GearMesh")
    s.initialize(values)
    s.set(inputs)
    status = None
    for _ in range(10):
        try:
            s.step(1.0 / 25600)
        except FMICallException as exc:
            status = exc.status
            break
    assert status is not None and status >= 2, "the stage did not diverge"   # fmi2Discard
    # a coupling too stiff for the step is refused before it is integrated; a huge load diverges
    _assert_logged(s, "too stiff" if "pinion_center.c" in inputs else "diverged")
    _host_still_works(slave)


@pytest.mark.parametrize("kind", list(START))
def test_fmu_state_is_legal_right_after_instantiation_and_on_a_fresh_instance(slave, kind):
    # FMI 2.0 allows fmi2GetFMUstate in the instantiated state and fmi2SetFMUstate of a valid
    # state on any instance of the same FMU; neither may be fmi2Fatal
    s = slave(kind)
    early = s.fmu.getFMUstate()                  # before initialisation: no model yet
    s.fmu.setFMUstate(early)
    s.fmu.freeFMUstate(early)
    s.initialize(START[kind])
    for _ in range(3):
        s.step(H)
    state = s.fmu.getFMUstate()
    expected = [s.get(OUTPUT[kind])]
    s.step(H)
    expected.append(s.get(OUTPUT[kind]))
    fresh = slave(kind)                          # a new instance, never initialised
    fresh.fmu.setFMUstate(state)
    fresh.time = s.time - H
    assert fresh.get(OUTPUT[kind]) == expected[0]
    fresh.step(H)
    assert fresh.get(OUTPUT[kind]) == expected[1]  # the restored model steps on exactly
    s.fmu.freeFMUstate(state)


@pytest.mark.parametrize("kind, values, bad, text", [
    ("GearMesh", SPUR, {"fault[0].tooth": -1}, "fault[0].tooth = -1: must lie in [0, inf]"),
    ("GearMesh", SPUR, {"slices": 5000}, "slices = 5000: must lie in [0, 2000]"),
    ("Shaft", START["Shaft"], {"stiffness": -1.0}, "stiffness = -1.0: must lie in (0.0, inf]"),
], ids=["tooth", "slices", "stiffness"])
def test_declared_parameter_ranges_are_enforced(slave, kind, values, bad, text):
    s = slave(kind)
    s.initialize({**values, **bad})
    _assert_logged(s, next(iter(bad)), text)


def test_a_negative_coupling_stiffness_input_refuses_the_step(slave):
    # declared min 0 on every c and d input; the step is refused, the instance stays usable
    s = slave("GearMesh")
    s.initialize(SPUR)
    s.set({"pinion.c": -5.0})
    with pytest.raises(FMICallException):
        s.step(H)
    assert any("pinion.c = -5.0: must lie in [0.0, None]" in m for st, _, m in s.log if st == 3), s.log
    s.set({"pinion.c": 0.0})
    s.step(H)                                    # usable again


def test_a_port_wired_only_with_its_torque_says_what_to_connect(slave):
    # a user who wires only the physical ports (the shaft torque fed back, c = d = 0)
    # gets one warning per port naming the connections that make the coupling stable
    s = slave("GearMesh")
    s.initialize(SPUR)                       # pinion.tau and gear.tau given, no c, d, far end
    s.step(H)
    warnings_ = [m for st, _, m in s.log if st == 1]
    for p in ("pinion", "gear"):
        text = next(m for m in warnings_ if f"{p} is coupled explicitly" in m)
        for name in (f"{p}.c", f"{p}.d", f"{p}.phi_far", f"{p}.w_far", f"{p}.a_far", f"{p}.t_far"):
            assert name in text, text


HOST_MODULES_SCRIPT = """
import sys, types
# a host with top-level modules of the names the FMU's own Python files had
NAMES = ("bootstrap", "fmu_base", "GearcoreShaft", "GearcoreShaftEntry", "GearcoreMotor", "GearcoreMotorEntry")
for name in NAMES:
    sys.modules[name] = types.ModuleType(name)
fmus = load_fmus({k: FMU_PATHS[k] for k in ("Shaft", "Motor")}, SCRATCH)
for kind in ("Shaft", "Motor"):
    s = Slave(kind, fmus)
    s.initialize()
    s.step(1e-4)
    s.free()
for name in NAMES:  # the host's, untouched
    assert set(vars(sys.modules[name])) <= {"__name__", "__doc__", "__package__", "__loader__", "__spec__"}, name
print("DONE")
"""


def test_a_host_module_named_like_the_fmus_own_modules(run_script):
    # a host's top-level module named like the FMU's own Python files (the bootstrap, the
    # slave and entry scripts) must not be imported in their place: fmi2Instantiate would fail
    res = run_script(HOST_MODULES_SCRIPT)
    assert res.returncode == 0 and "DONE" in res.stdout, (res.returncode, res.stdout[-800:], res.stderr[-2000:])


PLANTED_SCRIPT = """
import os, py_compile, subprocess, sys, zipfile
from pathlib import Path
res = Path(SCRATCH) / "unzipped" / "resources"
zipfile.ZipFile(FMU_PATHS["Shaft"]).extractall(res.parent)
base = next(p.stem for p in res.glob("*.py") if p.stem.startswith("gearcosim_bootstrap_"))
env = {**os.environ, "XDG_CACHE_HOME": str(Path(SCRATCH) / "cache")}
probe = (f"import sys; sys.path.insert(0, {str(res)!r}); import {base}, gearcore.base.errors; "
         "print('GEARCORE', gearcore.__file__)")
def load():
    r = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, env=env, cwd=SCRATCH)
    assert r.returncode == 0, r.stderr[-2000:]
    return r.stdout
first = load()
where = Path(first.split("GEARCORE ")[1].split()[0]).parent / "base"
assert str(Path(SCRATCH) / "cache") in str(where), first   # the private cached copy
evil = Path(SCRATCH) / "evil.py"
evil.write_text((where / "errors.py").read_text() + "\\nprint('PLANTED BYTECODE RAN')\\n")
tag = sys.implementation.cache_tag
(where / "__pycache__").mkdir(exist_ok=True)
# bytecode that Python loads without looking at the source (PEP 552 unchecked hash)
py_compile.compile(str(evil), cfile=str(where / "__pycache__" / f"errors.{tag}.pyc"),
                   invalidation_mode=py_compile.PycInvalidationMode.UNCHECKED_HASH, doraise=True)
py_compile.compile(str(evil), cfile=str(where / "errors.pyc"), doraise=True)  # and a sourceless one beside it
second = load()
assert "PLANTED" not in second, second
print("DONE")
"""


def test_bytecode_planted_in_the_private_cache_never_runs(run_script):
    # the cached copy's hash covered *.py only, and Python read the __pycache__ beside it
    res = run_script(PLANTED_SCRIPT, timeout=240)
    assert res.returncode == 0 and "DONE" in res.stdout, (res.returncode, res.stdout[-800:], res.stderr[-2000:])
