"""GearMesh FMU: one gear pair with both gear bodies and the fault-aware mesh (a body pair).

The mesh is never cut between FMUs (docs/architecture.md, "Coupling"): this FMU owns the rotations of pinion
and gear, the translations of its DOF variant and the mesh force, and integrates them
inside do_step with RK4 sub-steps of at most 1.65 us (gearcore.dynamics.coupled.StageModel).
The shafts and bearings around it provide torques / forces and, optionally, their
stiffness and damping for linear-implicit coupling.
"""

import math

from fmu_base import (INPUT, OUTPUT, PARAMETER, GearcoreSlave, Var, coupling_warnings,
                      measured_port_vars, read_ports, require_packages, rotational_port_vars,
                      sensor_variable, shared)

try:  # a package missing from the host's Python is reported at initialisation, by name
    import numpy as np

    from gearcore.dynamics.components import GearStage
    from gearcore.dynamics.coupled import StageModel
    from gearcore.geometry import BevelPair, CylindricalPair
    from gearcore.material import Material
    from gearcore.stiffness import (Chipping, MeshStiffnessModel, RootCrack, Spall, TabulatedStiffness,
                                    ToothBreakage)
    _MISSING = None
except ImportError as _exc:
    _MISSING = _exc

_AXES = ("x", "y", "z")
_DEG = math.pi / 180


#: Fault slots of the GearMesh FMU: fault[0] ... fault[FAULT_SLOTS - 1], each of any kind.
FAULT_SLOTS = 8
FAULT_KINDS = ("none", "crack", "spall", "breakage", "chipping")


def _fault_vars(i):
    f = f"fault[{i}]"
    return (
        Var(f"{f}.kind", PARAMETER, "String", "none", "1", f"fault {i}: {' | '.join(FAULT_KINDS)}"),
        Var(f"{f}.gear", PARAMETER, "String", "pinion", "1", "gear carrying the fault: pinion | gear"),
        Var(f"{f}.tooth", PARAMETER, "Integer", 0, "1", "faulty tooth index (0 enters the mesh first)", 0),
        Var(f"{f}.depth", PARAMETER, "Real", 1e-3, "m", "crack depth q (crack)", 0.0),
        Var(f"{f}.angle", PARAMETER, "Real", 90 * _DEG, "rad", "crack angle to the tooth centre line (crack)", 5 * _DEG, 90 * _DEG),
        Var(f"{f}.depth_profile", PARAMETER, "String", "uniform", "1", "crack depth across the face: uniform | linear | parabolic"),
        Var(f"{f}.face_start", PARAMETER, "Real", 0.0, "m", "start of the faulty part of the face width (crack, breakage, chipping)", 0.0),
        Var(f"{f}.face_end", PARAMETER, "Real", 0.0, "m", "end of the faulty part of the face width (0: the far end)", 0.0),
        Var(f"{f}.profile_extent", PARAMETER, "Real", 2e-3, "m", "spall extent along the involute profile (spall)", 0.0),
        Var(f"{f}.face_extent", PARAMETER, "Real", 5e-3, "m", "spall extent along the face width (spall)", 0.0),
        Var(f"{f}.profile_center", PARAMETER, "Real", 0.0, "m", "spall centre as involute arc length from the pitch point, + toward the tip (spall)"),
        Var(f"{f}.face_center", PARAMETER, "Real", -1.0, "m", "spall centre along the face width (spall; -1: the middle of the face)", -1.0),
        Var(f"{f}.height", PARAMETER, "Real", 1e-3, "m", "chip depth below the tip circle (chipping)", 0.0),
    )


