"""A sweep on an external Dask cluster (a ``dask scheduler`` and two ``dask worker``
processes on 127.0.0.1): a worker killed mid-sweep, then the client killed and resumed."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

from gearcore.dataset import load_sweep, open_dataset
from gearcore.base.errors import ParameterError

ROOT = Path(__file__).resolve().parents[2]
RUNS = 8
SWEEP = f"""
[sweep]
name = "cluster"
system = "two_stage_spur"
duration_s = 0.01
signals = ["stage2.pinion.y_acceleration_m_per_s2"]
[grid]
"load.torque_N_m" = {[20.0 + i for i in range(RUNS)]}
"""

# The client: a sweep whose task logs each computation's start and end (with its process)
# and holds one victim run 60 s on its first attempt, so the test can kill that worker
# while it computes; every run holds 0.25 s so the client can be killed mid-sweep.
CLIENT = """
import os, sys, time
from gearcore.dataset import execute_run, load_sweep, run_sweep

sweep, out, log, phase, victim, address = sys.argv[1:7]

def task(run, out, fmu_dir):
    first = not any(f" {run.run_id} " in line for line in open(log))
    with open(log, "a") as f:
        f.write(f"{phase} start {run.run_id} {os.getpid()}\\n")
    if run.run_id == victim and first:
        time.sleep(60)
    rec = execute_run(run, out, fmu_dir)
    time.sleep(0.25)
    with open(log, "a") as f:
        f.write(f"{phase} end {run.run_id} {os.getpid()}\\n")
    return rec

