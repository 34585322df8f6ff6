"""Meta-tests of the one-declaration rule (docs/architecture.md, "One declaration per parameter").

Every fault field is declared once (gearcore.base.fields.Field on the fault class); these tests
check that each layer is derived from that declaration: the dataclass, the TOML keys, the
GearMesh FMU variables and their ranges, the FMU parameter mapping, and docs/parameters.md.
"""

import dataclasses
import math
import sys
from pathlib import Path

import pytest

from gearcore.app import parameter_docs
from gearcore.base.fields import REQUIRED
from gearcore.fmi.interface import FAULT_SLOTS, stage_parameters
from gearcore.stiffness.spec import fault_keys
from gearcore.stiffness.faults import FAULT_TYPES, fault_fields
from gearcore.stiffness.model_fields import fault_kind_field

SLAVES = Path(__file__).resolve().parents[1] / "gearcore" / "fmi" / "slaves"


@pytest.fixture(scope="module")
def gearmesh_vars():
    sys.path.insert(0, str(SLAVES))
    try:
        import GearcoreGearMesh
    finally:
        sys.path.remove(str(SLAVES))
    return {v.name: v for v in GearcoreGearMesh.GearcoreGearMesh.VARIABLES}


@pytest.mark.parametrize("kind", list(FAULT_TYPES))
def test_fault_class_fields_are_its_declaration(kind):
    cls = FAULT_TYPES[kind]
    dc = {f.name: f for f in dataclasses.fields(cls)}
    assert [f.name for f in cls.FIELDS] == list(dc)
    for f in cls.FIELDS:
        d = dc[f.name].default
        if d is not dataclasses.MISSING:
            assert d == f.default, f.name
        else:  # the library requires it; files and FMUs give it a default or require it
            assert f.required or f.name in ("gear", "tooth"), f.name


@pytest.mark.parametrize("kind", list(FAULT_TYPES))
def test_file_keys_come_from_the_declaration(kind):
    cls = FAULT_TYPES[kind]
    expected = {"kind"} | {f.key for f in cls.FIELDS} | {f.fraction_key for f in cls.FIELDS if f.fraction_key}
    assert fault_keys()[kind] == expected


def test_gearmesh_fault_variables_are_the_declarations(gearmesh_vars):
    for i in range(FAULT_SLOTS):
        for name, (fld, kinds) in fault_fields().items():
            v = gearmesh_vars[f"fault[{i}].{name}"]
            assert (v.type, v.unit, v.max) == (fld.fmu_type, fld.unit, fld.fmu_max)
            assert v.min == fld.fmu_min
            assert v.start == fld.fmu_start
            assert fld.description in v.description and all(k in v.description for k in kinds)
            if fld.type == "Real" and v.min is not None:  # the start value lies in the declared range
                assert v.start >= v.min and (v.max is None or v.start <= v.max)


@pytest.mark.parametrize("kind", list(FAULT_TYPES))
def test_fmu_start_values_build_a_valid_fault(kind):
    """The FMU's start values of a slot make a valid fault of every kind (no hidden range)."""
    cls = FAULT_TYPES[kind]
    cls(**{f.name: f.from_fmu(f.fmu_start) for f in cls.FIELDS})


def test_stage_parameters_round_trip_every_fault(gearmesh_vars):
    """A stage's faults map to FMU values and back to equal faults through the declarations."""
    from gearcore.dynamics.description import load_description

    root = Path(__file__).resolve().parents[1] / "system_models"
    seen = set()
    for system in ("two_stage_spur", "helical_spall", "bevel_crack", "helical_breakage"):
        desc = load_description(root / system)
        for scen in desc.scenarios:
            for stage in desc.build(scen).stages.values():
                p = stage_parameters(stage)
                for i, fault in enumerate(stage.stiffness.faults):
                    cls = FAULT_TYPES[fault_kind_field().from_fmu(p[f"fault[{i}].kind"])]
                    back = cls(**{f.name: f.from_fmu(p[f"fault[{i}].{f.name}"]) for f in cls.FIELDS})
                    assert back == fault
                    assert all(f"fault[{i}].{f.name}" in gearmesh_vars for f in cls.FIELDS)
                    seen.add(cls.kind)
    assert seen == {"crack", "spall", "breakage", "chipping"}


