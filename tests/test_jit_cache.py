"""numba's cache dropped when a module or a file it inlines changed (gearcore.base.jit).

numba keys a cached function on its own source file only; the kernel inlines the laws and
the FMUs' C step inlines the kernel, so a change there would keep running the old machine
code.  ``drop_stale_cache`` stamps the files' contents beside the cache and drops the
module's cache files when the stamp differs.
"""

from __future__ import annotations

import pytest

from gearcore.base import jit


@pytest.mark.skipif(not jit.CACHE, reason="GEARCOSIM_NUMBA_CACHE=0: no cache to drop")
def test_a_changed_dependency_drops_the_modules_cache_and_nothing_else(tmp_path):
    module, laws = tmp_path / "kernel.py", tmp_path / "laws.py"
    module.write_text("x = 1\n")
    laws.write_text("y = 1\n")
    cache = tmp_path / "__pycache__"
    cache.mkdir()

    def plant():
        for name in ("kernel.integrate-74.py311.nbi", "kernel.integrate-74.py311.1.nbc", "other.f-1.py311.nbi"):
            (cache / name).write_text("machine code")

    plant()
    jit.drop_stale_cache(module, laws)  # no stamp yet: the cache cannot be trusted
    assert sorted(p.name for p in cache.iterdir()) == ["kernel.deps.stamp", "other.f-1.py311.nbi"]
    plant()
    jit.drop_stale_cache(module, laws)  # nothing changed: kept
    assert len(list(cache.glob("kernel.*.nb?"))) == 2
    laws.write_text("y = 2\n")
    jit.drop_stale_cache(module, laws)  # an inlined file changed: dropped
    assert not list(cache.glob("kernel.*.nb?")) and (cache / "other.f-1.py311.nbi").exists()
    plant()
    module.write_text("x = 2\n")
    jit.drop_stale_cache(module, laws)  # the module itself changed: dropped
    assert not list(cache.glob("kernel.*.nb?"))
