"""System description files (``system_models/<system>/system.toml``).

A description lists components with their parameters (engineering units in the key
names, converted to SI here), the connections between their ports, named scenarios
(faults and parameter overrides) and a ``[sources]`` table giving the origin of every
parameter.  The reference engine, the FMU co-simulation and the SSP export all read the
same file.

Overrides: ``--set KEY=VALUE`` with KEY one of
``system.<key>`` (e.g. ``system.input_speed_rpm``), ``<component>.<key>``
(e.g. ``load.torque_N_m``, ``stage2.mesh_damping_ratio``), ``<component>.pair.<key>``,
``<component>.material.<key>``, ``<component>.stiffness.<key>``, or
``fault[<i>].<key>`` for the scenario's i-th fault (e.g. ``fault[0].depth_mm``).
VALUE is read as a TOML value (number, string, true/false).
"""

from __future__ import annotations

import copy
import math
import sys
from dataclasses import dataclass
from pathlib import Path


if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

from ..base.errors import ParameterError
from ..base.fields import Field
from ..stiffness.spec import parse_spec, read_toml
from .components import Bearing, GearStage, Load, Motor, Shaft, TorqueLaw
from .system import Connection, System

RPM = 2.0 * math.pi / 60.0
DEG = math.pi / 180.0

def _keys(*fields) -> dict:
    return {f.key: f for f in fields}


_LAW_KEYS = _keys(*TorqueLaw.FIELDS)
#: Every file key of each component type and its declaration (gearcore.base.fields.Field; None:
#: handled apart), derived from the components' FIELDS.
COMPONENT_KEYS = {
    "Motor": {"type": None, **_keys(*Motor.FIELDS), **_LAW_KEYS},
    "Load": {"type": None, **_keys(*Load.FIELDS), **_LAW_KEYS},
    "Shaft": {"type": None, **_keys(*Shaft.FIELDS)},
    "Bearing": {"type": None, **_keys(*Bearing.FIELDS)},
    "GearStage": {"type": None, **_keys(*GearStage.FIELDS), "pair": None, "material": None,
                  "stiffness": None},
}
#: The ``[system]`` table: the operating speed and the run defaults (gearcore.base.fields).
SYSTEM_FIELDS = (
    Field("name", "1", "title of the system (default: its folder's name)", type="String",
          default=None, fmu=""),
    Field("description", "1", "one paragraph on the system", type="String", default="", fmu=""),
    Field("input_speed", "rad/s", "operating speed of the motor", file_unit="rpm", min=0.0,
          min_open=True, fmu=""),
    Field("duration", "s", "simulated time of a run", default=1.0, key="duration_s", min=0.0,
          min_open=True, fmu=""),
    Field("sample_rate", "Hz", "output rate of a run", default=25600.0, key="sample_rate_Hz",
          min=0.0, min_open=True, fmu=""),
    Field("settle", "s", "start-up time the analysis leaves out (a shorter run: at most half of it)",
          default=0.1, key="settle_s", min=0.0, fmu=""),
    Field("signal", "1", "the measured signal the analysis reads by default", type="String",
          default=None, fmu=""),
)
SYSTEM_KEYS = {f.key: f for f in SYSTEM_FIELDS}


def _run_defaults(system: dict) -> dict:
    return {f.name: f.from_file(system[f.key], f"system.{f.key}") if f.key in system else f.default
            for f in SYSTEM_FIELDS if f.name in ("duration", "sample_rate", "settle", "signal")}
TOP_KEYS = {"system", "components", "connections", "scenarios", "sources"}
SCENARIO_KEYS = {"description", "fault", "set", "seed_case"}


@dataclass(frozen=True)
class SystemDescription:
    """A system description file, parsed but not yet built.

    Attributes
    ----------
    path : Path
        The ``system.toml`` file.
    data : dict
        Its parsed TOML.
    """

    path: Path
    data: dict

    @property
    def name(self) -> str:
        return str(self.data["system"].get("name", self.path.parent.name))

    @property
    def scenarios(self) -> dict:
        return self.data.get("scenarios", {})

    @property
    def defaults(self) -> dict:
        """Run defaults from ``[system]``: duration, sample rate, settling time, signal (each
        checked against its declaration in :data:`SYSTEM_FIELDS`)."""
        return _run_defaults(self.data["system"])

    def defaults_for(self, scenario: str = "healthy", overrides=()) -> dict:
        """:attr:`defaults` after a scenario's ``set`` table and ``overrides`` (``--set
        system.duration_s=...`` changes the run's default as it changes the file)."""
        system = dict(self.data["system"])
        sets = dict(self.scenarios.get(scenario, {}).get("set", {}))
        sets.update(parse_override(text) for text in overrides)
        for key, value in sets.items():
            head, _, rest = key.partition(".")
            if head == "system" and rest in SYSTEM_KEYS:
                system[rest] = value
        return _run_defaults(system)

    @property
    def sources(self) -> dict:
        return self.data.get("sources", {})

    def build(self, scenario: str = "healthy", overrides=()) -> System:
        """Build the :class:`System` of a scenario with ``overrides`` (``KEY=VALUE`` texts)."""
        if scenario not in self.scenarios:
            raise ParameterError("--scenario", scenario,
                                 f"unknown; {self.name} has {', '.join(self.scenarios) or 'none'}")
        data = copy.deepcopy(self.data)
        scen = data["scenarios"][scenario]
        faults = list(scen.get("fault", []))
        sets = dict(scen.get("set", {}))
        for text in overrides:
            key, value = parse_override(text)
            sets[key] = value
        for key, value in sets.items():
            _apply_override(data, faults, key, value)
        return _build_system(data, faults, self.path)

    def parameter_keys(self) -> list:
        """Every parameter of every component, as ``component.key`` (and nested tables)."""
        keys = []
        for name, comp in self.data["components"].items():
            for k, v in comp.items():
                if k == "type":
                    continue
                if isinstance(v, dict):
                    keys += [f"{name}.{k}.{kk}" for kk in v]
                else:
                    keys.append(f"{name}.{k}")
        keys += [f"system.{k}" for k in self.data["system"] if k not in ("name", "description")]
        return keys