def test_declared_range_is_the_enforced_range():
    """A value just outside a declared range is refused by the library, just inside accepted."""
    for name, (fld, kinds) in fault_fields().items():
        cls = FAULT_TYPES[kinds[0]]
        base = {f.name: (f.example if f.default is REQUIRED else f.default) for f in cls.FIELDS}
        if fld.min is not None and fld.type != "String":
            below = fld.min - (1 if fld.type == "Integer" else 1e-6 * max(1.0, abs(fld.min)))
            with pytest.raises(ValueError, match=name):
                cls(**{**base, name: below})
        if fld.max is not None:
            with pytest.raises(ValueError, match=name):
                cls(**{**base, name: fld.max * (1 + 1e-6)})
            if fld.max_open:
                with pytest.raises(ValueError, match=name):
                    cls(**{**base, name: fld.max})
                cls(**{**base, name: math.nextafter(fld.max, -math.inf)})
            else:
                cls(**{**base, name: fld.max})


def test_parameter_docs_are_up_to_date():
    assert parameter_docs.DOC.read_text(encoding="utf-8") == parameter_docs.render(), \
        "docs/parameters.md is out of date: run python -m gearcore.app.parameter_docs"


# --- components ----------------------------------------------------------------------------
from gearcore.dynamics import components as C  # noqa: E402
from gearcore.dynamics import laws  # noqa: E402
from gearcore.dynamics.description import COMPONENT_KEYS  # noqa: E402

_NESTED = {"law", "stiffness"}  # a TorqueLaw (own FIELDS) and the MeshStiffnessModel (gearcore.stiffness.spec)


@pytest.mark.parametrize("cls", [C.TorqueLaw, C.Motor, C.Load, C.Shaft, C.Bearing, C.GearStage],
                         ids=lambda c: c.__name__)
def test_component_fields_are_its_declaration(cls):
    nested = _NESTED & {"law", "stiffness"} if cls in (C.Motor, C.Load, C.GearStage) else set()
    dc = {f.name: f for f in dataclasses.fields(cls) if f.name not in nested}
    assert [f.name for f in cls.FIELDS] == list(dc)
    for f in cls.FIELDS:
        d = dc[f.name].default
        assert (d is dataclasses.MISSING) == f.required, f.name
        if d is not dataclasses.MISSING:
            assert d == f.default, f.name


def test_component_file_keys_come_from_the_declarations():
    for kind, cls in (("Motor", C.Motor), ("Load", C.Load), ("Shaft", C.Shaft), ("Bearing", C.Bearing),
                      ("GearStage", C.GearStage)):
        declared = {f.key for f in cls.FIELDS} | ({f.key for f in C.TorqueLaw.FIELDS}
                                                   if kind in ("Motor", "Load") else set())
        keys = {k for k, v in COMPONENT_KEYS[kind].items() if v is not None}
        assert keys == declared, kind


def test_law_names_are_the_compiled_law_codes():
    """The names declared with TorqueLaw select the right branch of the compiled laws."""
    assert C.LAW_NAMES == {"constant_torque": laws.LAW_CONSTANT, "speed_control": laws.LAW_SPEED_CONTROL,
                           "curve": laws.LAW_CURVE, "induction": laws.LAW_INDUCTION,
                           "polynomial": laws.LAW_POLYNOMIAL}


def _slave_vars(kind):
    sys.path.insert(0, str(SLAVES))
    try:
        mod = __import__(f"Gearcore{kind}")
    finally:
        sys.path.remove(str(SLAVES))
    return {v.name: v for v in getattr(mod, f"Gearcore{kind}").VARIABLES}


@pytest.mark.parametrize("kind, fields", [
    ("Motor", C.Motor.FIELDS + C.TorqueLaw.FIELDS), ("Load", C.Load.FIELDS + C.TorqueLaw.FIELDS),
    ("Shaft", C.Shaft.FIELDS), ("Bearing", C.Bearing.FIELDS), ("GearMesh", C.GearStage.FIELDS)])
