"""The flat parameters of a mesh stiffness model, declared once (gearcore.base.fields).

Specification and system files (the ``[pair]`` table) and the GearMesh FMU give a gear pair
as one flat table: its kind, tooth counts, module, angles, face width and the per-gear tooth
proportions.  :data:`PAIR_FIELDS` declares that table; :func:`build_pair` makes the
geometry object of it and :func:`pair_values` flattens one back, so the file reader
(``gearcore/stiffness/spec.py``), the FMU (``GearcoreGearMesh``) and the FMU parameter mapping
(``gearcore.fmi.interface.stage_parameters``) share one declaration.  The material is
``gearcore.stiffness.material.Material.FIELDS``; :data:`SLICES` the slicing option.

Pure Python at import (the geometry is imported when a pair is built), like every declaration.
"""

from __future__ import annotations

import math

from ..base.errors import ParameterError
from ..base.fields import Field
from ..geometry import declarations as G
from .faults import FAULT_TYPES

DEG = math.pi / 180.0

PAIR_KINDS = ("spur", "helical", "bevel")

#: The geometry's declarations (gearcore.geometry.declarations), in the pair table's order.
GEOMETRY = (G.TEETH, G.MODULE, G.PRESSURE_ANGLE, G.HELIX_ANGLE, G.FACE_WIDTH, G.CENTER_DISTANCE,
            G.SHAFT_ANGLE, G.PROFILE_SHIFT, G.ADDENDUM, G.DEDENDUM, G.RACK_TIP_RADIUS, G.BORE_RADIUS)

#: The pair table; ``per_gear`` fields are (pinion, gear) tuples.
PAIR_FIELDS = (
    Field("kind", "1", "pair kind", type="String", default="spur", choices=PAIR_KINDS,
          enum="PairKind"),
    *GEOMETRY,
)

#: The per-gear tooth proportions, in the order the geometry constructors take them.
PER_GEAR = tuple(f for f in PAIR_FIELDS if f.per_gear == "either")

#: A file-only alternative to ``pressure_angle`` (seed 000 gives the transverse angle).
TRANSVERSE_PRESSURE_ANGLE = Field(
    "transverse_pressure_angle", "rad", "transverse pressure angle (instead of the normal one)",
    default=None, file_unit="deg", min=5 * DEG, max=40 * DEG, fmu="")

#: Face-width slices of the stiffness model (None: the model's default).
SLICES = Field("slices", "1", "face-width slices (none: 100 for helical and bevel pairs; spur 1, "
               "or 100 when a fault covers only part of the face)", type="Integer", default=None,
               none_as=0, min=1, max=2000)

#: How the stiffness curve is sampled (the ``[stiffness]`` table; ``points_per_mesh`` also a
#: GearStage key, the resolution of its stiffness table).  4096 samples per period bound the
#: table of a GearStage FMU (a revolution of a 90-tooth gear: some 3 MB).
POINTS_PER_MESH = Field("points_per_mesh", "1", "samples per mesh period of the stiffness curve",
                        type="Integer", default=64, min=4, max=4096)
MESH_PERIODS = Field("mesh_periods", "1", "mesh periods the curve covers (none: a revolution of the "
                     "faulty gear)", type="Integer", default=None, min=1, max=200000, fmu="")
SMOOTHING_SIGMA = Field("smoothing_sigma", "rad", "Gaussian-weighted moving average of the curve, "
                        "pinion angle", default=0.0, file_unit="deg", key="gwma_sigma_deg", min=0.0,
                        max=math.pi, max_open=True, fmu="")