def load_description(path) -> SystemDescription:
    """Read ``SYSTEM_DIR/system.toml`` (or the file itself) and check its structure.

    Examples
    --------
    >>> from gearcore.dynamics.description import load_description
    >>> desc = load_description("system_models/two_stage_spur")
    >>> sorted(desc.scenarios), desc.defaults["sample_rate"]
    (['broken', 'broken_fem', 'chipped', 'chipped_fem', 'healthy'], 25600.0)
    >>> system = desc.build("chipped", ["load.torque_N_m=20"])
    >>> sorted(system.stages)
    ['stage1', 'stage2']
    """
    p = Path(path)
    if p.is_dir():
        p = p / "system.toml"
    if not p.is_file():
        raise ParameterError("SYSTEM_DIR", str(path), "must be a folder holding system.toml")
    data = read_toml(p, "SYSTEM_DIR")
    for k in data:
        if k not in TOP_KEYS:
            raise ParameterError(k, data[k], f"unknown top-level key; allowed: {', '.join(sorted(TOP_KEYS))}")
    for k in ("system", "components", "connections", "scenarios"):
        if k not in data:
            raise ParameterError(k, None, "missing from the system description")
    for k in data["system"]:
        if k not in SYSTEM_KEYS:
            raise ParameterError(f"system.{k}", data["system"][k],
                                 f"unknown key; allowed: {', '.join(sorted(SYSTEM_KEYS))}")
    for name, scen in data["scenarios"].items():
        for k in scen:
            if k not in SCENARIO_KEYS:
                raise ParameterError(f"scenarios.{name}.{k}", scen[k],
                                     f"unknown key; allowed: {', '.join(sorted(SCENARIO_KEYS))}")
    desc = SystemDescription(p, data)
    return desc


def parse_override(text: str):
    """Split ``KEY=VALUE`` and read VALUE as TOML (bare words become strings)."""
    if "=" not in text:
        raise ParameterError("--set", text, "must be KEY=VALUE, e.g. load.torque_N_m=75")
    key, _, raw = text.partition("=")
    key = key.strip()
    if not key:
        raise ParameterError("--set", text, "has an empty KEY")
    try:
        value = tomllib.loads(f"v = {raw.strip()}")["v"]
    except tomllib.TOMLDecodeError:
        value = raw.strip()
    return key, value


def _apply_override(data, faults, key, value):
    head, _, rest = key.partition(".")
    if head.startswith("fault[") and head.endswith("]"):
        try:
            i = int(head[6:-1])
        except ValueError:
            raise ParameterError("--set", key, "fault index must be an integer, e.g. fault[0].depth_mm") from None
        if not 0 <= i < len(faults):
            raise ParameterError("--set", key, f"the scenario has {len(faults)} fault(s)")
        if not rest:
            raise ParameterError("--set", key, "needs a fault key, e.g. fault[0].depth_mm")
        faults[i] = {**faults[i], rest: value}
        return
    if head == "system":
        if rest not in SYSTEM_KEYS:
            raise ParameterError("--set", key, f"unknown system key; allowed: {', '.join(sorted(SYSTEM_KEYS))}")
        data["system"][rest] = value
        return
    comps = data["components"]
    if head not in comps:
        raise ParameterError("--set", key,
                             f"unknown component {head!r}; have {', '.join(comps)}, system, fault[i]")
    table = comps[head]
    parts = rest.split(".")
    if len(parts) == 2 and parts[0] in ("pair", "material", "stiffness"):
        table = table.setdefault(parts[0], {})
        parts = parts[1:]
    if len(parts) != 1 or not parts[0]:
        raise ParameterError("--set", key, "must be component.key or component.pair.key")
    allowed = COMPONENT_KEYS.get(comps[head].get("type"), {})
    if table is comps[head] and parts[0] not in allowed:
        raise ParameterError("--set", key, f"unknown key for {comps[head].get('type')}; allowed: "
                                           f"{', '.join(k for k in allowed if k != 'type')}")
    table[parts[0]] = value