def test_fmu_parameters_are_the_component_declarations(kind, fields):
    variables = _slave_vars(kind)
    for f in fields:
        if not f.fmu:
            assert f.name not in variables  # a table column no FMU carries
            continue
        v = variables[f.fmu]
        assert (v.causality, v.type, v.unit, v.min, v.max) == ("parameter", f.fmu_type, f.unit, f.fmu_min, f.fmu_max), f.name
        assert v.description.startswith(f.description) or f.description in v.description, f.name


def test_component_parameters_round_trip_through_the_declarations():
    """Every component of every seed system maps to FMU values that rebuild an equal component."""
    from gearcore.dynamics.description import load_description
    from gearcore.fmi.interface import fmu_values

    root = Path(__file__).resolve().parents[1] / "system_models"
    for system in ("two_stage_spur", "helical_spall", "bevel_crack", "helical_breakage"):
        for name, comp in load_description(root / system).build("healthy").components.items():
            p = fmu_values(comp)
            kw = {f.name: f.from_fmu(p[f.fmu]) for f in comp.FIELDS}
            if isinstance(comp, (C.Motor, C.Load)):
                lp = fmu_values(comp.law)
                law = C.TorqueLaw(**{f.name: f.from_fmu(lp[f.fmu]) for f in C.TorqueLaw.FIELDS if f.fmu})
                assert type(comp)(law=law, **kw) == comp, name
            elif isinstance(comp, C.GearStage):
                assert dataclasses.replace(comp, **kw) == comp, name
            else:
                assert type(comp)(**kw) == comp, name


# --- gear pair, material, slicing ------------------------------------------------------------
from gearcore.stiffness.material import Material  # noqa: E402
from gearcore.stiffness.spec import MATERIAL_KEYS, PAIR_KEYS, parse_spec  # noqa: E402
from gearcore.stiffness.model_fields import (ALIASES, PAIR_FIELDS, SLICES, TABLE_FIELDS, TRANSVERSE_PRESSURE_ANGLE,  # noqa: E402
                                             build_pair, pair_values)


def test_material_fields_are_its_declaration():
    assert [f.name for f in Material.FIELDS] == [f.name for f in dataclasses.fields(Material)]
    assert set(MATERIAL_KEYS) == {f.key for f in Material.FIELDS}


def test_table_file_keys_are_the_declarations():
    assert fault_keys()["table"] == {"kind"} | {f.key for f in TABLE_FIELDS}


def test_pair_file_keys_are_the_declarations():
    assert set(PAIR_KEYS) == {f.key for f in PAIR_FIELDS} | {TRANSVERSE_PRESSURE_ANGLE.key}


def test_gearmesh_pair_variables_are_the_declarations(gearmesh_vars):
    for f in PAIR_FIELDS + Material.FIELDS + (SLICES,) + TABLE_FIELDS:
        names = [f"{g}.{f.fmu}" for g in ("pinion", "gear")] if f.per_gear else [f.fmu]
        for n in names:
            v = gearmesh_vars[n]
            assert (v.type, v.unit, v.min, v.max) == (f.fmu_type, f.unit, f.fmu_min, f.fmu_max), n
            assert v.description.startswith(f.description), n


def test_every_seed_pair_round_trips_through_the_pair_table():
    from gearcore.dynamics.description import load_description

    root = Path(__file__).resolve().parents[1] / "system_models"
    for system in ("two_stage_spur", "helical_spall", "bevel_crack", "helical_breakage"):
        for stage in load_description(root / system).build("healthy").stages.values():
            assert build_pair(pair_values(stage.pair)) == stage.pair


_SPEC = {"pair": {"kind": "spur", "teeth": [19, 48], "module_mm": 3.2, "face_width_mm": 16,
                  "bore_radius_mm": 10}}


@pytest.mark.parametrize("fld", [f for f in PAIR_FIELDS if f.min is not None or f.max is not None],
                         ids=lambda f: f.name)
