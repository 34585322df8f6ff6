"""Benchmark: memory per instantiate/step/free cycle of each FMU kind.

Builds the five FMUs from this checkout, then runs ``--cycles`` cycles of each kind in a
fresh interpreter (``tests/fmus/leak.py``: fmi2Instantiate ... three fmi2DoStep ...
fmi2FreeInstance through FMPy's FMU2Slave) and prints per kind the RSS growth per cycle
after ``--warmup`` cycles, len(sys.path) after the warm-up and at the end, the number of
slave classes alive at the end, the child's exit status and its wall time.

"before" runs the same FMUs with ``resources/slavemodule.txt`` naming the slave script itself,
as before the entry script (``bootstrap.slave_entry``): pythonfmu 0.7 then re-executes the
whole script at every instantiation and keeps each class it made, and nothing removes the
resources folder it puts on sys.path at every instantiation (before the fix the slave's
``__init__`` deduplicated sys.path; the entry does it now).  The other part of the fix,
instances that are not reference cycles, is in both.

Run: ``python benchmarks/bench_leak.py [--cycles 1000] [--warmup 200] [--kinds GearMesh,Shaft]``
(about 1.5 min on 2 busy cores).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
import zipfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from gearcore.fmi.build import KINDS, build_all  # noqa: E402


def unfixed_copy(fmu: Path, kind: str, out: Path) -> Path:
    """``fmu`` with slavemodule.txt naming ``Gearcore<kind>`` (the script pythonfmu re-executes)."""
    target = out / fmu.name
    with zipfile.ZipFile(fmu) as src, zipfile.ZipFile(target, "w", zipfile.ZIP_DEFLATED) as dst:
        for info in src.infolist():
            data = src.read(info)
            if info.filename == "resources/slavemodule.txt":  # the slave script's (build-specific) name
                data = next(n[len("resources/"):-3] for n in src.namelist()
                            if n.startswith(f"resources/gearcosim_Gearcore{kind}_")).encode()
            dst.writestr(info, data)
    return target


def run(fmu: Path, kind: str, cycles: int, warmup: int) -> dict:
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT), *filter(None, [os.environ.get("PYTHONPATH")])])}
    t0 = time.perf_counter()
    res = subprocess.run([sys.executable, str(ROOT / "tests" / "fmus" / "leak.py"), str(fmu), kind, str(cycles),
                          "--warmup", str(warmup)], capture_output=True, text=True, env=env)
    wall = time.perf_counter() - t0
    lines = [x for x in res.stdout.splitlines() if x.startswith("{")]
    out = json.loads(lines[-1]) if lines else {}
    out.update(rc=res.returncode, wall=wall, stderr=res.stderr.strip()[-300:])
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--cycles", type=int, default=1000)
    ap.add_argument("--warmup", type=int, default=200)
    ap.add_argument("--kinds", default=",".join(KINDS))
    args = ap.parse_args(argv)
    kinds = args.kinds.split(",")
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        (tmp / "fixed").mkdir()
        (tmp / "before").mkdir()
        built = {Path(p).stem.removeprefix("Gearcore"): Path(p) for p, _ in build_all(tmp / "fixed", kinds)}
        n = args.cycles - args.warmup
        print(f"{args.cycles} cycles per kind (instantiate, setup, init, 3 doSteps, terminate, free), "
              f"RSS growth over the last {n}")
        print(f"{'kind':9} {'':7} {'KB/cycle':>9} {'RSS +MB':>8} {'sys.path':>9} {'classes':>8} {'exit':>5} {'wall s':>7}")
        for kind in kinds:
            for label, fmu in (("before", unfixed_copy(built[kind], kind, tmp / "before")), ("after", built[kind])):
                r = run(fmu, kind, args.cycles, args.warmup)
                if "at_end" not in r:
                    print(f"{kind:9} {label:7} failed (exit {r['rc']}): {r['stderr']}")
                    continue
                path = f"{r['at_warmup']['sys_path']}->{r['at_end']['sys_path']}"
                print(f"{kind:9} {label:7} {r['rss_kb_per_cycle']:9.2f} {r['rss_growth_kb'] / 1024:8.2f} {path:>9} "
                      f"{r['at_end']['slave_classes']:8d} {r['rc']:5d} {r['wall']:7.1f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
