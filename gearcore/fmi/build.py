"""Build the gearcore FMUs with pythonfmu: reproducible, skipped when up to date.

The slave scripts ship inside the package (``gearcore/fmi/slaves/Gearcore<Kind>.py``, unique
module and class names so that several kinds load in one process, and ``bootstrap.py``), so an
installed wheel builds FMUs from any folder.  The FMU bundles the script, the bootstrap, an
entry script, the ``gearcore`` modules the slaves import (the slave framework
``gearcore.fmi.framework`` and the physics, traced over every kind, so no CLI, plotting,
master or builder, and FMUs of one build loaded into one process share one complete copy) and
pythonfmu's own Python files in ``resources/`` (so it needs only Python with numpy, scipy and
numba), pythonfmu's binaries, and ``documentation/`` (index.html generated from the declared
variables, with ``fmus/<Kind>/README.md`` of a checkout, and externalDependencies.txt).
The FMU's own binary ``binaries/linux64/Gearcore<Kind>.so`` is the FMI 2.0 guard shim
(``gearcore/fmi/native/fmi2guard.c``, compiled at ``pip install``): it enforces the FMI 2.0
state machine, checks every call against ``resources/guard.txt`` (the GUID and the variable
table, written here from the modelDescription.xml) and forwards to pythonfmu's binary,
shipped as ``resources/pythonfmu-export.so``; after a fatal pythonfmu call it never touches
that instance again.  The archive is reproducible: fixed entry order and dates, and a
GUID and generation date derived from the content hash, so an unchanged source gives a
byte-identical FMU and is not rebuilt.
"""

from __future__ import annotations

import hashlib
import html
import importlib.util
import sys
import uuid
import zipfile
from pathlib import Path
from xml.dom.minidom import parseString
from xml.etree.ElementTree import fromstring, tostring

PACKAGE = Path(__file__).resolve().parents[1]          # the gearcore package
SLAVES = Path(__file__).resolve().parent / "slaves"    # the slave scripts, package data
ROOT = PACKAGE.parent
#: fmus/ of a source checkout: each kind's README (documentation notes) and reference output
FMU_DOCS = ROOT / "fmus"
from ..base.choices import KINDS  # noqa: E402
_FIXED_DATE = (1980, 1, 1, 0, 0, 0)


def _default_fmu_dir() -> Path:
    """``build/fmus`` of a source checkout, else the user's cache (an installed wheel)."""
    import os

    from gearcore import __version__

    if (ROOT / "pyproject.toml").is_file() and (ROOT / "system_models").is_dir():
        return ROOT / "build" / "fmus"
    base = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache")
    return base / "gearcosim" / f"fmus-{__version__}"


#: Where ``gearcosim run --engine fmi`` keeps the FMUs it builds (an artifact, not committed).
DEFAULT_FMU_DIR = _default_fmu_dir()


def _imported_modules(kind: str) -> list:
    """The gearcore modules the slave of ``kind`` imports, building its model included
    (traced in a child interpreter, so the FMU bundles only those)."""
    import json
    import subprocess

    code = (
        "import json, sys\n"
        f"sys.path[:0] = [{str(SLAVES)!r}, {str(ROOT)!r}]\n"
        f"import Gearcore{kind} as m\n"
        f"s = m.Gearcore{kind}(instance_name='trace', resources={str(SLAVES)!r})\n"
        "s.exit_initialization_mode()\n"
        "print(json.dumps(sorted(v.__file__ for k, v in sys.modules.items()\n"
        "                        if k.split('.')[0] == 'gearcore' and getattr(v, '__file__', None))))\n")
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=str(SLAVES))
    if res.returncode != 0:
        raise RuntimeError(f"tracing the imports of Gearcore{kind} failed: {res.stderr.strip()[-400:]}")
    files = [Path(f) for f in json.loads(res.stdout.strip().splitlines()[-1])]
    return sorted(f for f in files if PACKAGE in f.parents)


_TRACED: dict = {}


