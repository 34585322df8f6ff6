"""Shared test helpers."""

from __future__ import annotations

import pytest


@pytest.fixture
def one_error_line(capsys):
    """The single ``gearcosim: error:`` line a bad input must produce (and no traceback)."""

    def read():
        err = capsys.readouterr().err.strip().splitlines()
        errors = [ln for ln in err if ln.startswith("gearcosim: error:")]
        assert len(errors) == 1, err
        assert "Traceback" not in "\n".join(err)
        return errors[0]

    return read


# --- the fast subset for development: python -m pytest -m "not slow" (docs/development.md) ---
#: Tests that build or run FMUs, start clusters or browsers, build wheels, solve finite
#: elements or simulate seconds of a gearbox: by folder or file, so a test added there is
#: counted as slow without a marker of its own; single slow tests elsewhere by name.
SLOW_PATHS = ("tests/fmus/", "tests/cosim/", "tests/dataset/", "tests/fem/", "tests/report/",
              "tests/test_wheel.py", "tests/literature/test_seed_dynamics.py",
              "tests/literature/test_dynamics_terms.py", "tests/dynamics/test_sensor_means.py",
              "tests/cli/test_cli_output_safety.py", "tests/cli/test_cli_tvms_fem.py",
              "tests/cli/test_cli_bounds.py")


def pytest_collection_modifyitems(config, items):
    for item in items:
        path = item.nodeid.split("::", 1)[0]
        if not path.startswith("tests/"):
            path = "tests/" + path
        if path.startswith(SLOW_PATHS):
            item.add_marker(pytest.mark.slow)
