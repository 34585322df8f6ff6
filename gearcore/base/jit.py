"""Whether gearcore's compiled functions use numba's on-disk cache.

numba's cache (``__pycache__/*.nbi`` index and ``*.nbc`` data files beside the compiled
module) holds pickled machine code, which numba loads without a check of its own: it is as
trusted as the folder it lies in.  gearcore keeps it on by default (the GearMesh kernel
takes about 20 s to compile), and a process started with ``GEARCOSIM_NUMBA_CACHE=0`` neither
reads nor writes it: every process then compiles anew (docs/architecture.md, "pythonfmu
workarounds": a stable, checked gearcore).

>>> CACHE in (True, False)
True
"""

from __future__ import annotations

import os

#: True unless the environment variable ``GEARCOSIM_NUMBA_CACHE`` is ``0``.
CACHE = os.environ.get("GEARCOSIM_NUMBA_CACHE", "1").strip() != "0"
