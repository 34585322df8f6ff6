"""Lumped-parameter gearbox dynamics: components, systems and the reference engine.

The names are imported on first use (PEP 562), so that the component declarations
(``gearcore.dynamics.components`` FIELDS, pure Python) import in a host whose Python lacks
numpy or numba: an FMU then still builds its variable table and reports the missing package.
"""

import importlib

_WHERE = {"Bearing": "components", "GearStage": "components", "Load": "components",
          "Motor": "components", "Shaft": "components", "TorqueLaw": "components",
          "SimulationResult": "result", "Connection": "system", "System": "system"}

__all__ = sorted(_WHERE)


def __getattr__(name):
    if name not in _WHERE:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(f".{_WHERE[name]}", __name__), name)
    globals()[name] = value
    return value


def __dir__():
    return sorted(set(globals()) | set(_WHERE))
