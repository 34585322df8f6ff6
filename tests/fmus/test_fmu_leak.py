"""No leak: 1000 instantiate/step/free cycles of each kind keep RSS and sys.path flat.

Each kind runs in its own fresh interpreter (``leak.py``): fmi2Instantiate,
fmi2SetupExperiment, fmi2EnterInitializationMode, fmi2ExitInitializationMode, three fmi2DoStep,
fmi2Terminate, fmi2FreeInstance, 1000 times through FMPy's FMU2Slave, sampled after 200
cycles (imports and caches warmed) and at the end, then a normal interpreter exit.

Before the fix (pythonfmu 0.7 re-executing the slave script at every instantiation and
keeping every class it made, ``bootstrap.slave_entry``) the last 800 cycles grew RSS by
6.4 MB (Bearing, 8.0 KB a cycle), 6.9 MB (Shaft), 8.6 MB (Motor, Load) and 32.6 MB
(GearMesh, 40.8 KB a cycle) and left 1001 slave classes; with the fix 0.9-1.8 MB
(1.1-2.2 KB a cycle) and one class.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from gearcore.fmi.build import KINDS

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]
CYCLES = 1000
WARMUP = 200
#: RSS growth allowed over the last 800 cycles.  What stays after the fix, measured: about
#: 0.9 KB a cycle that pythonfmu 0.7's binary leaks in findClass whatever the script does
#: (the MRO list and the repr strings of the entry's class and the sys.path string it
#: inserts: about 14 small objects, counted with tracemalloc), plus FMPy's own cyclic
#: garbage of each FMU2Slave awaiting the garbage collector: 1.1-2.2 KB a cycle in all, 0.9
#: to 1.8 MB, the same to 0.01 MB from run to run.  4 MB (5 KB a cycle) is twice that, and
#: below the smallest leak before the fix (6.4 MB, Bearing).
RSS_BOUND_KB = 4000


@pytest.mark.parametrize("kind", KINDS)
def test_1000_instantiate_step_free_cycles_keep_rss_and_sys_path_flat(fmu_paths, kind, tmp_path):
    env = {**os.environ, "PYTHONFAULTHANDLER": "1",
           "PYTHONPATH": os.pathsep.join([str(ROOT), *filter(None, [os.environ.get("PYTHONPATH")])])}
    res = subprocess.run([sys.executable, str(HERE / "leak.py"), str(fmu_paths[kind]), kind, str(CYCLES),
                          "--warmup", str(WARMUP)], capture_output=True, text=True, timeout=180,
                         cwd=tmp_path, env=env)
    # exit status 0: no crash during the cycles, no abort in the exit handlers
    assert res.returncode == 0, (res.returncode, res.stdout[-500:], res.stderr[-2000:])
    out = json.loads(res.stdout.strip().splitlines()[-1])
    a, b = out["at_warmup"], out["at_end"]
    assert b["slave_classes"] == 1, f"{b['slave_classes']} Gearcore{kind} classes after {CYCLES} instantiations"
    assert b["sys_path"] == a["sys_path"] <= out["sys_path_start"] + 1, out  # the resources folder, once
    assert out["rss_growth_kb"] < RSS_BOUND_KB, (
        f"RSS grew {out['rss_growth_kb']} KB over the last {CYCLES - WARMUP} cycles "
        f"({out['rss_kb_per_cycle']:.1f} KB a cycle; bound {RSS_BOUND_KB} KB)")
