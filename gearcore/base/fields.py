"""Parameter declarations: each field of a component or fault is declared once, here in kind.

A :class:`Field` holds everything every layer needs about one parameter: the library's field
name and SI unit, the file key with its engineering unit, the FMU variable, its type, range,
default and description (docs/architecture.md, "One declaration per parameter").  The TOML
readers, the ``--set`` overrides, the FMU variable tables and modelDescription, the SSP
parameter sets, the error messages and the parameter tables in ``docs/parameters.md`` are
all derived from these declarations.

The module is pure Python (no numpy), so an FMU can build its variable table in a host
whose Python lacks numpy and still report that by name at initialisation.

Examples
--------
>>> depth = Field("depth", "m", "crack depth q", file_unit="mm", min=0.0, min_open=True)
>>> depth.key, depth.from_file(1.5, "fault[0].depth_mm")
('depth_mm', 0.0015)
>>> depth.from_file(-1, "fault[0].depth_mm")
Traceback (most recent call last):
...
gearcore.base.errors.ParameterError: fault[0].depth_mm = -1: must be a number > 0 mm
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass

from .errors import ParameterError

#: Engineering units allowed in file keys: the SI value of one unit and the SI unit.
FILE_UNITS = {
    "": (1.0, None), "mm": (1e-3, "m"), "um": (1e-6, "m"), "deg": (math.pi / 180.0, "rad"),
    "GPa": (1e9, "Pa"), "rpm": (2.0 * math.pi / 60.0, "rad/s"),
}


class _Required:
    def __repr__(self) -> str:
        return "REQUIRED"


#: Default of a field that has none: the file must give it.
REQUIRED = _Required()


def _type_name(v) -> str:
    return "a boolean" if isinstance(v, bool) else type(v).__name__


@dataclass(frozen=True)
class Field:
    """One parameter, declared once for every layer.

    Parameters
    ----------
    name : str
        Field of the library class (its value in SI).
    unit : str
        SI unit ("1": dimensionless), as written in the FMU's modelDescription.
    description : str
        One line for messages, FMU variables and documentation tables.
    type : {"Real", "Integer", "String", "RealList"}
        ("RealList": a table column given in files only, never an FMU variable)
    default : object
        Library default; :data:`REQUIRED` when the field must be given; None for an
        optional field that is absent.
    file_unit : str
        Engineering unit of the file key (a key of :data:`FILE_UNITS`).
    key : str, optional
        File key; default ``name`` with ``_<file_unit>`` appended.
    fmu : str, optional
        FMU variable name (default ``name``; "" for a field no FMU carries).
    min, max : float, optional
        Allowed range in SI (inclusive unless ``min_open`` / ``max_open``).
    min_open, max_open : bool
        The bound itself is excluded (a field that must be > min).
    allow_inf : bool
        +inf is allowed (no limit); the FMU carries it as ``inf_as``.
    choices : tuple of str
        Allowed strings (String fields).  A String field with choices selects a model: its
        FMU variable is an Integer numbering the choices from 1 in this order, of a declared
        type that lists them (OMSimulator drops String start values, and libcosim 0.11
        ignores FMI Enumeration variables altogether; every host applies Integers).  A
        String field without choices is free text (a file name).
    enum : str, optional
        Name of that declared type in the modelDescription (default: the FMU variable's last
        name part, capitalised).
    none_as : float, optional
        FMU value that stands for None (an optional Real; FMI has no empty value).
    example : object, optional
        FMU start value of a required field (FMI needs one).
    fraction_key : str, optional
        Alternative file key giving the value as a fraction of a geometric reference.
    per_gear : {"", "either", "both"}
        A value per gear of a pair: files give one number for both gears ("either") or
        the list ``[pinion, gear]`` ("either" or "both"); the library holds the tuple
        (pinion, gear); the FMU has ``pinion.<fmu>`` and ``gear.<fmu>``.
    """

    name: str
    unit: str
    description: str
    type: str = "Real"
    default: object = REQUIRED
    file_unit: str = ""
    key: str | None = None
    fmu: str | None = None
    min: float | None = None
    max: float | None = None
    min_open: bool = False
    max_open: bool = False
    allow_inf: bool = False
    inf_as: float | None = None
    choices: tuple = ()
    none_as: float | None = None
    example: object = None
    fraction_key: str | None = None
    per_gear: str = ""
    enum: str = ""

    def __post_init__(self):
        if self.key is None:
            object.__setattr__(self, "key", f"{self.name}_{self.file_unit}" if self.file_unit else self.name)
        if self.fmu is None:
            object.__setattr__(self, "fmu", "" if self.type == "RealList" else self.name)
        if self.file_unit not in FILE_UNITS:
            raise ValueError(f"{self.name}: unknown file unit {self.file_unit!r}")

    # --- units ----------------------------------------------------------------------
    @property
    def scale(self) -> float:
        """SI value of one file unit."""
        return FILE_UNITS[self.file_unit][0]

    @property
    def required(self) -> bool:
        return self.default is REQUIRED

    def to_file(self, value):
        """An SI value in the file's unit (for messages and written files)."""
        if self.per_gear and isinstance(value, tuple):
            return [self.to_file(v) for v in value]
        if self.type == "Real" and isinstance(value, (int, float)) and not isinstance(value, bool):
            return round(value / self.scale, 12)
        if self.type == "RealList" and isinstance(value, (tuple, list)):
            return [round(v / self.scale, 12) for v in value]
        return value

    # --- checks ---------------------------------------------------------------------
    def allowed(self, in_file: bool = False) -> str:
        """What is accepted, in SI or in the file's unit."""
        if self.type == "String":
            if not self.choices:
                return "must be a string"
            return f"must be one of {', '.join(repr(c) for c in self.choices)}"
        if in_file and self.file_unit:
            unit = self.file_unit
        else:
            unit = "" if self.unit == "1" else self.unit
        scale = self.scale if in_file else 1.0
        what = {"Integer": "an integer", "RealList": "a list of numbers"}.get(self.type, "a number")
        fmt = lambda x: f"{x / scale:.6g}" + (f" {unit}" if unit else "")
        lo, hi = self.min, self.max
        inf = " (inf: no limit)" if self.allow_inf else ""
        if lo is not None and hi is not None:
            return (f"must be {what} in {'(' if self.min_open else '['}{fmt(lo)}, "
                    f"{fmt(hi)}{')' if self.max_open else ']'}")
        if lo is not None:
            return f"must be {what} {'>' if self.min_open else '>='} {fmt(lo)}{inf}"
        if hi is not None:
            return f"must be {what} {'<' if self.max_open else '<='} {fmt(hi)}"
        return f"must be {what}" + (f" ({unit})" if unit else "")

    def _ok(self, v, scale: float, slack: float = 0.0) -> bool:
        if self.type == "String":
            return isinstance(v, str) and (not self.choices or v in self.choices)
        if self.type == "RealList":
            return isinstance(v, (tuple, list)) and all(self._ok_number(x, scale, slack) for x in v)
        if self.type == "Integer" and not isinstance(v, numbers.Integral):
            return False
        return self._ok_number(v, scale, slack)

    def _ok_number(self, v, scale: float, slack: float = 0.0) -> bool:
        # numbers.Real admits numpy's scalars too (they register with the ABCs) without
        # importing numpy here; a bool is not a number for a parameter
        if isinstance(v, bool) or not isinstance(v, numbers.Real):
            return False
        x = float(v) * scale
        if not math.isfinite(x) and not (self.allow_inf and x == math.inf):
            return False
        # exact in SI (FMU values, library objects: the declared range is the enforced one);
        # from a file, a relative slack so a value at a bound survives the unit conversion
        tol = slack * abs(x)
        if self.min is not None and (x < self.min - tol or (self.min_open and x <= self.min)):
            return False
        if self.max is not None and (x > self.max + tol or (self.max_open and x >= self.max)):
            return False
        return True

    def check(self, value, name: str | None = None) -> None:
        """Raise :class:`ParameterError` (named ``name`` or the field) unless the SI value is allowed."""
        if value is None and self.default is None:
            return
        if self.per_gear and isinstance(value, (tuple, list)) and len(value) == 2:
            for g, v in zip(("pinion", "gear"), value):
                if not self._ok(v, 1.0):
                    raise ParameterError(f"{g}.{name or self.name}", v, self.allowed())
            return
        if not self._ok(value, 1.0):
            raise ParameterError(name or self.name, value, self.allowed())

    def from_file(self, raw, name: str):
        """The SI value of a file entry ``raw`` under key ``name``, checked in the file's unit
        (a per-gear field: the tuple (pinion, gear))."""
        if self.per_gear:
            two = (f"a list of two {'integers' if self.type == 'Integer' else 'numbers'} [pinion, gear], "
                   f"each {self.allowed(in_file=True).removeprefix('must be ')}")
            if isinstance(raw, list):
                if len(raw) != 2:
                    raise ParameterError(name, raw, f"must be {two}")
                return tuple(self._one_from_file(x, f"{name}[{i}]") for i, x in enumerate(raw))
            if self.per_gear == "both":
                raise ParameterError(name, raw, f"must be {two}")
            x = self._one_from_file(raw, name)
            return (x, x)
        return self._one_from_file(raw, name)

    def _one_from_file(self, raw, name: str):
        if not self._ok(raw, self.scale, 1e-12):
            raise ParameterError(name, raw, self.allowed(in_file=True))
        if self.type == "Real":
            return float(raw) * self.scale
        if self.type == "RealList":
            return tuple(float(x) * self.scale for x in raw)
        return int(raw) if self.type == "Integer" else raw

    # --- FMU ------------------------------------------------------------------------
    @property
    def enumeration(self) -> bool:
        """True for a model-selecting choice, carried by the FMU as an Integer 1..n."""
        return self.type == "String" and bool(self.choices)

    @property
    def fmu_type(self) -> str:
        """FMI type of the FMU variable: "Integer" for a choice, else :attr:`type`."""
        return "Integer" if self.enumeration else self.type

    @property
    def enum_name(self) -> str:
        """Name of a choice's declared type in the modelDescription ("" for other fields)."""
        if not self.enumeration:
            return ""
        if self.enum:
            return self.enum
        last = (self.fmu or self.name).rsplit(".", 1)[-1]
        return "".join(w.capitalize() for w in last.split("_"))

    @property
    def fmu_start(self):
        """Start value of the FMU variable."""
        if self.default is None:
            return self.none_as
        value = self.example if self.default is REQUIRED else self.default
        return self.to_fmu(value) if self.enumeration and value is not None else value

    # FMI's min and max are inclusive: an open bound is declared as the nearest double inside
    # it, so the declared range is exactly the enforced one
    @property
    def fmu_min(self):
        if self.enumeration:
            return 1
        if self.min is None:
            return None
        lo = math.nextafter(self.min, math.inf) if self.min_open else self.min
        return lo if self.none_as is None else min(lo, self.none_as)

    @property
    def fmu_max(self):
        if self.enumeration:
            return len(self.choices)
        if self.max is None:
            return None
        return math.nextafter(self.max, -math.inf) if self.max_open else self.max

    def to_fmu(self, value):
        """The FMU value of a library value (None -> ``none_as``)."""
        if value is None:
            return self.none_as
        if self.inf_as is not None and value == math.inf:
            return self.inf_as
        if self.enumeration:
            return self.choices.index(value) + 1
        return {"Real": float, "Integer": int}.get(self.type, str)(value)

    def from_fmu(self, value):
        """The library value of an FMU value (``none_as`` -> None, ``inf_as`` or above -> inf)."""
        if self.enumeration:  # choices 1..n; anything else is left for check() to name
            ok = isinstance(value, numbers.Integral) and not isinstance(value, bool)
            return self.choices[value - 1] if ok and 1 <= value <= len(self.choices) else value
        if self.none_as is not None and value == self.none_as:
            return None
        if self.inf_as is not None and value >= self.inf_as:
            return math.inf
        return value


