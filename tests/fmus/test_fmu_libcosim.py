"""The FMUs under libcosim (OSP's C++ co-simulation master, through libcosimpy).

libcosim loads each FMU's pythonfmu binary into this process; the binary finds the
running interpreter (gearcore already imported), so no LD_PRELOAD is needed here.
libcosim calls the FMUs from its worker threads: pythonfmu takes the GIL around every call
(PyGILState_Ensure) and ctypes releases it during cosim_execution_step, so this works
without pinning libcosim to one thread.

Failures are run in subprocesses.  A failing step is fmi2Discard (GearcoreSlave.do_step
logs and returns False instead of raising): libcosim reports it and tears down cleanly.  A failing
fmi2ExitInitializationMode is still fmi2Fatal (pythonfmu 0.7 turns every exception into
fmi2Fatal), and libcosim 0.11 then aborts the host.
"""

from __future__ import annotations

import gc
import math

import numpy as np
import pytest
from fmpy import read_model_description
from fmu_choices import with_choices

# libcosimpy is a test dependency (pyproject.toml [test]): a missing one fails, never skips
from libcosimpy.CosimEnums import CosimVariableType  # noqa: E402
from libcosimpy.CosimExecution import CosimExecution  # noqa: E402
from libcosimpy.CosimLogging import CosimLogLevel, log_output_level  # noqa: E402
from libcosimpy.CosimObserver import CosimObserver  # noqa: E402
from libcosimpy.CosimSlave import CosimLocalSlave  # noqa: E402

STEP_NS = 100_000        # 1e-4 s communication step, in libcosim's nanoseconds
H = STEP_NS * 1e-9


class Cosim:
    """A libcosim execution with named access to its slaves' variables."""

    def __init__(self):
        log_output_level(CosimLogLevel.ERROR)
        self.ex = CosimExecution.from_step_size(step_size=STEP_NS)
        self.obs = CosimObserver.create_last_value()
        self.ex.add_observer(self.obs)
        self.slaves, self.index, self.vars, self.described = {}, {}, {}, {}

    def add(self, path, name):
        s = CosimLocalSlave(fmu_path=str(path), instance_name=name)
        self.slaves[name] = s  # keep the slave object alive as long as the execution
        i = self.ex.add_local_slave(s)
        assert i >= 0
        self.index[name] = i
        self.vars[name] = {v.name.decode(): (v.reference, CosimVariableType(v.type))
                           for v in self.ex.slave_variables(i)}
        self.described[name] = {v.name: v for v in read_model_description(str(path)).modelVariables}
        return i

    def init(self, name, values):
        setters = {CosimVariableType.REAL: self.ex.real_initial_value,
                   CosimVariableType.INTEGER: self.ex.integer_initial_value,
                   CosimVariableType.STRING: self.ex.string_initial_value,
                   CosimVariableType.BOOLEAN: self.ex.boolean_initial_value}
        for var, value in with_choices(self.described[name], values).items():
            ref, typ = self.vars[name][var]
            assert setters[typ](self.index[name], ref, value), var

    def connect(self, src, out, dst, inp):
        assert self.ex.connect_real_variables(self.index[src], self.vars[src][out][0],
                                              self.index[dst], self.vars[dst][inp][0]) >= 0

    def real(self, name, *variables):
        return self.obs.last_real_values(self.index[name], [self.vars[name][v][0] for v in variables])

    def close(self):
        """Destroy the execution (it frees the FMU instances), then the slave handles, now
        rather than at interpreter exit, when the FMUs could no longer call Python."""
        del self.ex, self.obs
        self.slaves.clear()
        gc.collect()


@pytest.fixture
def cosim():
    made = []

    def make():
        c = Cosim()
        made.append(c)
        return c

    yield make
    for c in made:
        c.close()


def test_motor_under_libcosim_accelerates_as_t_over_j(fmu_paths, cosim):
    J, T, n = 0.02, 3.0, 100
    c = cosim()
    c.add(fmu_paths["Motor"], "motor")
    c.init("motor", {"law": "constant_torque", "torque": T, "inertia": J, "flange.w_start": 0.0,
                     "flange.tau": 0.0})
    assert c.ex.step(n)
    w, phi = c.real("motor", "flange.w", "flange.phi")
    t = n * H
    # RK4 exact for constant acceleration; rounding only
    assert w == pytest.approx(T / J * t, rel=1e-12)
    assert phi == pytest.approx(T / J * t ** 2 / 2, rel=1e-12)


