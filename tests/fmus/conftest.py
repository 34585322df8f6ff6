"""Fixtures of the FMU tests: the five FMUs built once, and a thin FMPy host.

The FMUs are built from the working tree into a session temporary folder with
``gearcore.fmi.build.build_all``.  They run in this process (pythonfmu's binary uses the
running interpreter, which has gearcore imported already, so the numba kernels are
cached).  ``Slave`` wraps FMPy's low-level ``FMU2Slave``: values by variable name, the
FMU's log captured through the fmi2CallbackLogger, and the FMI call sequence
instantiate -> setupExperiment -> enterInitializationMode -> set -> exitInitializationMode.

Two pythonfmu 0.7 defects shape this harness (see the test modules for reproductions):

* Error statuses.  pythonfmu turns every Python exception raised in a slave into
  fmi2Fatal (its C++ ``handle_py_exception`` throws ``cppfmu::FatalError``); our slaves log
  the one-line reason with status fmi2Error (3) under ``logStatusError`` first.  A true
  fmi2Error return is impossible with pythonfmu 0.7: a failing
  fmi2ExitInitializationMode returns fmi2Fatal (4); a failing step returns fmi2Discard (2)
  (``do_step`` logs and returns False instead of raising).
  ``handle_py_exception`` also releases the instance's Python objects (``cleanPyObject``)
  without clearing the pointers, so any later call on a *fatal* instance -- fmi2Terminate,
  fmi2Reset, even fmi2FreeInstance -- touches freed objects and can crash the host
  (reproduced: 30 x (fatal doStep -> fmi2FreeInstance) segfaults).  FMI 2.0 forbids every
  call after fmi2Fatal anyway, so ``Slave`` abandons (never frees) an instance that
  returned fmi2Fatal; a discarded instance is freed normally.

* Module dictionary.  pythonfmu 0.7's ``findClass`` (run by every fmi2Instantiate)
  ``Py_DECREF``s the slave module's ``__dict__`` it got as a *borrowed* reference from
  ``PyModule_GetDict``.  Functions defined in the slave script hold references to that
  dict, and findClass leaks the re-executed script's classes (an MRO list it never
  releases), so each instantiation nets +(functions in the script) - 1 references.  A
  slave script without a function of its own -- ``GearcoreMotor.py`` and
  ``GearcoreLoad.py`` once were -- loses its module dict at the first
  instantiation, and the second instantiation in the process reads freed memory ("Failed
  to instantiate model", ``free(): invalid pointer`` or SIGSEGV).
  Since the FMUs run an entry script (``resources/gearcosim_Gearcore<Kind>Entry_<hash>.py``, named in
  ``slavemodule.txt``; ``bootstrap.slave_entry``) that defines no class and makes up that
  reference itself, the slave script is executed once per process and its classes are not
  leaked (``test_fmu_leak.py``).
  ``test_fmu_lifecycle.test_reinstantiation_in_a_fresh_process`` guards this in clean
  subprocesses; in this process ``pin_slave_modules`` holds extra references to the dict
  of every module pythonfmu loads, so that such a regression fails that test instead of
  crashing the whole session.
"""

from __future__ import annotations

import importlib
import itertools
import os
import subprocess
import sys
from ctypes import byref
from pathlib import Path

import pytest
from fmpy import calloc, extract, free, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (FMU2Slave, fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,
                       fmi2CallbackFunctions, fmi2CallbackLoggerTYPE)

from gearcore.fmi.build import KINDS, build_all
from fmu_choices import choice_value

try:  # FMPy's proxy formats the variadic fmi2CallbackLogger message in C
    from fmpy.logging import addLoggerProxy
except ImportError:  # pragma: no cover - older FMPy
    addLoggerProxy = None

HERE = Path(__file__).resolve().parent
_names = itertools.count()
_PINNED: list = []  # extra references to the slave modules' __dict__ (see module docstring)


def load_fmus(paths: dict, root) -> dict:
    """{kind: (model description, unzip folder)} for {kind: fmu path}."""
    root = Path(root)
    return {k: (read_model_description(str(p)), extract(str(p), str(root / k))) for k, p in paths.items()}


def pin_slave_modules(fmu_dirs: dict, references: int = 100_000) -> None:
    """Work around pythonfmu 0.7's over-released module dict (module docstring)."""
    for kind, (_, unzipdir) in fmu_dirs.items():
        resources = str(Path(unzipdir) / "resources")
        name = (Path(resources) / "slavemodule.txt").read_text().strip()  # what findClass loads
        if name not in sys.modules:
            sys.path.insert(0, resources)
            try:
                importlib.import_module(name)
            finally:
                sys.path.remove(resources)
        _PINNED.extend([sys.modules[name].__dict__] * references)


@pytest.fixture(scope="session")
def fmu_paths(tmp_path_factory) -> dict:
    """{kind: path} of the five FMUs, built once from the working tree."""
    out = tmp_path_factory.mktemp("fmus")
    built = build_all(out)
    paths = {Path(p).stem.removeprefix("Gearcore"): Path(p) for p, _ in built}
    assert sorted(paths) == sorted(KINDS)
    return paths


@pytest.fixture(scope="session")
def fmu_dirs(fmu_paths, tmp_path_factory) -> dict:
    """{kind: (model description, unzip folder)}, each FMU extracted once (modules pinned)."""
    dirs = load_fmus(fmu_paths, tmp_path_factory.mktemp("unzipped"))
    pin_slave_modules(dirs)
    return dirs


