"""The geometry's ranges, the [system] and [stiffness] keys and the number checks come from
their declarations (gearcore.base.fields.Field); a bad value is refused in one line
"key = value: must ...", with the declared text."""

import dataclasses
import math
import re
from pathlib import Path

import pytest

from gearcore.dynamics.description import SYSTEM_FIELDS, SYSTEM_KEYS, load_description
from gearcore.base.errors import ParameterError
from gearcore.base.fields import check_number
from gearcore.geometry import BevelPair, CylindricalPair, Gear
from gearcore.geometry import declarations as G
from gearcore.stiffness.spec import STIFFNESS_KEYS, parse_spec
from gearcore.stiffness.model_fields import PAIR_FIELDS, POINTS_PER_MESH, STIFFNESS_FIELDS

ROOT = Path(__file__).resolve().parents[1]
DEG = math.pi / 180.0

#: A valid gear of each class, keyword arguments (seed 004 Table 1 pinion; a 18/36 bevel pair).
GEAR = dict(teeth=19, normal_module=3.2e-3, bore_radius=10e-3)
BEVEL = dict(teeth=(18, 36), outer_module=4e-3, face_width=12e-3, bore_radius=(5e-3, 10e-3))


def _outside(fld):
    """A value just beyond each declared bound (the bound itself when it is open)."""
    out = []
    for bound, sign, is_open in ((fld.min, -1, fld.min_open), (fld.max, +1, fld.max_open)):
        if bound is None:
            continue
        step = 1 if fld.type == "Integer" else 1e-6 * max(1.0, abs(bound))
        out.append(bound if is_open else bound + sign * step)
    return out


def _cases():
    for cls, ranges in ((Gear, G.GEAR_RANGES), (CylindricalPair, G.PAIR_RANGES), (BevelPair, G.BEVEL_RANGES)):
        for attr, fld in ranges.items():
            for v in _outside(fld):
                yield pytest.param(cls, attr, fld, v, id=f"{cls.__name__}.{attr}={v:.6g}")


def _build(cls, attr, value):
    if cls is Gear:
        return Gear(**{**GEAR, attr: value})
    if cls is CylindricalPair:
        pair = CylindricalPair.from_teeth((19, 48), 3.2e-3, 16e-3, bore_radius=(10e-3, 10e-3))
        return CylindricalPair(pair.pinion, pair.gear, **{"face_width": 16e-3, attr: value})
    per_gear = G.BEVEL_RANGES[attr].per_gear
    return BevelPair(**{**BEVEL, attr: (value, BEVEL.get(attr, (value, value))[1] if attr in BEVEL
                                        else getattr(BevelPair, attr)[1]) if per_gear else value})


@pytest.mark.parametrize("cls, attr, fld, value", list(_cases()))
def test_geometry_refuses_a_value_outside_its_declaration_in_one_line(cls, attr, fld, value):
    """The geometry's own check is the declaration's: the message is exactly the declared
    range (a hand-written check would word or bound it otherwise)."""
    with pytest.raises(ParameterError) as info:
        _build(cls, attr, value)
    err = info.value
    assert err.allowed == fld.allowed(), str(err)
    assert re.fullmatch(rf"((pinion|gear)\.)?{attr} = \S+: must be .+", str(err)), str(err)
    assert "\n" not in str(err)


@pytest.mark.parametrize("cls, ranges, skip", [
    (Gear, G.GEAR_RANGES, {"name", "virtual"}),
    (CylindricalPair, G.PAIR_RANGES, {"pinion", "gear"}),
    (BevelPair, G.BEVEL_RANGES, set()),
])
def test_every_geometry_parameter_has_a_declared_range(cls, ranges, skip):
    """Each numeric parameter of a geometry class is bounded by a declaration, and that
    declaration is the pair table's (one object for the class, the files and the FMU)."""
    params = {f.name for f in dataclasses.fields(cls)} - skip
    assert set(ranges) == params
    table = {id(f) for f in PAIR_FIELDS}
    assert all(id(f) in table for f in ranges.values())


def test_geometry_classes_check_no_range_by_hand():
    """No literal bound of a declared range is left in the geometry modules' checks."""
    for name in ("cylindrical.py", "bevel.py"):
        text = (ROOT / "gearcore" / "geometry" / name).read_text(encoding="utf-8")
        assert "require_finite_positive" not in text
        assert not re.search(r"math\.radians\((5|10|35|45|170)\.0\)", text), name