def test_load_under_libcosim_decelerates_at_t_over_j(fmu_paths, cosim):
    J, T, w0, n = 0.05, 28.448, 35.19, 100
    c = cosim()
    c.add(fmu_paths["Load"], "load")
    c.init("load", {"law": "constant_torque", "torque": T, "inertia": J, "flange.w_start": w0,
                    "flange.tau": 0.0})
    assert c.ex.step(n)
    assert c.real("load", "flange.w")[0] == pytest.approx(w0 - T / J * n * H, rel=1e-12)


def test_compliances_under_libcosim(fmu_paths, cosim):
    c = cosim()
    c.add(fmu_paths["Shaft"], "shaft")
    c.add(fmu_paths["Bearing"], "bearing")
    k, d, pa, wa, pb, wb = 200.0, 3.0, 0.1, 2.0, 0.03, -1.0
    c.init("shaft", {"stiffness": k, "damping": d, "flange_a.phi": pa, "flange_a.w": wa,
                     "flange_b.phi": pb, "flange_b.w": wb})
    kb, cb, x, v = 6.56e8, 1.8e3, 2e-6, -1e-3   # seed 004 Table 3 bearing
    c.init("bearing", {"stiffness": kb, "damping": cb, "body.x": x, "body.vx": v, "body.y": 0.0,
                       "body.z": 0.0, "body.vy": 0.0, "body.vz": 0.0})
    assert c.ex.step(5)
    tau, ta, tb, kc, dc = c.real("shaft", "tau", "flange_a.tau", "flange_b.tau", "flange_a.c", "flange_a.d")
    assert tau == pytest.approx(k * (pa - pb) + d * (wa - wb), rel=1e-15)   # one rounding
    assert (ta, tb, kc, dc) == (-tau, tau, k, d)
    fx, fy, bc, bd = c.real("bearing", "body.f_x", "body.f_y", "body.c", "body.d")
    assert fx == pytest.approx(-(kb * x + cb * v), rel=1e-15)
    assert (fy, bc, bd) == (0.0, kb, cb)


def test_gearmesh_under_libcosim_equals_stage_model(fmu_paths, cosim):
    from gearcore.dynamics.components import GearStage
    from gearcore.dynamics.coupled import StageModel
    from gearcore.geometry import CylindricalPair
    from gearcore.stiffness.material import Material
    from gearcore.stiffness import MeshStiffnessModel

    n, T, w1 = 200, 28.448, 87.947   # seed 004 stage 2 operating point, torsional
    c = cosim()
    c.add(fmu_paths["GearMesh"], "mesh")
    c.init("mesh", {"kind": "spur", "dof": "torsional", "module": 1.5e-3, "face_width": 15e-3,
                    "pressure_angle": 20 * math.pi / 180, "pinion.teeth": 36, "gear.teeth": 90,
                    "pinion.bore_radius": 10e-3, "gear.bore_radius": 15e-3, "youngs_modulus": 206.8e9,
                    "poisson_ratio": 0.3, "mesh_damping_ratio": 0.05, "fault[0].kind": "none",
                    "pinion.inertia": 1.21e-4, "gear.inertia": 3.89e-3, "pinion.mass": 0.294,
                    "gear.mass": 1.79, "pinion.w_start": w1, "gear.w_start": w1 * 36 / 90,
                    "sensor_cutoff": 0.0})
    pair = CylindricalPair.from_teeth((36, 90), 1.5e-3, 15e-3, 20 * math.pi / 180, 0.0, (0.0, 0.0),
                                      1.0, 1.25, 0.38, (10e-3, 15e-3))
    stage = GearStage(MeshStiffnessModel(pair, Material(206.8e9, 0.3)), 0.294, 1.79, 1.21e-4, 3.89e-3,
                      dof="torsional", mesh_damping_ratio=0.05)
    rb1, rb2 = stage.base_radii
    c.init("mesh", {"pinion.tau": T * rb1 / rb2, "gear.tau": -T})
    assert c.ex.step(n)
    ref = StageModel(stage)
    ref.set_state(np.zeros(2), np.array([w1, w1 * 36 / 90]))
    for _ in range(n):
        ref.advance(H, np.array([T * rb1 / rb2, -T]))
    dte, force, w = c.real("mesh", "dte", "force", "pinion.w")
    # same engine; libcosim's step (ns -> s) may differ from 1e-4 in the last bit
    assert dte == pytest.approx(ref.mesh[0], rel=1e-9)
    assert force == pytest.approx(ref.mesh[1], rel=1e-9)
    assert w == pytest.approx(ref.v[0], rel=1e-12)


