"""Time-varying mesh stiffness: potential-energy terms, faults, slicing and assembly.

The names are imported on first use (PEP 562), so that ``gearcore.stiffness.faults`` (the
fault declarations, pure Python) imports in a host whose Python lacks numpy: an FMU then
still builds its variable table and reports the missing package by name.
"""

import importlib

_WHERE = {"Chipping": "faults", "RootCrack": "faults", "Spall": "faults", "ToothBreakage": "faults",
          "MeshStiffness": "mesh", "MeshStiffnessModel": "mesh", "mesh_stiffness": "mesh",
          "TabulatedStiffness": "tabulated", "gwma": "tabulated"}

__all__ = sorted(_WHERE)


def __getattr__(name):
    if name not in _WHERE:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(f".{_WHERE[name]}", __name__), name)
    globals()[name] = value
    return value


def __dir__():
    return sorted(set(globals()) | set(_WHERE))