#: A tabulated (FEM) stiffness replacing the computed curve (TabulatedStiffness; the file's
#: ``kind = "table"``, the FMU's ``table.*``).
TABLE_FIELDS = (
    Field("path", "1", "tabulated (FEM) mesh stiffness replacing the computed curve: a CSV of pinion "
          "angle and stiffness (files: relative to the file; FMU: a name in its resources/, an "
          "absolute path or a file: URI, '' none)", type="String", key="file", fmu="table.file",
          example=""),
    Field("span", "1", "what the table covers", type="String", default="auto",
          choices=("auto", "mesh", "revolution"), fmu="table.span"),
    Field("smoothing_sigma", "rad", "GWMA smoothing of the table, pinion angle", default=0.0,
          file_unit="deg", key="gwma_sigma_deg", fmu="table.gwma_sigma", min=0.0),
)

def fault_kind_field() -> Field:
    """A GearMesh FMU fault slot's kind ("none": the slot is unused): the kinds registered
    now, in the order of gearcore.stiffness.faults.FAULT_TYPES, so a kind defined later
    appends an item and the numbers of the others stay."""
    return Field("kind", "1", "fault kind of the slot", type="String", default="none",
                 choices=("none", *FAULT_TYPES), enum="FaultKind")

#: The GearMesh FMU's choice between the computed stiffness and the table ``table.file``: an
#: Integer choice every host applies, so that a host which drops the String file name is caught
#: (the FMU refuses to initialise) instead of running the computed curve silently.
STIFFNESS_SOURCE = Field("source", "1", "mesh stiffness: computed from the geometry, or read from "
                         "table.file (which must then be given)", type="String", default="computed",
                         choices=("computed", "table"), fmu="table.source", enum="StiffnessSource")

#: Geometry attribute names that the pair table calls otherwise (for messages).
ALIASES = {"normal_module": "module", "outer_module": "module", "normal_pressure_angle": "pressure_angle"}


def build_pair(v: dict):
    """The CylindricalPair or BevelPair of a pair table ``v`` (field name -> SI value).

    Cross-field rules: a spur pair has no helix angle and a helical pair one; only bevel
    pairs take a shaft angle and only cylindrical pairs a centre distance.
    """
    from ..geometry import BevelPair, CylindricalPair

    kind = v.get("kind", "spur")
    if kind != "helical" and v.get("helix_angle", 0.0) != 0.0:
        raise ParameterError("helix_angle", v["helix_angle"], f"must be 0 for kind = {kind!r} "
                             "(use kind = 'helical')" if kind == "spur" else "must be 0 for a bevel pair")
    if kind == "helical" and v.get("helix_angle", 0.0) == 0.0:
        raise ParameterError("helix_angle", 0.0, "must be non-zero for kind = 'helical'")
    v = {**{f.name: (f.default, f.default) if f.per_gear else f.default for f in PAIR_FIELDS
            if not f.required}, **v}
    per_gear = [tuple(v[f.name]) for f in PER_GEAR]
    if kind == "bevel":
        if v.get("center_distance") is not None:
            raise ParameterError("center_distance", v["center_distance"],
                                 "not used by bevel pairs (the cone geometry fixes it)")
        return BevelPair(tuple(v["teeth"]), v["module"], v["face_width"], v["pressure_angle"],
                         v["shaft_angle"], *per_gear)
    if v.get("shaft_angle", 90 * DEG) != 90 * DEG:
        raise ParameterError("shaft_angle", v["shaft_angle"], "only for kind = 'bevel'")
    return CylindricalPair.from_teeth(tuple(v["teeth"]), v["module"], v["face_width"],
                                      v["pressure_angle"], v["helix_angle"], *per_gear,
                                      v.get("center_distance"))