def test_motor_shaft_load_system_under_libcosim_conserves_momentum(fmu_paths, cosim):
    # Explicit (Jacobi) coupling: the shaft torque read once per step acts as -tau on the
    # motor and +tau on the load, so J_m w_m + J_l w_l = (T_m - T_l) t exactly (rounding).
    Jm, Jl, Tm, Tl, n = 0.01, 0.05, 1.0, 0.4, 1000
    c = cosim()
    for kind in ("Motor", "Shaft", "Load"):
        c.add(fmu_paths[kind], kind.lower())
    c.init("motor", {"law": "constant_torque", "torque": Tm, "inertia": Jm, "flange.w_start": 0.0,
                     "flange.tau": 0.0})
    c.init("load", {"law": "constant_torque", "torque": Tl, "inertia": Jl, "flange.w_start": 0.0,
                    "flange.tau": 0.0})
    c.init("shaft", {"stiffness": 100.0, "damping": 0.1, "flange_a.phi": 0.0, "flange_a.w": 0.0,
                     "flange_b.phi": 0.0, "flange_b.w": 0.0})
    for side, body in (("a", "motor"), ("b", "load")):
        c.connect(body, "flange.phi", "shaft", f"flange_{side}.phi")
        c.connect(body, "flange.w", "shaft", f"flange_{side}.w")
        c.connect("shaft", f"flange_{side}.tau", body, "flange.tau")
    assert c.ex.step(n)
    wm, = c.real("motor", "flange.w")
    wl, = c.real("load", "flange.w")
    tau, = c.real("shaft", "tau")
    assert Jm * wm + Jl * wl == pytest.approx((Tm - Tl) * n * H, rel=1e-12)
    # the shaft did transmit torque: the load is far from its free deceleration -T_l t / J_l
    assert tau != 0.0
    assert abs(wl + Tl / Jl * n * H) > 0.1 * Tl / Jl * n * H, wl


FAIL_SCRIPT = """
import os
from libcosimpy.CosimExecution import CosimExecution
from libcosimpy.CosimSlave import CosimLocalSlave
from libcosimpy.CosimManipulator import CosimManipulator
from libcosimpy.CosimLogging import log_output_level, CosimLogLevel
from libcosimpy._internal import get_last_error_message
log_output_level(CosimLogLevel.ERROR)
ex = CosimExecution.from_step_size(step_size=100000)
man = CosimManipulator.create_override()
ex.add_manipulator(man)
slave = CosimLocalSlave(fmu_path=FMU_PATHS["Shaft"], instance_name="shaft")
i = ex.add_local_slave(slave)
vr = {v.name.decode(): v.reference for v in ex.slave_variables(i)}
if MODE == "init":
    ex.real_initial_value(i, vr["stiffness"], -1.0)
else:
    print("STEP1", ex.step(2), flush=True)
    man.slave_real_values(i, [vr["flange_a.phi"]], [float("nan")])
ok = ex.step(1)
print("STEP2", ok, get_last_error_message().splitlines()[0], flush=True)
del ex, slave
import gc
gc.collect()
print("DONE", flush=True)
"""


def test_libcosim_reports_a_failing_step_and_tears_down(run_script):
    # the step that fails returns False with the model error, the FMU's own one-line
    # message (naming the input) reaches libcosim's log, and destroying the execution
    # (fmi2Terminate, fmi2FreeInstance on the discarded instance) leaves the host running.
    # A raising step would be fmi2Fatal, and this teardown would touch the Python objects
    # pythonfmu had released (SIGSEGV, depending on the heap layout).
    res = run_script("MODE = 'step'\n" + FAIL_SCRIPT)
    assert res.returncode == 0 and "DONE" in res.stdout, (res.returncode, res.stdout[-1500:], res.stderr[-1500:])
    assert "STEP1 True" in res.stdout
    assert "STEP2 False" in res.stdout
    assert "input flange_a.phi = nan" in res.stdout + res.stderr   # libcosim logs to stdout


def test_libcosim_host_survives_a_failing_initialization(run_script):
    res = run_script("MODE = 'init'\n" + FAIL_SCRIPT)
    assert "stiffness = -1.0" in res.stdout + res.stderr   # the FMU's message got out first
    assert res.returncode == 0 and "STEP2 False" in res.stdout, (res.returncode, res.stderr[-1500:])
    assert "DONE" in res.stdout, res.stderr[-1500:]        # and the execution tears down cleanly