def _gearcore_files(kind: str) -> list:
    """:func:`_imported_modules`, cached per process and on disk by the package's content."""
    if kind in _TRACED:
        return _TRACED[kind]
    import json

    h = hashlib.sha256()
    for f in sorted(PACKAGE.rglob("*.py")):
        if "__pycache__" not in f.parts:
            h.update(f.relative_to(PACKAGE).as_posix().encode())
            h.update(f.read_bytes())
    cache = Path(__file__).resolve().parent / "__pycache__" / f"slave-imports-{kind}-{h.hexdigest()[:16]}.json"
    try:
        files = [PACKAGE / f for f in json.loads(cache.read_text())]
    except (OSError, ValueError):
        files = _imported_modules(kind)
        try:
            cache.parent.mkdir(exist_ok=True)
            cache.write_text(json.dumps([f.relative_to(PACKAGE).as_posix() for f in files]))
        except OSError:  # a read-only install traces every time
            pass
    _TRACED[kind] = files
    return files


def guard_binary() -> Path:
    """The compiled FMI 2.0 guard shim (``gearcore.fmi.native._fmi2guard``).

    It is built by ``pip install`` (setup.py), not here: a machine that builds FMUs need not
    have a C compiler.  It is located without importing it (it is not a Python module).
    """
    spec = importlib.util.find_spec("gearcore.fmi.native._fmi2guard")
    if spec is None or not spec.origin or not Path(spec.origin).is_file():
        raise RuntimeError("the FMI guard shim gearcore.fmi.native._fmi2guard is not compiled: "
                           "reinstall gearcosim (python -m pip install -e .) with a C compiler, "
                           "or run python setup.py build_ext --inplace")
    return Path(spec.origin)


def _bundled_gearcore() -> list:
    """The gearcore modules any slave imports: the union over every kind, so FMUs of one build
    loaded into one process (where the first one's gearcore serves them all) find every module
    they need, and share one cached copy and one numba cache (bootstrap._stable_gearcore)."""
    from ..base.choices import KINDS

    return sorted({f for k in KINDS for f in _gearcore_files(k)})


def _sources(kind: str) -> list:
    files = [SLAVES / f"Gearcore{kind}.py", SLAVES / "bootstrap.py"]
    return files + _bundled_gearcore()


def boot_module() -> str:
    """The name ``bootstrap.py`` has inside the FMUs: build-specific (its content's hash), so
    that it cannot collide with a host's own top-level module of that name (instantiation then
    imported the host's), while the FMUs of one build loaded into one process share it
    (docs/architecture.md, "pythonfmu workarounds")."""
    digest = hashlib.sha256((SLAVES / "bootstrap.py").read_bytes()).hexdigest()[:12]
    return f"gearcosim_bootstrap_{digest}"


def slave_module(kind: str) -> str:
    """The name of the slave script ``Gearcore<kind>.py`` inside the FMU: build-specific, as
    :func:`boot_module`, so that a host's own top-level module ``Gearcore<kind>`` cannot
    stand in for it."""
    digest = hashlib.sha256(slave_script(kind)).hexdigest()[:12]
    return f"gearcosim_Gearcore{kind}_{digest}"


def entry_module(kind: str) -> str:
    """The name of the entry script inside the FMU (``resources/slavemodule.txt``), build-specific."""
    digest = hashlib.sha256(entry_script(kind)).hexdigest()[:12]
    return f"gearcosim_Gearcore{kind}Entry_{digest}"


def slave_script(kind: str) -> bytes:
    """``resources/<slave_module(kind)>.py``: the slave script, which imports only gearcore
    (the framework and the physics) and the standard library."""
    return (SLAVES / f"Gearcore{kind}.py").read_bytes()


def entry_script(kind: str) -> bytes:
    """``resources/<entry_module(kind)>.py``, the module pythonfmu's binary loads (slavemodule.txt).

    pythonfmu 0.7 re-executes that module's file at every fmi2Instantiate and keeps every
    class the execution makes, and over-releases the module's namespace once each time
    (docs/architecture.md, "pythonfmu workarounds"): the entry therefore imports the
    bootstrap first, defines no class, only binds the slave class imported once from
    ``Gearcore<kind>.py`` (``bootstrap.slave_entry``), and makes up that reference.
    """
    slave = f"gearcosim_Gearcore{kind}_{hashlib.sha256(slave_script(kind)).hexdigest()[:12]}"
    return (f'"""pythonfmu\'s entry for Gearcore{kind} (written by gearcore/fmi/build.py): run at every\n'
            f'fmi2Instantiate, it binds the class of {slave}.py, imported once (bootstrap.slave_entry)."""\n'
            f"from {boot_module()} import slave_entry\n"
            f'Gearcore{kind} = slave_entry("{slave}", globals(), "Gearcore{kind}")\n').encode()


