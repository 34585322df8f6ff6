"""TOML specification files of a gear pair, its material, faults and stiffness options.

Files use engineering units with the unit in the key (``module_mm``, ``angle_deg``,
``youngs_modulus_GPa``); everything is converted to SI here and nowhere else.  Every
problem is reported as one :class:`~gearcore.errors.ParameterError` naming the key.
"""

from __future__ import annotations

import math
import sys
from dataclasses import dataclass
from pathlib import Path

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

from .errors import ParameterError
from .geometry import BevelPair, CylindricalPair
from .material import Material
from .stiffness import MeshStiffnessModel, TabulatedStiffness
from .stiffness.faults import FAULT_TYPES, fault_fields

PAIR_KINDS = ("spur", "helical", "bevel")
FAULT_KINDS = (*FAULT_TYPES, "table")
MM, DEG, GPA = 1e-3, math.pi / 180.0, 1e9


def _type_name(v) -> str:
    return type(v).__name__


def _number(key, v, *, positive=False, nonnegative=False, integer=False):
    ok = isinstance(v, (int, float)) and not isinstance(v, bool)
    if integer:
        ok = isinstance(v, int) and not isinstance(v, bool)
    if not ok:
        raise ParameterError(key, v, f"must be {'an integer' if integer else 'a number'}, "
                                     f"not {_type_name(v)}")
    if not math.isfinite(v):
        raise ParameterError(key, v, "must be finite")
    if positive and v <= 0:
        raise ParameterError(key, v, "must be > 0")
    if nonnegative and v < 0:
        raise ParameterError(key, v, "must be >= 0")
    return v


def _pairable(key, v, **kw):
    """A number, or a list of two numbers (pinion, gear)."""
    if isinstance(v, list):
        if len(v) != 2:
            raise ParameterError(key, v, "must be a number or a list of two numbers [pinion, gear]")
        return tuple(_number(f"{key}[{i}]", x, **kw) for i, x in enumerate(v))
    x = _number(key, v, **kw)
    return (x, x)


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


PAIR_KEYS = {
    "kind": "spur | helical | bevel",
    "teeth": "[pinion, gear] tooth counts",
    "module_mm": "normal module (bevel: outer transverse module), mm",
    "pressure_angle_deg": "normal pressure angle, deg (default 20)",
    "transverse_pressure_angle_deg": "transverse pressure angle, deg (instead of the normal one)",
    "helix_angle_deg": "helix angle at the reference cylinder, deg",
    "face_width_mm": "face width, mm",
    "addendum_coefficient": "h_a*, number or [pinion, gear] (default 1.0)",
    "dedendum_coefficient": "h_f*, number or [pinion, gear] (default 1.25)",
    "rack_tip_radius_coefficient": "rho_fP*, basic-rack tip radius / module (default 0.38)",
    "profile_shift": "x, number or [pinion, gear] (default 0)",
    "bore_radius_mm": "hub bore radius, number or [pinion, gear], mm",
    "center_distance_mm": "operating centre distance, mm (cylindrical pairs)",
    "shaft_angle_deg": "shaft angle, deg (bevel, default 90)",
}
MATERIAL_KEYS = {"youngs_modulus_GPa": "Young's modulus, GPa", "poisson_ratio": "Poisson's ratio"}
STIFFNESS_KEYS = {"slices": "face-width slices", "points_per_mesh": "samples per mesh period",
                  "mesh_periods": "mesh periods to cover (default: a revolution of the faulty gear)",
                  "gwma_sigma_deg": "Gaussian-weighted moving average sigma, deg of pinion angle"}
META_KEYS = {"name": "title", "description": "free text", "source": "where the data come from"}
TABLE_KEYS = {"kind", "file", "span", "gwma_sigma_deg"}
#: The file keys of each fault kind, from the kinds' declarations (gearcore.fields).
FAULT_KEYS = {
    **{kind: {"kind"} | {f.key for f in cls.FIELDS} | {f.fraction_key for f in cls.FIELDS if f.fraction_key}
       for kind, cls in FAULT_TYPES.items()},
    "table": TABLE_KEYS,
}
TOP_KEYS = {"pair": "", "material": "", "fault": "", "stiffness": "", "meta": ""}

