"""numba's on-disk cache is trusted as its folder is: ``GEARCOSIM_NUMBA_CACHE=0`` makes a
process neither read nor write it (gearcore.base.jit; docs/architecture.md, "pythonfmu
workarounds").

A scratch copy of the package gets a real cache index for one compiled law, which is then
overwritten by garbage (a planted file).  With the cache on, numba reads the planted file
(the control: the plant is where numba looks); with ``GEARCOSIM_NUMBA_CACHE=0`` the same
call neither reads it nor writes any cache file, and gives the closed form."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]

#: The compiled spring-damper law k dx + c dv (seed 004 eq. 1) at k = 3, c = 0.5, dx = 2,
#: dv = 4: 3 * 2 + 0.5 * 4 = 8 exactly in binary floating point.
PROBE = "from gearcore.dynamics.laws import spring_damper as f; print(repr(f(3.0, 0.5, 2.0, 4.0)))"


def _run(pkg: Path, cache: str | None):
    env = {k: v for k, v in os.environ.items() if not k.startswith(("NUMBA_", "GEARCOSIM_NUMBA"))}
    env["PYTHONPATH"] = str(pkg)
    if cache is not None:
        env["GEARCOSIM_NUMBA_CACHE"] = cache
    return subprocess.run([sys.executable, "-c", PROBE], capture_output=True, text=True, env=env,
                          cwd=str(pkg), timeout=300)


@pytest.mark.slow
def test_switched_off_the_cache_is_neither_read_nor_written(tmp_path):
    pkg = tmp_path / "pkg"
    shutil.copytree(REPO / "gearcore", pkg / "gearcore", ignore=shutil.ignore_patterns("__pycache__"))
    pycache = pkg / "gearcore" / "dynamics" / "__pycache__"

    first = _run(pkg, None)  # the default: the cache is on and written
    assert first.returncode == 0, first.stderr[-1500:]
    index = sorted(pycache.glob("laws.spring_damper-*.nbi"))
    assert index, f"no cache index written with the cache on: {sorted(p.name for p in pycache.glob('*'))}"
    assert first.stdout.split() == ["8.0"]

    for f in index:  # planted: not a numba index at all
        f.write_bytes(b"planted: not a pickle of numba's")
    control = _run(pkg, "1")
    assert control.returncode != 0, "numba did not read the planted index: the check below proves nothing"

    before = {p.name: p.stat().st_mtime_ns for p in pycache.iterdir()}
    off = _run(pkg, "0")
    assert off.returncode == 0, off.stderr[-1500:]
    assert off.stdout.split() == ["8.0"]
    after = {p.name: p.stat().st_mtime_ns for p in pycache.iterdir()}
    assert after == before, "GEARCOSIM_NUMBA_CACHE=0 wrote to numba's cache"
