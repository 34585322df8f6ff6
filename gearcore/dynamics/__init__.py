"""Lumped-parameter gearbox dynamics: components, systems and the reference engine.

The names are imported on first use (PEP 562), so that the component declarations
(``gearcore.dynamics.components`` FIELDS, pure Python) import in a host whose Python lacks
numpy or numba: an FMU then still builds its variable table and reports the missing package.
"""

from ..base.lazy import lazy_exports

_WHERE = {"Bearing": "components", "GearStage": "components", "Load": "components",
          "Motor": "components", "Shaft": "components", "TorqueLaw": "components",
          "SimulationResult": "result", "Connection": "system", "System": "system"}

__all__ = sorted(_WHERE)
__getattr__, __dir__ = lazy_exports(__name__, _WHERE)
