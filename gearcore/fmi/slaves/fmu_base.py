"""Shared machinery of the gearcore FMUs (pythonfmu slaves).

Every FMU declares its variables once (name, causality, variability, type, start, SI unit,
description, range); this base class registers them with pythonfmu, adds what pythonfmu
0.7 leaves out of modelDescription.xml (UnitDefinitions with base-unit exponents, units,
min/max, InitialUnknowns), checks inputs and parameters with one clear logged message
(fmi2Error, never a crash of the host), and saves the whole internal state for
fmi2GetFMUstate / fmi2SetFMUstate.  The physics lives in gearcore; a slave only maps
variables to gearcore objects and calls them.
"""

from __future__ import annotations

import math
import sys
import weakref
from dataclasses import dataclass
from pathlib import Path
from xml.etree.ElementTree import Element, SubElement


def _private_cache() -> Path | None:
    """The user's own cache folder for the stable gearcore copy, or None if it is not safe.

    ``$XDG_CACHE_HOME/gearcosim`` (default ``~/.cache/gearcosim``), created with mode 0700; used
    only when it and its parent belong to this user and nobody else can write to them, so no
    other local user can plant code that the FMU would import.
    """
    import os
    import stat

    base = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache")
    root = base / "gearcosim"
    try:
        root.mkdir(mode=0o700, parents=True, exist_ok=True)
        uid = os.getuid()
        for d in (base, root):
            st = d.lstat()
            if stat.S_ISLNK(st.st_mode) or st.st_uid != uid or st.st_mode & (stat.S_IWGRP | stat.S_IWOTH):
                return None
    except OSError:
        return None
    return root


def _tree_hash(folder: Path) -> str:
    """Hash of every file under ``folder`` but those in ``__pycache__`` folders (which the
    cached copy never reads Python bytecode from, :func:`_source_only_hook`): any other file
    added or changed, a planted ``.pyc`` beside a source included, changes it."""
    import hashlib

    h = hashlib.sha256()
    for f in sorted(folder.rglob("*")):
        if "__pycache__" in f.relative_to(folder).parts or not f.is_file():
            continue
        h.update(f.relative_to(folder).as_posix().encode() + b"\0")
        h.update(f.read_bytes())
    return h.hexdigest()


def _source_only_hook(root: Path):
    """A ``sys.path_hooks`` entry for the cached copy under ``root``: its modules are compiled
    from their checked ``.py`` sources only; bytecode (``__pycache__/*.pyc``, a sourceless
    ``.pyc``) is never read there, and none is written."""
    from importlib.machinery import FileFinder, SourceFileLoader

    class SourceOnly(SourceFileLoader):
        def get_code(self, fullname):
            path = self.get_filename(fullname)
            return self.source_to_code(self.get_data(path), path)

        def set_data(self, path, data, *, _mode=0o666):
            pass

    prefix = str(root)

    def hook(path):
        if path == prefix or path.startswith(prefix + "/"):
            return FileFinder(path, (SourceOnly, [".py"]))
        raise ImportError("not the cached gearcore")

    return hook


def _stable_gearcore() -> None:
    """Import the bundled gearcore from a fixed folder, so numba's cache outlives the FMU.

    A host unpacks the FMU into a new temporary folder every run, and numba keys its
    on-disk cache on the source path: the GearMesh kernel would compile anew (about 20 s)
    each time.  The bundled package is therefore copied once into the user's private cache
    (:func:`_private_cache`) as ``fmu2-<content hash>/gearcore`` and imported from there,
    after checking that the copy's content (every file, :func:`_tree_hash`) still hashes to
    its name, from its sources only (:func:`_source_only_hook`: no bytecode file there is
    ever read, so none can be planted).  A gearcore the host has
    already imported (a Python host with gearcosim installed) is used as it is; without a
    safe cache the bundled copy on the resources path is imported.
    """
    if "gearcore" in sys.modules:
        return
    try:
        import shutil
        import tempfile

        here = Path(__file__).resolve().parent
        bundled = here / "gearcore"
        root = _private_cache()
        if not bundled.is_dir() or root is None:
            return
        digest = _tree_hash(bundled)
        target = root / f"fmu2-{digest[:16]}"
        if not (target / "gearcore" / "__init__.py").is_file():
            staging = Path(tempfile.mkdtemp(prefix="staging-", dir=root))
            shutil.copytree(bundled, staging / "gearcore",
                            ignore=shutil.ignore_patterns("__pycache__"), copy_function=shutil.copy2)
            try:
                staging.rename(target)  # atomic: a concurrent host either wins or finds it done
            except OSError:
                shutil.rmtree(staging, ignore_errors=True)
        if _tree_hash(target / "gearcore") != digest:
            return  # changed since it was written: use the bundled copy
        if str(target) not in sys.path:
            sys.path_hooks.insert(0, _source_only_hook(target))
            sys.path_importer_cache.pop(str(target), None)
            sys.path.insert(0, str(target))
    except Exception:  # any trouble: the bundled copy on the resources path still works
        return


_stable_gearcore()

