"""Bodies cut out of a system and coupled to the outside at their ports (the FMUs' engines).

A co-simulated body (a gear stage with both gears, a motor rotor, a load) owns some degrees
of freedom and integrates them over a communication step with the compiled RK4 kernel of
:mod:`gearcore.dynamics.kernel`.  Every port degree of freedom meets the outside through

* the compliance attached to it, given by its stiffness ``k`` and damping ``c``: the body
  computes the compliance force ``-k (q - q_far(t)) - c (v - v_far(t))`` from its *own*
  state at every sub-step, with the far end moving as
  ``q_far(t) = q_f + v_f s + a_f s^2 / 2``, ``s = t - t_f``, from the far end's last
  communicated position, velocity, acceleration and their time ``t_f``; a bearing's far
  end is the fixed housing (all zero), so its force is exact at any step;
* an explicit force ``f`` held over the step, for an outside element given only by its
  force (a plain zero-order-hold coupling, stable only for soft elements).

No stale force enters the coupling: the only delayed quantity is the far end's motion, and
it enters extrapolated to second order.  docs/architecture.md ("Coupling") gives the
analysis: the extrapolated spring adds a small positive numerical damping to the coupling
mode, zeta ~ 3e-3 at h w = 0.72 for equal inertias, and is stable to h w ~ 1.5.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from ..base.errors import StepRefused, require
from .components import GearStage, TorqueLaw
from .kernel import STATUS_DIVERGED, Kernel, Recording
from .laws import LAW_RAMP
from .assembly import MAX_RK4_STEP, Dof, mesh_arrays, source_arrays, spring_arrays

#: Largest RK4 sub-step, s: the reference engine's default, so both take the same sub-step.
MAX_SUBSTEP = MAX_RK4_STEP
#: Largest communication step a body accepts, s.
MAX_COMMUNICATION_STEP = 1e-3
#: A step needing more RK4 sub-steps than this is refused (a too-stiff coupling for the step).
MAX_SUBSTEPS = 20000
#: Shortest communication step, s: the sub-step cache (:meth:`CoupledModel.substeps`) keys
#: steps by the picosecond, and shorter (or subnormal) steps only add round-off to the time.
MIN_COMMUNICATION_STEP = 1e-12
#: Lowest sensor cutoff but 0 (off), Hz: the filter needs cutoff x sub-step >= SENSOR_MIN_RATIO
#: (kernel.py), 0.6 Hz at the longest sub-step MAX_SUBSTEP.
SENSOR_MIN_CUTOFF = 1.0
#: h w of the RK4 sub-step for the coupling springs and the speed controller.
_HW = 0.3
#: Relative slack on the step limit: 1e-3 s computed as 1.0000000000000009e-3 is accepted.
_STEP_SLACK = 1e-9


class Ports(NamedTuple):
    """The port couplings of a :class:`CoupledModel`, one entry (row) per DOF: views of its
    kernel's arrays, written in place between steps."""

    #: Explicit outside force or torque, held over a step (N, N.m).
    force: np.ndarray
    #: Stiffness of the compliance at the DOF (N/m, N.m/rad); 0 where there is none.
    stiffness: np.ndarray
    #: Damping of the compliance (N.s/m, N.m.s/rad).
    damping: np.ndarray
    #: Far end of the compliance: rows ``[t_f, q_f, v_f, a_f]`` (s, position, velocity,
    #: acceleration); zero rows for a fixed support.
    anchor: np.ndarray


