"""TOML specification files of a gear pair, its material, faults and stiffness options.

Files use engineering units with the unit in the key (``module_mm``, ``angle_deg``,
``youngs_modulus_GPa``); everything is converted to SI here and nowhere else.  Every
problem is reported as one :class:`~gearcore.base.errors.ParameterError` naming the key.
"""

from __future__ import annotations

import math
import sys
from dataclasses import dataclass, replace
from pathlib import Path

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

from ..base.errors import ParameterError
from ..base.fields import check_number
from ..geometry import BevelPair
from .material import Material
from . import MeshStiffnessModel, TabulatedStiffness
from .faults import FAULT_TYPES, fault_fields
from .model_fields import (ALIASES, FEM_FIELDS, FOUNDATION, MESH_PERIODS, METHOD, PAIR_FIELDS,
                           POINTS_PER_MESH, SLICES, SMOOTHING_SIGMA, STIFFNESS_FIELDS,
                           TABLE_FIELDS, TRANSVERSE_PRESSURE_ANGLE, build_pair)

DEG = math.pi / 180.0


def _string(key, v, allowed):
    if not isinstance(v, str) or v not in allowed:
        raise ParameterError(key, v, f"must be one of {', '.join(repr(a) for a in allowed)}")
    return v


def _check_keys(section: str, table: dict, allowed: dict) -> None:
    if not isinstance(table, dict):
        raise ParameterError(section, table, "must be a table")
    for k in table:
        if k not in allowed:
            raise ParameterError(f"{section}.{k}", table[k],
                                 f"unknown key; allowed: {', '.join(sorted(allowed))}")


PAIR_KEYS_BY_NAME = {f.name: f for f in PAIR_FIELDS}
#: The [pair] and [material] keys, from their declarations (gearcore.stiffness.model_fields,
#: gearcore.stiffness.material.Material.FIELDS).
PAIR_KEYS = {f.key: f for f in (*PAIR_FIELDS, TRANSVERSE_PRESSURE_ANGLE)}
MATERIAL_KEYS = {f.key: f for f in Material.FIELDS}
STIFFNESS_KEYS = {f.key: f for f in STIFFNESS_FIELDS}
META_KEYS = {"name": "title", "description": "free text", "source": "where the data come from"}
TABLE_KEYS = {"kind"} | {f.key for f in TABLE_FIELDS}


def fault_kinds() -> tuple:
    """The ``kind`` values of a ``[[fault]]`` table: every registered fault kind and "table"."""
    return (*FAULT_TYPES, "table")


def fault_keys() -> dict:
    """The file keys of each fault kind, from the kinds' declarations (gearcore.base.fields)."""
    return {
        **{kind: {"kind"} | {f.key for f in cls.FIELDS} | {f.fraction_key for f in cls.FIELDS if f.fraction_key}
           for kind, cls in FAULT_TYPES.items()},
        "table": TABLE_KEYS,
    }


TOP_KEYS = {"pair": "", "material": "", "fault": "", "stiffness": "", "meta": ""}

def _renames() -> dict:
    """Library parameter names -> (spec key, factor from SI to the spec unit)."""
    return {
        **{f.name: (f"pair.{f.key}", 1 / f.scale) for f in PAIR_FIELDS},
        **{alias: (f"pair.{PAIR_KEYS_BY_NAME[name].key}", 1 / PAIR_KEYS_BY_NAME[name].scale)
           for alias, name in ALIASES.items()},
        "transverse_contact_ratio": ("pair (transverse contact ratio)", 1),
        **{f.name: (f"material.{f.key}", 1 / f.scale) for f in Material.FIELDS},
        **{name: (f.key, 1 / f.scale) for name, (f, _) in fault_fields().items()},
        **{f.name: (f"stiffness.{f.key}", 1 / f.scale) for f in FEM_FIELDS},
    }


