"""The monolithic reference engine: one ODE assembled from the system's components.

The components' equations (:mod:`gearcore.dynamics.laws`) are evaluated by one compiled
right-hand side and integrated by a fixed-step RK4 (:mod:`gearcore.dynamics.kernel`).
The run starts at the operating speed with the static deflection under the operating
load, so start-up transients are short.
"""

from __future__ import annotations

import math
import time as _time

import numpy as np

from ..base import interrupt
from ..base.errors import ParameterError, require
from .components import Bearing, GearStage, Load, Motor, Shaft
from .operating_point import OperatingPoint
from .kernel import (KERNEL_FIELDS, SENSOR_CUTOFF_RATIO, STATUS_DIVERGED, Kernel, Recording,
                     sensor_sos)
from .assembly import MAX_RK4_STEP, Dof, mesh_arrays, source_arrays, spring_arrays
from .result import SimulationResult
from .system import System

class ReferenceModel:
    """Monolithic model of a :class:`~gearcore.dynamics.system.System`.

    Parameters
    ----------
    system : System
    """

    def __init__(self, system: System):
        self.system = system
        self.dofs: list[Dof] = []
        self.index: dict = {}
        self._build_dofs()
        self._build_elements()
        self._operating_point()

    # --- degrees of freedom ---------------------------------------------------------
    def _add(self, name, owner, kind, inertia):
        self.index[name] = len(self.dofs)
        self.dofs.append(Dof(name, owner, kind, inertia))

    def _build_dofs(self):
        for name, c in self.system.components.items():
            if isinstance(c, (Motor, Load)):
                self._add(f"{name}.phi", name, "phi", c.inertia)
            elif isinstance(c, GearStage):
                self._add(f"{name}.pinion.phi", name, "phi", c.pinion_inertia)
                self._add(f"{name}.gear.phi", name, "phi", c.gear_inertia)
                for gear, mass in (("pinion", c.pinion_mass), ("gear", c.gear_mass)):
                    for d in c.translations:
                        self._add(f"{name}.{gear}.{d}", name, d, mass)

    def port_dofs(self, comp: str, port: str) -> list:
        """Indices of the degrees of freedom behind a body's port."""
        c = self.system.components[comp]
        if isinstance(c, (Motor, Load)):
            return [self.index[f"{comp}.phi"]]
        if port in ("pinion", "gear"):
            return [self.index[f"{comp}.{port}.phi"]]
        gear = port.replace("_center", "")
        return [self.index[f"{comp}.{gear}.{d}"] for d in c.translations]

    # --- elements -------------------------------------------------------------------
    def _build_elements(self):
        sysm = self.system
        links = sysm.port_links()
        spr = []
        self.shafts = {}
        for name, c in sysm.components.items():
            if isinstance(c, Shaft):
                a = self.port_dofs(*links[(name, "flange_a")])[0]
                b = self.port_dofs(*links[(name, "flange_b")])[0]
                self.shafts[name] = (len(spr), a, b)
                spr.append((a, b, c.stiffness, c.damping))
            elif isinstance(c, Bearing):
                for d in self.port_dofs(*links[(name, "body")]):
                    spr.append((d, -1, c.stiffness, c.damping))
        arrays = spring_arrays(spr)
        self.mesh_names = list(sysm.stages)
        arrays.update(mesh_arrays(sysm.stages, self.index))

        src = [(n, c.law, +1.0, self.index[f"{n}.phi"]) for n, c in sysm.components.items()
               if isinstance(c, Motor)]
        src += [(n, c.law, -1.0, self.index[f"{n}.phi"]) for n, c in sysm.components.items()
                if isinstance(c, Load)]
        self.source_names = [s[0] for s in src]
        arrays.update(source_arrays(src))
        n = len(self.dofs)
        arrays["inv_m"] = np.array([1.0 / d.inertia for d in self.dofs])
        arrays["n"] = n
        for k, v in arrays.items():
            setattr(self, k, v)
        self.n_controller = int(np.count_nonzero(self.s_state >= 0))

    # --- operating point ----------------------------------------------------------
    def _operating_point(self):
        """Speeds at the operating point, the static deflection and the motor torque."""
        n = self.n
        sysm = self.system
        speed = np.full(n, np.nan)
        for k, d in enumerate(self.dofs):
            if d.kind != "phi":
                speed[k] = 0.0
        motor = self.index[f"{sysm.motor_name}.phi"]
        speed[motor] = sysm.input_speed
        edges = [(a, b, 1.0) for _, a, b in self.shafts.values()]
        for name, st in sysm.stages.items():
            edges.append((self.index[f"{name}.pinion.phi"], self.index[f"{name}.gear.phi"], st.ratio))
        for _ in range(n):
            changed = False
            for a, b, r in edges:
                if np.isnan(speed[b]) and not np.isnan(speed[a]):
                    speed[b] = speed[a] * r
                    changed = True
                elif np.isnan(speed[a]) and not np.isnan(speed[b]):
                    speed[a] = speed[b] / r
                    changed = True
            if not changed:
                break
        if np.isnan(speed).any():
            lost = [self.dofs[k].name for k in np.nonzero(np.isnan(speed))[0]]
            raise ParameterError("connections", ", ".join(lost), "not linked to the motor by shafts and meshes")
        self.operating_speed = speed

        # Static deflection under the operating load, mean mesh stiffness, motor held.
        K = self.stiffness_matrix()
        F = np.zeros(n)
        for m in range(len(self.mesh_names)):
            idx, v = self._mesh_projection(m)
            F[idx] += self.m_mean_k[m] * self.m_b[m] * v  # preload that closes the backlash
            if self.m_fric[m] > 0:
                # mean friction torques -mu F A1 on the pinion, +mu F A2 on the gear, with
                # F = k (v.q - b): linear in q, so they join the static stiffness matrix
                n_tab = self.m_n[m]
                a1 = float(np.mean(self.m_arm1[m, :n_tab]))
                a2 = float(np.mean(self.m_arm2[m, :n_tab]))
                mu_k = self.m_fric[m] * self.m_mean_k[m]
                K[self.m_rotp[m], idx] += mu_k * a1 * v
                K[self.m_rotg[m], idx] -= mu_k * a2 * v
                F[self.m_rotp[m]] += mu_k * a1 * self.m_b[m]
                F[self.m_rotg[m]] -= mu_k * a2 * self.m_b[m]
        src_torque = np.zeros(len(self.source_names))
        for s in range(len(self.source_names)):
            d = self.s_dof[s]
            if d == motor and self.s_code[s] in (1,):
                continue  # the speed-controlled motor supplies the reaction
            from .laws import LAW_CURVE, curve_torque, torque_law
            if self.s_code[s] == LAW_CURVE:
                tq = curve_torque.py_func(self.s_cw[s], self.s_ct[s], speed[d])
            else:
                # the operating point is the mean one: no fluctuation (g = 1)
                tq, _ = torque_law.py_func(self.s_code[s], tuple(self.s_par[s, :6]), speed[d], 0.0, 0.0, 1.0)
            src_torque[s] = tq
            if d != motor:
                F[d] += self.s_sign[s] * tq
        free = np.array([k for k in range(n) if k != motor])
        try:
            q = np.zeros(n)
            q[free] = np.linalg.solve(K[np.ix_(free, free)], F[free])
        except np.linalg.LinAlgError:
            raise ParameterError("system", sysm.name,
                                 "has an unsupported rigid-body motion besides the drive rotation "
                                 "(a gear centre without a bearing, or a free shaft line)") from None
        reaction = (K @ q - F)[motor]
        self.static_q = q
        for s in range(len(self.source_names)):
            if self.s_dof[s] == motor and self.s_code[s] == 1:
                self.s_par[s, 2] = reaction  # feed-forward: the PI starts at zero error
                src_torque[s] = reaction
        self.static_source_torque = src_torque
        self.static_mesh_force = np.array([
            self.m_mean_k[m] * (self._mesh_projection(m)[1] @ q[self._mesh_projection(m)[0]] - self.m_b[m])
            for m in range(len(self.mesh_names))])
        # the same arrays, by name, for the master, the exports and the checks
        self.operating_point = OperatingPoint(
            tuple(d.name for d in self.dofs), self.operating_speed, self.static_q,
            tuple(self.source_names), src_torque,
            {self.source_names[s]: float(self.s_par[s, 2]) for s in range(len(self.source_names))
             if self.s_code[s] == 1},
            tuple(self.mesh_names), self.static_mesh_force)
        self.kernel = Kernel(**{f: getattr(self, f) for f in KERNEL_FIELDS if not f.startswith("f_")})

    def initial_state(self) -> np.ndarray:
        y = np.zeros(2 * self.n + self.n_controller + 3)
        y[: self.n] = self.static_q
        y[self.n: 2 * self.n] = self.operating_speed
        return y

    def initial_acceleration(self) -> np.ndarray:
        """Accelerations of every DOF in the initial state (rad/s^2, m/s^2)."""
        rec = Recording(self.kernel, 1)
        self.kernel.run(self.initial_state(), 0.0, 1.0, 0, 1, rec, 0, math.inf)
        return rec.acc[0].copy()

    # --- run ----------------------------------------------------------------------
    def simulate(self, duration: float, sample_rate: float = 25600.0, substeps: int | None = None,
                 max_step: float = MAX_RK4_STEP, progress=None, lam_limit: float = 1e-3,
                 sensor_cutoff: float | str = "auto", sink=None) -> SimulationResult:
        """Integrate over ``duration`` and sample at ``sample_rate``.

        Parameters
        ----------
        duration : float
            Simulated time, s.
        sample_rate : float
            Output rate, Hz (seed 004: 25.6 kHz).
        substeps : int, optional
            RK4 steps per output sample; default the fewest that keep the step <= ``max_step``
            (the same sub-step the FMUs take at a communication step of one sample).
        max_step : float
            Largest RK4 step, s, when ``substeps`` is not given (:data:`MAX_RK4_STEP`).
        progress : callable, optional
            Called as ``progress(done_fraction)`` between chunks.
        lam_limit : float
            A mesh deflection beyond this (m) is taken as divergence.
        sensor_cutoff : float or "auto"
            Cutoff (Hz) of the sensor model every recorded signal passes through before it is
            sampled, as in a data-acquisition system: a causal Butterworth low-pass
            (:data:`~gearcore.dynamics.kernel.SENSOR_ORDER`) run at every RK4 sub-step, the
            same filter the FMUs apply to their measured outputs.  "auto":
            ``SENSOR_CUTOFF_RATIO`` x ``sample_rate``; 0: plain point samples.  Without it,
            the stiffness kinks at contact changes put content at high mesh harmonics into
            the accelerations that sampling folds onto the spectrum.
        sink : callable, optional
            Streaming: called with each chunk of samples as a :class:`SimulationResult`
            (about 50 ms of simulated time, times absolute) as soon as it is computed, so
            memory does not grow with ``duration``; the result returned then holds no
            samples, only the status, message and provenance (``info["samples"]``).

        Returns
        -------
        SimulationResult
            Marked partial (with the samples so far) if the run diverged or was interrupted.
        """
        require(isinstance(duration, (int, float)) and math.isfinite(duration) and duration > 0,
                "duration", duration, "must be > 0 s")
        require(isinstance(sample_rate, (int, float)) and math.isfinite(sample_rate) and sample_rate > 0,
                "sample_rate", sample_rate, "must be > 0 Hz")
        if substeps is None:
            substeps = max(1, int(math.ceil(1.0 / (sample_rate * max_step) - 1e-9)))
        require(isinstance(substeps, int) and substeps >= 1, "substeps", substeps, "must be an integer >= 1")
        h = 1.0 / (sample_rate * substeps)
        if sensor_cutoff == "auto":
            sensor_cutoff = SENSOR_CUTOFF_RATIO * sample_rate
        n_out = int(round(duration * sample_rate))
        require(n_out >= 2, "duration", duration, "gives fewer than 2 samples")
        y = self.initial_state()
        chunk = max(64, int(sample_rate * 0.05))
        # streaming: a buffer of one chunk, handed to the sink as it fills (constant memory)
        rec = Recording(self.kernel, chunk if sink is not None else n_out)
        self.kernel.run(y, 0.0, h, 0, 1, rec, 0, math.inf)  # the start, unfiltered
        self.kernel.set_sensor(sensor_sos(sensor_cutoff, h), self.kernel.channels_of(rec, 0))
        info = {"engine": "reference", "rk4_step_s": h, "sensor_cutoff_Hz": float(sensor_cutoff)}
        if sink is not None:  # chunks are copies: the buffer is overwritten by the next one
            sink(self._result(rec.y[:1].copy(), rec.acc[:1].copy(), rec.mesh[:1].copy(), rec.src[:1].copy(),
                              sample_rate, False, "", info))
        done = 1
        status = 0
        message = ""
        t0 = _time.perf_counter()
        try:
            while done < n_out:
                count = min(chunk, n_out - done)
                row = 0 if sink is not None else done
                k, status = self.kernel.run(y, (done - 1) / sample_rate, h, substeps, count, rec, row,
                                            lam_limit)
                if sink is not None and k:
                    sink(self._result(rec.y[:k].copy(), rec.acc[:k].copy(), rec.mesh[:k].copy(),
                                      rec.src[:k].copy(), sample_rate, False, "", info, first=done))
                done += k
                if status == STATUS_DIVERGED:
                    message = (f"the solution diverged at t = {done / sample_rate:.6g} s (a mesh "
                               f"deflection left +/-{lam_limit:g} m or the state became non-finite); "
                               f"try a smaller step (substeps) or check stiffness and damping")
                    break
                if progress is not None:
                    progress(done / n_out)
                if interrupt.requested():
                    message = f"interrupted by {interrupt.requested()} at t = {done / sample_rate:.6g} s"
                    break
        except KeyboardInterrupt:
            message = f"interrupted at t = {done / sample_rate:.6g} s"
        info["wall_time_s"] = _time.perf_counter() - t0
        info["samples"] = done
        if sink is not None:  # the samples went to the sink: return the status and provenance
            keep = 0
            return self._result(rec.y[:keep], rec.acc[:keep], rec.mesh[:keep], rec.src[:keep], sample_rate,
                                bool(message), message, info, first=done)
        return self._result(rec.y[:done], rec.acc[:done], rec.mesh[:done], rec.src[:done], sample_rate,
                            bool(message), message, info)

    def result_names(self) -> list:
        """The columns a result of this model has (time first), known before it is run.

        The same :meth:`_result` builds them from an empty recording, so the list cannot
        drift from the result's.
        """
        rec = Recording(self.kernel, 0)
        return self._result(rec.y, rec.acc, rec.mesh, rec.src, 1.0, False, "", {}).names

    def _result(self, ys, acc, mesh, src, fs, partial, message, info, first: int = 0) -> SimulationResult:
        n = self.n
        t = (first + np.arange(ys.shape[0])) / fs
        sig = {}
        for m, name in enumerate(self.mesh_names):
            sig[f"{name}.dte_m"] = mesh[:, m, 0]
            sig[f"{name}.force_N"] = mesh[:, m, 1]
            sig[f"{name}.stiffness_N_per_m"] = mesh[:, m, 2]
            sig[f"{name}.dte_velocity_m_per_s"] = mesh[:, m, 3]
            sig[f"{name}.dte_acceleration_m_per_s2"] = mesh[:, m, 4]
        for k, d in enumerate(self.dofs):
            base = d.name[:-4] if d.kind == "phi" else d.name
            if d.kind == "phi":
                sig[f"{base}.speed_rad_per_s"] = ys[:, n + k]
                sig[f"{base}.angular_acceleration_rad_per_s2"] = acc[:, k]
            else:
                sig[f"{base}_m"] = ys[:, k]
                sig[f"{base}_velocity_m_per_s"] = ys[:, n + k]
                sig[f"{base}_acceleration_m_per_s2"] = acc[:, k]
        for name, (e, a, b) in self.shafts.items():
            sig[f"{name}.torque_N_m"] = self.spr_k[e] * (ys[:, a] - ys[:, b]) + \
                self.spr_c[e] * (ys[:, n + a] - ys[:, n + b])
        for s, name in enumerate(self.source_names):
            sig[f"{name}.torque_N_m"] = src[:, s]
        ne = ys.shape[1] - 3
        sig["energy.source_J"] = ys[:, ne]
        sig["energy.dissipated_J"] = ys[:, ne + 1]
        sig["energy.excitation_J"] = ys[:, ne + 2]
        sig["energy.mechanical_J"] = self.mechanical_energy(ys, mesh)
        info = {"system": self.system.name, **info}
        return SimulationResult(t, sig, fs, info, partial, message)

    def mechanical_energy(self, ys, mesh) -> np.ndarray:
        """Kinetic energy plus the elastic energy of shafts, bearings and meshes, J."""
        n = self.n
        m = 1.0 / self.inv_m
        e = 0.5 * (ys[:, n:2 * n] ** 2 @ m)
        for i, j, k in zip(self.spr_i, self.spr_j, self.spr_k):
            dx = ys[:, i] - (ys[:, j] if j >= 0 else 0.0)
            e += 0.5 * k * dx ** 2
        for mm in range(len(self.mesh_names)):
            lam = mesh[:, mm, 0]
            b = self.m_b[mm]
            f = np.where(lam > b, lam - b, np.where(lam < -b, lam + b, 0.0))
            e += 0.5 * mesh[:, mm, 2] * f ** 2
        return e

    def _mesh_projection(self, m: int):
        """Degrees of freedom and coefficients d(lambda)/d(q) of mesh m."""
        idx = self.m_idx[m][self.m_idx[m] >= 0]
        return idx, self.m_coef[m][: idx.size]

    def stiffness_matrix(self) -> np.ndarray:
        """Stiffness matrix of shafts, bearings and meshes at their mean stiffness (N/m, N.m/rad)."""
        n = self.n
        K = np.zeros((n, n))
        for i, j, k in zip(self.spr_i, self.spr_j, self.spr_k):
            K[i, i] += k
            if j >= 0:
                K[j, j] += k
                K[i, j] -= k
                K[j, i] -= k
        for m in range(len(self.mesh_names)):
            idx, v = self._mesh_projection(m)
            K[np.ix_(idx, idx)] += self.m_mean_k[m] * np.outer(v, v)
        return K

    def linearized_modes(self) -> np.ndarray:
        """Natural frequencies (Hz) of the linear system with the mean mesh stiffnesses,
        without the rigid-body rotation (undamped)."""
        K = self.stiffness_matrix()
        s = np.sqrt(self.inv_m)
        w2 = np.sort(np.linalg.eigvalsh(s[:, None] * K * s[None, :]))
        # the drive line turns freely: exactly one rigid-body (zero) mode to drop
        return np.sqrt(np.clip(w2[1:], 0, None)) / (2 * math.pi)
