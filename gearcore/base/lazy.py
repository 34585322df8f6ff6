"""Package names imported on first use (PEP 562).

``gearcore.stiffness`` and ``gearcore.dynamics`` export their classes this way, so that their
pure declaration modules (fault and component FIELDS) import in a host whose Python lacks
numpy or numba: an FMU then still builds its variable table and reports the missing package
by name (docs/architecture.md, "One declaration per parameter").
"""

from __future__ import annotations

import importlib


def lazy_exports(package: str, where: dict):
    """``__getattr__`` and ``__dir__`` for ``package`` exporting ``{name: submodule}``."""
    def __getattr__(name):
        if name not in where:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        module = importlib.import_module(f"{package}.{where[name]}")
        value = getattr(module, name)
        setattr(importlib.import_module(package), name, value)
        return value

    def __dir__():
        return sorted(set(vars(importlib.import_module(package))) | set(where))

    return __getattr__, __dir__