def _translate(err: ParameterError, prefix: str = "") -> ParameterError:
    """Rename a library error to the spec key, the value in the spec's unit."""
    name = err.name
    head, _, last = name.rpartition(".")
    fault_prefix = ""
    if name.startswith("fault["):
        fault_prefix, _, last = name.partition("].")
        fault_prefix += "]."
        head = ""
    key, factor = _renames().get(last, (None, 1))
    if fault_prefix and key is not None and key.startswith(("pair.", "material.", "stiffness.")):
        key = None  # a fault's own key (its kind) is not the pair's namesake
    if key is None:
        return ParameterError(prefix + name, err.value, err.allowed)
    value = err.value
    if isinstance(value, float) and factor != 1:
        value = round(value * factor, 12)
    if head in ("pinion", "gear") and key.startswith("pair."):
        key = f"{key} ({head})"
    return ParameterError(prefix + fault_prefix + key, value, err.allowed)


@dataclass(frozen=True)
class StiffnessSpec:
    """A parsed TVMS specification: the pair, its material, faults and options.

    Attributes
    ----------
    pair : CylindricalPair or BevelPair
    material : Material
    faults : tuple
        Fault objects (``gearcore.stiffness.faults``) or one ``TabulatedStiffness``.
    slices : int or None
        Face-width slices (None: the model's default).
    points_per_mesh : int
        Samples per mesh period.
    mesh_periods : int or None
        Mesh periods to cover (None: a revolution of the faulty gear).
    smoothing_sigma : float
        GWMA standard deviation of the final curve, rad of pinion angle.
    name : str
        Title from ``[meta] name``.
    path : Path or None
        The file the spec was read from.
    method : {"pe", "fem"}
        Mesh stiffness method (``[stiffness] method``).
    fem : FemOptions or None
        Finite-element options (``[stiffness] fem_load``, ``torque_N_m``, ...).
    foundation : {"independent", "coupled"}
        Potential-energy fillet foundations (``[stiffness] pe_foundation``).
    """

    pair: object
    material: Material
    faults: tuple = ()
    slices: int | None = None
    points_per_mesh: int = POINTS_PER_MESH.default
    mesh_periods: int | None = MESH_PERIODS.default
    smoothing_sigma: float = SMOOTHING_SIGMA.default
    name: str = ""
    path: Path | None = None
    method: str = "pe"
    fem: object = None
    foundation: str = "independent"

    @property
    def kind(self) -> str:
        if isinstance(self.pair, BevelPair):
            return "bevel"
        return "helical" if self.pair.pinion.helix_angle != 0 else "spur"

    def model(self, slices: int | None = None, method: str | None = None) -> MeshStiffnessModel:
        """The stiffness model; ``method`` ("pe" or "fem") overrides the spec's."""
        method = method or self.method
        fem = None
        if method == "fem":
            from .fem import FemOptions
            fem = self.fem if self.fem is not None else FemOptions()
        try:
            return MeshStiffnessModel(self.pair, self.material, self.faults,
                                      self.slices if slices is None else slices, fem=fem,
                                      foundation=self.foundation)
        except ParameterError as err:
            raise _translate(err) from None

    def healthy(self) -> "StiffnessSpec":
        return replace(self, faults=())


#: Largest TOML file read, bytes (the shipped descriptions are under 20 kB).
MAX_TOML_BYTES = 4 << 20


def read_toml(path: Path, key: str) -> dict:
    """Parse a TOML file; a bad file is a :class:`ParameterError` on ``key`` (the CLI argument)."""
    try:
        size = path.stat().st_size
        if size > MAX_TOML_BYTES:  # read before parsing: a huge file is refused unread
            raise ParameterError(key, str(path), f"is {size} bytes; a description is at most "
                                                 f"{MAX_TOML_BYTES} bytes")
        return tomllib.loads(path.read_text(encoding="utf-8"))
    except tomllib.TOMLDecodeError as exc:
        raise ParameterError(key, str(path), f"is not valid TOML ({exc})") from None
    except UnicodeDecodeError:
        raise ParameterError(key, str(path), "is not a UTF-8 text file") from None
    except RecursionError:  # tomllib recurses per nested array or inline table
        raise ParameterError(key, str(path), "nests arrays or inline tables too deeply to be a "
                                             "description") from None


def load_spec(path) -> StiffnessSpec:
    """Read and validate a TVMS specification file (TOML)."""
    p = Path(path)
    if not p.is_file():
        raise ParameterError("SPEC", str(path), "must be an existing TOML file")
    return parse_spec(read_toml(p, "SPEC"), base_dir=p.parent, path=p)