class CoupledModel:
    """Degrees of freedom with meshes and torque laws, coupled at every DOF to the outside.

    Parameters
    ----------
    dofs : list of Dof
    stages : dict
        Stage name -> :class:`GearStage` whose DOFs are among ``dofs``.
    sources : list
        (name, TorqueLaw, sign, dof index) of the torque laws inside the body.
    """

    #: Largest communication step, s: a gear stage's mesh and bearings need sub-steps anyway.
    max_step = MAX_COMMUNICATION_STEP

    def __init__(self, dofs: list, stages: dict | None = None, sources=()):
        self.dofs = list(dofs)
        self.index = {d.name: k for k, d in enumerate(self.dofs)}
        n = len(self.dofs)
        self.n = n
        arrays = spring_arrays([(k, -1, 0.0, 0.0) for k in range(n)])
        arrays.update(mesh_arrays(stages or {}, self.index))
        self.law_sources = len(sources)
        boundary = [(d.name, TorqueLaw(), 1.0, k) for k, d in enumerate(self.dofs)]
        arrays.update(source_arrays(list(sources) + boundary))
        arrays["s_code"][self.law_sources:] = LAW_RAMP  # explicit port forces, held over a step
        arrays["inv_m"] = np.array([1.0 / d.inertia for d in self.dofs])
        arrays["n"] = n
        self.kernel = Kernel(**arrays)
        self._law_rate = max([(law.kp if law.kind == "speed_control" else 0.0) / self.dofs[d].inertia
                              for _, law, _, d in sources] + [0.0])
        self.y = np.zeros(2 * n + self.kernel.n_controller + 3)
        # the time lives in an array: the FMUs' compiled step (gearcore.dynamics.port_entry)
        # advances it in place, without Python
        self.clock = np.zeros(1)
        kr = self.kernel
        self._ports = Ports(kr.s_par[self.law_sources:, 0], kr.spr_k, kr.spr_c, kr.spr_anchor)
        self._rec = Recording(self.kernel, 1)      # raw outputs now (the coupling signals)
        self._sensor = Recording(self.kernel, 1)   # the same through the sensor filter
        self.sensor_cutoff = 0.0
        self._sos_h = None
        self._evaluate()

    # --- state ----------------------------------------------------------------------
    @property
    def time(self) -> float:
        """The model's time, s."""
        return self.clock.item(0)

    @time.setter
    def time(self, value: float) -> None:
        self.clock[0] = value

    def set_state(self, q, v) -> None:
        """Positions (rad, m) and velocities of the DOFs, in ``self.dofs`` order."""
        self.y[: self.n] = q
        self.y[self.n: 2 * self.n] = v
        self._evaluate()

    @property
    def q(self) -> np.ndarray:
        return self.y[: self.n]

    @property
    def v(self) -> np.ndarray:
        return self.y[self.n: 2 * self.n]

    @property
    def acceleration(self) -> np.ndarray:
        return self._rec.acc[0]

    @property
    def mesh(self) -> np.ndarray:
        """(lambda m, force N, stiffness N/m, lambda_dot m/s, lambda_ddot m/s^2) of mesh 0 now."""
        return self._rec.mesh[0, 0]

    @property
    def sensor(self) -> Recording:
        """The outputs now through the sensor filter (rows of one record: y, acc, mesh, src);
        the raw outputs while the filter is off or before the first step."""
        return self._sensor

    def set_sensor(self, cutoff: float) -> None:
        """Pass the measured outputs through the sensor low-pass of ``cutoff`` Hz (0: off),
        starting at rest at the present outputs (:func:`gearcore.dynamics.kernel.sensor_sos`)."""
        require(isinstance(cutoff, (int, float)) and math.isfinite(cutoff)
                and (cutoff == 0 or cutoff >= SENSOR_MIN_CUTOFF),
                "sensor_cutoff", cutoff, f"must be 0 Hz (plain samples) or >= {SENSOR_MIN_CUTOFF:g} Hz")
        self.sensor_cutoff = float(cutoff)
        self._sos_h = None
        self.kernel.set_sensor(None)
        self._copy_raw_to_sensor()

    def _copy_raw_to_sensor(self) -> None:
        for a, b in zip(self._sensor.view(0), self._rec.view(0)):
            a[:] = b

    @property
    def ports(self) -> "Ports":
        """The port couplings in place: views of the kernel's arrays, to be written between
        steps and then used by :meth:`advance_ports` (the FMUs' path: no copies)."""
        return self._ports

    def coupling_force(self, i: int) -> float:
        """Force (torque) the outside puts on DOF ``i`` now: compliance plus explicit, N (N.m)."""
        # Python floats (the same IEEE operations in the same order as the kernel's, at a
        # fraction of numpy scalars' cost: called for every rotation at every FMU step)
        kr = self.kernel
        t_ref, q, v, a = kr.spr_anchor[i].tolist()
        s = self.time - t_ref
        dx = self.y.item(i) - (q + s * (v + s * (0.5 * a)))
        dv = self.y.item(self.n + i) - (v + s * a)
        return -(kr.spr_k.item(i) * dx + kr.spr_c.item(i) * dv) + kr.s_par.item(self.law_sources + i, 0)

    def snapshot(self) -> list:
        """The whole internal state as plain numbers (for FMU get/set state)."""
        kr = self.kernel
        return [self.time, *map(float, self.y), *map(float, kr.spr_k), *map(float, kr.spr_c),
                *map(float, kr.spr_anchor.ravel()), *map(float, kr.s_par[self.law_sources:, 0]),
                self.sensor_cutoff, -1.0 if self._sos_h is None else self._sos_h,
                *map(float, kr.f_z.ravel()), *[float(x) for a in self._sensor.view(0) for x in a.ravel()]]

    def restore(self, values) -> None:
        n, ny = self.n, self.y.size
        values = np.asarray(values, dtype=float)
        nsens = sum(a.size for a in self._sensor.view(0))
        size = 1 + ny + 7 * n + 2 + nsens
        require(values.size > size, "state", values.size, f"must hold more than {size} numbers")
        kr = self.kernel
        self.time = float(values[0])
        o = 1
        self.y[:] = values[o:o + ny]
        o += ny
        kr.spr_k[:] = values[o:o + n]
        kr.spr_c[:] = values[o + n:o + 2 * n]
        kr.spr_anchor[:] = values[o + 2 * n:o + 6 * n].reshape(n, 4)
        o += 6 * n
        kr.s_par[self.law_sources:, 0] = values[o:o + n]
        o += n
        self.sensor_cutoff = float(values[o])
        self._sos_h = None if values[o + 1] < 0 else float(values[o + 1])
        o += 2
        nz = values.size - o - nsens
        if self._sos_h is not None:
            from .kernel import sensor_sos
            kr.set_sensor(sensor_sos(self.sensor_cutoff, self._sos_h))
        else:
            kr.set_sensor(None)
        require(kr.f_z.size == nz, "state", values.size, "does not match this model's sensor filter")
        kr.f_z[:] = values[o:o + nz].reshape(kr.f_z.shape)
        o += nz
        for a in self._sensor.view(0):
            a[:] = values[o:o + a.size].reshape(a.shape)
            o += a.size
        self._evaluate()

    # --- stepping -------------------------------------------------------------------
    def _evaluate(self) -> None:
        # zero sub-steps: records the outputs (accelerations, mesh force) at the state
        self.kernel.run(self.y, self.time, 1.0, 0, 1, self._rec, 0, math.inf)

    def substeps(self, step: float, stiffness, damping) -> int:
        """RK4 sub-steps for ``step``: <= MAX_SUBSTEP, and h w <= 0.3 for the coupling springs
        and the speed controller; refuses a step that would need more than MAX_SUBSTEPS."""
        # a host's step varies in its last bits (libcosim: ns differences): 1e-9 relative
        key = (round(step * 1e12), stiffness.tobytes(), damping.tobytes())
        if key == getattr(self, "_sub_key", None):
            return self._sub
        self._sub = self._substeps(step, stiffness, damping)
        self._sub_key = key
        return self._sub

    def _substeps(self, step: float, stiffness, damping) -> int:
        inv_m = self.kernel.inv_m
        rate = float(np.max(np.sqrt(np.maximum(stiffness, 0.0) * inv_m) + np.maximum(damping, 0.0) * inv_m))
        rate += self._law_rate
        h_max = MAX_SUBSTEP if rate <= 0 else min(MAX_SUBSTEP, _HW / rate)
        sub = step / h_max
        if not sub <= MAX_SUBSTEPS:
            k = int(np.argmax(np.sqrt(np.maximum(stiffness, 0.0) * inv_m) + np.maximum(damping, 0.0) * inv_m))
            raise StepRefused(
                f"a communication step of {step:.6g} s would need {sub:.3g} RK4 sub-steps (at most "
                f"{MAX_SUBSTEPS}): the coupling at {self.dofs[k].name} (stiffness {stiffness[k]:.4g}, "
                f"damping {damping[k]:.4g}) is too stiff for this step; use a smaller step")
        return max(1, int(math.ceil(sub - 1e-9)))

    def check_step(self, step: float) -> None:
        """Refuse a step outside (0, max_step] (with round-off slack)."""
        if not (math.isfinite(step) and MIN_COMMUNICATION_STEP <= step <= self.max_step * (1.0 + _STEP_SLACK)):
            raise StepRefused(f"communication step = {step!r} s: must lie in [{MIN_COMMUNICATION_STEP:g}, "
                              f"{self.max_step:g}] s")

    def _set_coupling(self, force, stiffness, damping, anchor) -> None:
        p = self._ports
        p.stiffness[:] = 0.0 if stiffness is None else stiffness
        p.damping[:] = 0.0 if damping is None else damping
        p.anchor[:] = 0.0 if anchor is None else anchor
        p.force[:] = 0.0 if force is None else force  # the ramp's slope p1 stays 0

    def couple(self, force=None, stiffness=None, damping=None, anchor=None) -> None:
        """Put the port couplings in place without stepping (outputs then include them):
        arguments as :meth:`advance`."""
        self._set_coupling(force, stiffness, damping, anchor)
        self._evaluate()

    def couple_ports(self) -> None:
        """Outputs under the couplings written into :attr:`ports`, without stepping."""
        self._evaluate()

    def advance(self, step: float, force=None, stiffness=None, damping=None, anchor=None) -> None:
        """Integrate over ``step`` seconds under the port couplings.

        Parameters
        ----------
        step : float
            Communication step, s (0 < step <= MAX_COMMUNICATION_STEP).
        force : array, optional
            Explicit outside force or torque on every DOF, held over the step (N, N.m).
        stiffness, damping : array, optional
            Stiffness and damping of the compliance at every DOF (N/m or N.m/rad,
            N.s/m or N.m.s/rad); zero where there is none.
        anchor : array (n, 4), optional
            Far end of each compliance: rows ``[t_f, q_f, v_f, a_f]`` (time s, position,
            velocity, acceleration); zero rows for a fixed support.
        """
        self.check_step(step)
        k = np.zeros(self.n) if stiffness is None else np.asarray(stiffness, dtype=float)
        c = np.zeros(self.n) if damping is None else np.asarray(damping, dtype=float)
        self.substeps(step, k, c)  # a refused step leaves the couplings as they were
        self._set_coupling(force, k, c, anchor)
        self.advance_ports(step)

    def advance_ports(self, step: float) -> None:
        """Integrate over ``step`` seconds under the couplings written into :attr:`ports`
        (as :meth:`advance`, which writes them from its arguments)."""
        self.check_step(step)
        kr = self.kernel
        sub = self.substeps(step, kr.spr_k, kr.spr_c)
        y0 = self.y.copy()
        h = step / sub
        if self.sensor_cutoff and (self._sos_h is None or abs(h - self._sos_h) > 1e-9 * h):
            from ..base.errors import ParameterError
            from .kernel import sensor_sos
            try:
                sos = sensor_sos(self.sensor_cutoff, h)
            except ParameterError as exc:  # this step's sub-step does not suit the filter: refused
                raise StepRefused(f"communication step = {step!r} s: {exc}") from None
            if self._sos_h is None:
                kr.set_sensor(sos, kr.channels_of(self._rec, 0))
            else:
                kr.set_sos(sos)
            self._sos_h = h
        f_z = kr.f_z.copy()
        _, status = kr.run(self.y, self.time, h, sub, 1, self._sensor, 0, 1e-3, raw=self._rec)
        if status == STATUS_DIVERGED:  # the kernel checks every sub-step's state for finiteness
            # leave the state as it was (outputs under the new inputs): a smaller step may succeed
            self.y[:] = y0
            kr.f_z[:] = f_z
            self._evaluate()
            raise StepRefused(f"the body diverged in the step from t = {self.time:.6g} s (mesh deflection "
                                f"beyond 1 mm or a non-finite state)")
        self.time += step
        if not self.sensor_cutoff:
            self._copy_raw_to_sensor()