def _gear_vars(g, mass, inertia, bore, w, tau):
    return (
        Var(f"{g}.teeth", PARAMETER, "Integer", {"pinion": 36, "gear": 90}[g], "1", f"number of teeth of the {g}", 5),
        Var(f"{g}.profile_shift", PARAMETER, "Real", 0.0, "1", f"profile shift coefficient x of the {g}", -1.5, 1.5),
        Var(f"{g}.addendum_coefficient", PARAMETER, "Real", 1.0, "1", f"addendum coefficient h_a* of the {g}", 0.0, 2.0),
        Var(f"{g}.dedendum_coefficient", PARAMETER, "Real", 1.25, "1", f"dedendum coefficient h_f* of the {g} (rack addendum)", 0.0, 2.5),
        Var(f"{g}.rack_tip_radius_coefficient", PARAMETER, "Real", 0.38, "1", f"basic-rack tip radius / module of the {g} (root fillet)", 0.0, 0.6),
        Var(f"{g}.bore_radius", PARAMETER, "Real", bore, "m", f"hub bore radius of the {g} (fillet-foundation term, Sainsot 2004)", 0.0),
        Var(f"{g}.mass", PARAMETER, "Real", mass, "kg", f"mass of the {g} (translational DOFs)", 0.0),
        Var(f"{g}.inertia", PARAMETER, "Real", inertia, "kg.m2", f"polar moment of inertia of the {g}", 0.0),
        Var(f"{g}.phi_start", PARAMETER, "Real", 0.0, "rad", f"initial rotation of the {g} (0 = pair 0 at start of contact)"),
        Var(f"{g}.w_start", PARAMETER, "Real", w, "rad/s", f"initial speed of the {g}"),
        *[Var(f"{g}_center.{a}_start", PARAMETER, "Real", 0.0, "m", f"initial {a} displacement of the {g} centre") for a in _AXES],
        *rotational_port_vars(g, g),
        *measured_port_vars(g, g),
        *[Var(f"{g}_center.f_{a}", INPUT, "Real", 0.0, "N", f"explicit bearing force on the {g} centre along {a}; used only when {g}_center.c = {g}_center.d = 0") for a in _AXES],
        Var(f"{g}_center.c", INPUT, "Real", 0.0, "N/m", f"bearing stiffness at the {g} centre (> 0: the bearing force is computed inside the step, exact at any step)", 0.0),
        Var(f"{g}_center.d", INPUT, "Real", 0.0, "N.s/m", f"bearing damping at the {g} centre", 0.0),
        *[Var(f"{g}_center.{a}", OUTPUT, "Real", 0.0, "m", f"displacement of the {g} centre along {a} (0 if not modelled; through the sensor filter)") for a in _AXES],
        *[Var(f"{g}_center.v{a}", OUTPUT, "Real", 0.0, "m/s", f"velocity of the {g} centre along {a} (through the sensor filter)") for a in _AXES],
        *[Var(f"{g}_center.a{a}", OUTPUT, "Real", 0.0, "m/s2", f"acceleration of the {g} centre along {a} (through the sensor filter)") for a in _AXES],
    )