from gearcore.dynamics.components import ROTOR_INERTIA, TorqueLaw  # pure declarations
from pythonfmu import Boolean, DefaultExperiment, Fmi2Causality, Fmi2Slave, Fmi2Variability, Integer, Real, String
from pythonfmu.enums import Fmi2Initial, Fmi2Status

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
        from gearcore.base.fields import enum_items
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
    script runs: :func:`slave_entry` makes pythonfmu run it once, and so does the build)."""
    return _SHARED.setdefault(key, tuple(variables))


#: The entry scripts' namespaces, one reference per execution (see :func:`slave_entry`).
_ENTRY_NAMESPACES: list = []


def slave_entry(module: str, namespace: dict, name: str | None = None) -> type:
    """The slave class ``module.name`` (``name`` defaults to ``module``), for the FMU's entry script.

    pythonfmu 0.7's ``findClass`` (``PySlaveInstance.cpp``), run by every fmi2Instantiate:

    1. inserts the resources folder at ``sys.path[0]`` (a new entry every time);
    2. imports the module named in ``resources/slavemodule.txt`` (cached after the first),
       then compiles that module's file again and executes it with the module's ``__dict__``
       as globals and a fresh dict as locals;
    3. for every class in those locals takes ``PySequence_List(cls.__mro__)`` and the repr of
       each base, and never releases them: each class the script defines is kept forever,
       with its methods, their freshly compiled code objects and its class dict (8-41 KB an
       instantiation: 1000 cycles of GearMesh left 1001 GearcoreGearMesh classes and 32 MB
       more RSS over the last 800; benchmarks/bench_leak.py);
    4. fetches the class by name from the module (the first import's class, not the new one)
       and ``Py_DECREF``s the module's ``__dict__``, a borrowed reference: one reference lost
       per instantiation, made up until now only by the leaked classes' methods (whose
       globals it is).  A script whose classes define no function loses its namespace at
       its first instantiation and the host crashes at the second (the "stub slave"
       segfault that Motor and Load scripts without a function of their own caused).

    So the script pythonfmu runs is a three-line entry (``resources/gearcosim_Gearcore<Kind>Entry_<hash>.py``,
    written by ``gearcore/fmi/build.py``; every module name inside the FMU is build-specific) that only binds the real slave class, imported once
    per process, under its name: each re-execution then makes no class (what stays is the MRO
    list of the existing class and five repr strings, about 1 KB), and pins the entry's
    namespace once here, exactly the reference that findClass then drops.  The duplicates
    of ``sys.path[0]`` (the folder pythonfmu just inserted) are removed, so sys.path stays
    flat; the first occurrence wins an import anyway, so this changes no lookup.
    """
    import importlib

    _ENTRY_NAMESPACES.append(namespace)
    if sys.path:
        first = sys.path[0]
        if first in sys.path[1:]:
            sys.path[1:] = [p for p in sys.path[1:] if p != first]
    return getattr(importlib.import_module(module), name or module)


_TYPES = {"Real": Real, "Integer": Integer, "String": String, "Boolean": Boolean}


def _finite_tree(x, depth: int = 0) -> bool:
    """True if ``x`` (a decoded internal state) holds only finite numbers, strings and None,
    in lists and string-keyed dicts nested at most 16 deep."""
    if depth > 16:
        return False
    if x is None or isinstance(x, (bool, str)):
        return True
    if isinstance(x, (int, float)):
        return math.isfinite(x)
    if isinstance(x, list):
        return all(_finite_tree(y, depth + 1) for y in x)
    if isinstance(x, dict):
        return all(isinstance(k, str) and _finite_tree(y, depth + 1) for k, y in x.items())
    return False


class SharedValues:
    """The Real, Integer and Boolean values of one instance, shared with the guard shim.

    The shim (gearcore/fmi/native/fmi2guard.c, "values without Python") serves the host's
    fmi2Get* and fmi2Set* from this block; the slave reads its inputs (and parameters) from
    it when a call enters Python and writes its outputs back before returning.  Layout: a
    64-byte header (magic, nvars, header size, then the int32 flags ``bound``, ``stepless``,
    ``failed``, ``unchecked``, ``stale``), then per value reference ``real`` (float64),
    ``lo`` and ``hi`` (float64: the range a Real input must lie in to need no check),
    ``ival`` (int32: Integers and Booleans), ``fed`` and ``type`` (bytes).

    Parameters
    ----------
    address : int
        The block's address, as the shim offers it (``sys._gearcosim_shared``).
    variables : dict
        pythonfmu's ``vars`` (value reference -> variable) and ``decls``, the declared
        :class:`Var` by name.
    """

    BOUND, STEPLESS, FAILED, UNCHECKED, STALE = 4, 5, 6, 7, 8
    TYPES = {"Real": 0, "Integer": 1, "Boolean": 2, "String": 3}

    def __init__(self, address: int, variables: dict, decls: dict):
        import ctypes

        if ctypes.string_at(address, 8) != b"GCSHARE1":
            raise ValueError("not a shared block")
        n, header = (ctypes.c_uint32 * 2).from_address(address + 8)
        if n != max(variables, default=-1) + 1:
            raise ValueError("another variable table")

        def view(offset, ctype, count, fmt):
            return memoryview((ctype * count).from_address(address + offset)).cast("B").cast(fmt)

        self.flags = view(0, ctypes.c_int32, header // 4, "i")
        self.real = view(header, ctypes.c_double, n, "d")
        self.lo = view(header + 8 * n, ctypes.c_double, n, "d")
        self.hi = view(header + 16 * n, ctypes.c_double, n, "d")
        self.ival = view(header + 24 * n, ctypes.c_int32, n, "i")
        self.fed = view(header + 28 * n, ctypes.c_uint8, n, "B")
        types = bytes(view(header + 29 * n, ctypes.c_uint8, n, "B"))
        for vr, var in variables.items():
            if types[vr] != self.TYPES[decls[var.name].type]:
                raise ValueError("another variable table")
        self._keep = address
        self.array = None  # numpy's view of real, made when a fast step needs it


class GearcoreSlave(Fmi2Slave):
    """Base of the gearcore FMUs: declared variables, checks, state, conformant XML."""

    VARIABLES: tuple = ()

    @classmethod
    def all_variables(cls) -> tuple:
        """The kind's variables and the ``failed`` status output every kind has."""
        return cls.VARIABLES + (FAILED,)
    #: True for compliances: outputs follow the inputs at once (direct feedthrough), and the
    #: slave has no state of its own (a step changes no output).
    FEEDTHROUGH = False
    #: Outputs of a feedthrough kind that depend on the parameters only (set at initialisation).
    PARAMETER_OUTPUTS: tuple = ()
    author = "gearcosim"
    license = "MIT"
    from gearcore import __version__ as version  # the one version string
    #: 0.1 s at the seed 004 sampling rate (25.6 kHz communication step).
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=0.1, step_size=1.0 / 25600)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.values = {}
        self._unchecked = True
        self._initialized = False
        self._failure = ""
        self._dirty = True
        self._real_inputs = [(v.name, v.unit, v.min, v.max) for v in self.all_variables()
                             if v.causality == INPUT and v.type == "Real"]
        for v in self.all_variables():
            self.values[v.name] = v.start
            causality = {PARAMETER: Fmi2Causality.parameter, INPUT: Fmi2Causality.input,
                         OUTPUT: Fmi2Causality.output}[v.causality]
            variability = Fmi2Variability.fixed if v.causality == PARAMETER else Fmi2Variability.continuous
            if v.type != "Real" and v.causality != PARAMETER:
                variability = Fmi2Variability.discrete
            kw = dict(causality=causality, variability=variability, description=v.description,
                      getter=self._getter(v))
            if v.causality != OUTPUT:
                kw["setter"] = self._setter(v)
            else:
                kw["initial"] = Fmi2Initial.calculated
            self.register_variable(_TYPES[v.type](v.name, **kw), nested=False)
        self._real_names = {vr: var.name for vr, var in self.vars.items() if isinstance(var, Real)}
        self._real_outputs = tuple(v.name for v in self.all_variables() if v.causality == OUTPUT and v.type == "Real")
        # inputs only: parameters go through the generic setter (locked after initialisation).
        # Per value reference: the name and the range a value must lie in to need no check at
        # the next step (finite, within the declared min and max): one chained comparison
        # is False for nan, +-inf and a value out of range alike.
        big = sys.float_info.max
        declared = {v.name: v for v in self.VARIABLES}
        self._settable = {vr: (v.name, -big if v.min is None else v.min, big if v.max is None else v.max)
                          for vr, v in ((vr, declared.get(var.name)) for vr, var in self.vars.items())
                          if v is not None and v.causality == INPUT and v.type == "Real"}
        # feedthrough outputs that follow the inputs (the others, a compliance's c and d,
        # depend on the parameters only and are written at initialisation)
        fixed = set(self.PARAMETER_OUTPUTS)
        self._fed = frozenset(vr for vr, var in self.vars.items()
                              if var.causality == Fmi2Causality.output and var.name not in fixed)
        self._shared = None
        self._fast = {}  # step size -> the fast step's arguments (see _arm_fast)
        self._bind_shared()

    # --- values shared with the guard shim -----------------------------------------------
    def _bind_shared(self):
        """Take the block the guard shim offers this instance (SharedValues), if any: the
        shim then serves the host's value calls from it.  Without a shim (the build, a test
        in Python) or with a block that does not fit, the values stay in ``self.values``
        only and the shim forwards every call."""
        import threading
        from operator import itemgetter

        table = getattr(sys, "_gearcosim_shared", None)
        address = table.pop(threading.get_ident(), None) if isinstance(table, dict) else None
        if not address:
            return
        decls = {v.name: v for v in self.all_variables()}
        try:
            sh = SharedValues(address, self.vars, decls)
        except ValueError:
            return
        by_vr = sorted((vr, decls[var.name]) for vr, var in self.vars.items())
        kinds = {"Real": sh.real, "Integer": sh.ival, "Boolean": sh.ival}

        def group(select):
            """(names, getter of their values, the views and value references)"""
            rows = [(v.name, vr, v.type) for vr, v in by_vr if v.type in kinds and select(v)]
            return rows

        self._sh_inputs = group(lambda v: v.causality == INPUT)
        self._sh_settable = group(lambda v: v.causality != OUTPUT)
        self._sh_outputs = group(lambda v: v.causality == OUTPUT and v.name != "failed")
        self._sh_failed = next(vr for vr, v in by_vr if v.name == "failed")
        real_in = [(n, vr) for n, vr, t in self._sh_inputs if t == "Real"]
        self._sh_real_in = (tuple(n for n, _ in real_in),
                            # two spare items: a tuple even for one input (zip stops at the names)
                            itemgetter(*[vr for _, vr in real_in], 0, 0) if real_in else None)
        self._sh_other_in = [(n, vr, t) for n, vr, t in self._sh_inputs if t != "Real"]
        self._sh_real_out = [(n, vr) for n, vr, t in self._sh_outputs if t == "Real"]
        self._sh_other_out = [(n, vr, t) for n, vr, t in self._sh_outputs if t != "Real"]
        for vr, (name, lo, hi) in self._settable.items():
            sh.lo[vr], sh.hi[vr] = lo, hi
        for vr in self._fed if self.FEEDTHROUGH else ():
            sh.fed[vr] = 1
        self._shared = sh
        self._push_all()
        f = sh.flags
        # a step that changes nothing: a compliance whose outputs follow the inputs when read
        f[sh.STEPLESS] = int(self.FEEDTHROUGH and type(self).step is GearcoreSlave.step)
        f[sh.BOUND] = 1

    def _pull(self, rows):
        """Values of ``rows`` (name, vr, type) from the block into ``self.values``."""
        sh, values = self._shared, self.values
        real, ival = sh.real, sh.ival
        for name, vr, t in rows:
            values[name] = real[vr] if t == "Real" else (ival[vr] != 0 if t == "Boolean" else ival[vr])

    def _pull_inputs(self):
        """The inputs the host set, into ``self.values`` (a step, a fed output's refresh)."""
        sh = self._shared
        names, get = self._sh_real_in
        if get is not None:
            self.values.update(zip(names, get(sh.real)))
        if self._sh_other_in:
            self._pull(self._sh_other_in)
        if sh.flags[sh.UNCHECKED]:
            self._unchecked = True
        self._dirty = True

    def _pull_all(self):
        """Every value of the block into ``self.values``: the parameters and inputs the host
        set, and the outputs a fast step wrote (see :meth:`_fast_step`)."""
        sh = self._shared
        self._pull(self._sh_settable)
        self._pull(self._sh_outputs)
        if sh.flags[sh.UNCHECKED]:
            self._unchecked = True
        self._dirty = True

    def _push_outputs(self):
        """Outputs and the status flags into the block, as the host will get them."""
        sh, values = self._shared, self.values
        real = sh.real
        for name, vr in self._sh_real_out:
            real[vr] = values[name]
        for name, vr, t in self._sh_other_out:
            sh.ival[vr] = int(values[name])
        failed = bool(self._failure)
        sh.ival[self._sh_failed] = failed
        f = sh.flags
        f[sh.FAILED] = failed
        f[sh.UNCHECKED] = int(self._unchecked)

    def _push_all(self):
        sh, values = self._shared, self.values
        for name, vr, t in self._sh_settable:
            if t == "Real":
                sh.real[vr] = values[name]
            else:
                sh.ival[vr] = int(values[name])
        self._push_outputs()
        sh.flags[sh.STALE] = 0

    # --- variables ---------------------------------------------------------------------
    # The getters and setters pythonfmu keeps in self.vars reach the instance through a weak
    # reference (or only through self.values): a closure over self would make every
    # instance a reference cycle, which fmi2FreeInstance (pythonfmu drops its one reference)
    # does not free; it would wait, with its model, for the next full garbage collection
    # (RSS then grows for hundreds of instantiate/free cycles before it levels).
    def _getter(self, var: Var):
        name = var.name
        me = weakref.ref(self)
        if name == "failed":
            return lambda: bool(me()._failure)
        if var.causality == OUTPUT and self.FEEDTHROUGH and name not in self.PARAMETER_OUTPUTS:
            def get_value():
                s = me()
                if s._dirty and s._initialized and not s._failure:
                    s._refresh()
                return s.values[name]
            return get_value
        values = self.values  # never rebound: updated in place
        return lambda: values[name]

    def _setter(self, var: Var):
        me = weakref.ref(self)

        def set_value(value):
            s = me()
            if var.causality == PARAMETER and s._initialized:
                s.log(f"{var.name}: a parameter cannot change after initialization",
                      Fmi2Status.warning)
                return
            s.values[var.name] = value
            s._dirty = True
            s._unchecked = True
        return set_value

    def __getitem__(self, name):
        return self.values[name]

    # Fast paths for the calls a master makes every step: pythonfmu's generic versions go
    # through a lambda and a type check per variable.
    def get_real(self, vrs):
        if self._shared is not None:  # the shim forwards a fed output read after an input changed
            self._pull_inputs()
            try:
                return self._get_real(vrs)
            finally:
                self._push_outputs()
                self._shared.flags[SharedValues.STALE] = 0
        return self._get_real(vrs)

    def _get_real(self, vrs):
        # a compliance's outputs are computed when one that follows the inputs is read
        if self._dirty and self.FEEDTHROUGH and self._initialized and not self._failure \
                and not self._fed.isdisjoint(vrs):
            self._refresh()
        names, values = self._real_names, self.values
        try:
            return [values[names[vr]] for vr in vrs]
        except KeyError:
            return super().get_real(vrs)  # raises pythonfmu's TypeError for a non-Real

    def set_real(self, vrs, reals):
        settable, values = self._settable, self.values
        for vr, x in zip(vrs, reals):
            entry = settable.get(vr)
            if entry is None:  # a parameter, an output, an unknown reference
                self._unchecked = True
                return super().set_real(vrs, reals)  # the generic checks and messages
            name, lo, hi = entry
            values[name] = x
            if not lo <= x <= hi:  # nan, +-inf or out of range
                self._unchecked = True  # checked at the next step, refused with its name
        self._dirty = True

    def _refresh(self):
        try:
            self.update_outputs()
        except Exception as exc:  # a non-finite input: logged, outputs kept
            self._failure = self._message(exc)
            self.log(self._failure, Fmi2Status.error)
        else:
            self._check_outputs("the inputs")
        self._dirty = False

    def _check_outputs(self, cause: str) -> bool:
        """Log (fmi2Error) a non-finite Real output, e.g. an overflow from huge finite inputs;
        the guard shim refuses to return it.  True if every output is finite."""
        values = self.values
        # one sum in the common case; it is not finite if any term is not (or on an overflow
        # of the sum itself, which the loop then tells apart)
        if math.isfinite(sum([values[n] for n in self._real_outputs])):
            return True
        problem = self._nonfinite_outputs()
        if problem is None:
            return True
        self.log(f"{self.__class__.__name__} {self.instance_name}: {problem} is not finite: {cause} "
                 "put the model out of its range", Fmi2Status.error)
        return False

    # --- FMI calls ---------------------------------------------------------------------
    def exit_initialization_mode(self):
        # A bad parameter (or a package missing from the host) is logged as one line with
        # status fmi2Error (the guard shim passes it on even with logging off), sets the
        # output "failed", and every step is then refused (fmi2Discard, after which
        # fmi2Terminated is true: FMPy's simulate stops there with this message).  Not
        # raising: pythonfmu 0.7 would turn an exception into fmi2Fatal and drop the message,
        # and an fmi2Error from fmi2ExitInitializationMode makes libcosim abort its host.
        if self._shared is not None:
            self._pull_all()
            self._fast = {}
            try:
                self._exit_initialization_mode()
            finally:
                self._push_all()
            return
        self._exit_initialization_mode()

    def _exit_initialization_mode(self):
        try:
            self._check_parameters()
            self._check_inputs()
            self.build()
            self._initialized = True
            self.update_outputs()
        except Exception as exc:
            self._failure = self._message(exc)
            self.log(self._failure, Fmi2Status.error)

    def do_step(self, current_time: float, step_size: float) -> bool:
        if self._shared is None:
            return self._do_step(current_time, step_size)
        fast = self._fast.get(step_size)
        if fast is not None and not self._failure and not self._shared.flags[SharedValues.UNCHECKED]:
            done = self._fast_step(fast)
            if done is not None:
                return done
        self._pull_all()
        try:
            ok = self._do_step(current_time, step_size)
        finally:
            self._push_outputs()
        if not ok:
            self._fast = {}
        else:
            # one entry per step size: libcosim's nanosecond clock alternates two (39062 and
            # 39063 ns for 1/25600 s), each with its own sub-step and sensor coefficients
            if len(self._fast) >= 4:
                self._fast = {}
            armed = self._arm_fast(step_size)
            if armed is not None:
                self._fast[step_size] = armed
        return ok

    # --- the fast step ---------------------------------------------------------------------
    # A body's step with the block bound, once a step of the same size went through the
    # Python path: gearcore.dynamics.kernel.port_step reads the inputs from the block, steps
    # and writes the outputs there, in one compiled call.  What it cannot decide (another
    # stiffness or damping: maybe another sub-step count; a diverged step; an input the
    # shim found out of range) goes through the Python path above, which gives the same
    # result and message as without the block; the equivalence is tested
    # (tests/fmus/test_fmu_shared_values.py).
    def fast_model(self):
        """The body's model (a gearcore.dynamics.coupled.CoupledModel), or None: no fast step."""
        return None

    def fast_ports(self) -> list:
        """Per DOF of :meth:`fast_model`, the input names of its port (as :func:`read_ports`)."""
        return []

    def fast_outputs(self) -> list:
        """(output name, what, index) for every Real output a step writes, as
        ``update_outputs`` writes it (what: gearcore.dynamics.kernel OUT_*)."""
        return []

    def _arm_fast(self, step):
        """The arguments of the fast step for steps of ``step`` s, or None (not a body, not
        bound, or the Python path still has work the fast step does not do)."""
        m = self.fast_model()
        if m is None or self._failure or self._unchecked or getattr(self, "_warned", True) is False:
            return None
        import numpy as np

        from gearcore.dynamics import kernel as K

        kr = m.kernel
        sub = m._sub
        if m.sensor_cutoff and m._sos_h is None:
            return None
        vr_of = {var.name: vr for vr, var in self.vars.items()}
        ports = self.fast_ports()
        in_map = np.full((len(ports), 7), -1, dtype=np.int64)
        for i, names in enumerate(ports):
            in_map[i, :len(names)] = [vr_of[x] for x in names]
        rows = [(vr_of[name], what, index) for name, what, index in self.fast_outputs()]
        if {r[0] for r in rows} - {vr_of[n] for n in self._real_outputs}:
            return None
        out_map = np.array(rows, dtype=np.int64).reshape(-1, 3)
        n = len(ports)
        sh = self._shared
        if sh.array is None:
            sh.array = np.frombuffer(sh.real, dtype=np.float64)
        args = (sh.array, in_map, out_map, kr.spr_k[:n].copy(), kr.spr_c[:n].copy(), m.law_sources,
                bool(m.sensor_cutoff), m.y, m.time, step, step / sub, sub, *kr._args, *m._sensor.view(0),
                *m._rec.view(0), np.empty_like(m.y), np.empty_like(kr.f_z))
        # the arrays as one argument (kernel.port_step_packed): numba then unboxes one array
        # a call instead of 46; ``args`` keeps the memory its addresses point to alive
        packed = K.pack_port_arrays([a for a in args if isinstance(a, np.ndarray)])
        if packed is not None:
            return (step, K.port_step_packed, (packed, args[5], args[6], step, step / sub, sub, kr.n), m, args)
        return (step, K.port_step, args, m, None)

    def _fast_step(self, fast):
        """The fast step; None when the Python path must take it (nothing has changed)."""
        from gearcore.dynamics.kernel import PORT_CHANGED, PORT_NONFINITE, PORT_OK

        step, port_step, args, m, arrays = fast
        if arrays is not None:
            p, law_sources, filtered, step, h, sub, n = args
            code = port_step(p, law_sources, filtered, m.time, step, h, sub, n)
        else:
            code = port_step(*(args[:8] + (m.time,) + args[9:]))
        if code == PORT_OK:
            m.time += step
            return True
        if code != PORT_NONFINITE:
            return None  # nothing changed (a diverged step is put back): the Python path
        m.time += step  # as the Python path: the step is done, its outputs are not finite
        self._pull_all()
        try:
            if self._check_outputs("the step"):
                return True
            self._failure = f"{self.__class__.__name__} {self.instance_name}: a non-finite output"
            return False
        finally:
            self._push_outputs()
            self._fast = {}

    def _do_step(self, current_time: float, step_size: float) -> bool:  # noqa: C901
        # A failed step logs one line (status fmi2Error) and returns False, which pythonfmu
        # reports as fmi2Discard: raising would make it fmi2Fatal, and pythonfmu 0.7's fatal
        # path can leave the host's interpreter unstable afterwards.  A refused step (too
        # large, too stiff, diverging) leaves the state as it was: a smaller step may follow.
        StepRefused = _step_refused()
        if self._failure:  # after a failed initialisation or step the state is not usable
            self.log(f"{self._failure} (the instance cannot step; reset or re-instantiate it)",
                     Fmi2Status.error)
            return False
        try:
            self._check_inputs()
            if not (math.isfinite(step_size) and step_size > 0):
                raise StepRefused(f"communication step = {step_size!r}: must be a finite number > 0 s")
            self.step(current_time, step_size)
            if not self.FEEDTHROUGH:  # a compliance's outputs follow its inputs: computed when read
                self.update_outputs()
                if not self._check_outputs("the step"):
                    self._failure = f"{self.__class__.__name__} {self.instance_name}: a non-finite output"
                    return False
        except StepRefused as exc:
            self.log(self._message(exc) + " (step refused; the instance is unchanged)", Fmi2Status.error)
            return False
        except Exception as exc:
            self._failure = self._message(exc)
            self.log(self._failure, Fmi2Status.error)
            return False
        return True

    def _message(self, exc) -> str:
        text = str(exc).strip().splitlines()
        return f"{self.__class__.__name__} {self.instance_name}: {text[0] if text else type(exc).__name__}"

    def _check_inputs(self):
        # every input set through the generic setter, or non-finite through the fast path,
        # sets _unchecked; the fast path checks finiteness as values arrive
        if not self._unchecked:
            return
        from gearcore.base.errors import StepRefused

        values = self.values
        for name, unit, lo, hi in self._real_inputs:
            x = values[name]
            if not (isinstance(x, (int, float)) and math.isfinite(x)):
                raise StepRefused(f"input {name} = {x!r}: must be a finite number ({unit})")
            if (lo is not None and x < lo) or (hi is not None and x > hi):
                raise StepRefused(f"input {name} = {x!r}: must lie in [{lo}, {hi}] {unit}")
        self._unchecked = False

    def _check_parameters(self):
        """Every parameter within its declared range (the modelDescription's min and max)."""
        for v in self.VARIABLES:
            if v.causality != PARAMETER or v.type not in ("Real", "Integer"):
                continue
            x = self.values[v.name]
            ok = isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)
            if v.items:
                if not (ok and x in range(1, len(v.items) + 1)):
                    named = ", ".join(f"{i} ({n})" for i, n in enumerate(v.items, 1))
                    raise ValueError(f"{v.name} = {x!r}: must be one of {named}")
                continue
            if v.type == "Integer":
                ok = ok and float(x).is_integer()
            if not ok:
                raise ValueError(f"{v.name} = {x!r}: must be a finite {'integer' if v.type == 'Integer' else 'number'}")
            if (v.min is not None and x < v.min) or (v.max is not None and x > v.max):
                unit = "" if v.unit == "1" else f" {v.unit}"
                raise ValueError(f"{v.name} = {x!r}: must lie in {range_text(v.min, v.max)}{unit}")

    # --- for subclasses ------------------------------------------------------------------
    def build(self):
        """Create the gearcore objects from the parameters (raise on a bad one)."""

    def step(self, t: float, h: float):
        """Advance the internal state from t to t + h."""

    def update_outputs(self):
        """Write the output values from the internal state."""

    def internal_state(self):
        """Everything beyond the registered variables needed to resume (JSON-able)."""
        return None

    def restore_internal_state(self, state):
        pass

    def require(self, ok: bool, name: str, value, allowed: str):
        """Raise a one-line parameter error naming the FMU variable."""
        if not ok:
            raise ValueError(f"{name} = {value!r}: {allowed}")

    # --- FMU state ---------------------------------------------------------------------
    def _get_fmu_state(self):
        # legal in every state from instantiation on: before build() there is no model yet
        if self._shared is not None:  # what the host set since the last call into Python
            self._pull_all()
        internal = self.internal_state() if self._initialized and not self._failure else None
        return {"values": dict(self.values), "initialized": self._initialized,
                "failure": self._failure, "internal": internal}

    def _set_fmu_state(self, state):
        # legal on a fresh or reset instance too: rebuild the model from the saved parameters
        # first, then restore its internal state.  A state is checked as the inputs are (every
        # variable of this kind, of its type, finite; the parameters in range once initialised)
        # and applied all or nothing: one that does not fit is logged at fmi2Error, which the
        # guard shim returns, and the instance is left as it was (raising would be fmi2Fatal)
        if self._shared is not None:  # restoring the instance as it is now, should it be refused
            self._pull_all()
            self._fast = {}  # the model may be rebuilt: its arrays are new
        problem = self._state_problem(state)
        if problem is None:
            saved, values = dict(self.__dict__), dict(self.values)
            try:
                self._apply_state(state)
                problem = self._nonfinite_outputs()
            except Exception as exc:
                problem = self._message(exc)
            if problem is not None:
                self.__dict__.clear()
                self.__dict__.update(saved)
                self.values.clear()  # the same dict: the getters hold it
                self.values.update(values)
        if problem is not None:
            self.log(f"{self.__class__.__name__} {self.instance_name}: fmi2SetFMUstate: {problem}: not a "
                     "state of this FMU (refused; the instance is unchanged)", Fmi2Status.error)
        elif self._shared is not None:
            self._push_all()

    def _apply_state(self, state):
        self.values.update(state["values"])
        self._initialized = state["initialized"]
        self._failure = state["failure"]
        self._dirty = True
        self._unchecked = True
        if self._initialized and not self._failure:
            self.build()
            if state["internal"] is not None:
                self.restore_internal_state(state["internal"])
            self.update_outputs()
            self._dirty = False

    def _state_problem(self, state) -> str | None:
        """Why ``state`` is not one this kind wrote (None if it may be): its shape, and every
        value as the setters and :meth:`_check_parameters` would take it."""
        keys = {"values", "initialized", "failure", "internal"}
        if not isinstance(state, dict) or set(state) != keys:
            return "the state is not a mapping of " + ", ".join(sorted(keys))
        values = state["values"]
        if not isinstance(state["initialized"], bool) or not isinstance(state["failure"], str):
            return "initialized must be true or false and failure a string"
        if not isinstance(values, dict) or set(values) != set(self.values):
            return "its variables are not this kind's"
        for v in self.all_variables():
            x = values[v.name]
            if v.type == "Real":
                ok = isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)
            elif v.type == "Integer":
                ok = isinstance(x, int) and not isinstance(x, bool) and -2**31 <= x < 2**31
            elif v.type == "Boolean":
                ok = isinstance(x, bool)
            else:
                ok = isinstance(x, str) and len(x.encode("utf-8", "surrogatepass")) <= 4096
            if not ok:
                return f"{v.name} = {x!r:.60}: not a {v.type} value this FMU takes"
        if state["initialized"] and not state["failure"]:
            current = dict(self.values)
            try:
                self.values.update(values)
                self._check_parameters()
            except ValueError as exc:
                return str(exc)
            finally:
                self.values.clear()
                self.values.update(current)
        internal = state["internal"]
        if internal is not None and not (state["initialized"] and not state["failure"]):
            return "an internal state without an initialised model"
        if not _finite_tree(internal):
            return "its internal state holds a non-finite or non-numeric value"
        return None

    def _nonfinite_outputs(self) -> str | None:
        """The first Real output that is not finite, as ``name = value`` (None: all finite)."""
        values = self.values
        for name in self._real_outputs:
            x = values[name]
            if not math.isfinite(x):
                return f"output {name} = {x!r}"
        return None

    @staticmethod
    def _fmu_state_from_bytes(state: bytes):
        # pythonfmu would turn an exception here into fmi2Fatal: an unreadable payload becomes a
        # state that fmi2SetFMUstate refuses (_state_problem)
        import json

        try:
            return json.loads(bytes(state).decode("utf-8"))
        except Exception:
            return None

    # --- model description ----------------------------------------------------------------
    def to_xml(self, model_options=dict()):
        root = super().to_xml(model_options)
        used = sorted({v.unit for v in self.all_variables() if v.type == "Real"})
        units = Element("UnitDefinitions")
        for u in used:
            el = SubElement(units, "Unit", name=u)
            SubElement(el, "BaseUnit", {k: str(e) for k, e in UNITS[u].items()})
        children = list(root)
        pos = next(i for i, c in enumerate(children) if c.tag == "CoSimulation") + 1
        root.insert(pos, units)
        # A choice is an Integer of a declared type listing its values, not an FMI Enumeration:
        # libcosim 0.11 ignores Enumeration variables (its SSP parameters never reach them)
        enums = {}
        for v in self.all_variables():
            if v.items and enums.setdefault(v.enum, v.items) != v.items:
                raise ValueError(f"{v.name}: type {v.enum} declared with other values {enums[v.enum]}")
        if enums:  # FMI 2.0: TypeDefinitions follows UnitDefinitions
            from gearcore.base.fields import enum_items

            types = Element("TypeDefinitions")
            for name, items in sorted(enums.items()):
                simple = SubElement(types, "SimpleType", name=name, description=enum_items(items))
                SubElement(simple, "Integer", min="1", max=str(len(items)))
            root.insert(pos + 1, types)
        by_name = {v.name: v for v in self.all_variables()}
        for sv in root.find("ModelVariables"):
            var = by_name[sv.get("name")]
            typed = sv[0]
            if var.items:
                typed.set("declaredType", var.enum)
            if var.type == "Real":
                typed.set("unit", var.unit)
                if typed.get("start") is not None:
                    # pythonfmu writes 16 significant digits, which can round a start value
                    # past its declared bound (90 deg as 1.570796326794897 > 1.5707963267948966)
                    typed.set("start", repr(float(var.start)))
            if var.min is not None:
                typed.set("min", repr(float(var.min)) if var.type == "Real" else str(int(var.min)))
            if var.max is not None:
                typed.set("max", repr(float(var.max)) if var.type == "Real" else str(int(var.max)))
        structure = root.find("ModelStructure")
        outputs = structure.find("Outputs")
        if outputs is not None:
            if not self.FEEDTHROUGH:
                # bodies: outputs are states of the step, not direct functions of inputs
                for unknown in outputs:
                    unknown.set("dependencies", "")
            initial = SubElement(structure, "InitialUnknowns")
            for unknown in outputs:
                SubElement(initial, "Unknown", index=unknown.get("index"))
        return root