def source_hash(kind: str) -> str:
    """Hash of everything that goes into the FMU of ``kind`` (sources, the shim, pythonfmu)."""
    import pythonfmu

    h = hashlib.sha256()
    for f in _sources(kind):
        h.update(str(f.relative_to(PACKAGE)).encode())
        h.update(f.read_bytes())
    h.update(entry_script(kind))
    h.update(guard_binary().read_bytes())  # a rebuilt shim rebuilds the FMUs
    h.update(pythonfmu.__version__.encode())
    h.update(_python_record())  # another Python (or environment) rebuilds them too
    return h.hexdigest()


_RECORD: list = []


def _python_record() -> bytes:
    """:func:`python_record`, once per process."""
    if not _RECORD:
        _RECORD.append(python_record())
    return _RECORD[0]


def _slave_class(kind: str):
    script = SLAVES / f"Gearcore{kind}.py"
    for p in (str(SLAVES), str(ROOT)):
        if p not in sys.path:
            sys.path.insert(0, p)
    spec = importlib.util.spec_from_file_location(f"Gearcore{kind}", script)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return getattr(module, f"Gearcore{kind}")


def _version() -> str:
    from gearcore import __version__
    return __version__


def model_description(kind: str, digest: str = "") -> bytes:
    """modelDescription.xml of ``kind`` (pretty-printed UTF-8)."""
    cls = _slave_class(kind)
    instance = cls(instance_name="build", resources=str(SLAVES))
    instance.guid = uuid.uuid5(uuid.NAMESPACE_URL, f"gearcosim/{kind}/{digest}")
    # the slaves save their whole internal state (gearcore.fmi.framework.slave, _get_fmu_state), JSON-serialisable
    root = instance.to_xml({"canGetAndSetFMUstate": True, "canSerializeFMUstate": True})
    root.set("generationTool", f"gearcosim {_version()} with pythonfmu")
    root.set("generationDateAndTime", "2026-01-01T00:00:00Z")  # fixed: reproducible builds
    return parseString(tostring(root, "UTF-8")).toprettyxml(encoding="UTF-8")


def guard_table(md: bytes) -> bytes:
    """resources/guard.txt: the GUID, then ``vr type causality variability name`` per variable.

    The guard shim checks the host's GUID and every get/set against it, so it is derived
    from the very modelDescription.xml that goes into the FMU (defaults as in FMI 2.0:
    causality local, variability continuous).
    """
    root = fromstring(md)
    lines = [root.get("guid")]
    for sv in root.find("ModelVariables"):
        lines.append(f"{sv.get('valueReference')} {sv[0].tag} {sv.get('causality', 'local')} "
                     f"{sv.get('variability', 'continuous')} {sv.get('name')}")
    return ("\n".join(lines) + "\n").encode()


