"""GearMesh FMU: one gear pair with both gear bodies and the fault-aware mesh (a body pair).

The mesh is never cut between FMUs (docs/architecture.md, "Coupling"): this FMU owns the rotations of pinion
and gear, the translations of its DOF variant and the mesh force, and integrates them
inside do_step with RK4 sub-steps of at most 1.65 us (gearcore.dynamics.coupled.StageModel).
The shafts and bearings around it provide torques / forces and, optionally, their
stiffness and damping for linear-implicit coupling.
"""

import math

from gearcore.fmi.framework.ports import (coupling_warnings, measured_port_vars, read_ports, rotational_port_vars,
                                          sensor_variable)
from gearcore.fmi.framework.slave import GearcoreSlave, require_packages
from gearcore.fmi.framework.variables import INPUT, OUTPUT, PARAMETER, Var, field_kwargs, field_var, shared

try:  # a package missing from the host's Python is reported at initialisation, by name
    import numpy as np

    from gearcore.dynamics.coupled import StageModel
    from gearcore.stiffness import MeshStiffnessModel, TabulatedStiffness
    from gearcore.stiffness.fem import FemOptions
    _MISSING = None
except ImportError as _exc:
    _MISSING = _exc

from gearcore.dynamics.components import GearStage  # pure declarations
from gearcore.fmi.interface import FAULT_SLOTS, centre_start, rotation_start  # the system's FMU face, bundled
from gearcore.stiffness.material import Material
from gearcore.stiffness.faults import FAULT_TYPES, fault_fields
from gearcore.stiffness.model_fields import (ALIASES, FEM_FIELDS, FOUNDATION, METHOD, PAIR_FIELDS,
                                             SLICES, STIFFNESS_SOURCE, TABLE_FIELDS, build_pair,
                                             fault_kind_field)

#: The finite-element options an FMU carries (the mesh sizes beyond the flank's are defaults).
_FEM_FMU_FIELDS = tuple(f for f in FEM_FIELDS if f.fmu)

_AXES = ("x", "y", "z")
_DEG = math.pi / 180


def fault_kinds():
    """The values of ``fault[i].kind``: "none" (an empty slot) and every registered fault kind."""
    return ("none", *FAULT_TYPES)


def _fault_vars(i):
    """The variables of fault slot i, derived from the fault kinds' declarations
    (gearcore.stiffness.faults FIELDS; docs/architecture.md, "One declaration per parameter")."""
    f = f"fault[{i}]"
    kind = field_var(fault_kind_field(), prefix=f"{f}.", description=f"fault {i}: its kind")
    return (kind, *[field_var(fld, prefix=f"{f}.", description=fld.description
                              + (f" (FMI {fld.none_as:g}: none)" if fld.none_as is not None else "")
                              + f" [{', '.join(kinds)}]")
                    for fld, kinds in fault_fields().values()])