# dataclass parameter names -> (spec key, factor from SI to the spec unit)
_RENAME = {
    "teeth": ("pair.teeth", 1), "normal_module": ("pair.module_mm", 1 / MM),
    "outer_module": ("pair.module_mm", 1 / MM),
    "normal_pressure_angle": ("pair.pressure_angle_deg", 1 / DEG),
    "helix_angle": ("pair.helix_angle_deg", 1 / DEG), "profile_shift": ("pair.profile_shift", 1),
    "addendum_coefficient": ("pair.addendum_coefficient", 1),
    "dedendum_coefficient": ("pair.dedendum_coefficient", 1),
    "rack_tip_radius_coefficient": ("pair.rack_tip_radius_coefficient", 1),
    "bore_radius": ("pair.bore_radius_mm", 1 / MM), "face_width": ("pair.face_width_mm", 1 / MM),
    "center_distance": ("pair.center_distance_mm", 1 / MM),
    "shaft_angle": ("pair.shaft_angle_deg", 1 / DEG),
    "transverse_contact_ratio": ("pair (transverse contact ratio)", 1),
    "youngs_modulus": ("material.youngs_modulus_GPa", 1 / GPA),
    "poisson_ratio": ("material.poisson_ratio", 1),
    **{name: (f.key, 1 / f.scale) for name, (f, _) in fault_fields().items()},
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
    key, factor = _RENAME.get(last, (None, 1))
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
    """

    pair: object
    material: Material
    faults: tuple = ()
    slices: int | None = None
    points_per_mesh: int = 50
    mesh_periods: int | None = None
    smoothing_sigma: float = 0.0
    name: str = ""
    path: Path | None = None

    @property
    def kind(self) -> str:
        if isinstance(self.pair, BevelPair):
            return "bevel"
        return "helical" if self.pair.pinion.helix_angle != 0 else "spur"

    def model(self, slices: int | None = None) -> MeshStiffnessModel:
        try:
            return MeshStiffnessModel(self.pair, self.material, self.faults,
                                      self.slices if slices is None else slices)
        except ParameterError as err:
            raise _translate(err) from None

    def healthy(self) -> "StiffnessSpec":
        return StiffnessSpec(self.pair, self.material, (), self.slices, self.points_per_mesh,
                             self.mesh_periods, self.smoothing_sigma, self.name, self.path)


def read_toml(path: Path, key: str) -> dict:
    """Parse a TOML file; a bad file is a :class:`ParameterError` on ``key`` (the CLI argument)."""
    try:
        return tomllib.loads(path.read_text(encoding="utf-8"))
    except tomllib.TOMLDecodeError as exc:
        raise ParameterError(key, str(path), f"is not valid TOML ({exc})") from None
    except UnicodeDecodeError:
        raise ParameterError(key, str(path), "is not a UTF-8 text file") from None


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
    slices = opts.get("slices")
    if slices is not None:
        _number("stiffness.slices", slices, positive=True, integer=True)
    ppm = opts.get("points_per_mesh", 50)
    _number("stiffness.points_per_mesh", ppm, positive=True, integer=True)
    periods = opts.get("mesh_periods")
    if periods is not None:
        _number("stiffness.mesh_periods", periods, positive=True, integer=True)
    sigma = _number("stiffness.gwma_sigma_deg", opts.get("gwma_sigma_deg", 0.0), nonnegative=True)
    spec = StiffnessSpec(pair, material, faults, slices, ppm, periods, sigma * DEG,
                         str(meta.get("name", "")), path)
    spec.model()  # faults are checked against the geometry here
    return spec


def _parse_material(m: dict) -> Material:
    _check_keys("material", m, MATERIAL_KEYS)
    e = _number("material.youngs_modulus_GPa", m.get("youngs_modulus_GPa", 206.8), positive=True)
    nu = _number("material.poisson_ratio", m.get("poisson_ratio", 0.3))
    try:
        return Material(e * GPA, nu)
    except ParameterError as err:
        raise _translate(err) from None


def _parse_pair(p: dict):
    _check_keys("pair", p, PAIR_KEYS)
    kind = _string("pair.kind", p.get("kind", "spur"), PAIR_KINDS)
    for required in ("teeth", "module_mm", "face_width_mm"):
        if required not in p:
            raise ParameterError(f"pair.{required}", None, f"missing: {PAIR_KEYS[required]}")
    teeth = p["teeth"]
    if not (isinstance(teeth, list) and len(teeth) == 2):
        raise ParameterError("pair.teeth", teeth, "must be a list of two integers [pinion, gear]")
    for i, z in enumerate(teeth):
        _number(f"pair.teeth[{i}]", z, integer=True)
        if z < 5:
            raise ParameterError(f"pair.teeth[{i}]", z, "must be an integer >= 5")
    module = _number("pair.module_mm", p["module_mm"], positive=True) * MM
    width = _number("pair.face_width_mm", p["face_width_mm"], positive=True) * MM
    helix = _number("pair.helix_angle_deg", p.get("helix_angle_deg", 0.0)) * DEG
    if kind == "spur" and helix != 0.0:
        raise ParameterError("pair.helix_angle_deg", p["helix_angle_deg"],
                             "must be 0 for kind = 'spur' (use kind = 'helical')")
    if kind == "helical" and helix == 0.0:
        raise ParameterError("pair.helix_angle_deg", p.get("helix_angle_deg", 0.0),
                             "must be non-zero for kind = 'helical'")
    if "pressure_angle_deg" in p and "transverse_pressure_angle_deg" in p:
        raise ParameterError("pair.transverse_pressure_angle_deg", p["transverse_pressure_angle_deg"],
                             "give either pressure_angle_deg (normal) or "
                             "transverse_pressure_angle_deg, not both")
    if "transverse_pressure_angle_deg" in p:
        at = _number("pair.transverse_pressure_angle_deg", p["transverse_pressure_angle_deg"],
                     positive=True) * DEG
        if not 5 * DEG <= at <= 40 * DEG:
            raise ParameterError("pair.transverse_pressure_angle_deg",
                                 p["transverse_pressure_angle_deg"], "must lie in [5, 40] deg")
        alpha_n = math.atan(math.tan(at) * math.cos(helix))
    else:
        alpha_n = _number("pair.pressure_angle_deg", p.get("pressure_angle_deg", 20.0),
                          positive=True) * DEG
    x = _pairable("pair.profile_shift", p.get("profile_shift", 0.0))
    ha = _pairable("pair.addendum_coefficient", p.get("addendum_coefficient", 1.0), positive=True)
    hf = _pairable("pair.dedendum_coefficient", p.get("dedendum_coefficient", 1.25), positive=True)
    rho = _pairable("pair.rack_tip_radius_coefficient", p.get("rack_tip_radius_coefficient", 0.38),
                    nonnegative=True)
    if "bore_radius_mm" not in p:
        raise ParameterError("pair.bore_radius_mm", None,
                             "missing: the hub bore radius enters the fillet-foundation term "
                             "(Sainsot 2004); give a number or [pinion, gear] in mm")
    bore = tuple(v * MM for v in _pairable("pair.bore_radius_mm", p["bore_radius_mm"], positive=True))
    try:
        if kind == "bevel":
            if "center_distance_mm" in p:
                raise ParameterError("pair.center_distance_mm", p["center_distance_mm"],
                                     "not used by bevel pairs (the cone geometry fixes it)")
            sigma = _number("pair.shaft_angle_deg", p.get("shaft_angle_deg", 90.0), positive=True) * DEG
            pair = BevelPair(tuple(teeth), module, width, alpha_n, sigma, x, ha, hf, rho, bore)
        else:
            if "shaft_angle_deg" in p:
                raise ParameterError("pair.shaft_angle_deg", p["shaft_angle_deg"],
                                     "only for kind = 'bevel'")
            a = p.get("center_distance_mm")
            if a is not None:
                a = _number("pair.center_distance_mm", a, positive=True) * MM
            pair = CylindricalPair.from_teeth(tuple(teeth), module, width, alpha_n, helix, x, ha,
                                              hf, rho, bore, a)
    except ParameterError as err:
        raise _translate(err) from None
    return pair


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
        kind = _string(f"{key}.kind", f.get("kind"), FAULT_KINDS)
        allowed = FAULT_KEYS[kind]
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
        if "file" not in f or not isinstance(f["file"], str):
            raise ParameterError(f"{key}.file", f.get("file"), "must name a CSV file")
        path = Path(f["file"])
        if not path.is_absolute():
            path = base_dir / path
        span = _string(f"{key}.span", f.get("span", "auto"), ("auto", "mesh", "revolution"))
        sigma = _number(f"{key}.gwma_sigma_deg", f.get("gwma_sigma_deg", 0.0), nonnegative=True)
        try:
            return TabulatedStiffness.from_csv(path, span, sigma * DEG)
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
            frac = _number(f"{key}.{fld.fraction_key}", f[fld.fraction_key], positive=True)
            if frac >= 1.0:
                raise ParameterError(f"{key}.{fld.fraction_key}", frac, "must lie in (0, 1)")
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
