"""Bootstrap of a gearcore FMU: the first module its entry script imports, before any gearcore.

It makes the bundled ``gearcore`` importable from a stable, checked folder
(:func:`_stable_gearcore`, so numba's on-disk cache outlives the host's temporary unpacking)
and binds the slave class for pythonfmu's entry script (:func:`slave_entry`).  Nothing here
imports gearcore, numpy or pythonfmu: the slave framework is ``gearcore.fmi.framework``,
imported by the slave scripts once this has run (docs/architecture.md, "pythonfmu
workarounds").  Inside an FMU this file has a build-specific name
(``gearcosim_bootstrap_<hash>.py``, ``gearcore/fmi/build.py``).
"""

from __future__ import annotations

import sys
from pathlib import Path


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


#: The entry scripts' namespaces, one reference per execution (see :func:`slave_entry`).
_ENTRY_NAMESPACES: list = []


def slave_entry(module: str, namespace: dict, name: str | None = None) -> type:
    """The slave class ``module.name`` (``name`` defaults to ``module``), for the FMU's entry script.

    The entry script pythonfmu re-executes at every fmi2Instantiate only binds the slave class,
    imported once per process under its build-specific name; this keeps one reference to the
    entry's namespace per execution (the one pythonfmu's ``findClass`` drops) and removes the
    duplicates of ``sys.path[0]`` it inserts (docs/architecture.md, "pythonfmu workarounds":
    the entry script).
    """
    import importlib

    _ENTRY_NAMESPACES.append(namespace)
    if sys.path:
        first = sys.path[0]
        if first in sys.path[1:]:
            sys.path[1:] = [p for p in sys.path[1:] if p != first]
    return getattr(importlib.import_module(module), name or module)


_stable_gearcore()
