"""Time-varying mesh stiffness: potential-energy terms, faults, slicing and assembly.

The names are imported on first use (PEP 562), so that ``gearcore.stiffness.faults`` (the
fault declarations, pure Python) imports in a host whose Python lacks numpy: an FMU then
still builds its variable table and reports the missing package by name.  Every fault kind
of ``faults.py`` is exported by its class name.
"""

from ..base.lazy import lazy_exports
from .faults import FAULT_TYPES as _KINDS

_WHERE = {**{cls.__name__: "faults" for cls in _KINDS.values()}, "ToothFault": "faults",
          "MeshStiffness": "mesh", "MeshStiffnessModel": "mesh", "ToothContact": "mesh",
          "mesh_stiffness": "mesh", "TabulatedStiffness": "tabulated", "gwma": "tabulated"}

__all__ = sorted(_WHERE)
__getattr__, __dir__ = lazy_exports(__name__, _WHERE)