# --- coupling ports (shared by the body FMUs) ---------------------------------------------
# docs/architecture.md, "Coupling": a body computes the force of the compliance at a port
# from its own state, the compliance's stiffness and damping (inputs c, d) and the far end's
# communicated motion (phi_far, w_far, a_far at time t_far), so no stale force enters.  An
# explicit torque or force input is used only where c = d = 0.

COUPLING_HINT = ("connect the compliance's stiffness and damping outputs to {p}.c and {p}.d and the "
                 "far body's {far} to {p}.phi_far, {p}.w_far, {p}.a_far, {p}.t_far")


def rotational_port_vars(p, what, tau_start=0.0):
    """Input and output variables of a rotational coupling port ``p`` (a flange of ``what``)."""
    return (
        Var(f"{p}.tau", INPUT, "Real", tau_start, "N.m", f"explicit torque on the {what}, held over the step; used only when {p}.c = {p}.d = 0"),
        Var(f"{p}.c", INPUT, "Real", 0.0, "N.m/rad", f"stiffness of the shaft at this flange (> 0: the {what} computes the shaft torque itself from the far end's motion)", 0.0),
        Var(f"{p}.d", INPUT, "Real", 0.0, "N.m.s/rad", "damping of the shaft at this flange", 0.0),
        Var(f"{p}.phi_far", INPUT, "Real", 0.0, "rad", "rotation of the shaft's far end (the other body's flange phi)"),
        Var(f"{p}.w_far", INPUT, "Real", 0.0, "rad/s", "speed of the shaft's far end"),
        Var(f"{p}.a_far", INPUT, "Real", 0.0, "rad/s2", "angular acceleration of the shaft's far end"),
        Var(f"{p}.t_far", INPUT, "Real", 0.0, "s", "time at which phi_far, w_far, a_far hold (the other body's flange t)"),
        Var(f"{p}.phi", OUTPUT, "Real", 0.0, "rad", f"rotation of the {what} (positive when driven)"),
        Var(f"{p}.w", OUTPUT, "Real", 0.0, "rad/s", f"speed of the {what}"),
        Var(f"{p}.a", OUTPUT, "Real", 0.0, "rad/s2", f"angular acceleration of the {what}"),
        Var(f"{p}.t", OUTPUT, "Real", 0.0, "s", "time at which phi, w, a hold (connect to the far body's t_far)"),
        Var(f"{p}.tau_coupling", OUTPUT, "Real", 0.0, "N.m", f"torque of the connected shaft (or the explicit torque) on the {what} now"),
    )