def documentation(kind: str) -> dict:
    """documentation/index.html and externalDependencies.txt of ``kind``."""
    cls = _slave_class(kind)
    rows = "\n".join(
        f"<tr><td><code>{html.escape(v.name)}</code></td><td>{v.causality}</td><td>{v.type}</td>"
        f"<td>{html.escape(str(v.start))}</td><td>{html.escape(v.unit if v.type == 'Real' else '')}</td>"
        f"<td>{'' if v.min is None else v.min}</td><td>{'' if v.max is None else v.max}</td>"
        f"<td>{html.escape(v.description)}</td></tr>" for v in cls.all_variables())
    doc = html.escape((cls.__doc__ or "").strip())
    extra = (FMU_DOCS / kind / "README.md")
    notes = html.escape(extra.read_text()) if extra.is_file() else ""
    page = f"""<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>Gearcore{kind}</title>
<style>body{{font-family:sans-serif;max-width:70em;margin:2em}} td,th{{border:1px solid #ccc;padding:2px 6px}}
table{{border-collapse:collapse}} pre{{background:#f4f4f4;padding:1em;white-space:pre-wrap}}</style></head>
<body><h1>Gearcore{kind}</h1>
<p>{html.escape(cls.description)}</p>
<pre>{doc}</pre>
<h2>Variables (SI units)</h2>
<table><tr><th>name</th><th>causality</th><th>type</th><th>start</th><th>unit</th><th>min</th><th>max</th><th>description</th></tr>
{rows}</table>
<h2>Notes, equations and sources</h2>
<pre>{notes}</pre>
<h2>Running it</h2>
<p>The FMU is a pythonfmu co-simulation FMU: its binary embeds a Python interpreter loader and
runs <code>resources/{slave_module(kind)}.py</code> with the bundled <code>gearcore</code> package.
It needs the Python version that built it, {sys.version_info[0]}.{sys.version_info[1]}, with numpy, scipy and numba
installed (see <code>externalDependencies.txt</code>).</p>
<p>From Python: <code>fmpy.simulate_fmu("Gearcore{kind}.fmu")</code>; a Python host (FMPy,
libcosimpy, ecospy) lends the FMU its own interpreter, which must have numpy, scipy and numba.
In a host without Python (OMSimulator, a C or C++ master, a simulation tool) the FMU's binary
starts the Python that built it, recorded in <code>resources/python.txt</code> (its libpython,
home and module search path), or the libpython named by the environment variable
<code>GEARCOSIM_PYTHON_LIBRARY</code> (then with Python's own PYTHONHOME and PYTHONPATH).  A
runtime that is missing or cannot start is one fmi2Error line from fmi2Instantiate naming what
was looked for; the interpreter is never finalized, so the host's exit is not at risk.</p>
<p>Model-selecting parameters (a kind, a law, a DOF variant) are Integers numbering their
values from 1 (listed in each description); only file names are Strings.</p>
<p>Binaries: 64-bit Linux (x86_64) only; there is no Windows or macOS binary.</p>
</body></html>
"""
    deps = ("64-bit Linux (x86_64) only: binaries/linux64; the FMU carries no Windows or macOS binary\n"
            f"Python {sys.version_info[0]}.{sys.version_info[1]} (the version that built the FMU): a Python host (FMPy, libcosimpy,\n"
            "  ecospy) lends its own interpreter; in any other host the FMU starts the runtime recorded in\n"
            "  resources/python.txt, or the libpython named by GEARCOSIM_PYTHON_LIBRARY\n"
            "numpy >= 1.24, scipy >= 1.10 and numba >= 0.59 installed in that Python (every FMU: the\n"
            "  component laws and the kernel are numba-compiled)\n"
            "glibc >= 2.17 and libstdc++ >= 3.4.19 (GCC 4.8), for pythonfmu's binary\n")
    return {"documentation/index.html": page.encode(), "documentation/externalDependencies.txt": deps.encode()}


def python_record() -> bytes:
    """resources/python.txt: the Python runtime building the FMU, for hosts without Python.

    The guard shim (gearcore/fmi/native/pyruntime.c) starts this runtime in a host process
    that has no Python: its shared libpython, its home (sys.base_prefix), its executable and
    its module search path (the standard library and the site-packages holding numpy, scipy
    and numba), taken from an isolated child interpreter so that neither PYTHONPATH nor the
    current folder leaks in.  A Python built without a shared libpython records none (the
    shim then asks for GEARCOSIM_PYTHON_LIBRARY).
    """
    import json
    import subprocess

    code = ("import json, os, sys, sysconfig\n"
            "lib = os.path.join(sysconfig.get_config_var('LIBDIR') or '', sysconfig.get_config_var('INSTSONAME') or '')\n"
            "print(json.dumps({'version': '%d.%d' % sys.version_info[:2], 'home': sys.base_prefix,\n"
            "                  'executable': sys.executable, 'library': lib if os.path.isfile(lib) else '',\n"
            "                  'path': [p for p in sys.path if os.path.isabs(p)]}))\n")
    info = json.loads(subprocess.run([sys.executable, "-I", "-c", code], capture_output=True, text=True,
                                     check=True).stdout)
    lines = ["# The Python runtime that built this FMU (gearcore/fmi/build.py); the FMU's binary starts it",
             "# in a host without Python, unless GEARCOSIM_PYTHON_LIBRARY names another libpython.",
             f"version {info['version']}", f"library {info['library']}", f"home {info['home']}",
             f"executable {info['executable']}", *[f"path {p}" for p in info["path"]]]
    return ("\n".join(lines) + "\n").encode()


