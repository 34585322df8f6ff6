"""Lumped-parameter components of a gearbox: one element per class.

Each component declares its ports (where connections attach) and owns the degrees of
freedom of its bodies.  Bodies (Motor, Load, GearStage) own inertia and take torques and
forces; compliances (Shaft, Bearing) connect ports and produce torques and forces.  The
same classes describe a system for the monolithic reference engine and for the FMU
co-simulation.  All values SI.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property
from typing import ClassVar

from ..base.errors import require
from ..base.fields import Field, check_fields
from ..stiffness.model_fields import POINTS_PER_MESH

try:
    import numpy as np

    from ..geometry import BevelPair
    from ..stiffness import MeshStiffnessModel
except ImportError:  # pragma: no cover - the declarations below still import (FMU variable
    np = BevelPair = MeshStiffnessModel = None  # tables); an FMU reports the missing package by name

#: Torque-law names and their codes in the compiled laws (gearcore.dynamics.laws LAW_*).
LAW_NAMES = {"constant_torque": 0, "speed_control": 1, "curve": 2, "induction": 3, "polynomial": 4}


#: Sinusoidal terms of a torque law's slow fluctuation (the kernel's s_par columns 6 to 14).
FLUCTUATION_TERMS = 3
_FLUCTUATION_FIELDS = tuple(f for k in range(1, FLUCTUATION_TERMS + 1) for f in (
    Field(f"fluctuation{k}_amplitude", "1", f"relative amplitude a{k} of the law's slow fluctuation "
          f"1 + sum a sin(2 pi f t + phi) (set speed of a speed law, else torque)", default=0.0,
          min=0.0, max=1.0, max_open=True),
    Field(f"fluctuation{k}_frequency", "Hz", f"frequency f{k} of the slow fluctuation", default=0.0,
          key=f"fluctuation{k}_frequency_Hz", min=0.0),
    Field(f"fluctuation{k}_phase", "rad", f"phase phi{k} of the slow fluctuation at t = 0", default=0.0,
          file_unit="deg")))


@dataclass(frozen=True)
class TorqueLaw:
    """Torque of a motor (driving) or load (resisting) as a function of its speed.

    Parameters
    ----------
    kind : {"constant_torque", "speed_control", "curve", "induction", "polynomial"}
        constant_torque: T = torque.
        speed_control: PI speed controller, T = torque + kp (speed - w) + ki int(speed - w) dt,
        limited to |T| <= torque_limit (the constant-speed drive of seeds 000/001/004).
        curve: T interpolated in (curve_speed, curve_torque).
        induction: steady-state Kloss curve T = 2 T_b / (s/s_b + s_b/s), slip
        s = (speed - w)/speed with ``speed`` the synchronous speed, T_b = torque_limit
        the breakdown torque and s_b = breakdown_slip (seed 004 couples an induction
        machine in its reference [22]).
        polynomial: T = torque + viscous w + quadratic w|w| (a brake with a fan, seed 004).
    torque : float
        Constant or feed-forward torque, N.m.
    speed : float
        Reference (speed control) or synchronous (induction) speed, rad/s.
    kp : float
        Proportional gain, N.m.s/rad.
    ki : float
        Integral gain, N.m/rad.
    torque_limit : float
        Torque limit of the controller, or breakdown torque (induction), N.m.
    breakdown_slip : float
        Slip at the breakdown torque (induction).
    viscous : float
        Linear speed coefficient, N.m.s/rad (polynomial).
    quadratic : float
        Quadratic speed coefficient, N.m.s^2/rad^2 (polynomial).
    curve_speed, curve_torque : tuple
        Torque-speed table, rad/s and N.m (curve).
    fluctuation1_amplitude, fluctuation2_amplitude, fluctuation3_amplitude : float
        Relative amplitudes a_k of a slow fluctuation g(t) = 1 + sum_k a_k sin(2 pi f_k t +
        phi_k) of the law (0: none; their sum below 1).  A speed law (speed_control,
        induction) has its set speed times g(t), every other law its torque times g(t).
    fluctuation1_frequency, fluctuation2_frequency, fluctuation3_frequency : float
        Frequencies f_k of the fluctuation terms, Hz.
    fluctuation1_phase, fluctuation2_phase, fluctuation3_phase : float
        Phases phi_k of the fluctuation terms at t = 0, rad.
    """

    kind: str = "constant_torque"
    torque: float = 0.0
    speed: float = 0.0
    kp: float = 0.0
    ki: float = 0.0
    torque_limit: float = math.inf
    breakdown_slip: float = 0.2
    viscous: float = 0.0
    quadratic: float = 0.0
    curve_speed: tuple = ()
    curve_torque: tuple = ()
    fluctuation1_amplitude: float = 0.0
    fluctuation1_frequency: float = 0.0
    fluctuation1_phase: float = 0.0
    fluctuation2_amplitude: float = 0.0
    fluctuation2_frequency: float = 0.0
    fluctuation2_phase: float = 0.0
    fluctuation3_amplitude: float = 0.0
    fluctuation3_frequency: float = 0.0
    fluctuation3_phase: float = 0.0

    FIELDS: ClassVar[tuple] = (
        Field("kind", "1", "torque law", type="String", default="constant_torque",
              choices=tuple(LAW_NAMES), key="law", fmu="law"),
        Field("torque", "N.m", "constant (or feed-forward) torque", default=0.0, key="torque_N_m"),
        Field("speed", "rad/s", "reference speed (speed_control) or synchronous speed (induction); "
              "in a system file it defaults to system.input_speed_rpm", default=0.0, file_unit="rpm"),
        Field("kp", "N.m.s/rad", "proportional gain of the speed controller", default=0.0,
              key="kp_N_m_s_per_rad", min=0.0),
        Field("ki", "N.m/rad", "integral gain of the speed controller", default=0.0,
              key="ki_N_m_per_rad", min=0.0),
        Field("torque_limit", "N.m", "controller torque limit, or breakdown torque (induction)",
              default=math.inf, key="torque_limit_N_m", min=0.0, min_open=True, allow_inf=True,
              inf_as=1e12),
        Field("breakdown_slip", "1", "slip at the breakdown torque (induction)", default=0.2,
              min=0.0, max=1.0),
        Field("viscous", "N.m.s/rad", "linear speed coefficient (polynomial)", default=0.0,
              key="viscous_N_m_s_per_rad"),
        Field("quadratic", "N.m.s2/rad2", "quadratic speed coefficient (polynomial)", default=0.0,
              key="quadratic_N_m_s2_per_rad2"),
        Field("curve_speed", "rad/s", "speeds of the torque-speed table (curve)", type="RealList",
              default=(), file_unit="rpm"),
        Field("curve_torque", "N.m", "torques of the torque-speed table (curve)", type="RealList",
              default=(), key="curve_torque_N_m"),
        *_FLUCTUATION_FIELDS,
    )

    def __post_init__(self):
        check_fields(self, self.FIELDS)
        amplitude = sum(a for a, _, _ in self.fluctuation_terms())
        # g(t) > 0 at all times: the set speed or torque never reverses
        require(amplitude < 1.0, "fluctuation1_amplitude", self.fluctuation1_amplitude,
                f"the fluctuation amplitudes must sum to < 1 (they sum to {amplitude:.6g})")
        if self.kind == "speed_control":
            require(self.speed > 0, "speed", self.speed, "must be > 0 rad/s for speed control")
            require(self.kp > 0, "kp", self.kp, "must be > 0 N.m.s/rad for speed control")
        if self.kind == "induction":
            require(self.speed > 0, "speed", self.speed, "synchronous speed must be > 0 rad/s")
            require(math.isfinite(self.torque_limit), "torque_limit", self.torque_limit,
                    "the breakdown torque must be finite for an induction machine")
            require(0 < self.breakdown_slip < 1, "breakdown_slip", self.breakdown_slip,
                    "must lie in (0, 1)")
        if self.kind == "curve":
            w = np.asarray(self.curve_speed, float)
            tq = np.asarray(self.curve_torque, float)
            require(w.ndim == 1 and w.size >= 2 and w.shape == tq.shape, "curve_speed",
                    self.curve_speed, "needs >= 2 points and as many torques")
            require(bool(np.all(np.diff(w) > 0)), "curve_speed", self.curve_speed,
                    "must be strictly increasing")

    @property
    def code(self) -> int:
        return LAW_NAMES[self.kind]

    def fluctuation_terms(self) -> tuple:
        """(a_k, f_k in Hz, phi_k in rad) of the slow fluctuation's terms."""
        return tuple((getattr(self, f"fluctuation{k}_amplitude"), getattr(self, f"fluctuation{k}_frequency"),
                      getattr(self, f"fluctuation{k}_phase")) for k in range(1, FLUCTUATION_TERMS + 1))

    def parameters(self) -> np.ndarray:
        """Packed parameters: 6 for :func:`gearcore.dynamics.laws.torque_law`, then the
        fluctuation's (a_k, 2 pi f_k, phi_k) for :func:`gearcore.dynamics.laws.fluctuation`."""
        lim = self.torque_limit if math.isfinite(self.torque_limit) else 1e300
        if self.kind == "speed_control":
            law = [self.speed, self.kp, self.torque, lim, self.ki, 0.0]
        elif self.kind == "induction":
            law = [self.speed, self.torque_limit, self.breakdown_slip, 0, 0, 0.0]
        elif self.kind == "polynomial":
            law = [self.torque, self.viscous, self.quadratic, 0, 0, 0.0]
        else:
            law = [self.torque, 0, 0, 0, 0, 0.0]
        fl = [x for a, f, ph in self.fluctuation_terms() for x in (a, 2.0 * math.pi * f, ph)]
        return np.array(law + fl, dtype=float)

    def curve(self):
        if self.kind == "curve":
            return np.asarray(self.curve_speed, float), np.asarray(self.curve_torque, float)
        return np.zeros(2), np.zeros(2)