def _step_refused():
    """gearcore.base.errors.StepRefused, imported once (gearcore is bundled or the host's)."""
    global _STEP_REFUSED
    if _STEP_REFUSED is None:
        from gearcore.base.errors import StepRefused
        _STEP_REFUSED = StepRefused
    return _STEP_REFUSED


_STEP_REFUSED = None


def require_packages(missing) -> None:
    """Raise a one-line error naming the package the host's Python lacks (an ImportError kept
    from the slave's import), so the host sees it in the log instead of a bare failure."""
    if missing is None:
        return
    name = getattr(missing, "name", None) or str(missing)
    raise ValueError(f"the host's Python ({sys.executable}, {sys.version.split()[0]}) cannot import "
                     f"{name!r} ({missing}); the FMU needs numpy, scipy and numba installed there "
                     "(documentation/externalDependencies.txt)")


def sensor_variable(cutoff=7680.0):
    """The sensor-filter parameter of a body FMU (the reference engine's sensor model)."""
    return Var("sensor_cutoff", PARAMETER, "Real", cutoff, "Hz",
               "cutoff of the sensor model on the measured outputs: a causal 6th-order Butterworth "
               "run at every RK4 sub-step on each output's mean over the sub-step, so that sampling "
               "them does not alias (gearcore's reference engine applies the same); 0.3 x your "
               "sample rate, 0 for plain point values, else at least 1 Hz (a step whose RK4 "
               "sub-step h has cutoff x h < 1e-6 is refused: the filter would be singular)", 0.0)


