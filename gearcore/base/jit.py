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

import numba as nb
from numba.core import cgutils, types

#: True unless the environment variable ``GEARCOSIM_NUMBA_CACHE`` is ``0``.
CACHE = os.environ.get("GEARCOSIM_NUMBA_CACHE", "1").strip() != "0"


@nb.extending.intrinsic
def pointer(typingctx, addr):
    """The integer ``addr`` as a void pointer, in compiled code (for ``numba.carray``)."""

    def codegen(context, builder, sig, args):
        return builder.inttoptr(args[0], cgutils.voidptr_t)

    return types.voidptr(types.int64), codegen


def drop_stale_cache(module: str, *dependencies: str) -> None:
    """Drop numba's cached functions of ``module`` (a file path) when it or one of the
    ``dependencies`` (files whose compiled functions it calls) changed.

    numba keys a cached function on its own source file only, so a change in a function it
    calls and inlines would silently keep the old machine code.  A stamp of all the files'
    contents next to the cache forces a recompile when any of them changes.  A read-only
    install skips it: numba then caches elsewhere and keys on the files' times.
    """
    import hashlib
    from pathlib import Path

    if not CACHE:
        return
    here = Path(module).resolve()
    cache = here.parent / "__pycache__"
    digest = hashlib.sha256(b"".join(Path(f).read_bytes() for f in (here, *dependencies))).hexdigest()
    stamp = cache / f"{here.stem}.deps.stamp"
    try:
        if stamp.is_file() and stamp.read_text() == digest:
            return
        cache.mkdir(exist_ok=True)
        for f in list(cache.glob(f"{here.stem}.*.nbi")) + list(cache.glob(f"{here.stem}.*.nbc")):
            f.unlink()
        stamp.write_text(digest)
    except OSError:
        pass