def stage_dofs(stage: GearStage, name: str = "mesh") -> list:
    """The DOFs of a gear stage on its own: both rotations, then the translations."""
    dofs = [Dof(f"{name}.pinion.phi", name, "phi", stage.pinion_inertia),
            Dof(f"{name}.gear.phi", name, "phi", stage.gear_inertia)]
    for gear, mass in (("pinion", stage.pinion_mass), ("gear", stage.gear_mass)):
        dofs += [Dof(f"{name}.{gear}.{d}", name, d, mass) for d in stage.translations]
    return dofs


class StageModel(CoupledModel):
    """One :class:`GearStage` with both gears (the GearMesh FMU's engine)."""

    def __init__(self, stage: GearStage, name: str = "mesh"):
        self.stage = stage
        self.name = name
        super().__init__(stage_dofs(stage, name), {name: stage})


class RotorModel(CoupledModel):
    """A rotor of inertia ``inertia`` driven (sign +1) or braked (sign -1) by ``law``
    (the Motor and Load FMUs' engine)."""

    #: A rotor alone takes long steps: at most MAX_SUBSTEPS sub-steps of MAX_SUBSTEP.
    max_step = MAX_SUBSTEPS * MAX_SUBSTEP

    def __init__(self, inertia: float, law: TorqueLaw, sign: float = 1.0, name: str = "rotor"):
        self.law = law
        self.sign = sign
        super().__init__([Dof(f"{name}.phi", name, "phi", inertia)], {}, [(name, law, sign, 0)])
