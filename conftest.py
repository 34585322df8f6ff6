"""pytest's set-up for the whole checkout: the docstring examples of gearcore (run by
``--doctest-modules``, pyproject.toml) use paths of the repository, so they run from its root."""

from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent

# pythonfmu's slave scripts are package data that pythonfmu runs inside an FMU, not modules of
# the package: importing them here would put their folder on sys.path
collect_ignore = ["gearcore/fmi/slaves"]


@pytest.fixture(autouse=True)
def _doctests_from_the_repository_root(request, monkeypatch):
    if isinstance(request.node, pytest.DoctestItem):
        monkeypatch.chdir(ROOT)
