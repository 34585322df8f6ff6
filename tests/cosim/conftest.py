"""Fixtures of the co-simulation tests."""

import pytest

from gearcore.fmi.build import build_all


@pytest.fixture(scope="session")
def fmu_dir(tmp_path_factory):
    """The five FMUs, built once for every co-simulation test that runs them from a folder."""
    out = tmp_path_factory.mktemp("fmus")
    build_all(out)
    return out