def measured_port_vars(p, what):
    return (
        Var(f"{p}.w_measured", OUTPUT, "Real", 0.0, "rad/s", f"speed of the {what} through the sensor filter (for sampling)"),
        Var(f"{p}.a_measured", OUTPUT, "Real", 0.0, "rad/s2", f"angular acceleration of the {what} through the sensor filter (for sampling)"),
    )


def read_ports(values, ports, force, stiffness, damping, anchor):
    """Fill the coupling arrays of a body's DOFs from the port inputs (in place: the body
    model's :attr:`~gearcore.dynamics.coupled.CoupledModel.ports`).

    ``ports`` holds per DOF the input names (f, c, d) of a translation or
    (tau, c, d, phi_far, w_far, a_far, t_far) of a rotation.
    """
    for i, names in enumerate(ports):
        k = values[names[1]]
        c = values[names[2]]
        stiffness[i] = k
        damping[i] = c
        if k != 0.0 or c != 0.0:
            force[i] = 0.0
            if len(names) > 3:
                anchor[i, 0] = values[names[6]]
                anchor[i, 1] = values[names[3]]
                anchor[i, 2] = values[names[4]]
                anchor[i, 3] = values[names[5]]
            else:
                anchor[i] = 0.0  # bearing: the housing is fixed
        else:
            force[i] = values[names[0]]
            anchor[i] = 0.0