def parse_spec(data: dict, base_dir: Path | str = ".", path: Path | None = None) -> StiffnessSpec:
    """Validate a TVMS specification given as a dict (the parsed TOML)."""
    _check_keys("spec", data, TOP_KEYS)
    for k in TOP_KEYS:
        if k in data and k != "fault" and not isinstance(data[k], dict):
            raise ParameterError(k, data[k], "must be a table ([" + k + "])")
    if "pair" not in data:
        raise ParameterError("pair", None, "missing: the spec needs a [pair] table")
    meta = data.get("meta", {})
    _check_keys("meta", meta, META_KEYS)
    material = _parse_material(data.get("material", {}))
    pair = _parse_pair(data["pair"])
    faults = _parse_faults(data.get("fault", []), pair, Path(base_dir))
    opts = data.get("stiffness", {})
    _check_keys("stiffness", opts, STIFFNESS_KEYS)
    given = _read("stiffness", opts, (SLICES, POINTS_PER_MESH, MESH_PERIODS, SMOOTHING_SIGMA,
                                      METHOD, FOUNDATION))
    slices, ppm, periods, sigma, method, foundation = (
        given.get(f.name, f.default) for f in (SLICES, POINTS_PER_MESH, MESH_PERIODS, SMOOTHING_SIGMA,
                                               METHOD, FOUNDATION))
    fem_given = _read("stiffness", opts, FEM_FIELDS)
    fem = None
    if fem_given or method == "fem":
        from .fem import FemOptions
        fem = FemOptions(**fem_given)
    spec = StiffnessSpec(pair, material, faults, slices, ppm, periods, sigma,
                         str(meta.get("name", "")), path, method, fem, foundation)
    spec.model()  # faults are checked against the geometry here
    return spec


def _read(section: str, table: dict, fields) -> dict:
    """Field name -> SI value of the keys a file table gives (checked in the file's units)."""
    out = {}
    for f in fields:
        if f.key in table:
            out[f.name] = f.from_file(table[f.key], f"{section}.{f.key}")
    return out


def _parse_material(m: dict) -> Material:
    _check_keys("material", m, MATERIAL_KEYS)
    try:
        return Material(**_read("material", m, Material.FIELDS))
    except ParameterError as err:
        raise _translate(err) from None


def _parse_pair(p: dict):
    _check_keys("pair", p, PAIR_KEYS)
    v = _read("pair", p, PAIR_FIELDS)
    for f in PAIR_FIELDS:
        if f.required and f.name not in v:
            extra = (" (enters the fillet-foundation term, Sainsot 2004; a number or [pinion, gear])"
                     if f.name == "bore_radius" else "")
            raise ParameterError(f"pair.{f.key}", None,
                                 f"missing: {f.description}{', ' + f.file_unit if f.file_unit else ''}{extra}")
    alt = TRANSVERSE_PRESSURE_ANGLE
    if alt.key in p:
        if "pressure_angle" in v:
            raise ParameterError(f"pair.{alt.key}", p[alt.key], "give either pressure_angle_deg "
                                 "(normal) or transverse_pressure_angle_deg, not both")
        at = alt.from_file(p[alt.key], f"pair.{alt.key}")
        v["pressure_angle"] = math.atan(math.tan(at) * math.cos(v.get("helix_angle", 0.0)))
    if "shaft_angle" in v and v.get("kind", "spur") != "bevel":
        raise ParameterError("pair.shaft_angle_deg", p["shaft_angle_deg"], "only for kind = 'bevel'")
    try:
        return build_pair(v)
    except ParameterError as err:
        raise _translate(err) from None


def _gear_teeth(pair, which):
    if isinstance(pair, BevelPair):
        return pair.teeth[0 if which == "pinion" else 1]
    return (pair.pinion if which == "pinion" else pair.gear).teeth