def check_number(name: str, value, unit: str = "", *, min: float | None = None,
                 max: float | None = None, min_open: bool = False, max_open: bool = False,
                 integer: bool = False, allow_inf: bool = False):
    """The one number check of gearcore: ``value`` as a float (an int if ``integer``), or a
    :class:`~gearcore.base.errors.ParameterError` "name = value: must be ...".

    For a number that is not a declared parameter (a function argument, a command-line
    option); a parameter is checked by its :class:`Field`.  The rules are the fields': a
    bool is not a number, NaN and infinity are refused unless ``allow_inf``.

    Examples
    --------
    >>> check_number("fs", 25600, "Hz", min=0.0, min_open=True)
    25600.0
    >>> check_number("--duration", -1.0, "s", min=0.0, min_open=True)
    Traceback (most recent call last):
    ...
    gearcore.base.errors.ParameterError: --duration = -1.0: must be a number > 0 s
    """
    fld = Field(name, unit or "1", "", type="Integer" if integer else "Real", min=min, max=max,
                min_open=min_open, max_open=max_open, allow_inf=allow_inf)
    fld.check(value, name)
    return int(value) if integer else float(value)


def enum_items(choices) -> str:
    """The FMU numbering of a choice, for people: "1 spur, 2 helical, 3 bevel"."""
    return ", ".join(f"{i} {c}" for i, c in enumerate(choices, 1))