def _kwargs(name, table, kind):
    allowed = COMPONENT_KEYS[kind]
    out = {}
    for k, v in table.items():
        if k not in allowed:
            raise ParameterError(f"{name}.{k}", v, f"unknown key for {kind}; allowed: "
                                                    f"{', '.join(a for a in allowed if a != 'type')}")
        fld = allowed[k]
        if fld is not None:
            out[fld.name] = fld.from_file(v, f"{name}.{k}")
    return out


def _component_error(name, kind, err: ParameterError) -> ParameterError:
    """A library error renamed to the file key, its value in the file's unit."""
    for fld in COMPONENT_KEYS[kind].values():
        if fld is not None and fld.name == err.name:
            allowed = fld.allowed(in_file=True) if err.allowed == fld.allowed() else err.allowed
            return ParameterError(f"{name}.{fld.key}", fld.to_file(err.value), allowed)
    return ParameterError(f"{name}.{err.name}", err.value, err.allowed)


def _build_law(name, kind, kw, input_speed):
    law_kw = {k: kw.pop(k) for k in list(kw) if k in {f.name for f in TorqueLaw.FIELDS}}
    if law_kw.get("kind") in ("speed_control", "induction") and "speed" not in law_kw:
        law_kw["speed"] = input_speed
    try:
        return TorqueLaw(**law_kw)
    except ParameterError as err:
        raise _component_error(name, kind, err) from None
    except TypeError as err:  # pragma: no cover - guarded by the key check
        raise ParameterError(name, law_kw, str(err)) from None


def _build_system(data, faults, path) -> System:
    sysd = data["system"]
    if "input_speed_rpm" not in sysd:
        raise ParameterError("system.input_speed_rpm", None, "missing: the operating speed of the motor")
    input_speed = SYSTEM_KEYS["input_speed_rpm"].from_file(sysd["input_speed_rpm"],
                                                           "system.input_speed_rpm")
    stage_faults = {}
    for k, f in enumerate(faults):
        if not isinstance(f, dict) or "component" not in f:
            raise ParameterError(f"fault[{k}].component", None, "missing: the GearStage the fault is on")
        comp = f["component"]
        if data["components"].get(comp, {}).get("type") != "GearStage":
            raise ParameterError(f"fault[{k}].component", comp, "must name a GearStage component")
        stage_faults.setdefault(comp, []).append((k, {kk: vv for kk, vv in f.items() if kk != "component"}))
    components = {}
    for name, table in data["components"].items():
        if not isinstance(table, dict):
            raise ParameterError(f"components.{name}", table, "must be a table")
        kind = table.get("type")
        if kind not in COMPONENT_KEYS:
            raise ParameterError(f"{name}.type", kind, f"must be one of {', '.join(COMPONENT_KEYS)}")
        kw = _kwargs(name, table, kind)
        try:
            if kind in ("Motor", "Load"):
                law = _build_law(name, kind, kw, input_speed)
                cls = Motor if kind == "Motor" else Load
                components[name] = cls(law=law, **kw)
            elif kind == "Shaft":
                components[name] = Shaft(**kw)
            elif kind == "Bearing":
                components[name] = Bearing(**kw)
            else:
                components[name] = _build_stage(name, table, kw, stage_faults.get(name, []), path)
        except ParameterError as err:
            if err.name.startswith(name + ".") or err.name.startswith("fault["):
                raise
            raise _component_error(name, kind, err) from None
        except TypeError as err:
            raise ParameterError(name, kind, f"missing parameters: {err}") from None
    cons = []
    for k, c in enumerate(data["connections"]):
        if not isinstance(c, dict) or set(c) != {"from", "to"}:
            raise ParameterError(f"connections[{k}]", c, "must be a table with keys from and to")
        cons.append(Connection(str(c["from"]), str(c["to"])))
    return System(str(sysd.get("name", path.parent.name)), components, tuple(cons), input_speed,
                  str(sysd.get("description", "")))


def _build_stage(name, table, kw, faults, path):
    spec_data = {"pair": table.get("pair", {}), "material": table.get("material", {})}
    if "stiffness" in table:
        spec_data["stiffness"] = table["stiffness"]
    spec_data["fault"] = [f for _, f in faults]
    try:
        spec = parse_spec(spec_data, base_dir=path.parent)
    except ParameterError as err:
        nm = err.name
        if nm.startswith("fault["):
            idx = int(nm[6:nm.index("]")])
            nm = f"fault[{faults[idx][0]}]" + nm[nm.index("]") + 1:]
        else:
            nm = f"{name}.{nm}"
        raise ParameterError(nm, err.value, err.allowed) from None
    # the component's key, else its [stiffness] table's (one default: POINTS_PER_MESH)
    ppm = kw.pop("points_per_mesh", None)
    if ppm is None:
        ppm = spec.points_per_mesh
    try:
        return GearStage(spec.model(), points_per_mesh=ppm, **kw)
    except ParameterError as err:
        raise _component_error(name, "GearStage", err) from None
