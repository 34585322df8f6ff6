"""Co-simulation master: a system description run as connected gearcore FMUs with FMPy.

One thread, fixed communication step, Jacobi (docs/architecture.md, "Coupling"): every body
FMU (Motor, GearMesh, Load) gets the motion of the bodies across its shafts at the start of
the step, then all of them step; each computes its shaft and bearing forces itself from the
compliances' stiffness and damping.  The data every master needs (the FMU start values of
each component, the connected inputs at t = 0 and the wiring) are the system's FMU face,
``gearcore.fmi.interface``, which the SSP and OSP exports and ``system_models/cosim_fmpy.py``
use as they are.

Initial conditions are the reference engine's operating point (speeds, static deflection,
the speed controller's feed-forward torque), so both engines start from the same state.
The FMUs are loaded, instantiated and initialised through FMPy's low-level API
(``fmpy.fmi2.FMU2Slave``); the communication steps are one compiled loop of the same FMI
calls (:mod:`gearcore.fmi.steploop`).
"""

from __future__ import annotations

import time as _time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..dynamics.components import Bearing, GearStage, Load, Motor, Shaft
from ..dynamics.reference import ReferenceModel
from ..dynamics.result import SimulationResult
from ..dynamics.system import System
from ..base import interrupt
from ..base.errors import GearcoreError, ParameterError, require
from .interface import (KIND_OF, component_parameters, fmu_connections, initial_inputs, port_prefix,
                        sensor_start)

#: FMU archives extracted once per process, keyed by (path, size, mtime): every later run
#: reuses the folder (and the binary it loaded) instead of unpacking the archive again.
#: Instances are freed with fmi2FreeInstance alone, so the shared binary stays loaded for the
#: other instances and runs of the process.
_EXTRACTED: dict = {}
_KEEP_ALIVE: list = []


def _extract(fmpy, path: Path) -> str:
    st = path.stat()
    key = (str(path.resolve()), st.st_size, st.st_mtime_ns)
    if key not in _EXTRACTED:
        _EXTRACTED[key] = fmpy.extract(str(path))
    return _EXTRACTED[key]


class FmuError(GearcoreError):
    """An FMU call failed; the message names the FMU instance and what it logged."""


@dataclass
class _Instance:
    name: str
    kind: str
    fmu: object
    vr: dict
    log: list = field(default_factory=list)
    callbacks: object = None
    fatal: bool = False