def coupling_warnings(slave, ports, far_names):
    """One logged warning per port whose wiring cannot couple stably or is ambiguous."""
    from pythonfmu.enums import Fmi2Status

    v = slave.values
    for names, far in zip(ports, far_names):
        p = names[0].rsplit(".", 1)[0]
        k, c, f = v[names[1]], v[names[2]], v[names[0]]
        if k == 0.0 and c == 0.0:
            if f != 0.0:
                slave.log(f"{slave.instance_name}: {p} is coupled explicitly ({names[0]} only, {p}.c = {p}.d = 0): "
                          f"stable only for a soft element at a small step; for any step "
                          + COUPLING_HINT.format(p=p, far=far), Fmi2Status.warning)
        else:
            if f != 0.0:
                slave.log(f"{slave.instance_name}: {names[0]} = {f!r} is ignored: {p}.c or {p}.d is set, so the "
                          f"{p} computes the compliance force itself", Fmi2Status.warning)
            if len(names) > 3 and all(v[n] == 0.0 for n in names[3:]):
                slave.log(f"{slave.instance_name}: {p}.c is set but {p}.phi_far, w_far, a_far, t_far are all 0: "
                          + COUPLING_HINT.format(p=p, far=far), Fmi2Status.warning)


# --- rotor bodies (Motor and Load FMUs) --------------------------------------------------
# One base for both slaves.  (While pythonfmu 0.7 re-executed the slave scripts themselves,
# a slave class without methods of its own crashed the host at its second instantiation;
# the entry script, slave_entry, removed that cause.)