def _write(zf: zipfile.ZipFile, name: str, data: bytes) -> None:
    info = zipfile.ZipInfo(name, date_time=_FIXED_DATE)
    info.compress_type = zipfile.ZIP_DEFLATED
    info.external_attr = 0o644 << 16
    zf.writestr(info, data)


def build_fmu(kind: str, out_dir, force: bool = False) -> tuple:
    """Build ``Gearcore<kind>.fmu`` into ``out_dir``; returns (path, built: bool)."""
    if kind not in KINDS:
        from ..base.errors import ParameterError
        raise ParameterError("kind", kind, f"must be one of {', '.join(KINDS)}")
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    digest = source_hash(kind)
    # one build at a time per folder (concurrent runs on a fresh folder wait and then find
    # the FMU up to date); the lock file is not the dataset's (dataset/run.py), which holds
    # its own around build_all in this process
    import fcntl

    with open(out_dir / ".gearcosim-fmus.lock", "a") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        try:
            return _build_fmu(kind, out_dir, digest, force)
        finally:
            fcntl.flock(lock, fcntl.LOCK_UN)


def _file_hash(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def _build_fmu(kind: str, out_dir: Path, digest: str, force: bool) -> tuple:
    import os
    import tempfile

    import pythonfmu

    target = out_dir / f"Gearcore{kind}.fmu"
    stamp = out_dir / f".Gearcore{kind}.sha256"
    # the stamp holds the source hash and the FMU file's own hash: an FMU changed or
    # truncated since (or overwritten by an output) is rebuilt, not "up to date"
    if not force and target.is_file() and stamp.is_file():
        try:
            if stamp.read_text().split() == [digest, _file_hash(target)]:
                return target, False
        except OSError:
            pass
    entries = {}
    entries["modelDescription.xml"] = model_description(kind, digest)
    entries["resources/guard.txt"] = guard_table(entries["modelDescription.xml"])
    entries[f"resources/{slave_module(kind)}.py"] = slave_script(kind)
    entries[f"resources/{boot_module()}.py"] = (SLAVES / "bootstrap.py").read_bytes()
    # pythonfmu runs the entry, not the slave script, at every instantiation (entry_script)
    entries[f"resources/{entry_module(kind)}.py"] = entry_script(kind)
    entries["resources/slavemodule.txt"] = entry_module(kind).encode()
    for f in _bundled_gearcore():  # only what the slaves import
        entries[f"resources/gearcore/{f.relative_to(PACKAGE).as_posix()}"] = f.read_bytes()
    here = Path(pythonfmu.__file__).parent
    for f in sorted(here.glob("*.py")):
        entries[f"resources/pythonfmu/{f.name}"] = f.read_bytes()
    # the guard shim is the FMU's binary; it loads pythonfmu's from resources/.  Linux x86_64
    # only: pythonfmu's win64 (and any other) binary would run without the guard's state
    # machine, fatal-error protection and Python discovery, and nothing here has ever run it
    entries["resources/pythonfmu-export.so"] = (here / "resources" / "binaries" / "linux64"
                                                / "libpythonfmu-export.so").read_bytes()
    entries[f"binaries/linux64/Gearcore{kind}.so"] = guard_binary().read_bytes()
    entries["resources/python.txt"] = _python_record()
    entries.update(documentation(kind))
    fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".part", dir=out_dir)
    os.close(fd)
    tmp = Path(tmp)
    try:
        with zipfile.ZipFile(tmp, "w") as zf:
            for name in sorted(entries):
                _write(zf, name, entries[name])
        os.chmod(tmp, 0o644 & ~_umask())
        tmp.replace(target)
        fd, side = tempfile.mkstemp(prefix=f"{stamp.name}.", suffix=".part", dir=out_dir)
        with open(fd, "w") as f:
            f.write(f"{digest} {_file_hash(target)}\n")
        os.replace(side, stamp)
    finally:
        if tmp.exists():
            tmp.unlink()
    return target, True


def _umask() -> int:
    import os

    mask = os.umask(0)
    os.umask(mask)
    return mask


def build_all(out_dir, kinds=KINDS, force: bool = False) -> list:
    """Build every FMU kind; returns [(path, built)]."""
    return [build_fmu(k, out_dir, force) for k in kinds]