ROTOR_INERTIA = Field("inertia", "kg.m2", "rotor inertia J", key="inertia_kg_m2", min=0.0, min_open=True)


@dataclass(frozen=True)
class Motor:
    """Driving machine: a rotor inertia with a torque law (a body).

    Parameters
    ----------
    inertia : float
        Rotor inertia, kg.m^2.
    law : TorqueLaw
        Driving torque against speed.

    Notes
    -----
    Ports: ``flange`` (rotational).
    """

    inertia: float
    law: TorqueLaw = field(default_factory=TorqueLaw)

    kind: ClassVar[str] = "Motor"
    ports: ClassVar[dict] = {"flange": "rotational"}
    FIELDS: ClassVar[tuple] = (ROTOR_INERTIA,)

    def __post_init__(self):
        check_fields(self, self.FIELDS)


@dataclass(frozen=True)
class Load:
    """Driven machine: an inertia with a resisting torque law (a body).

    Parameters
    ----------
    inertia : float
        Inertia, kg.m^2.
    law : TorqueLaw
        Resisting torque against speed (positive values brake the shaft).

    Notes
    -----
    Ports: ``flange`` (rotational).
    """

    inertia: float
    law: TorqueLaw = field(default_factory=TorqueLaw)

    kind: ClassVar[str] = "Load"
    ports: ClassVar[dict] = {"flange": "rotational"}
    FIELDS: ClassVar[tuple] = (ROTOR_INERTIA,)

    def __post_init__(self):
        check_fields(self, self.FIELDS)


