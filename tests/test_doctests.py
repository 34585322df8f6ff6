"""The docstring examples of every gearcore module run as tests: pytest collects the package
with ``--doctest-modules`` (pyproject.toml), so an example added anywhere runs without an
allow-list, and one that rots fails the suite."""

from __future__ import annotations

import sys
from pathlib import Path

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

REPO = Path(__file__).resolve().parents[1]


def test_pytest_collects_every_module_of_the_package_for_doctests():
    config = tomllib.loads((REPO / "pyproject.toml").read_text())["tool"]["pytest"]["ini_options"]
    assert "--doctest-modules" in config["addopts"].split()
    assert "gearcore" in config["testpaths"]
    # what the root conftest leaves out is package data pythonfmu runs, never a module with examples
    namespace = {"__file__": str(REPO / "conftest.py")}
    exec((REPO / "conftest.py").read_text(), namespace)
    for ignored in namespace["collect_ignore"]:
        folder = REPO / ignored
        assert not (folder / "__init__.py").exists(), f"{ignored} is a package: its doctests must run"
        assert not any(">>>" in p.read_text() for p in folder.rglob("*.py")), \
            f"{ignored} holds examples that no test would run"