def test_stiffness_keys_are_the_declarations():
    assert STIFFNESS_KEYS == {f.key: f for f in STIFFNESS_FIELDS}
    assert {"points_per_mesh", "mesh_periods", "gwma_sigma_deg", "slices", "method"} <= set(STIFFNESS_KEYS)


def test_system_keys_are_the_declarations():
    assert SYSTEM_KEYS == {f.key: f for f in SYSTEM_FIELDS}
    desc = load_description(ROOT / "system_models" / "two_stage_spur")
    assert set(desc.data["system"]) <= set(SYSTEM_KEYS)


def test_points_per_mesh_has_one_default():
    """The spec, the GearStage, the models' compute and the CLI share one default."""
    import inspect

    from gearcore.dynamics.components import GearStage
    from gearcore.stiffness.spec import StiffnessSpec
    from gearcore.stiffness.fem.model import FemStiffnessModel
    from gearcore.stiffness.mesh import MeshStiffnessModel

    d = POINTS_PER_MESH.default
    assert StiffnessSpec.__dataclass_fields__["points_per_mesh"].default == d
    assert GearStage.__dataclass_fields__["points_per_mesh"].default == d
    assert POINTS_PER_MESH in GearStage.FIELDS
    for fn in (MeshStiffnessModel.compute, FemStiffnessModel.compute):
        assert inspect.signature(fn).parameters["points_per_mesh"].default == d
    spec = parse_spec({"pair": {"teeth": [19, 48], "module_mm": 3.2, "face_width_mm": 16,
                                "bore_radius_mm": 10}})
    assert spec.points_per_mesh == d
    # a stage without a points_per_mesh key takes the same default
    desc = load_description(ROOT / "system_models" / "two_stage_spur")
    desc.data["components"]["stage1"].pop("points_per_mesh", None)
    desc.data["components"]["stage1"].get("stiffness", {}).pop("points_per_mesh", None)
    assert desc.build("healthy").components["stage1"].points_per_mesh == d


_PAIR = {"teeth": [19, 48], "module_mm": 3.2, "face_width_mm": 16, "bore_radius_mm": 10}


@pytest.mark.parametrize("key, value, allowed", [
    ("points_per_mesh", 2, POINTS_PER_MESH.allowed(in_file=True)),
    ("points_per_mesh", 64.5, POINTS_PER_MESH.allowed(in_file=True)),
    ("mesh_periods", 0, STIFFNESS_KEYS["mesh_periods"].allowed(in_file=True)),
    ("gwma_sigma_deg", -1.0, STIFFNESS_KEYS["gwma_sigma_deg"].allowed(in_file=True)),
    ("gwma_sigma_deg", 180.0, STIFFNESS_KEYS["gwma_sigma_deg"].allowed(in_file=True)),
])
def test_bad_stiffness_key_gives_the_declared_one_line_message(key, value, allowed):
    with pytest.raises(ParameterError) as info:
        parse_spec({"pair": _PAIR, "stiffness": {key: value}})
    assert str(info.value) == f"stiffness.{key} = {value!r}: {allowed}"


@pytest.mark.parametrize("key, value", [("input_speed_rpm", 0), ("duration_s", -1.0),
                                        ("sample_rate_Hz", "fast"), ("settle_s", -0.1)])
def test_bad_system_key_gives_the_declared_one_line_message(key, value):
    from gearcore.scenario import run_scenario

    desc_dir = ROOT / "system_models" / "two_stage_spur"
    with pytest.raises(ParameterError) as info:
        run_scenario(desc_dir, "healthy", overrides=[f"system.{key}={value!r}".replace("'", '"')])
    assert str(info.value) == f"system.{key} = {value!r}: {SYSTEM_KEYS[key].allowed(in_file=True)}"


def test_check_number_is_the_fields_check():
    assert check_number("n", 3, min=1, integer=True) == 3
    for bad in (float("nan"), float("inf"), True, "1", None):
        with pytest.raises(ParameterError, match=r"^x = .+: must be a number > 0 s$"):
            check_number("x", bad, "s", min=0.0, min_open=True)


def test_one_number_check_helper():
    """The hand-written number checks are gone; every module checks through gearcore.base.fields."""
    gone = {"base/errors.py": "def require_finite_positive", "stiffness/spec.py": "def _number(",
            "dynamics/description.py": "def _num(", "signals/spectra.py": "must be a positive finite"}
    for path, text in gone.items():
        assert text not in (ROOT / "gearcore" / path).read_text(encoding="utf-8"), path