def pair_values(pair) -> dict:
    """The pair table of a CylindricalPair or BevelPair (the inverse of :func:`build_pair`)."""
    names = [f.name for f in PER_GEAR]
    if hasattr(pair, "outer_module"):  # a BevelPair
        return {"kind": "bevel", "teeth": tuple(pair.teeth), "module": pair.outer_module,
                "pressure_angle": pair.pressure_angle, "helix_angle": 0.0,
                "face_width": pair.face_width, "center_distance": None,
                "shaft_angle": pair.shaft_angle, **{n: tuple(getattr(pair, n)) for n in names}}
    g1, g2 = pair.pinion, pair.gear
    return {"kind": "helical" if g1.helix_angle else "spur", "teeth": (g1.teeth, g2.teeth),
            "module": g1.normal_module, "pressure_angle": g1.normal_pressure_angle,
            "helix_angle": g1.helix_angle, "face_width": pair.face_width,
            "center_distance": pair.center_distance, "shaft_angle": 90 * DEG,
            **{n: (getattr(g1, n), getattr(g2, n)) for n in names}}

#: Mesh stiffness methods: the potential-energy model with slicing, or plane finite elements
#: of both gear bodies (gearcore.stiffness.fem, seed 004 secs. 2.3-2.4).
STIFFNESS_METHODS = ("pe", "fem")
METHOD = Field("method", "1", "mesh stiffness method: pe (potential energy with slicing) or fem "
               "(plane finite elements of both gear bodies, seed 004)", type="String", default="pe",
               choices=STIFFNESS_METHODS, fmu="stiffness.method")

#: The potential-energy model's fillet foundations: each loaded tooth's foundation deflects
#: only under its own load (Sainsot et al. 2004, the seeds), or the loaded teeth of one gear
#: share the body's torsion (the refinement measured against the finite elements in
#: docs/validation.md).
FOUNDATIONS = ("independent", "coupled")
FOUNDATION = Field("foundation", "1", "potential-energy fillet foundations: independent per loaded tooth "
                   "(seeds), or coupled through the gear body's torsion between bore and root circle",
                   type="String", default="independent", choices=FOUNDATIONS, key="pe_foundation",
                   fmu="stiffness.foundation")

#: Options of the finite-element method (gearcore.stiffness.fem.FemOptions).
FEM_FIELDS = (
    Field("load", "1", "finite-element load application (seed 004 sec. 2.4): rfem, the torque at the "
          "pinion's hub reference with the gear's bore held; cfem, the load at the teeth with each "
          "body held on a rim below its root circle", type="String", default="rfem",
          choices=("rfem", "cfem"), key="fem_load", fmu="fem.load"),
    Field("plane", "1", "plane model of the gear sections (strain: faces wider than the teeth are "
          "thick)", type="String", default="strain", choices=("strain", "stress"), key="fem_plane",
          fmu="fem.plane"),
    Field("torque", "N.m", "pinion torque at which the finite-element stiffness is computed (the "
          "contact makes it load dependent)", default=10.0, key="torque_N_m", min=0.0, min_open=True,
          fmu="fem.torque"),
    Field("element_size", "m", "element size at the loaded flanks (none: m_n / 30)", default=None,
          file_unit="mm", key="element_size_mm", min=0.0, min_open=True, none_as=0.0,
          fmu="fem.element_size"),
    Field("fillet_size", "m", "element size at the root fillets and cracks (none: 3.2 x "
          "element_size, at most m_n / 8)", default=None, file_unit="mm", key="fillet_size_mm", min=0.0,
          min_open=True, none_as=0.0, fmu=""),
    Field("coarse_size", "m", "largest element size in the gear bodies (none: 60 x element_size)",
          default=None, file_unit="mm", key="coarse_size_mm", min=0.0, min_open=True, none_as=0.0,
          fmu=""),
    Field("patch_half_width", "m", "half-width a_ref of the Hertzian pressure patch the bodies are "
          "loaded with (none: 3 x element_size)", default=None, file_unit="mm",
          key="patch_half_width_mm", min=0.0, min_open=True, none_as=0.0, fmu=""),
)

#: Every key of a ``[stiffness]`` table, declared (gearcore.stiffness.spec reads them from here).
STIFFNESS_FIELDS = (SLICES, POINTS_PER_MESH, MESH_PERIODS, SMOOTHING_SIGMA, METHOD, FOUNDATION,
                    *FEM_FIELDS)