#: The FMU offers no "curve" law: a torque-speed table has no place among scalar parameters.
LAWS = "constant_torque | speed_control | induction | polynomial"
_LAW = next(f for f in TorqueLaw.FIELDS if f.fmu == "law")
_ROTOR_PORT = ("flange.tau", "flange.c", "flange.d", "flange.phi_far", "flange.w_far", "flange.a_far",
               "flange.t_far")


def rotor_variables(inertia, law, torque, speed, role):
    """Variables of a rotor FMU (role: 'driving' for the Motor, 'resisting' for the Load);
    the parameters from the Motor / Load and TorqueLaw declarations, with these start values."""
    starts = {"law": law, "torque": torque, "speed": speed, "kp": 1.0, "ki": 10.0, "torque_limit": 1.0e6}
    return (
        field_var(ROTOR_INERTIA, inertia),
        *[field_var(f, starts.get(f.fmu), description=f"{role} {f.description}, one of {LAWS}" if f.fmu == "law" else None)
          for f in TorqueLaw.FIELDS if f.fmu],
        Var("flange.phi_start", PARAMETER, "Real", 0.0, "rad", "initial rotation"),
        Var("flange.w_start", PARAMETER, "Real", speed, "rad/s", "initial speed"),
        sensor_variable(),
        *rotational_port_vars("flange", "rotor"),
        *measured_port_vars("flange", "rotor"),
        Var("law_torque", OUTPUT, "Real", 0.0, "N.m", f"{role} torque of the law (through the sensor filter)"),
    )