@dataclass(frozen=True)
class Shaft:
    """Torsional spring-damper between two flanges (a compliance).

    Parameters
    ----------
    stiffness : float
        Torsional stiffness, N.m/rad.
    damping : float
        Torsional damping, N.m.s/rad.

    Notes
    -----
    Ports: ``flange_a``, ``flange_b``; torque k (phi_a - phi_b) + c (w_a - w_b) acts
    against flange a and on flange b.
    """

    stiffness: float
    damping: float = 0.0

    kind: ClassVar[str] = "Shaft"
    ports: ClassVar[dict] = {"flange_a": "rotational", "flange_b": "rotational"}
    FIELDS: ClassVar[tuple] = (
        Field("stiffness", "N.m/rad", "torsional stiffness k", key="stiffness_N_m_per_rad",
              min=0.0, min_open=True),
        Field("damping", "N.m.s/rad", "torsional damping c", default=0.0, key="damping_N_m_s_per_rad",
              min=0.0),
    )

    def __post_init__(self):
        check_fields(self, self.FIELDS)


@dataclass(frozen=True)
class Bearing:
    """Linear spring-damper supports of a gear centre, one per modelled direction.

    Parameters
    ----------
    stiffness : float
        Support stiffness in every direction, N/m.
    damping : float
        Support damping in every direction, N.s/m.

    Notes
    -----
    Ports: ``body`` (translational, the directions of the gear it is connected to).
    """

    stiffness: float
    damping: float = 0.0

    kind: ClassVar[str] = "Bearing"
    ports: ClassVar[dict] = {"body": "translational"}
    FIELDS: ClassVar[tuple] = (
        Field("stiffness", "N/m", "support stiffness k in every direction", key="stiffness_N_per_m",
              min=0.0, min_open=True),
        Field("damping", "N.s/m", "support damping c in every direction", default=0.0,
              key="damping_N_s_per_m", min=0.0),
    )

    def __post_init__(self):
        check_fields(self, self.FIELDS)