def test_pair_ranges_are_enforced_as_declared(fld):
    """A file value just outside a declared bound is refused naming its key; the geometry
    itself (not only the file reader) refuses it too, so an FMU cannot pass it either."""
    for bound, sign in ((fld.min, -1), (fld.max, +1)):
        if bound is None:
            continue
        step = 1 if fld.type == "Integer" else 1e-6 * max(1.0, abs(bound))
        outside = bound + sign * step if not (fld.min_open and sign < 0) else bound
        raw = fld.to_file(outside)
        raw = [raw, raw] if fld.per_gear == "both" else raw
        spec = {"pair": {**_SPEC["pair"], fld.key: raw}}
        if fld.name == "helix_angle":
            spec["pair"]["kind"] = "helical"
        if fld.name == "shaft_angle":
            spec["pair"].update(kind="bevel", teeth=[18, 36], module_mm=4.0, face_width_mm=12)
        with pytest.raises(ValueError, match=fld.key):
            parse_spec(spec)
        table = pair_values(parse_spec(_SPEC).pair)
        table[fld.name] = (outside, table[fld.name][1]) if fld.per_gear else outside
        if fld.name == "helix_angle":
            table["kind"] = "helical"
        if fld.name in ("shaft_angle", "center_distance"):
            continue  # cross-field rules of the pair (bevel only / cylindrical only)
        names = [fld.name] + [a for a, n in ALIASES.items() if n == fld.name]
        with pytest.raises(ValueError, match="|".join(names)):  # refused for this field's range
            build_pair(table)


def _all_fields():
    from gearcore.stiffness.faults import FAULT_TYPES as kinds

    out = {}
    for group in ([c.FIELDS for c in kinds.values()] + [C.TorqueLaw.FIELDS, C.Motor.FIELDS, C.Shaft.FIELDS,
                  C.Bearing.FIELDS, C.GearStage.FIELDS, PAIR_FIELDS, Material.FIELDS, TABLE_FIELDS, (SLICES,)]):
        for f in group:
            out[(f.name, f.fmu, id(f))] = f
    return [f for f in out.values() if f.fmu and f.type in ("Real", "Integer")]


@pytest.mark.parametrize("f", _all_fields(), ids=lambda f: f.fmu)
def test_fmu_declared_bounds_are_exactly_the_enforced_ones(f):
    """An FMU value at a declared min or max is accepted and the next double (or integer)
    outside it refused: FMI's inclusive bounds carry the open ones exactly."""
    step = (lambda x, d: x + d) if f.type == "Integer" else (lambda x, d: math.nextafter(x, d * math.inf))
    for bound, outward in ((f.fmu_min, -1), (f.fmu_max, +1)):
        if bound is None:
            continue
        f.check(f.from_fmu(bound))
        beyond = step(bound, outward)
        if f.inf_as is not None and beyond >= f.inf_as:
            continue  # stands for "no limit"
        with pytest.raises(ValueError):
            f.check(f.from_fmu(beyond))


def test_the_fmu_face_of_a_system_is_written_once():
    """The fault slots and the body FMUs' sensor-cutoff rule are stated in gearcore/fmi/interface.py
    alone; the master, the exports, the example loop and the GearMesh FMU read them there."""
    import re

    root = Path(__file__).resolve().parents[1]
    files = [*(root / "gearcore").rglob("*.py"), *(root / "system_models").rglob("*.py")]
    slots = [f for f in files if re.search(r"^FAULT_SLOTS\s*=", f.read_text(encoding="utf-8"), re.M)]
    assert [f.relative_to(root).as_posix() for f in slots] == ["gearcore/fmi/interface.py"]
    rule = [f.relative_to(root).as_posix() for f in files
            if re.search(r"SENSOR_CUTOFF_RATIO \* ", f.read_text(encoding="utf-8"))]
    # the reference engine's own default and the FMU face: nowhere else
    assert sorted(rule) == ["gearcore/dynamics/reference.py", "gearcore/fmi/interface.py"], rule
