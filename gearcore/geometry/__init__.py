"""Involute gear geometry: spur and helical pairs, straight bevel pairs.

The names are imported on first use (PEP 562), so that ``gearcore.geometry.declarations``
(the geometry's ranges, pure Python) imports in a host whose Python lacks numpy, as the
other declaration modules do.
"""

from ..base.lazy import lazy_exports

_WHERE = {"BevelPair": "bevel", "CylindricalPair": "cylindrical", "Gear": "cylindrical",
          "inv": "involute", "inv_inverse": "involute"}

__all__ = sorted(_WHERE)
__getattr__, __dir__ = lazy_exports(__name__, _WHERE)