#: Degree-of-freedom variants of a gear stage and the translations of each gear.
DOF_VARIANTS = {
    "torsional": (),                 # seed 003: rotations only
    "lateral": ("y",),               # seed 004: translation along the line of action
    "helical6": ("x", "y"),          # seed 000: axial x and line-of-action y
    "bevel8": ("x", "y", "z"),       # seed 001: lateral, longitudinal, axial
}


@dataclass(frozen=True)
class GearStage:
    """One meshing pair with both gear bodies and its fault-aware mesh (a body pair).

    Parameters
    ----------
    stiffness : MeshStiffnessModel
        Geometry, material and faults of the pair; tabulated once against pinion angle.
    pinion_mass, gear_mass : float
        Masses, kg (used by the translational degrees of freedom).
    pinion_inertia, gear_inertia : float
        Polar moments of inertia, kg.m^2.
    dof : {"torsional", "lateral", "helical6", "bevel8"}
        Degree-of-freedom variant (see ``DOF_VARIANTS``).
    mesh_damping : float
        Constant mesh damping c_m, N.s/m (used when ``mesh_damping_ratio`` and
        ``mesh_damping_factor`` are 0).
    mesh_damping_ratio : float
        Damping ratio zeta: c_m = 2 zeta sqrt(k_mean m_e),
        m_e = J_p J_g / (J_p r_bg^2 + J_g r_bp^2) (seed 002 Table 1: zeta = 0.10).
    mesh_damping_factor : float
        Stiffness-proportional damping beta: c_m(t) = beta k(t), s.
    backlash : float
        Total backlash 2b along the line of action, m (seed 001 f(lambda)).
    te_amplitude : float
        Amplitude of the static transmission error e(t), m.
    te_harmonic : int
        Mesh harmonic of e(t): e = a sin(h z_1 theta_p + phase).
    te_phase : float
        Phase of e(t), rad.
    friction : float
        Coulomb tooth-friction coefficient mu (seed 003 friction torques).
    points_per_mesh : int
        Samples per mesh period of the stiffness table.
    pinion_pitch_error_rms, gear_pitch_error_rms : float
        RMS of each gear's random cumulative pitch deviations, m along the line of action
        (0: none; :meth:`pitch_deviations`).
    pitch_error_seed : int
        Seed of those deviations.
    """

    stiffness: MeshStiffnessModel
    pinion_mass: float
    gear_mass: float
    pinion_inertia: float
    gear_inertia: float
    dof: str = "torsional"
    mesh_damping: float = 0.0
    mesh_damping_ratio: float = 0.0
    mesh_damping_factor: float = 0.0
    backlash: float = 0.0
    te_amplitude: float = 0.0
    te_harmonic: int = 1
    te_phase: float = 0.0
    friction: float = 0.0
    points_per_mesh: int = POINTS_PER_MESH.default
    pinion_pitch_error_rms: float = 0.0
    gear_pitch_error_rms: float = 0.0
    pitch_error_seed: int = 0

    kind: ClassVar[str] = "GearStage"
    #: Every field but ``stiffness`` (the pair, material and faults: gearcore.stiffness.spec, faults FIELDS).
    FIELDS: ClassVar[tuple] = (
        *[Field(f"{g}_{q}", unit, f"{what} of the {g}", key=f"{g}_{q}_{unit.replace('.', '_')}",
                fmu=f"{g}.{q}", min=0.0, min_open=True)
          for q, unit, what in (("mass", "kg", "mass (translational DOFs)"),
                                ("inertia", "kg.m2", "polar moment of inertia")) for g in ("pinion", "gear")],
        Field("dof", "1", "DOF variant (the translating ones need bearings)", type="String",
              default="torsional", choices=tuple(DOF_VARIANTS)),
        Field("mesh_damping", "N.s/m", "constant mesh damping c_m", default=0.0,
              key="mesh_damping_N_s_per_m", min=0.0),
        Field("mesh_damping_ratio", "1", "mesh damping ratio zeta, c_m = 2 zeta sqrt(k_mean m_e)",
              default=0.0, min=0.0),
        Field("mesh_damping_factor", "s", "stiffness-proportional mesh damping beta, c_m = beta k(t)",
              default=0.0, key="mesh_damping_factor_s", min=0.0),
        Field("backlash", "m", "total backlash 2b along the line of action", default=0.0,
              file_unit="um", min=0.0),
        Field("te_amplitude", "m", "static transmission error amplitude", default=0.0,
              file_unit="um", min=0.0),
        Field("te_harmonic", "1", "mesh harmonic of the static transmission error", type="Integer",
              default=1, min=1),
        Field("te_phase", "rad", "phase of the static transmission error", default=0.0, file_unit="deg"),
        Field("friction", "1", "Coulomb tooth-friction coefficient mu (seed 003)", default=0.0,
              key="friction_coefficient", min=0.0, max=0.5, max_open=True),
        POINTS_PER_MESH,
        *[Field(f"{g}_pitch_error_rms", "m", f"RMS of the {g}'s random cumulative pitch deviations along "
                f"the line of action (one per tooth, seeded; 0: none)", default=0.0, file_unit="um", min=0.0)
          for g in ("pinion", "gear")],
        Field("pitch_error_seed", "1", "seed of the random pitch deviations", type="Integer", default=0,
              min=0, max=2 ** 31 - 1),
    )

    def __post_init__(self):
        require(isinstance(self.stiffness, MeshStiffnessModel), "stiffness", type(self.stiffness).__name__,
                "must be a MeshStiffnessModel")
        check_fields(self, self.FIELDS)
        if self.dof == "bevel8":
            require(self.stiffness.is_bevel, "dof", self.dof, "bevel8 needs a bevel pair")
        elif self.stiffness.is_bevel:
            require(self.dof in ("torsional", "bevel8"), "dof", self.dof,
                    "a bevel pair takes dof 'torsional' or 'bevel8'")
        require(sum(v > 0 for v in (self.mesh_damping, self.mesh_damping_ratio,
                                    self.mesh_damping_factor)) <= 1, "mesh_damping",
                (self.mesh_damping, self.mesh_damping_ratio, self.mesh_damping_factor),
                "give one of mesh_damping, mesh_damping_ratio, mesh_damping_factor")

    @property
    def ports(self) -> dict:
        ports = {"pinion": "rotational", "gear": "rotational"}
        if DOF_VARIANTS[self.dof]:
            ports.update({"pinion_center": "translational", "gear_center": "translational"})
        return ports

    @property
    def translations(self) -> tuple:
        return DOF_VARIANTS[self.dof]

    @property
    def pair(self):
        return self.stiffness.pair

    @property
    def teeth(self) -> tuple:
        return self.stiffness.teeth

    def pitch_deviations(self) -> tuple:
        """Cumulative pitch deviation of each tooth of the pinion and of the gear, m along the
        line of action (an empty array for a gear without pitch error).

        Single pitch deviations are drawn independent and Gaussian
        (``numpy.random.default_rng([pitch_error_seed, g])``, g = 0 pinion, 1 gear), their
        mean removed so that they close round the gear; their running sum, mean removed and
        scaled to the gear's RMS, is the cumulative deviation of teeth 0 to z - 1 (a closed
        random walk: its long-wave content, the shaft orders 1, 2, ..., dominates, as in the
        cumulative pitch deviations ISO 1328-1 measures).
        """
        out = []
        for g, (z, rms) in enumerate(zip(self.teeth, (self.pinion_pitch_error_rms, self.gear_pitch_error_rms))):
            if rms == 0.0:
                out.append(np.zeros(0))
                continue
            f = np.random.default_rng([self.pitch_error_seed, g]).standard_normal(int(z))
            cum = np.cumsum(f - f.mean())
            cum -= cum.mean()
            out.append(cum * (rms / math.sqrt(float(np.mean(cum * cum)))))
        return tuple(out)

    @property
    def base_radii(self) -> tuple:
        """Base radii (m) whose rotation moves the contact along the line of action.

        Cylindrical pairs: r_b of the transverse section.  Bevel pairs: the base radius of
        the mean section, r_m cos(alpha), to which the slice stiffnesses are referred.
        """
        pair = self.pair
        if isinstance(pair, BevelPair):
            rm = pair.mean_cone_distance
            return tuple(rm * math.sin(d) * math.cos(pair.pressure_angle) for d in pair.pitch_cone_angles)
        return pair.pinion.base_radius, pair.gear.base_radius

    @property
    def ratio(self) -> float:
        """Speed ratio w_gear / w_pinion = z_1 / z_2."""
        z1, z2 = self.teeth
        return z1 / z2

    @cached_property
    def table(self):
        """Mesh stiffness over a revolution of the faulty gear, and the friction arms."""
        return self.stiffness.compute(self.points_per_mesh, smoothing_sigma=0.0)

    def damping_constant(self) -> float:
        """Constant mesh damping c_m in N.s/m (0 when stiffness-proportional)."""
        if self.mesh_damping_ratio > 0:
            rp, rg = self.base_radii
            me = self.pinion_inertia * self.gear_inertia / (
                self.pinion_inertia * rg ** 2 + self.gear_inertia * rp ** 2)
            return 2.0 * self.mesh_damping_ratio * math.sqrt(float(np.mean(self.table.stiffness)) * me)
        return self.mesh_damping

    def line_of_action_coefficients(self) -> dict:
        """d(lambda)/d(q) for each of the stage's own degrees of freedom.

        Rotations: r_bp for the pinion, -r_bg for the gear (both positive when driven).
        Translations (lambda grows when the pinion moves toward the gear):
        lateral (seed 004 eq. 2): +y_p - y_g;
        helical6 (seed 000): +y_p - y_g along the line of action and -tan(beta_b) x_p +
        tan(beta_b) x_g axially, so that the axial mesh forces +/- N tan(beta_b) of
        seed 000 derive from the same lambda (energy-consistent);
        bevel8 (seed 001 lambda): x sin(alpha) cos(delta) + y cos(alpha) +/- z sin(alpha) sin(delta).
        """
        rp, rg = self.base_radii
        c = {("pinion", "phi"): rp, ("gear", "phi"): -rg}
        if self.dof == "lateral":
            c.update({("pinion", "y"): 1.0, ("gear", "y"): -1.0})
        elif self.dof == "helical6":
            tb = math.tan(self.pair.base_helix_angle)
            c.update({("pinion", "y"): 1.0, ("gear", "y"): -1.0,
                      ("pinion", "x"): -tb, ("gear", "x"): tb})
        elif self.dof == "bevel8":
            a = self.pair.pressure_angle
            d1, d2 = self.pair.pitch_cone_angles
            c.update({("pinion", "x"): math.sin(a) * math.cos(d1), ("pinion", "y"): math.cos(a),
                      ("pinion", "z"): math.sin(a) * math.sin(d1),
                      ("gear", "x"): -math.sin(a) * math.cos(d2), ("gear", "y"): -math.cos(a),
                      ("gear", "z"): math.sin(a) * math.sin(d2)})
        return c

    def friction_arms(self):
        """Signed friction moment arms of both gears against pinion angle, m.

        The friction force mu F acts perpendicular to the line of action at each contact;
        its moment arm is the contact's distance from the base-circle tangency point (s_1
        on the pinion, s_2 on the gear) and its sense reverses at the pitch point.  With
        the load shared in proportion to the pair stiffnesses,
        A_i = sum_n (k_n / k) s_i,n sgn(s_1,n - s_P) (Vaishya & Singh 2001; seed 003 M_1, M_2).
        """
        res = self.table
        model = self.stiffness
        ref = model.ref
        theta_v = res.pinion_angle * (math.cos(self.pair.pitch_cone_angles[0]) if model.is_bevel else 1.0)
        phase = float(np.mean(model.layout.phase))
        s1 = model.s_start + ref.pinion.base_radius * theta_v[:, None] \
            - res.pair_index * ref.transverse_base_pitch + phase
        s2 = ref.line_of_action_length - s1
        sign = np.sign(s1 - ref.pitch_point)
        k = res.pair_stiffness
        tot = np.where(k.sum(axis=1) > 0, k.sum(axis=1), 1.0)
        scale = self.base_radii[0] / ref.pinion.base_radius  # bevel: reference -> mean section
        a1 = (k * s1 * sign).sum(axis=1) / tot * scale
        a2 = (k * s2 * sign).sum(axis=1) / tot * scale
        return a1, a2