def _gear_vars(g, teeth, mass, inertia, bore, w, tau):
    return (
        # the per-gear pair fields (gearcore.stiffness.model_fields) with this gear's start values
        *[field_var(f, {"teeth": teeth, "bore_radius": bore}.get(f.name), prefix=f"{g}.",
                    description=f"{f.description} of the {g}") for f in PAIR_FIELDS if f.per_gear],
        *[field_var(f, {"mass": mass, "inertia": inertia}.get(f.fmu.split(".")[1])) for f in GearStage.FIELDS
          if f.fmu.startswith(g + ".")],
        Var(rotation_start(g)[0], PARAMETER, "Real", 0.0, "rad", f"initial rotation of the {g} (0 = pair 0 at start of contact)"),
        Var(rotation_start(g)[1], PARAMETER, "Real", w, "rad/s", f"initial speed of the {g}"),
        *[Var(centre_start(g, a), PARAMETER, "Real", 0.0, "m", f"initial {a} displacement of the {g} centre") for a in _AXES],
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
    stiffness.MeshStiffnessModel with slicing, every kind of stiffness.faults.FAULT_TYPES,
    TabulatedStiffness); dynamics gearcore.dynamics.GearStage with the DOF
    variants torsional (seed 003), lateral (seed 004), helical6 (seed 000), bevel8
    (seed 001); mesh force k(theta) f(lambda) + c lambda_dot along the line of action.
    """

    description = "Gear pair (spur, helical, straight bevel) with both gear bodies and fault-aware time-varying mesh stiffness (gearcore GearStage)"
    VARIABLES = shared("GearMesh", (
        # pair, material and slicing from their declarations (docs/architecture.md, "One
        # declaration per parameter"); defaults: seed 004's second stage
        *[field_var(f) for f in PAIR_FIELDS if not f.per_gear],
        sensor_variable(),
        *[field_var(f) for f in Material.FIELDS],
        field_var(SLICES),
        # mesh and dynamics parameters from GearStage.FIELDS (mesh damping ratio 0.05 to start)
        *[field_var(f, {"mesh_damping_ratio": 0.05}.get(f.name)) for f in GearStage.FIELDS if "." not in f.fmu],
        *[v for i in range(FAULT_SLOTS) for v in _fault_vars(i)],
        field_var(STIFFNESS_SOURCE),
        *[field_var(f) for f in TABLE_FIELDS],
        *[field_var(f) for f in (METHOD, FOUNDATION, *_FEM_FMU_FIELDS)],
        # defaults: seed 004 stage 2 at its operating point (pinion 11.38 N.m, 87.95 rad/s)
        *_gear_vars("pinion", 36, 0.294, 1.21e-4, 10e-3, 87.947, 11.379),
        *_gear_vars("gear", 90, 1.79, 3.89e-3, 15e-3, 35.179, -28.448),
        Var("dte", OUTPUT, "Real", 0.0, "m", "dynamic transmission error lambda along the line of action (through the sensor filter)"),
        Var("dte_velocity", OUTPUT, "Real", 0.0, "m/s", "time derivative of the DTE (through the sensor filter)"),
        Var("dte_acceleration", OUTPUT, "Real", 0.0, "m/s2", "second time derivative of the DTE (through the sensor filter)"),
        Var("force", OUTPUT, "Real", 0.0, "N", "mesh force k f(lambda) + c lambda_dot (through the sensor filter)"),
        Var("stiffness", OUTPUT, "Real", 0.0, "N/m", "mesh stiffness k(theta_pinion) (through the sensor filter)"),
    ))

    # --- parameters -> gearcore ----------------------------------------------------------
    def _pair(self):
        v = self.values
        table = {f.name: (v[f"pinion.{f.fmu}"], v[f"gear.{f.fmu}"]) if f.per_gear else f.from_fmu(v[f.fmu])
                 for f in PAIR_FIELDS}
        for f in PAIR_FIELDS:
            f.check(table[f.name])
        return build_pair(table)

    def _faults(self):
        """The faults of the used slots (in slot order) and their slot numbers, and the table."""
        v = self.values
        faults, slots = [], []
        for i in range(FAULT_SLOTS):
            f = f"fault[{i}]"
            kind = fault_kind_field().from_fmu(v[f"{f}.kind"])  # an item number, checked at initialisation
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
        cls = FAULT_TYPES[kind]
        return cls(**{fld.name: fld.from_fmu(self.values[f"{f}.{fld.name}"]) for fld in cls.FIELDS})

    def _table(self, faults, slots):
        v = self.values
        path = v["table.file"]
        # a String a host may not apply (OMSimulator drops every String start value): the
        # Integer table.source says whether the table is meant; a mismatch is refused by name
        source = STIFFNESS_SOURCE.from_fmu(v[STIFFNESS_SOURCE.fmu])
        if source == "table" and not path:
            raise ValueError(f"table.file = '': {STIFFNESS_SOURCE.fmu} = {v[STIFFNESS_SOURCE.fmu]} (table) needs the "
                             "CSV file's name; the host did not set it (a host that drops String "
                             "parameters: set it through the host's own String setter)")
        if source == "computed" and path:
            raise ValueError(f"table.file = {path!r}: given but {STIFFNESS_SOURCE.fmu} = {v[STIFFNESS_SOURCE.fmu]} "
                             "(computed); set it to 2 (table) to use the table")
        if path:
            import os
            from urllib.parse import unquote, urlparse

            if path.startswith("file:"):
                path = unquote(urlparse(path).path)
            if not os.path.isabs(path) and self.resources:
                path = os.path.join(self.resources, path)
            try:
                faults.append(TabulatedStiffness.from_csv(path, **{f.name: f.from_fmu(v[f.fmu])
                                                                      for f in TABLE_FIELDS if f.name != "path"}))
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
            fem = None
            method = METHOD.from_fmu(v[METHOD.fmu])
            foundation = FOUNDATION.from_fmu(v[FOUNDATION.fmu])
            for fld, value in ((METHOD, method), (FOUNDATION, foundation)):
                fld.check(value, fld.fmu)
            if method == "fem":
                fem = FemOptions(**field_kwargs(v, _FEM_FMU_FIELDS))
            model = MeshStiffnessModel(pair, Material(**field_kwargs(v, Material.FIELDS)), faults,
                                       SLICES.from_fmu(v["slices"]), fem=fem, foundation=foundation)
            stage = GearStage(model, **field_kwargs(v, GearStage.FIELDS))
        except ValueError as exc:
            raise ValueError(self._fmi_name(str(exc), getattr(self, "_slots", []))) from None
        self.stage = stage
        self.model = StageModel(stage)
        q = np.zeros(self.model.n)
        w = np.zeros(self.model.n)
        for k, d in enumerate(self.model.dofs):
            _, gear, what = d.name.split(".")
            if what == "phi":
                phi, speed = rotation_start(gear)
                q[k], w[k] = v[phi], v[speed]
            else:
                q[k] = v[centre_start(gear, what)]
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
        self._warned = False
        read_ports(v, self._ports, *self.model.ports)
        self.model.couple_ports()
        self.model.set_sensor(v["sensor_cutoff"])

    @staticmethod
    def _fmi_name(text, slots=()):
        # library names -> FMU variable names (the value is SI in both)
        mapping = {**ALIASES, **{f.name: f.fmu for f in GearStage.FIELDS}}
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
        read_ports(self.values, self._ports, *self.model.ports)
        self.model.advance_ports(h)

    def update_outputs(self):
        v = self.values
        m = self.model
        n = m.n
        y, a = m.y.tolist(), m.acceleration.tolist()  # y: positions, then velocities
        sens = m.sensor
        sy, sa = sens.y[0].tolist(), sens.acc[0].tolist()
        for i, (nq, nv, na, nt, nwm, nam) in enumerate(self._out_names):
            if nt is not None:  # a rotation: raw values couple, measured ones are for sampling
                v[nq], v[nv], v[na], v[nt] = y[i], y[n + i], a[i], m.coupling_force(i)
                v[nwm], v[nam] = sy[n + i], sa[i]
            else:
                v[nq], v[nv], v[na] = sy[i], sy[n + i], sa[i]
        v["pinion.t"] = v["gear.t"] = m.time
        lam, force, stiff, lam_d, lam_dd = sens.mesh[0, 0].tolist()
        v["dte"], v["force"], v["stiffness"] = lam, force, stiff
        v["dte_velocity"], v["dte_acceleration"] = lam_d, lam_dd

    # --- the fast step (gearcore.fmi.framework.slave.GearcoreSlave._arm_fast): update_outputs, declared --------
    def fast_model(self):
        return self.model

    def fast_ports(self):
        return self._ports

    def fast_outputs(self):
        from gearcore.dynamics import kernel as K

        n = self.model.n
        rows = []
        for i, (nq, nv, na, nt, nwm, nam) in enumerate(self._out_names):
            if nt is not None:
                rows += [(nq, K.OUT_Q, i), (nv, K.OUT_V, i), (na, K.OUT_ACC, i), (nt, K.OUT_COUPLING, i),
                         (nwm, K.OUT_SENSOR_Y, n + i), (nam, K.OUT_SENSOR_ACC, i)]
            else:
                rows += [(nq, K.OUT_SENSOR_Y, i), (nv, K.OUT_SENSOR_Y, n + i), (na, K.OUT_SENSOR_ACC, i)]
        rows += [("pinion.t", K.OUT_TIME, 0), ("gear.t", K.OUT_TIME, 0)]
        rows += [(name, K.OUT_SENSOR_MESH, j) for j, name in
                 enumerate(("dte", "force", "stiffness", "dte_velocity", "dte_acceleration"))]
        return rows

    def internal_state(self):
        return self.model.snapshot()

    def restore_internal_state(self, state):
        self.model.restore(state)