class Slave:
    """One FMU instance driven through FMPy's FMU2Slave, with its log captured."""

    def __init__(self, kind: str, fmu_dirs: dict, name: str | None = None, logging_on: bool = True):
        md, unzipdir = fmu_dirs[kind]
        self.kind = kind
        self.md = md
        self.vars = {v.name: v for v in md.modelVariables}
        self.name = name or f"{kind.lower()}{next(_names)}"
        self.log: list = []  # (status, category, message) as received by the logger
        self.failed = False  # an FMI call returned fmi2Fatal: abandoned, never called again
        self._callbacks = fmi2CallbackFunctions()  # kept referenced: the FMU calls it later
        self._callbacks.logger = fmi2CallbackLoggerTYPE(self._logger)
        self._callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        self._callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        if addLoggerProxy is not None:
            addLoggerProxy(byref(self._callbacks))
        self.fmu = FMU2Slave(guid=md.guid, unzipDirectory=unzipdir,
                             modelIdentifier=md.coSimulation.modelIdentifier, instanceName=self.name)
        self.fmu.instantiate(callbacks=self._callbacks, loggingOn=logging_on)
        self.time = 0.0
        self.alive = True

    def _logger(self, env, instance, status, category, message):
        self.log.append((status, (category or b"").decode(), (message or b"").decode()))

    def _call(self, fn, *args):
        try:
            return fn(*args)
        except FMICallException as exc:
            if exc.status >= 4:
                self.failed = True
            raise

    # --- values by name --------------------------------------------------------------
    def vr(self, name: str) -> int:
        return self.vars[name].valueReference

    def set(self, values: dict) -> None:
        """Set by name; an Integer choice takes its number or its value's name (looked up in
        the modelDescription's declared type, as a host's user interface would)."""
        for name, value in values.items():
            var = self.vars[name]
            if var.type == "Integer" and isinstance(value, str):
                value = choice_value(var, value)
            setter = {"Real": self.fmu.setReal, "Integer": self.fmu.setInteger,
                      "Boolean": self.fmu.setBoolean, "String": self.fmu.setString}[var.type]
            self._call(setter, [var.valueReference], [value])

    def get(self, *names):
        out = []
        for name in names:
            var = self.vars[name]
            getter = {"Real": self.fmu.getReal, "Integer": self.fmu.getInteger,
                      "Boolean": self.fmu.getBoolean, "String": self.fmu.getString}[var.type]
            value = self._call(getter, [var.valueReference])[0]
            out.append(value.decode() if isinstance(value, bytes) else value)
        return out[0] if len(out) == 1 else out

    # --- FMI call sequence ------------------------------------------------------------
    def initialize(self, start_values: dict | None = None, start_time: float = 0.0) -> None:
        self._call(self.fmu.setupExperiment, None, start_time)
        self._call(self.fmu.enterInitializationMode)
        self.set(start_values or {})
        self._call(self.fmu.exitInitializationMode)
        self.time = start_time

    def step(self, h: float) -> None:
        self._call(self.fmu.doStep, self.time, h)
        self.time += h

    def reset(self) -> None:
        self._call(self.fmu.reset)
        self.time = 0.0

    def free(self) -> None:
        if self.alive and not self.failed:  # a fatal instance must not be called again
            self.fmu.freeInstance()
        self.alive = False

    def messages(self, min_status: int = 3) -> str:
        return "\n".join(m for s, _, m in self.log if s >= min_status)


@pytest.fixture
def slave(fmu_dirs):
    """Factory ``slave(kind, name=None)``; every healthy instance is freed at teardown."""
    made = []

    def make(kind: str, name: str | None = None, logging_on: bool = True) -> Slave:
        s = Slave(kind, fmu_dirs, name, logging_on)
        made.append(s)
        return s

    yield make
    for s in made:
        s.free()


@pytest.fixture
def fails():
    """``fails(call, *args)``: run an FMI call that must fail; returns its status."""

    def run(call, *args) -> int:
        with pytest.raises(FMICallException) as info:
            call(*args)
        return info.value.status

    return run


@pytest.fixture(scope="session")
def run_script(fmu_paths, tmp_path_factory):
    """Run a Python script in a fresh interpreter (gearcore imported as in pytest).

    The script sees ``FMU_PATHS`` ({kind: str path}), ``Slave`` and ``load_fmus`` of this
    conftest, and a scratch folder ``SCRATCH``; returns the CompletedProcess.
    """
    counter = itertools.count()

    def run(body: str, timeout: float = 60.0) -> subprocess.CompletedProcess:
        scratch = tmp_path_factory.mktemp(f"script{next(counter)}")
        prelude = (
            "import sys\n"
            f"sys.path.insert(0, {str(HERE)!r})\n"
            "import gearcore.dynamics.coupled  # as in the pytest process\n"
            "from conftest import Slave, load_fmus\n"
            f"FMU_PATHS = {({k: str(v) for k, v in fmu_paths.items()})!r}\n"
            f"SCRATCH = {str(scratch)!r}\n"
        )
        return subprocess.run([sys.executable, "-c", prelude + body], capture_output=True, text=True,
                              timeout=timeout, cwd=scratch,
                              # TMPDIR: libcosim unpacks FMUs there; an aborted host leaves them
                              env={**os.environ, "PYTHONFAULTHANDLER": "1", "TMPDIR": str(scratch)})

    return run
