"""The ranges of the gear geometry, declared once (gearcore.base.fields).

The geometry classes check their parameters against these declarations, and the pair table
of specification files, system files and the GearMesh FMU
(``gearcore.stiffness.model_fields.PAIR_FIELDS``) is made of the same objects, so a range is
written in one place.  The names are the pair table's; :data:`GEAR_RANGES`,
:data:`PAIR_RANGES` and :data:`BEVEL_RANGES` say which attribute of which class each one
bounds.  Checks that depend on other values (a bore inside the root circle, a contact ratio
of at least 1) stay in the classes: no single range can state them.

Pure Python, like every declaration module.
"""

from __future__ import annotations

import math

from ..base.fields import Field

DEG = math.pi / 180.0

TEETH = Field("teeth", "1", "number of teeth", type="Integer", min=5, per_gear="both", example=36)
MODULE = Field("module", "m", "normal module (bevel: outer transverse module)", file_unit="mm",
               min=0.0, min_open=True, example=1.5e-3)
PRESSURE_ANGLE = Field("pressure_angle", "rad", "normal pressure angle", default=20 * DEG,
                       file_unit="deg", min=5 * DEG, max=35 * DEG)
HELIX_ANGLE = Field("helix_angle", "rad", "helix angle at the reference cylinder (0 for spur, "
                    "non-zero for helical)", default=0.0, file_unit="deg", min=-45 * DEG, max=45 * DEG)
FACE_WIDTH = Field("face_width", "m", "face width", file_unit="mm", min=0.0, min_open=True,
                   example=15e-3)
CENTER_DISTANCE = Field("center_distance", "m", "operating centre distance (none: the zero-backlash "
                        "distance; cylindrical pairs)", default=None, file_unit="mm", min=0.0,
                        none_as=0.0)
SHAFT_ANGLE = Field("shaft_angle", "rad", "shaft angle (bevel)", default=90 * DEG, file_unit="deg",
                    min=10 * DEG, max=170 * DEG)
PROFILE_SHIFT = Field("profile_shift", "1", "profile shift coefficient x", default=0.0, min=-1.5,
                      max=1.5, per_gear="either")
ADDENDUM = Field("addendum_coefficient", "1", "addendum coefficient h_a*", default=1.0, min=0.0,
                 min_open=True, max=2.0, per_gear="either")
DEDENDUM = Field("dedendum_coefficient", "1", "dedendum coefficient h_f* (the basic rack's addendum)",
                 default=1.25, min=0.0, min_open=True, max=2.5, per_gear="either")
RACK_TIP_RADIUS = Field("rack_tip_radius_coefficient", "1", "basic-rack tip radius / module "
                        "(generates the root fillet)", default=0.38, min=0.0, max=0.6,
                        per_gear="either")
BORE_RADIUS = Field("bore_radius", "m", "hub bore radius (fillet-foundation term, Sainsot 2004)",
                    file_unit="mm", min=0.0, per_gear="either", example=10e-3)

#: A virtual (Tredgold) gear of a bevel slice: a tooth count that need not be an integer.
VIRTUAL_TEETH = Field("teeth", "1", "virtual number of teeth", min=5)

#: Attribute of :class:`~gearcore.geometry.cylindrical.Gear` -> its declaration.
GEAR_RANGES = {
    "teeth": TEETH, "normal_module": MODULE, "normal_pressure_angle": PRESSURE_ANGLE,
    "helix_angle": HELIX_ANGLE, "profile_shift": PROFILE_SHIFT, "addendum_coefficient": ADDENDUM,
    "dedendum_coefficient": DEDENDUM, "rack_tip_radius_coefficient": RACK_TIP_RADIUS,
    "bore_radius": BORE_RADIUS,
}
#: Attribute of :class:`~gearcore.geometry.cylindrical.CylindricalPair` -> its declaration.
PAIR_RANGES = {"face_width": FACE_WIDTH, "center_distance": CENTER_DISTANCE}
#: Attribute of :class:`~gearcore.geometry.bevel.BevelPair` -> its declaration (per-gear values
#: are (pinion, gear) tuples).
BEVEL_RANGES = {
    "teeth": TEETH, "outer_module": MODULE, "face_width": FACE_WIDTH,
    "pressure_angle": PRESSURE_ANGLE, "shaft_angle": SHAFT_ANGLE, "profile_shift": PROFILE_SHIFT,
    "addendum_coefficient": ADDENDUM, "dedendum_coefficient": DEDENDUM,
    "rack_tip_radius_coefficient": RACK_TIP_RADIUS, "bore_radius": BORE_RADIUS,
}


def check_ranges(obj, ranges: dict, prefix: str = "") -> None:
    """Check each attribute of ``obj`` named in ``ranges`` against its declaration; the
    message names ``prefix`` + the attribute (a per-gear tuple: ``pinion.<name>``)."""
    for attr, fld in ranges.items():
        fld.check(getattr(obj, attr), f"{prefix}{attr}")