run_sweep(load_sweep(sweep), out, scheduler=address, progress=False, task=task)
"""


def _wait(cond, what, timeout=90.0):
    deadline = time.time() + timeout
    while time.time() < deadline:
        if cond():
            return
        time.sleep(0.05)
    pytest.fail(f"timed out waiting for {what}")


@pytest.fixture
def cluster(tmp_path):
    """A scheduler and two workers (no nanny: a killed worker stays dead), each in its own
    folder; yields (address, worker processes), and ends them all by their pid."""
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    sched_file = tmp_path / "scheduler.json"
    procs = [subprocess.Popen([sys.executable, "-m", "distributed.cli.dask_scheduler", "--host", "127.0.0.1",
                               "--port", "0", "--no-dashboard", "--scheduler-file", str(sched_file)],
                              env=env, cwd=tmp_path, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)]
    try:
        _wait(lambda: sched_file.is_file() and json.loads(sched_file.read_text() or "{}").get("address"),
              "the scheduler")
        address = json.loads(sched_file.read_text())["address"]
        workers = []
        for i in range(2):
            wd = tmp_path / f"worker{i}"
            wd.mkdir()
            workers.append(subprocess.Popen(
                [sys.executable, "-m", "distributed.cli.dask_worker", address, "--nthreads", "1",
                 "--no-nanny", "--host", "127.0.0.1", "--no-dashboard", "--name", f"w{i}",
                 "--local-directory", str(wd)],
                env=env, cwd=wd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
        procs += workers
        from distributed import Client

        with Client(address) as c:
            c.wait_for_workers(2, timeout=60)
        yield address, workers
    finally:
        for p in reversed(procs):
            if p.poll() is None:
                p.kill()
            p.wait(timeout=30)


def _log(path: Path) -> list:
    return [line.split() for line in path.read_text().splitlines()]


def test_worker_and_client_killed_then_resumed(tmp_path, cluster):
    address, workers = cluster
    client_dir = tmp_path / "client"  # the workers run elsewhere: "ds" means this folder's
    client_dir.mkdir()
    (client_dir / "sweep.toml").write_text(SWEEP)
    (client_dir / "client.py").write_text(textwrap.dedent(CLIENT))
    spec = load_sweep(client_dir / "sweep.toml")
    ids = [r.run_id for r in spec.runs()]
    # a run submitted late: its worker has finished runs before it, which a client holding
    # every future made the scheduler compute again once that worker died
    victim = ids[3]
    log = tmp_path / "computed.log"
    log.write_text("")
    out = client_dir / "ds"
    env = {**os.environ, "PYTHONPATH": str(ROOT)}

    def client(phase):
        return subprocess.Popen([sys.executable, "client.py", "sweep.toml", "ds", str(log), phase, victim,
                                 address], cwd=client_dir, env=env, stdout=subprocess.PIPE,
                                stderr=subprocess.PIPE, text=True)

    def recorded():
        return {p.stem for p in (out / "records").glob("*.json")} if (out / "records").is_dir() else set()

    a = client("A")
    _wait(lambda: any(w[:3] == ["A", "start", victim] for w in _log(log)), "the victim run to start")
    pid = int(next(w[3] for w in _log(log) if w[:3] == ["A", "start", victim]))
    victim_worker = next(w for w in workers if w.pid == pid)
    # every run that worker finished is stored: killing it now may cost only the victim
    _wait(lambda: {w[2] for w in _log(log) if w[1] == "end" and int(w[3]) == pid} <= recorded(),
          "the victim worker's finished runs to be stored")
    victim_worker.send_signal(signal.SIGKILL)
    victim_worker.wait(timeout=30)
    _wait(lambda: len(recorded()) >= 5, "five records after the worker's death")
    a.send_signal(signal.SIGKILL)
    a.communicate(timeout=30)
    before = recorded()
    assert 5 <= len(before) < RUNS, before
    # consistent as the killed client left it, read by plain pandas.  A kill inside a commit
    # (store.Committer: records staged, then the table, then the renames; on a loaded machine
    # a window of milliseconds) leaves staged records: the table holds all of them or none,
    # and the resume completes the commit
    import pandas as pd

    staged = {q.name[1:-len(".json.staged")] for q in (out / "records").glob(".*")}
    assert all(q.name.endswith(".json.staged") for q in (out / "records").glob(".*"))
    table = set(pd.read_parquet(out / "runs.parquet")["run_id"])
    assert table in (before, before | staged), (sorted(table), sorted(before), sorted(staged))
    before = table

    b = client("B")
    _, err = b.communicate(timeout=120)
    assert b.returncode == 0, err
    entries = _log(log)
    ends_a = [w[2] for w in entries if w[:2] == ["A", "end"]]
    assert len(ends_a) == len(set(ends_a)), "a run finished twice before the client was killed"
    starts_b = {w[2] for w in entries if w[:2] == ["B", "start"]}
    assert not starts_b & before, "the resumed sweep recomputed stored runs"
    assert recorded() == set(ids)
    assert not list((out / "records").glob(".*")), "the resume left staged records"
    ds = open_dataset(out)
    assert sorted(ds.runs["run_id"]) == sorted(ids) and set(ds.runs["status"]) == {"ok"}
    man = (out / "manifest.json").read_text()
    assert str(tmp_path) not in man and "/work" not in man  # no machine path

    # each run as an uninterrupted sweep computes it (its task, in this process): the same
    # floats in the signals and the same record
    import pyarrow.parquet as pq
    from distributed import Client

    from gearcore.dataset import execute_run
    from gearcore.dataset.run import check_workers_reach

    ref = tmp_path / "ref"
    for run in spec.runs():
        rec = execute_run(run, ref)
        assert pq.read_table(out / "signals" / f"{run.run_id}.parquet").equals(
            pq.read_table(ref / "signals" / f"{run.run_id}.parquet"), check_metadata=True), run.run_id
        got = ds.record(run.run_id)
        for k in ("status", "params", "labels", "signature", "identity"):
            assert got[k] == json.loads(json.dumps(rec[k])), (run.run_id, k)
    with Client(address) as c, pytest.raises(ParameterError, match="a Dask worker cannot write there"):
        check_workers_reach(c, tmp_path / "no such folder")