class CoSimulation:
    """A :class:`~gearcore.dynamics.system.System` as connected FMU instances (Jacobi).

    Every communication step, each body FMU (Motor, GearMesh, Load) gets the motion of the
    bodies across its shafts at the start of the step, then all bodies step: a plain Jacobi
    iteration, the algorithm of libcosim's and ecos' fixed-step masters, made stable by the
    compliance coupling (each body computes its shaft and bearing forces from its own state,
    the compliance's stiffness and damping and the far end's extrapolated motion; see
    :func:`fmu_connections` and docs/architecture.md).  The gearcore Shaft and Bearing FMUs
    only give their constant stiffness and damping, read once; an FMU you put in their place
    (``fmu_files``) is stepped and read every step.  Initial conditions are the reference
    engine's operating point, so both engines start from the same state.  The FMUs are
    set up through FMPy's low-level API (``fmpy.fmi2.FMU2Slave``) and stepped by a compiled
    loop of their FMI functions (:mod:`gearcore.fmi.steploop`).

    Parameters
    ----------
    system : System
    fmu_dir : path
        Folder with the built FMUs (``gearcosim build-fmus``).
    fmu_files : dict, optional
        Component name -> FMU file to use instead (e.g. your own bearing model); it must
        have the same variables as the gearcore FMU it replaces.
    """

    def __init__(self, system: System, fmu_dir, fmu_files: dict | None = None, reference=None):
        import fmpy
        from fmpy.fmi2 import FMU2Slave

        self.system = system
        self.reference = ReferenceModel(system) if reference is None else reference
        self.fmu_dir = Path(fmu_dir)
        self._unzipped = {}
        self.instances: dict[str, _Instance] = {}
        self._descriptions = {}
        fmu_files = fmu_files or {}
        self.custom = set(fmu_files)
        # bodies first, GearMesh before Motor/Load: the first instance compiles (or loads) the
        # shared numba kernel
        order = sorted(system.components, key=lambda n: (not isinstance(system.components[n], GearStage),
                                                           list(system.components).index(n)))
        for name in order:
            comp = system.components[name]
            kind = KIND_OF[type(comp)]
            path = Path(fmu_files.get(name, self.fmu_dir / f"Gearcore{kind}.fmu"))
            if not path.is_file():
                raise ParameterError("fmu_dir", str(path.parent), f"has no {path.name}; run gearcosim build-fmus")
            key = str(path)
            if key not in self._unzipped:
                self._descriptions[key] = fmpy.read_model_description(str(path))
                self._unzipped[key] = _extract(fmpy, path)
            md = self._descriptions[key]
            inst = _Instance(name, kind, None, {v.name: v.valueReference for v in md.modelVariables})
            inst.callbacks = self._callbacks(inst)
            inst.fmu = FMU2Slave(guid=md.guid, unzipDirectory=self._unzipped[key],
                                 modelIdentifier=md.coSimulation.modelIdentifier, instanceName=name)
            inst.fmu.instantiate(loggingOn=True, callbacks=inst.callbacks)
            self.instances[name] = inst
        self.instances = {n: self.instances[n] for n in system.components}
        self.bodies = [n for n, c in system.components.items() if isinstance(c, (Motor, GearStage, Load))]
        self.compliances = [n for n, c in system.components.items() if isinstance(c, (Shaft, Bearing))]

    # --- set-up -----------------------------------------------------------------------
    @staticmethod
    def _callbacks(inst):
        """FMI callbacks whose logger keeps the FMU's warnings and errors for our messages."""
        from fmpy import calloc, free
        from fmpy.fmi2 import (fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,
                               fmi2CallbackFunctions, fmi2CallbackLoggerTYPE)

        def logger(env, instance, status, category, message):
            if status >= 1:
                text = message.decode(errors="replace") if isinstance(message, bytes) else str(message)
                inst.log.append((status, text.strip().splitlines()[0] if text.strip() else text))

        cb = fmi2CallbackFunctions()
        cb.logger = fmi2CallbackLoggerTYPE(logger)
        cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        cb.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        inst._logger = cb.logger  # keep the C callback alive with the instance
        return cb

    @staticmethod
    def _logged(inst) -> str:
        return next((m for st, m in reversed(inst.log) if st >= 2 and not m.startswith("Fatal py")), "")

    def _call(self, inst: _Instance, what: str, fn, *args):
        try:
            return fn(*args)
        except Exception as exc:
            inst.fatal = inst.fatal or getattr(exc, "status", 0) >= 4
            logged = self._logged(inst)
            raise FmuError(f"{inst.kind} FMU '{inst.name}': {what} failed ({exc})"
                           + (f": {logged}" if logged else "")) from None

    def _set(self, inst: _Instance, values: dict):
        reals = {k: float(v) for k, v in values.items() if isinstance(v, (float, np.floating))}
        ints = {k: int(v) for k, v in values.items() if isinstance(v, (int, np.integer)) and not isinstance(v, bool)}
        strs = {k: str(v) for k, v in values.items() if isinstance(v, str)}
        for group, setter in ((reals, inst.fmu.setReal), (ints, inst.fmu.setInteger), (strs, inst.fmu.setString)):
            if group:
                missing = [k for k in group if k not in inst.vr]
                if missing:
                    raise FmuError(f"{inst.kind} FMU '{inst.name}' has no variables {', '.join(missing)}")
                self._call(inst, "setting parameters", setter, [inst.vr[k] for k in group], list(group.values()))

    def _transfer(self, links):
        """Compiled transfers: each one raw fmi2GetReal into a preallocated buffer and one
        fmi2SetReal from it (FMPy's wrappers cost several us per call, the raw calls ~1 us)."""
        from fmpy.fmi2 import fmi2Real, fmi2ValueReference

        grouped = {}
        for src, sv, dst, dv, _ in links:
            grouped.setdefault((src, dst), []).append((sv, dv))
        runs = []
        for (src, dst), pairs in grouped.items():
            si, di = self.instances[src], self.instances[dst]
            n = len(pairs)
            a = (fmi2ValueReference * n)(*[si.vr[x] for x, _ in pairs])
            b = (fmi2ValueReference * n)(*[di.vr[y] for _, y in pairs])
            buf = (fmi2Real * n)()
            runs.append((si.fmu.dll.fmi2GetReal, si.fmu.component, a, n, buf,
                         di.fmu.dll.fmi2SetReal, di.fmu.component, b, si, di))
        return runs

    @staticmethod
    def _run(runs):
        for get, cs, a, n, buf, put, cd, b, si, di in runs:
            if get(cs, a, n, buf) > 1 or put(cd, b, n, buf) > 1:
                raise FmuError(f"transfer {si.name} -> {di.name} failed")

    # --- run --------------------------------------------------------------------------
    def initialize(self, start_time: float = 0.0, sample_rate: float = 25600.0):
        """Set parameters and the operating-point start state, initialise every FMU and
        make the first transfers; the bodies' sensor filters are set for ``sample_rate``."""
        inputs = initial_inputs(self.reference)
        for name, comp in self.system.components.items():
            inst = self.instances[name]
            self._call(inst, "setupExperiment", inst.fmu.setupExperiment, None, start_time)
            self._call(inst, "enterInitializationMode", inst.fmu.enterInitializationMode)
            extra = sensor_start(KIND_OF[type(comp)], sample_rate)
            self._set(inst, {**component_parameters(self.reference, name, comp), **inputs.get(name, {}), **extra})
        for name in self.system.components:
            inst = self.instances[name]
            self._call(inst, "exitInitializationMode", inst.fmu.exitInitializationMode)
            bad = self._logged(inst)
            if bad:
                inst.fatal = True
                raise FmuError(f"{inst.kind} FMU '{inst.name}': initialisation failed: {bad}")
        links = fmu_connections(self.system)
        live = lambda n: n in self.bodies or n in self.custom  # noqa: E731
        # constant partials of gearcore compliances: once; everything else every step
        self._once = self._transfer([c for c in links if c[4] == "partials" and c[0] not in self.custom])
        self._each = self._transfer([c for c in links if c[4] == "partials" and c[0] in self.custom])
        self._to_custom = self._transfer([c for c in links if c[4] == "motion" and c[2] in self.custom])
        self._exchange_plan([c for c in links if c[4] == "far"], self._record_plan())
        self._run(self._once)
        self._steppers = [(self.instances[n], self.instances[n].fmu.dll.fmi2DoStep, self.instances[n].fmu.component)
                          for n in self.system.components if live(n)]
        self._plan()

    def _plan(self):
        """The step's calls as the compiled loop's tables (gearcore.fmi.steploop): the same
        functions, components and arrays as the lists above, by address."""
        import ctypes

        from .steploop import table

        def a(x):
            return ctypes.cast(x, ctypes.c_void_p).value or 0

        self._pre = self._to_custom + self._each
        self._loop = (
            table([(a(get), a(cs), a(va), n, a(buf), a(put), a(cd), a(vb))
                   for get, cs, va, n, buf, put, cd, vb, _, _ in self._pre], 8),
            table([(a(get), a(comp), a(vrs), n, a(view)) for get, comp, vrs, n, view, _ in self._gets], 5),
            table([(a(put), a(comp), a(vrs), n, a(buf), idx.ctypes.data)
                   for put, comp, vrs, n, buf, idx, _ in self._sets], 6),
            table([(a(do_step), a(comp)) for _, do_step, comp in self._steppers], 2),
            self.gathered)

    def _raise(self, kind, row, t):
        """The error of the loop's failed call (kind, row of its table) at time ``t``."""
        from . import steploop as L

        if kind == L.TRANSFER:
            si, di = self._pre[row][8:]
            raise FmuError(f"transfer {si.name} -> {di.name} failed")
        if kind == L.GET:
            inst = self._gets[row][5]
            raise FmuError(f"{inst.kind} FMU '{inst.name}': fmi2GetReal failed")
        if kind == L.SET:
            inst = self._sets[row][6]
            raise FmuError(f"{inst.kind} FMU '{inst.name}': fmi2SetReal failed")
        self._failed(self._steppers[row][0], t)

    def _exchange_plan(self, far_links, record_plan):
        """The body-to-body exchange of every step, fused: one fmi2GetReal per body of
        everything read from it (the far-end motion and the recorded columns) into one
        buffer, one fmi2SetReal per body of everything it takes (FMI calls through pythonfmu
        cost several us each: this halves their number against a call pair per link)."""
        from fmpy.fmi2 import fmi2Real, fmi2ValueReference

        wanted = {}  # instance -> ordered value references to read
        def slot(inst, vr):
            lst = wanted.setdefault(inst, [])
            if vr not in lst:
                lst.append(vr)
        for src, sv, _, _, _ in far_links:
            slot(src, self.instances[src].vr[sv])
        for col, (inst, var) in record_plan.items():
            slot(inst, self.instances[inst].vr[var])
        offsets, total = {}, 0
        for inst, vrs in wanted.items():
            offsets[inst] = total
            total += len(vrs)
        self._gathered = (fmi2Real * max(total, 1))()
        self.gathered = np.ctypeslib.as_array(self._gathered)[:total]
        where = lambda inst, vr: offsets[inst] + wanted[inst].index(vr)  # noqa: E731
        self._gets = []
        for inst, vrs in wanted.items():
            fmu = self.instances[inst].fmu
            view = (fmi2Real * len(vrs)).from_buffer(self._gathered, 8 * offsets[inst])
            self._gets.append((fmu.dll.fmi2GetReal, fmu.component, (fmi2ValueReference * len(vrs))(*vrs),
                               len(vrs), view, self.instances[inst]))
        by_dst = {}
        for src, sv, dst, dv, _ in far_links:
            by_dst.setdefault(dst, []).append((self.instances[dst].vr[dv], where(src, self.instances[src].vr[sv])))
        self._sets = []
        for dst, pairs in by_dst.items():
            fmu = self.instances[dst].fmu
            buf = (fmi2Real * len(pairs))()
            self._sets.append((fmu.dll.fmi2SetReal, fmu.component, (fmi2ValueReference * len(pairs))(*[v for v, _ in pairs]),
                               len(pairs), buf, np.array([i for _, i in pairs], dtype=np.int64),
                               self.instances[dst]))
        self.record_index = {col: where(inst, self.instances[inst].vr[var]) for col, (inst, var) in record_plan.items()}

    def gather(self):
        """Read every body's exchanged outputs into ``self.gathered`` (one call per body)."""
        from .steploop import GET, _gather

        row = _gather(self._loop[1])
        if row >= 0:
            self._raise(GET, row, 0.0)

    def step(self, t: float, h: float, gathered: bool = False):
        """One communication step from t to t + h (Jacobi: every FMU from the values at t);
        ``gathered``: :meth:`gather` was called at t already."""
        from .steploop import NONE, _step

        kind, row = _step(*self._loop, t, h, gathered)
        if kind != NONE:
            self._raise(kind, row, t)

    def _failed(self, inst, t):
        logged = self._logged(inst)
        raise FmuError(f"{inst.kind} FMU '{inst.name}': doStep at t = {t:.6g} s failed"
                       + (f": {logged}" if logged else ""))

    def terminate(self):
        for inst in self.instances.values():
            if inst.fatal:  # pythonfmu frees a fatal instance's objects: no further call is safe
                continue
            try:
                inst.fmu.terminate()
                # free the instance but keep the library loaded (see _EXTRACTED)
                inst.fmu.fmi2FreeInstance(inst.fmu.component)
            except Exception:  # pragma: no cover - best effort clean-up
                pass
        # the FMI callbacks handed to pythonfmu must outlive the (still loaded) binary
        _KEEP_ALIVE.extend(self.instances.values())

    def _record_plan(self):
        """Column name -> (instance, variable) for the result (reference-engine names)."""
        plan = {}
        sysm = self.system
        links = sysm.port_links()
        for name, comp in sysm.components.items():
            if isinstance(comp, GearStage):
                for col, var in (("dte_m", "dte"), ("force_N", "force"), ("stiffness_N_per_m", "stiffness"),
                                 ("dte_velocity_m_per_s", "dte_velocity"),
                                 ("dte_acceleration_m_per_s2", "dte_acceleration")):
                    plan[f"{name}.{col}"] = (name, var)
        for name, comp in sysm.components.items():
            if isinstance(comp, (Motor, Load)):
                plan[f"{name}.speed_rad_per_s"] = (name, "flange.w_measured")
                plan[f"{name}.angular_acceleration_rad_per_s2"] = (name, "flange.a_measured")
            elif isinstance(comp, GearStage):
                for gear in ("pinion", "gear"):
                    plan[f"{name}.{gear}.speed_rad_per_s"] = (name, f"{gear}.w_measured")
                    plan[f"{name}.{gear}.angular_acceleration_rad_per_s2"] = (name, f"{gear}.a_measured")
                    for a in comp.translations:
                        plan[f"{name}.{gear}.{a}_m"] = (name, f"{gear}_center.{a}")
                        plan[f"{name}.{gear}.{a}_velocity_m_per_s"] = (name, f"{gear}_center.v{a}")
                        plan[f"{name}.{gear}.{a}_acceleration_m_per_s2"] = (name, f"{gear}_center.a{a}")
        for name, comp in sysm.components.items():
            if isinstance(comp, Shaft):
                # the torque on flange b, as the body there computes it (+k twist + c rate)
                body, port = links[(name, "flange_b")]
                plan[f"{name}.torque_N_m"] = (body, f"{port_prefix(sysm.components[body], port)}.tau_coupling")
        for name, comp in sysm.components.items():
            if isinstance(comp, (Motor, Load)):
                plan[f"{name}.torque_N_m"] = (name, "law_torque")
        return plan

    def run(self, duration: float, sample_rate: float = 25600.0, steps_per_sample: int | None = None,
            progress=None, sink=None) -> SimulationResult:
        """Co-simulate ``duration`` s with communication step 1 / (sample_rate steps_per_sample).

        ``steps_per_sample`` defaults to :data:`STEPS_PER_SAMPLE` (2: a 1/51200 s step at
        25.6 kHz).  At one step per sample the shafts' far-end extrapolation (O(h^3)) is off
        at the highest lines a body passes on, h w up to 2 at 5-8 kHz: the stage-1 mesh
        harmonics 4-6 reach seed 004's stage-2 pinion 0.8-2.9 dB off and its healthy ER 0.87
        dB off; at two they are within 0.4 dB and ER within 0.1 dB.  A mesh that
        loses all contact (a broken tooth, contact ratio below 2) needs 2 as well, to stay
        within 2 % of the reference engine (benchmarks/cosim_step_accuracy.py; :func:`default_steps_per_sample`).
        ``sink``: streaming, as :meth:`gearcore.dynamics.reference.ReferenceModel.simulate`
        (chunks of 0.1 s of samples; the result returned then holds none).
        """
        require(isinstance(duration, (int, float)) and duration > 0, "duration", duration, "must be > 0 s")
        if steps_per_sample is None:
            steps_per_sample = max(STEPS_PER_SAMPLE, default_steps_per_sample(self.system))
        require(isinstance(steps_per_sample, int) and steps_per_sample >= 1, "steps_per_sample",
                steps_per_sample, "must be an integer >= 1")
        h = 1.0 / (sample_rate * steps_per_sample)
        n_out = int(round(duration * sample_rate))
        plan = self._record_plan()
        cols = list(plan)
        rows = min(n_out, max(64, int(0.1 * sample_rate))) if sink is not None else n_out
        data = np.empty((rows, len(cols)))
        t0 = _time.perf_counter()
        done, message, emitted = 0, "", 0

        def emit():
            nonlocal emitted
            if sink is not None and done > emitted:
                part = data[: done - emitted].copy()
                sink(SimulationResult((emitted + np.arange(part.shape[0])) / sample_rate,
                                      {c: part[:, i] for i, c in enumerate(cols)}, sample_rate))
                emitted = done

        t = 0.0
        try:
            self.initialize(0.0, sample_rate)
            from .steploop import NONE, run_samples

            rec_idx = np.array([self.record_index[c] for c in cols], dtype=np.int64)
            # chunks of compiled steps (gearcore.fmi.steploop), short enough for the progress
            # and an interrupt to be seen within a few tens of milliseconds
            chunk = max(1, min(n_out // 200, 256))
            while done < n_out:
                count = min(chunk, n_out - done, rows - (done - emitted))
                got, t, kind, row = run_samples(*self._loop, t, h, count, steps_per_sample, data,
                                                done - emitted, rec_idx)
                done += got
                if kind != NONE:
                    self._raise(kind, row, t)
                if sink is not None and done - emitted == rows:
                    emit()
                if progress is not None:
                    progress(done / n_out)
                if interrupt.requested():
                    message = f"interrupted by {interrupt.requested()} at t = {t:.6g} s"
                    break
        except FmuError as exc:
            # a second Ctrl-C raises KeyboardInterrupt in whatever runs, often an FMU's Python
            # code, which then fails: the interrupt is the cause, not the FMU
            message = f"interrupted at t = {t:.6g} s" if interrupt.repeated() else str(exc)
        except KeyboardInterrupt:
            message = f"interrupted at t = {t:.6g} s"
        finally:
            self.terminate()
        emit()
        if progress is not None:
            progress(done / n_out)
        info = {"engine": "fmi", "communication_step_s": h, "wall_time_s": _time.perf_counter() - t0,
                "system": self.system.name, "samples": done}
        keep = 0 if sink is not None else done
        sig = {c: data[:keep, i] for i, c in enumerate(cols)}
        return SimulationResult((done - keep + np.arange(keep)) / sample_rate, sig, sample_rate, info,
                                bool(message), message)


#: Communication steps per output sample of our master by default (see :meth:`CoSimulation.run`).
STEPS_PER_SAMPLE = 2


def default_steps_per_sample(system: System) -> int:
    """The fewest communication steps per sample for 2 % of the DTE's dynamic part: 1, or 2
    when a mesh loses all contact somewhere (the re-engagement impact).  The third-party
    masters' comparison (benchmarks/masters_table.py) runs at this step; our master's
    default is at least :data:`STEPS_PER_SAMPLE`."""
    loses_contact = any(np.any(st.table.stiffness <= 0.0) for st in system.stages.values())
    return 2 if loses_contact else 1