class GearcoreGearMesh(GearcoreSlave):
    """Gear pair with both bodies and the fault-aware potential-energy mesh stiffness.

    Geometry, material and fault as in gearcore (geometry.CylindricalPair / BevelPair,
    stiffness.MeshStiffnessModel with slicing, faults RootCrack, Spall, ToothBreakage,
    Chipping, TabulatedStiffness); dynamics gearcore.dynamics.GearStage with the DOF
    variants torsional (seed 003), lateral (seed 004), helical6 (seed 000), bevel8
    (seed 001); mesh force k(theta) f(lambda) + c lambda_dot along the line of action.
    """

    description = "Gear pair (spur, helical, straight bevel) with both gear bodies and fault-aware time-varying mesh stiffness (gearcore GearStage)"
    VARIABLES = shared("GearMesh", (
        Var("kind", PARAMETER, "String", "spur", "1", "pair kind: spur | helical | bevel"),
        sensor_variable(),
        Var("module", PARAMETER, "Real", 1.5e-3, "m", "normal module (bevel: outer transverse module)", 0.0),
        Var("pressure_angle", PARAMETER, "Real", 20 * _DEG, "rad", "normal pressure angle", 5 * _DEG, 35 * _DEG),
        Var("helix_angle", PARAMETER, "Real", 0.0, "rad", "helix angle at the reference cylinder (helical)", -45 * _DEG, 45 * _DEG),
        Var("face_width", PARAMETER, "Real", 15e-3, "m", "face width", 0.0),
        Var("center_distance", PARAMETER, "Real", 0.0, "m", "operating centre distance (0: zero-backlash distance; cylindrical pairs)", 0.0),
        Var("shaft_angle", PARAMETER, "Real", 90 * _DEG, "rad", "shaft angle (bevel)", 10 * _DEG, 170 * _DEG),
        Var("youngs_modulus", PARAMETER, "Real", 206.8e9, "Pa", "Young's modulus of both gears", 0.0),
        Var("poisson_ratio", PARAMETER, "Real", 0.3, "1", "Poisson's ratio of both gears", 0.0, 0.5),
        Var("slices", PARAMETER, "Integer", 0, "1", "face-width slices (0: 100 for helical and bevel, 1 for spur unless a fault covers part of the face)", 0, 2000),
        Var("points_per_mesh", PARAMETER, "Integer", 64, "1", "stiffness table samples per mesh period", 8, 4096),
        Var("dof", PARAMETER, "String", "torsional", "1", "DOF variant: torsional | lateral | helical6 | bevel8 (the translating ones need bearing inputs)"),
        Var("mesh_damping", PARAMETER, "Real", 0.0, "N.s/m", "constant mesh damping c_m", 0.0),
        Var("mesh_damping_ratio", PARAMETER, "Real", 0.05, "1", "mesh damping ratio zeta (c_m = 2 zeta sqrt(k_mean m_e)); used when > 0", 0.0),
        Var("mesh_damping_factor", PARAMETER, "Real", 0.0, "s", "stiffness-proportional mesh damping c_m = beta k(t); used when > 0", 0.0),
        Var("backlash", PARAMETER, "Real", 0.0, "m", "total backlash 2b along the line of action", 0.0),
        Var("te_amplitude", PARAMETER, "Real", 0.0, "m", "static transmission error amplitude", 0.0),
        Var("te_harmonic", PARAMETER, "Integer", 1, "1", "mesh harmonic of the static transmission error", 1),
        Var("te_phase", PARAMETER, "Real", 0.0, "rad", "phase of the static transmission error"),
        Var("friction", PARAMETER, "Real", 0.0, "1", "tooth friction coefficient mu (seed 003 friction torques)", 0.0, 0.5),
        *[v for i in range(FAULT_SLOTS) for v in _fault_vars(i)],
        Var("table.file", PARAMETER, "String", "", "1", "tabulated (FEM) mesh stiffness replacing the computed curve: a CSV of pinion angle and stiffness, a file name in the FMU's resources/ or an absolute path ('' none)"),
        Var("table.span", PARAMETER, "String", "auto", "1", "what the table covers: auto | mesh | revolution"),
        Var("table.gwma_sigma", PARAMETER, "Real", 0.0, "rad", "GWMA smoothing of the table, pinion angle", 0.0),
        # defaults: seed 004 stage 2 at its operating point (pinion 11.38 N.m, 87.95 rad/s)
        *_gear_vars("pinion", 0.294, 1.21e-4, 10e-3, 87.947, 11.379),
        *_gear_vars("gear", 1.79, 3.89e-3, 15e-3, 35.179, -28.448),
        Var("dte", OUTPUT, "Real", 0.0, "m", "dynamic transmission error lambda along the line of action (through the sensor filter)"),
        Var("dte_velocity", OUTPUT, "Real", 0.0, "m/s", "time derivative of the DTE (through the sensor filter)"),
        Var("dte_acceleration", OUTPUT, "Real", 0.0, "m/s2", "second time derivative of the DTE (through the sensor filter)"),
        Var("force", OUTPUT, "Real", 0.0, "N", "mesh force k f(lambda) + c lambda_dot (through the sensor filter)"),
        Var("stiffness", OUTPUT, "Real", 0.0, "N/m", "mesh stiffness k(theta_pinion) (through the sensor filter)"),
    ))

    # --- parameters -> gearcore ----------------------------------------------------------
    def _pair(self):
        v = self.values
        two = lambda key: (v[f"pinion.{key}"], v[f"gear.{key}"])
        kind = v["kind"]
        self.require(kind in ("spur", "helical", "bevel"), "kind", kind, "must be spur, helical or bevel")
        if kind == "bevel":
            return BevelPair((v["pinion.teeth"], v["gear.teeth"]), v["module"], v["face_width"],
                             v["pressure_angle"], v["shaft_angle"], two("profile_shift"),
                             two("addendum_coefficient"), two("dedendum_coefficient"),
                             two("rack_tip_radius_coefficient"), two("bore_radius"))
        self.require((kind == "spur") == (v["helix_angle"] == 0.0), "helix_angle", v["helix_angle"],
                     "must be 0 for kind = spur and non-zero for kind = helical")
        return CylindricalPair.from_teeth(
            (v["pinion.teeth"], v["gear.teeth"]), v["module"], v["face_width"], v["pressure_angle"],
            v["helix_angle"], two("profile_shift"), two("addendum_coefficient"), two("dedendum_coefficient"),
            two("rack_tip_radius_coefficient"), two("bore_radius"),
            v["center_distance"] if v["center_distance"] > 0 else None)

    def _faults(self):
        """The faults of the used slots (in slot order) and their slot numbers, and the table."""
        v = self.values
        faults, slots = [], []
        for i in range(FAULT_SLOTS):
            f = f"fault[{i}]"
            kind = v[f"{f}.kind"]
            self.require(kind in FAULT_KINDS, f"{f}.kind", kind, f"must be one of {', '.join(FAULT_KINDS)}")
            if kind == "none":
                continue
            try:
                fault = self._fault(f, kind)
            except ValueError as exc:  # the fault's own check names its field
                raise ValueError(f"{f}.{exc}") from None
            faults.append(fault)
            slots.append(i)
        return self._table(faults, slots)

    def _fault(self, f, kind):
        v = self.values
        g, tooth = v[f"{f}.gear"], v[f"{f}.tooth"]
        face = dict(face_start=v[f"{f}.face_start"],
                    face_end=v[f"{f}.face_end"] if v[f"{f}.face_end"] > 0 else None)
        if kind == "crack":
            return RootCrack(g, tooth, v[f"{f}.depth"], v[f"{f}.angle"],
                             depth_profile=v[f"{f}.depth_profile"], **face)
        if kind == "spall":
            fc = v[f"{f}.face_center"]
            return Spall(g, tooth, v[f"{f}.profile_extent"], v[f"{f}.face_extent"],
                         v[f"{f}.profile_center"], None if fc < 0 else fc)
        if kind == "breakage":
            return ToothBreakage(g, tooth, **face)
        return Chipping(g, tooth, v[f"{f}.height"], **face)

    def _table(self, faults, slots):
        v = self.values
        path = v["table.file"]
        if path:
            import os
            from urllib.parse import unquote, urlparse

            if path.startswith("file:"):
                path = unquote(urlparse(path).path)
            if not os.path.isabs(path) and self.resources:
                path = os.path.join(self.resources, path)
            try:
                faults.append(TabulatedStiffness.from_csv(path, v["table.span"], v["table.gwma_sigma"]))
            except ValueError as exc:
                raise ValueError(f"table.{exc}") from None
            slots.append(None)
        self._slots = slots
        return faults

    def build(self):
        require_packages(_MISSING)
        v = self.values
        try:
            pair = self._pair()
            faults = self._faults()
            model = MeshStiffnessModel(pair, Material(v["youngs_modulus"], v["poisson_ratio"]), faults,
                                       v["slices"] if v["slices"] > 0 else None)
            stage = GearStage(model, v["pinion.mass"], v["gear.mass"], v["pinion.inertia"], v["gear.inertia"],
                              dof=v["dof"], mesh_damping=v["mesh_damping"],
                              mesh_damping_ratio=v["mesh_damping_ratio"],
                              mesh_damping_factor=v["mesh_damping_factor"], backlash=v["backlash"],
                              te_amplitude=v["te_amplitude"], te_harmonic=v["te_harmonic"],
                              te_phase=v["te_phase"], friction=v["friction"],
                              points_per_mesh=v["points_per_mesh"])
        except ValueError as exc:
            raise ValueError(self._fmi_name(str(exc), getattr(self, "_slots", []))) from None
        self.stage = stage
        self.model = StageModel(stage)
        q = np.zeros(self.model.n)
        w = np.zeros(self.model.n)
        for k, d in enumerate(self.model.dofs):
            _, gear, what = d.name.split(".")
            if what == "phi":
                q[k], w[k] = v[f"{gear}.phi_start"], v[f"{gear}.w_start"]
            else:
                q[k] = v[f"{gear}_center.{what}_start"]
        self.model.set_state(q, w)
        # name maps resolved once: the hot path only indexes
        self._ports, self._out_names, far = [], [], []
        for d in self.model.dofs:
            _, gear, what = d.name.split(".")
            if what == "phi":
                self._ports.append(tuple(f"{gear}.{x}" for x in ("tau", "c", "d", "phi_far", "w_far", "a_far", "t_far")))
                self._out_names.append((f"{gear}.phi", f"{gear}.w", f"{gear}.a", f"{gear}.tau_coupling",
                                        f"{gear}.w_measured", f"{gear}.a_measured"))
                far.append("shaft end's phi, w, a, t")
            else:
                self._ports.append((f"{gear}_center.f_{what}", f"{gear}_center.c", f"{gear}_center.d"))
                self._out_names.append((f"{gear}_center.{what}", f"{gear}_center.v{what}", f"{gear}_center.a{what}",
                                        None, None, None))
                far.append("")
        self._far = far
        n = self.model.n
        self._f, self._k, self._c = np.zeros(n), np.zeros(n), np.zeros(n)
        self._anchor = np.zeros((n, 4))
        self._warned = False
        read_ports(v, self._ports, self._f, self._k, self._c, self._anchor)
        self.model.couple(self._f, self._k, self._c, self._anchor)
        self.model.set_sensor(v["sensor_cutoff"])

    @staticmethod
    def _fmi_name(text, slots=()):
        # library names -> FMU variable names (the value is SI in both)
        mapping = {"normal_module": "module", "outer_module": "module",
                   "normal_pressure_angle": "pressure_angle", "pinion_mass": "pinion.mass",
                   "gear_mass": "gear.mass", "pinion_inertia": "pinion.inertia",
                   "gear_inertia": "gear.inertia"}
        name, sep, rest = text.partition(" = ")
        if name.startswith("fault["):  # the library counts used faults; the FMU its slots
            k = int(name[6:name.index("]")])
            slot = slots[k] if k < len(slots) and slots[k] is not None else k
            return f"fault[{slot}]" + name[name.index("]") + 1:] + sep + rest
        return mapping.get(name, name) + sep + rest

    # --- stepping -----------------------------------------------------------------------
    def step(self, t, h):
        if not self._warned:
            self._warned = True
            coupling_warnings(self, self._ports, self._far)
        read_ports(self.values, self._ports, self._f, self._k, self._c, self._anchor)
        self.model.advance(h, self._f, self._k, self._c, self._anchor)

    def update_outputs(self):
        v = self.values
        m = self.model
        n = m.n
        q, w, a = m.q.tolist(), m.v.tolist(), m.acceleration.tolist()
        sens = m.sensor
        sq, sw, sa = sens.y[0, :n].tolist(), sens.y[0, n:2 * n].tolist(), sens.acc[0].tolist()
        for i, (nq, nv, na, nt, nwm, nam) in enumerate(self._out_names):
            if nt is not None:  # a rotation: raw values couple, measured ones are for sampling
                v[nq], v[nv], v[na], v[nt] = q[i], w[i], a[i], m.coupling_force(i)
                v[nwm], v[nam] = sw[i], sa[i]
            else:
                v[nq], v[nv], v[na] = sq[i], sw[i], sa[i]
        v["pinion.t"] = v["gear.t"] = m.time
        lam, force, stiff, lam_d, lam_dd = sens.mesh[0, 0].tolist()
        v["dte"], v["force"], v["stiffness"] = lam, force, stiff
        v["dte_velocity"], v["dte_acceleration"] = lam_d, lam_dd

    def internal_state(self):
        return self.model.snapshot()

    def restore_internal_state(self, state):
        self.model.restore(state)
