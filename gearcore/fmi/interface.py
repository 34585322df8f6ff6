"""The FMU face of a system: what every master needs to run a gearcore system from its FMUs.

Which FMU kind each component is (:data:`KIND_OF`), the GearMesh FMU's fault slots, each
component's FMU start values at the operating point (:func:`component_parameters`; the
start-state names, :func:`rotation_start` and :func:`centre_start`; with
the sensor cutoff the body FMUs get for sampling, :func:`sensor_start`), the connected
inputs' values at t = 0 (:func:`initial_inputs`) and the wiring (:func:`fmu_connections`).
Our FMPy master (``gearcore.fmi.master``), the SSP and OSP exports, the plain loop of
``system_models/cosim_fmpy.py`` and the GearMesh FMU itself read them here, written once.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from ..base.choices import COUPLINGS
from ..base.errors import ParameterError, require
from ..dynamics.components import Bearing, GearStage, Load, Motor, Shaft
from ..stiffness.model_fields import (FEM_FIELDS, FOUNDATION, METHOD, PAIR_FIELDS, STIFFNESS_SOURCE,
                                     TABLE_FIELDS, fault_kind_field, pair_values)

if TYPE_CHECKING:  # the types only: the GearMesh FMU imports this module without the engines
    from ..dynamics.reference import ReferenceModel
    from ..dynamics.system import System

#: The FMU kind of each component class.
KIND_OF = {Motor: "Motor", Load: "Load", Shaft: "Shaft", Bearing: "Bearing", GearStage: "GearMesh"}
#: The body FMUs: they integrate, and their measured outputs pass the sensor model.
BODY_KINDS = ("Motor", "GearMesh", "Load")
_AXES = ("x", "y", "z")

#: Fault slots of the GearMesh FMU: fault[0] ... fault[FAULT_SLOTS - 1], each of any kind.
FAULT_SLOTS = 8


def rotation_start(prefix: str) -> tuple:
    """The FMU parameters of a body's start rotation and speed at its port ``prefix``
    (``flange`` of a Motor or Load, ``pinion`` or ``gear`` of a GearMesh).

    >>> rotation_start("pinion")
    ('pinion.phi_start', 'pinion.w_start')
    """
    return f"{prefix}.phi_start", f"{prefix}.w_start"


def centre_start(gear: str, axis: str) -> str:
    """The FMU parameter of a GearMesh gear centre's start displacement along ``axis``.

    >>> centre_start("gear", "y")
    'gear_center.y_start'
    """
    return f"{gear}_center.{axis}_start"


def sensor_start(kind: str, sample_rate: float) -> dict:
    """The sensor cutoff a body FMU gets when its outputs are sampled at ``sample_rate``:
    the reference engine's anti-aliasing rule (``SENSOR_CUTOFF_RATIO`` x the rate,
    docs/architecture.md, "Sensor model"); nothing for the compliances."""
    if kind not in BODY_KINDS:
        return {}
    from ..dynamics.kernel import SENSOR_CUTOFF_RATIO

    return {"sensor_cutoff": SENSOR_CUTOFF_RATIO * sample_rate}


def fmu_values(obj, fields=None) -> dict:
    """FMU parameter values (SI) of a component or law, through its declaration (FIELDS)."""
    return {f.fmu: f.to_fmu(getattr(obj, f.name)) for f in (fields or obj.FIELDS) if f.fmu}


def stage_parameters(stage: GearStage) -> dict:
    """FMU parameters (SI) of a GearMesh FMU for a gearcore GearStage: the whole stiffness
    model (per-gear tooth proportions, up to FAULT_SLOTS faults of any kind on either gear,
    off-centre spalls, and a tabulated stiffness by its file)."""
    model = stage.stiffness
    p = {**fmu_values(model.material), "slices": int(model.layout.count), **fmu_values(stage)}
    table = pair_values(model.pair)
    for f in PAIR_FIELDS:
        value = table[f.name]
        if f.per_gear:
            p.update({f"{g}.{f.fmu}": f.to_fmu(x) for g, x in zip(("pinion", "gear"), value)})
        else:
            p[f.fmu] = f.to_fmu(value)
    require(len(model.faults) <= FAULT_SLOTS, "faults", len(model.faults),
            f"a GearMesh FMU carries at most {FAULT_SLOTS} tooth faults")
    for i in range(FAULT_SLOTS):
        p[f"fault[{i}].kind"] = fault_kind_field().to_fmu("none")
    for i, f in enumerate(model.faults):
        p[f"fault[{i}].kind"] = fault_kind_field().to_fmu(f.kind)
        p.update({f"fault[{i}].{fld.name}": fld.to_fmu(getattr(f, fld.name)) for fld in f.FIELDS})
    p[METHOD.fmu] = METHOD.to_fmu("pe" if model.fem is None else "fem")
    p[FOUNDATION.fmu] = FOUNDATION.to_fmu(model.foundation)
    if model.fem is not None:
        p.update(fmu_values(model.fem, tuple(f for f in FEM_FIELDS if f.fmu)))
    table = model.table
    p["table.file"] = ""
    p[STIFFNESS_SOURCE.fmu] = STIFFNESS_SOURCE.to_fmu("computed" if table is None else "table")
    if table is not None:
        if table.path is None:
            raise ParameterError("table", table.source, "a GearMesh FMU reads a tabulated stiffness from "
                                 "its CSV file: build the table from a file")
        p.update(fmu_values(table, TABLE_FIELDS))
    return p


def component_parameters(reference: ReferenceModel, name: str, comp) -> dict:
    """FMU parameters (SI) of component ``name``, with the start state of the operating point.

    Start values are the reference engine's: operating speeds, static deflection, and the
    speed controller's feed-forward torque, so every engine starts from the same state.
    """
    op = reference.operating_point
    if isinstance(comp, (Motor, Load)):
        p = fmu_values(comp.law)
        p["torque"] = op.feed_forward.get(name, comp.law.torque)
        phi, w = rotation_start(port_prefix(comp, "flange"))
        p.update({**fmu_values(comp), phi: op.deflection_of(f"{name}.phi"), w: op.speed_of(f"{name}.phi")})
        return p
    if isinstance(comp, (Shaft, Bearing)):
        return fmu_values(comp)
    p = stage_parameters(comp)
    for gear in ("pinion", "gear"):
        phi, w = rotation_start(gear)
        p[phi] = op.deflection_of(f"{name}.{gear}.phi")
        p[w] = op.speed_of(f"{name}.{gear}.phi")
        for a in comp.translations:
            p[centre_start(gear, a)] = op.deflection_of(f"{name}.{gear}.{a}")
    return p


def port_prefix(body, port: str) -> str:
    """FMU variable prefix of a body port (Motor/Load: flange; GearMesh: the port's name)."""
    return "flange" if isinstance(body, (Motor, Load)) else port


def fmu_connections(system: System, coupling: str = "compliance") -> list:
    """Every variable connection of the system's FMUs: (from, variable, to, variable, role).

    ``coupling = "compliance"`` (docs/architecture.md, "Coupling"): each compliance gives
    the bodies it joins its stiffness and damping (role ``partials``), the bodies on either
    side of a shaft give each other their motion and its time (role ``far``), and the bodies
    give the compliances their motion (role ``motion``; the compliances' torque and force
    outputs are then for monitoring).  Every body computes its compliance forces itself:
    stable and accurate in any master (Jacobi, Gauss-Seidel) at the sampling step.
    ``coupling = "explicit"`` wires the plain physical ports instead (motion to the
    compliances, their torque or force back; role ``force``), a zero-order-hold coupling that
    is stable only for soft elements at small steps.
    """
    require(coupling in COUPLINGS, "coupling", coupling, f"must be one of {', '.join(COUPLINGS)}")
    links = system.port_links()
    out = []
    for cname, comp in system.components.items():
        if not isinstance(comp, (Shaft, Bearing)):
            continue
        ends = []
        for port in comp.ports:
            bname, bport = links[(cname, port)]
            body = system.components[bname]
            b = port_prefix(body, bport)
            ends.append((bname, b))
            if isinstance(comp, Shaft):
                out += [(bname, f"{b}.{v}", cname, f"{port}.{v}", "motion") for v in ("phi", "w")]
                if coupling == "explicit":
                    out.append((cname, f"{port}.tau", bname, f"{b}.tau", "force"))
                else:
                    out += [(cname, f"{port}.{v}", bname, f"{b}.{v}", "partials") for v in ("c", "d")]
            else:
                out += [(bname, f"{b}.{a}", cname, f"body.{a}", "motion") for a in _AXES]
                out += [(bname, f"{b}.v{a}", cname, f"body.v{a}", "motion") for a in _AXES]
                if coupling == "explicit":
                    out += [(cname, f"body.f_{a}", bname, f"{b}.f_{a}", "force") for a in _AXES]
                else:
                    out += [(cname, f"body.{v}", bname, f"{b}.{v}", "partials") for v in ("c", "d")]
        if isinstance(comp, Shaft) and coupling == "compliance":
            (na, pa), (nb, pb) = ends
            for v, far in (("phi", "phi_far"), ("w", "w_far"), ("a", "a_far"), ("t", "t_far")):
                out.append((na, f"{pa}.{v}", nb, f"{pb}.{far}", "far"))
                out.append((nb, f"{pb}.{v}", na, f"{pa}.{far}", "far"))
    return out


def initial_inputs(reference: ReferenceModel, coupling: str = "compliance") -> dict:
    """Every connected input's value at t = 0 (component -> {variable: value}), from the
    reference engine's operating point, without instantiating any FMU.

    A master that transfers values only after the first step (libcosim, ecos) then starts
    every body at the operating point, with its couplings already in place.
    """
    sysm = reference.system
    op = reference.operating_point
    q, v = op.deflection, op.speed
    acc = reference.initial_acceleration()
    out = {}

    def motion(body: str, var: str) -> float:
        comp = sysm.components[body]
        prefix, _, what = var.rpartition(".")
        if isinstance(comp, (Motor, Load)):
            d = reference.index[f"{body}.phi"]
        elif what in ("phi", "w", "a", "t"):
            d = reference.index[f"{body}.{prefix}.phi"]
        else:
            key = f"{body}.{prefix.replace('_center', '')}.{what[-1]}"
            if key not in reference.index:
                return 0.0  # a direction the stage's DOF variant does not move
            d = reference.index[key]
            what = what[:-1] if len(what) > 1 else "x"
        return {"phi": q[d], "x": q[d], "w": v[d], "v": v[d], "a": acc[d], "t": 0.0}[what]

    for src, sv, dst, dv, role in fmu_connections(sysm, coupling):
        comp = sysm.components[src]
        if role in ("motion", "far"):
            value = motion(src, sv)
        elif role == "partials":
            value = comp.stiffness if sv.endswith(".c") else comp.damping
        else:  # explicit force: the compliance's force at the operating point
            bname, bvar = dst, dv
            if isinstance(comp, Shaft):
                e, a, b = reference.shafts[src]
                tau = comp.stiffness * (q[a] - q[b]) + comp.damping * (v[a] - v[b])
                value = -tau if sv.startswith("flange_a") else tau
            else:
                value = -comp.stiffness * motion(bname, bvar.replace(".f_", "."))
        out.setdefault(dst, {})[dv] = float(value)
    return out