def check_fields(obj, fields) -> None:
    """Check every declared field of a parameter object (for ``__post_init__``)."""
    for f in fields:
        f.check(getattr(obj, f.name))


def markdown_table(fields, *, fmu_prefix: str = "", kinds: dict | None = None) -> str:
    """A documentation table of declared fields: file key, FMU variable, SI unit, default,
    range, description (``kinds``: field name -> the kinds that use it)."""
    rows = ["| file key | FMU variable | SI unit | default | allowed | description |",
            "|---|---|---|---|---|---|"]
    for f in fields:
        if f.required:
            default = "required"
        elif f.default is None:
            default = "none" + (f" (FMU: {f.none_as:g})" if f.none_as is not None else "")
        elif f.type == "Real":
            default = f"{f.to_file(f.default):g} {f.file_unit}".strip()
        elif f.type == "RealList":
            default = "[]"
        else:
            default = repr(f.default) if f.type == "String" else str(f.default)
        allowed = f.allowed(in_file=True).removeprefix("must be ")
        desc = f.description + (f" ({', '.join(kinds[f.name])})" if kinds and f.name in kinds else "")
        key = f"`{f.key}`" + (f" or `{f.fraction_key}`" if f.fraction_key else "") \
            + (" (number or [pinion, gear])" if f.per_gear == "either" else " ([pinion, gear])" if f.per_gear else "")
        if not f.fmu:
            fmu = "(file only)"
        elif f.per_gear:
            fmu = f"`{fmu_prefix}pinion.{f.fmu}`, `{fmu_prefix}gear.{f.fmu}`"
        else:
            fmu = f"`{fmu_prefix}{f.fmu}`"
        if f.enumeration and f.fmu:
            fmu += f" (Integer: {enum_items(f.choices)})"
        rows.append(f"| {key} | {fmu} | {f.unit} | {default} | {allowed} | {desc} |")
    return "\n".join(rows) + "\n"