class RotorSlave(GearcoreSlave):
    """A rotor body FMU (Motor, Load): J w' = SIGN T_law(w) + tau_shaft (gearcore RotorModel);
    a subclass gives its VARIABLES (:func:`rotor_variables`) and SIGN."""

    SIGN = 1.0

    def build(self):
        try:
            from gearcore.dynamics.coupled import RotorModel
        except ImportError as exc:
            require_packages(exc)

        v = self.values
        self.require(_LAW.from_fmu(v["law"]) != "curve", "law", v["law"],
                     f"the FMU offers {LAWS} (a torque-speed curve has no table input here)")
        try:
            law = TorqueLaw(**field_kwargs(v, TorqueLaw.FIELDS))
            ROTOR_INERTIA.check(v["inertia"])
        except ValueError as exc:
            raise ValueError(fmi_names(str(exc), TorqueLaw.FIELDS)) from None
        self.body = RotorModel(v["inertia"], law, self.SIGN)
        self.body.set_state([v["flange.phi_start"]], [v["flange.w_start"]])
        self._warned = False
        read_ports(v, (_ROTOR_PORT,), *self.body.ports)
        self.body.couple_ports()
        self.body.set_sensor(v["sensor_cutoff"])

    def step(self, t, h):
        if not self._warned:
            self._warned = True
            coupling_warnings(self, [_ROTOR_PORT], ["flange phi, w, a, t"])
        read_ports(self.values, (_ROTOR_PORT,), *self.body.ports)
        self.body.advance_ports(h)

    def update_outputs(self):
        v = self.values
        b = self.body
        v["flange.phi"], v["flange.w"] = float(b.q[0]), float(b.v[0])
        v["flange.a"] = float(b.acceleration[0])
        v["flange.t"] = b.time
        v["flange.tau_coupling"] = b.coupling_force(0)
        sens = b.sensor
        v["flange.w_measured"] = float(sens.y[0, 1])
        v["flange.a_measured"] = float(sens.acc[0, 0])
        v["law_torque"] = float(sens.src[0, 0])

    # the fast step (GearcoreSlave._arm_fast): update_outputs, declared
    def fast_model(self):
        return self.body

    def fast_ports(self):
        return [_ROTOR_PORT]

    def fast_outputs(self):
        from gearcore.dynamics import kernel as K

        return [("flange.phi", K.OUT_Q, 0), ("flange.w", K.OUT_V, 0), ("flange.a", K.OUT_ACC, 0),
                ("flange.t", K.OUT_TIME, 0), ("flange.tau_coupling", K.OUT_COUPLING, 0),
                ("flange.w_measured", K.OUT_SENSOR_Y, 1), ("flange.a_measured", K.OUT_SENSOR_ACC, 0),
                ("law_torque", K.OUT_SENSOR_SRC, 0)]

    def internal_state(self):
        return {"model": self.body.snapshot()}

    def restore_internal_state(self, s):
        self.body.restore(s["model"])