def _parse_faults(faults, pair, base_dir: Path) -> tuple:
    if isinstance(faults, dict):
        faults = [faults]
    if not isinstance(faults, list):
        raise ParameterError("fault", faults, "must be an array of tables ([[fault]])")
    out = []
    for k, f in enumerate(faults):
        key = f"fault[{k}]"
        if not isinstance(f, dict):
            raise ParameterError(key, f, "must be a table")
        kind = _string(f"{key}.kind", f.get("kind"), fault_kinds())
        allowed = fault_keys()[kind]
        for name in f:
            if name not in allowed:
                raise ParameterError(f"{key}.{name}", f[name],
                                     f"unknown key for kind = '{kind}'; allowed: "
                                     f"{', '.join(sorted(allowed))}")
        try:
            out.append(_build_fault(kind, f, key, pair, base_dir))
        except ParameterError as err:
            if err.name.startswith(key):
                raise
            translated = _translate(err)
            raise ParameterError(f"{key}.{translated.name}", translated.value,
                                 translated.allowed) from None
    return tuple(out)


def _build_fault(kind, f, key, pair, base_dir):
    if kind == "table":
        path_f, span_f, sigma_f = TABLE_FIELDS
        if path_f.key not in f:
            raise ParameterError(f"{key}.{path_f.key}", None, "missing: must name a CSV file")
        path = Path(path_f.from_file(f[path_f.key], f"{key}.{path_f.key}"))
        if not path.is_absolute():
            path = base_dir / path
        span = span_f.from_file(f.get(span_f.key, span_f.default), f"{key}.{span_f.key}")
        sigma = sigma_f.from_file(f.get(sigma_f.key, 0.0), f"{key}.{sigma_f.key}")
        try:
            return TabulatedStiffness.from_csv(path, span, sigma)
        except ParameterError as err:
            raise ParameterError(f"{key}.{err.name}", err.value, err.allowed) from None
    cls = FAULT_TYPES[kind]
    kw = {}
    for fld in cls.FIELDS:
        name = f"{key}.{fld.key}"
        if fld.fraction_key and (fld.key in f) == (fld.fraction_key in f):
            raise ParameterError(name, f.get(fld.key), f"give exactly one of {fld.key} or "
                                 f"{fld.fraction_key} (of the whole tooth depth)")
        if fld.key in f:
            kw[fld.name] = fld.from_file(f[fld.key], name)
        elif fld.fraction_key and fld.fraction_key in f:
            frac = check_number(f"{key}.{fld.fraction_key}", f[fld.fraction_key], min=0.0,
                                max=1.0, min_open=True, max_open=True)
            kw[fld.name] = frac * _whole_depth(pair, kw["gear"])
        elif fld.required:
            raise ParameterError(name, None, f"missing: {fld.description}, {fld.file_unit}")
        elif fld.default is not None:
            kw[fld.name] = fld.default
    z = _gear_teeth(pair, kw["gear"])
    if kw["tooth"] >= z:
        raise ParameterError(f"{key}.tooth", kw["tooth"],
                             f"fault on a tooth that does not exist: the {kw['gear']} has teeth 0..{z - 1}")
    return cls(**kw)


def _whole_depth(pair, gear: str) -> float:
    """Whole tooth depth of ``gear`` (bevel: at the mean cone distance), m."""
    ref = pair.virtual_pair if isinstance(pair, BevelPair) else pair
    g = ref.pinion if gear == "pinion" else ref.gear
    depth = g.tip_radius - g.root_radius
    if isinstance(pair, BevelPair):
        depth *= pair.mean_cone_distance / pair.outer_cone_distance
    return depth


def with_fem_overrides(spec: StiffnessSpec, load: str | None = None,
                       torque: float | None = None) -> StiffnessSpec:
    """The spec with the finite-element load application and torque replaced where given
    (the ``tvms`` command's ``--fem-load`` and ``--torque``)."""
    if load is None and torque is None:
        return spec
    from .fem import FemOptions

    fem = spec.fem if spec.fem is not None else FemOptions()
    try:
        fem = replace(fem, **({"load": load} if load is not None else {}),
                      **({"torque": torque} if torque is not None else {}))
    except ParameterError as err:
        raise ParameterError(f"--{err.name.replace('load', 'fem-load')}", err.value,
                             err.allowed) from None
    return replace(spec, fem=fem)
