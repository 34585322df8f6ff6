"""The variables of a gearcore FMU: one :class:`Var` per FMU variable, made from the
library's ``Field`` declarations (:func:`field_var`), and back (:func:`field_kwargs`).

Pure declarations (no numpy, no pythonfmu): a slave script imports them before it knows
whether the host's Python has the packages its physics needs.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

#: SI units used by the FMUs and their base-unit exponents (FMI 2.0 UnitDefinitions).
UNITS = {
    "1": {},
    "m": {"m": 1}, "m/s": {"m": 1, "s": -1}, "m/s2": {"m": 1, "s": -2},
    "rad": {"rad": 1}, "rad/s": {"rad": 1, "s": -1}, "rad/s2": {"rad": 1, "s": -2},
    "s": {"s": 1}, "kg": {"kg": 1}, "kg.m2": {"kg": 1, "m": 2},
    "N": {"kg": 1, "m": 1, "s": -2}, "N.m": {"kg": 1, "m": 2, "s": -2},
    "N/m": {"kg": 1, "s": -2}, "N.s/m": {"kg": 1, "s": -1},
    "N.m/rad": {"kg": 1, "m": 2, "s": -2, "rad": -1},
    "N.m.s/rad": {"kg": 1, "m": 2, "s": -1, "rad": -1},
    "N.m.s2/rad2": {"kg": 1, "m": 2, "rad": -2},
    "Pa": {"kg": 1, "m": -1, "s": -2}, "J": {"kg": 1, "m": 2, "s": -2}, "Hz": {"s": -1},
}

PARAMETER = "parameter"
INPUT = "input"
OUTPUT = "output"


@dataclass(frozen=True)
class Var:
    """One FMU variable.

    Attributes
    ----------
    name : str
        Structured name (``flange.phi``).
    causality : {"parameter", "input", "output"}
    type : {"Real", "Integer", "String", "Boolean"}
    start : object
        Start value (parameters and inputs; a choice's number).
    unit : str
        SI unit, a key of ``UNITS`` ("1" for dimensionless); Reals only.
    description : str
    min, max : float, optional
        Physical range (Reals and Integers).
    items : tuple of str
        The names of a choice's values (an Integer numbering them from 1).
    enum : str
        A choice's declared type (a TypeDefinitions SimpleType whose description lists them).
    """

    name: str
    causality: str
    type: str
    start: object
    unit: str
    description: str
    min: float | None = None
    max: float | None = None
    items: tuple = ()
    enum: str = ""


#: Every FMU's status output: true once the instance can only refuse steps (the reason is
#: logged), for a host to tell a refusal it may retry smaller from the end.
FAILED = Var("failed", OUTPUT, "Boolean", False, "1",
             "true once the instance cannot go on (a bad parameter, a missing host package, a "
             "failed step); the reason is logged; reset or free the instance")

_SHARED: dict = {}


def range_text(lo, hi) -> str:
    """A declared range for people: an open bound, declared as the nearest double inside it
    (gearcore.base.fields.Field.fmu_min), reads as the bound it excludes: "(0.0, 0.5)"."""
    def near(x, toward):
        y = math.nextafter(x, toward)
        return y if len(repr(y)) < len(repr(x)) else None

    if lo is None:
        left = "[-inf"
    else:
        o = near(lo, -math.inf) if isinstance(lo, float) else None
        left = f"({o}" if o is not None else f"[{lo}"
    if hi is None:
        right = "inf]"
    else:
        o = near(hi, math.inf) if isinstance(hi, float) else None
        right = f"{o})" if o is not None else f"{hi}]"
    return f"{left}, {right}"


def field_var(fld, start=None, prefix: str = "", description: str | None = None) -> Var:
    """The FMU parameter of a declared field (gearcore.base.fields.Field): name, type, SI unit,
    range and description all from the declaration; ``start`` overrides its start value."""
    if fld.enumeration and start is not None:
        start = fld.to_fmu(start)
    text = description or fld.description
    if fld.enumeration:
        from ...base.fields import enum_items
        text += f" ({enum_items(fld.choices)})"
    return Var(prefix + fld.fmu, PARAMETER, fld.fmu_type, fld.fmu_start if start is None else start,
               fld.unit, text, fld.fmu_min, fld.fmu_max, fld.choices if fld.enumeration else (), fld.enum_name)


def field_kwargs(values, fields, prefix: str = "") -> dict:
    """Library keyword arguments from the FMU values of declared fields."""
    return {f.name: f.from_fmu(values[prefix + f.fmu]) for f in fields if f.fmu}


def fmi_names(text: str, fields) -> str:
    """A library message ``field = value: ...`` with the field named as its FMU variable."""
    name, sep, rest = text.partition(" = ")
    for f in fields:
        if f.name == name and f.fmu:
            return f.fmu + sep + rest
    return text


def shared(key: str, variables) -> tuple:
    """The variable table of a kind, made once per process (one tuple however often the slave
    script runs: the entry script makes pythonfmu import it once, and so does the build)."""
    return _SHARED.setdefault(key, tuple(variables))

