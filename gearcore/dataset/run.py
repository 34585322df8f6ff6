"""Running a sweep on Dask: one task per simulation, signals written by the workers,
records committed by the client.

Each task (:func:`execute_run`) simulates one :class:`~gearcore.dataset.spec.RunSpec` with
:func:`~gearcore.scenario.run_scenario`, adds the measurement noise, computes the fault
signature and writes the run's signals into the dataset; the small record travels back to
the client, which checks the signals are on its disk and commits the record with the runs
table (:class:`~gearcore.dataset.store.Committer`), then releases the task's result, so a
worker that dies later costs nothing that was already stored.  The dataset folder is made
absolute on the client and every worker must show it can write there before a run starts.
A run that fails (divergence, an exception) is a record with status ``failed`` and the
reason.  A worker that dies while running a task lets the scheduler give the task to
another worker (``allowed_failures`` times); after that the client records the run as
failed with the reason.  Ctrl-C and SIGTERM cancel the remaining tasks, commit the results
in hand and close the cluster; runs still computing on the workers are not recorded, so
the dataset stays consistent and a rerun computes only what is missing.
"""

from __future__ import annotations

import contextlib
import copy
import logging
import math
import os
import signal as _signal
import sys
import threading
import time
import uuid
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..base.errors import InputError, ParameterError
from . import channels, store
from .spec import SweepSpec, RunSpec


def effective_faults(desc, scenario: str, overrides) -> list:
    """The scenario's fault tables with its own ``set`` and the run's ``fault[i].key`` overrides."""
    from ..dynamics.description import parse_override

    scen = desc.scenarios[scenario]
    faults = copy.deepcopy(list(scen.get("fault", [])))
    sets = dict(scen.get("set", {}))
    for text in overrides:
        k, v = parse_override(text)
        sets[k] = v
    for k, v in sets.items():
        head, _, rest = k.partition(".")
        if head.startswith("fault[") and head.endswith("]") and rest:
            i = int(head[6:-1])
            if 0 <= i < len(faults):
                faults[i][rest] = v
    return faults


def run_params(run: RunSpec, desc=None) -> dict:
    """The parameter columns of a run (overrides of faults appear among the labels).

    With the system description ``desc`` the operating conditions are filled in too
    (:func:`~gearcore.dataset.channels.operating_conditions`), varied or not.
    """
    p = {"system": Path(run.system_dir).name, "engine": run.engine, "scenario": run.scenario,
         "duration_s": run.duration, "sample_rate_Hz": run.sample_rate,
         "noise_snr_dB": run.noise_snr_dB, "noise_seed": run.noise_seed,
         "condition_id": run.condition_id, "replicate": 0 if run.replicate is None else run.replicate,
         "split": run.split, "split_group": run.group}
    if run.steps_per_sample is not None:
        p["steps_per_sample"] = run.steps_per_sample
    if desc is not None:
        p.update(channels.operating_conditions(desc, run.scenario, run.set_texts))
    for k, v in run.all_overrides:
        if not k.startswith("fault["):
            p[k] = v
    for k, v in run.variability:
        p[f"variability.{k}"] = v
    if run.fluctuation_seed is not None:
        p["fluctuation_seed"] = run.fluctuation_seed
    return p


def add_noise(signals: dict, snr_dB: float, seed: int) -> dict:
    """White Gaussian noise on each signal at ``snr_dB`` (variance ratio, mean removed), seeded.

    Signals are taken in their given order from one generator; a constant signal is left
    as it is.
    """
    rng = np.random.default_rng(seed)
    out = {}
    for k, x in signals.items():
        sd = float(np.std(x)) if x.size else 0.0
        noise = rng.standard_normal(x.size)
        out[k] = x + noise * (sd / 10.0 ** (snr_dB / 20.0)) if sd > 0 else x
    return out


def _locked_build(fmu_dir) -> None:
    """Build (or find up to date) the FMUs in ``fmu_dir`` under an exclusive file lock."""
    import fcntl

    from ..fmi.build import build_all

    fmu_dir = Path(fmu_dir)
    fmu_dir.mkdir(parents=True, exist_ok=True)
    with open(fmu_dir / ".gearcosim-build.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        try:
            build_all(fmu_dir)
        finally:
            fcntl.flock(lock, fcntl.LOCK_UN)


def _worker_name() -> str:
    try:
        from distributed import get_worker
        return str(get_worker().name)
    except (ImportError, ValueError):
        return f"pid {os.getpid()}"


def simulate(run: RunSpec, fmu_dir=None, system=None):
    """Simulate a run as ``gearcosim run`` would (no noise, all signals); ``system``: the
    run's system already built (its stiffness tables are then reused)."""
    from ..scenario import run_scenario

    if run.engine == "fmi" and fmu_dir is not None:
        _locked_build(fmu_dir)
    return run_scenario(run.system_dir, run.scenario, run.engine, run.duration, run.set_texts,
                        run.sample_rate, fmu_dir=fmu_dir, steps_per_sample=run.steps_per_sample,
                        system=system)


def execute_run(run: RunSpec, out, fmu_dir=None) -> dict:
    """Simulate, analyse and store one run's signals; return its record (never raises for a
    bad run).

    The record is not written here: the sweep's client commits it (records and runs table
    together, :class:`~gearcore.dataset.store.Committer`), so a run is in the dataset only
    once the client has it, and nothing a worker finishes after the client stopped can make
    the runs table disagree with the records.

    Parameters
    ----------
    run : RunSpec
        The run.
    out : path
        The dataset folder.
    fmu_dir : path, optional
        fmi engine: the FMU folder (built under a lock when missing or stale).

    Returns
    -------
    dict
        The record to commit as ``records/<run_id>.json``: run id, status (``ok`` or
        ``failed``), message, params, labels, signature columns and the full signature
        (``signature_full``), warnings, wall time (s), samples, worker.
    """
    from ..signals.analysis import result_signature
    from ..dynamics.description import load_description
    from ..dynamics.result import SimulationResult

    t0 = time.perf_counter()
    rec = {"run_id": run.run_id, "status": "failed", "message": "", "params": run_params(run),
           "labels": {}, "signature": {}, "identity": run.identity(), "worker": _worker_name()}
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            desc = load_description(run.system_dir)
            rec["params"] = run_params(run, desc)
            rec["labels"] = store.fault_labels(effective_faults(desc, run.scenario, run.set_texts))
            system = desc.build(run.scenario, run.set_texts)
            rec["labels"].update(channels.stiffness_severity(system, run.system_dir, run.system_hash,
                                                             run.scenario, run.set_texts))
            result = simulate(run, fmu_dir, system)  # the tables the severity computed
            missing = [s for s in run.signals if s not in result.signals]
            if missing:
                raise KeyError(f"the run has no signal {missing[0]!r}")
            sig = {s: result.signals[s] for s in run.signals}
            if run.transfer is not None:
                # the housing carries vibration to the accelerometers, not the mesh's own outputs
                sig = {k: channels.apply_transfer(v, run.sample_rate, run.transfer)
                       if store.signal_unit(k) == "m_per_s2" else v for k, v in sig.items()}
            if run.noise_snr_dB is not None:
                sig = add_noise(sig, run.noise_snr_dB, run.noise_seed)
            rec["samples"] = int(result.time.size)
            rec["run_time_s"] = float(result.info.get("run_time_s", math.nan))
            extra = channels.shaft_channels(result.time, result.signals) if run.tachometer else {}
            store.write_signals(out, run.run_id, result.time, {**sig, **extra},
                                store.signal_metadata(run, list(sig), list(extra)))
            if result.partial:
                rec["message"] = result.message
            else:
                rec["status"] = "ok"
                measured = SimulationResult(result.time, sig, result.sample_rate, result.info)
                try:
                    s = result_signature(measured, run.signal, run.settle).as_dict()
                except InputError as exc:  # e.g. a record too short to resolve the sidebands
                    rec["message"] = f"no signature: {exc}"
                else:
                    rec["signature"] = store.signature_columns(s)
                    rec["signature_full"] = s
        except Exception as exc:  # a failed run is data: record why
            rec["message"] = f"{type(exc).__name__}: {exc}"
    rec["warnings"] = sorted({str(w.message) for w in caught})
    rec["wall_time_s"] = time.perf_counter() - t0
    rec["finished_at"] = store._now()
    return rec


def _died_record(run: RunSpec, reason: str) -> dict:
    return {"run_id": run.run_id, "status": "failed", "message": reason, "params": run_params(run),
            "labels": {}, "signature": {}, "identity": run.identity(), "worker": None,
            "wall_time_s": math.nan, "finished_at": store._now(), "warnings": []}


class SweepProgress:
    """``name [#####.....] 12/40 runs, 1 failed, 31 s, ETA 1:02`` on a stream (stderr).

    Parameters
    ----------
    label : str
        Text before the bar.
    total : int
        Runs to compute.
    stream : file, optional
        Where to write (default stderr).
    """

    def __init__(self, label: str, total: int, stream=None):
        self.label = label
        self.total = total
        self.done = 0
        self.failed = 0
        self.stream = stream or sys.stderr
        self.t0 = time.perf_counter()

    def update(self, failed: bool) -> None:
        """Count one finished run and redraw."""
        self.done += 1
        self.failed += bool(failed)
        el = time.perf_counter() - self.t0
        eta = el / self.done * (self.total - self.done)
        n = int(round(30 * self.done / max(self.total, 1)))
        self.stream.write(f"\r{self.label} [{'#' * n}{'.' * (30 - n)}] {self.done}/{self.total} runs, "
                          f"{self.failed} failed, {el:.0f} s, ETA {int(eta) // 60}:{int(eta) % 60:02d}")
        self.stream.flush()

    def close(self) -> None:
        """End the line."""
        if self.done:
            self.stream.write("\n")
            self.stream.flush()


@dataclass(frozen=True)
class SweepSummary:
    """What a sweep did.

    Attributes
    ----------
    path : Path
        The dataset folder.
    total : int
        Runs in the sweep.
    skipped : int
        Runs already done (status ok with signals) and not recomputed.
    computed : int
        Runs computed now.
    failed : int
        Runs computed now that failed.
    wall_time_s : float
        Wall time of the computing part, s.
    runs : object
        The rebuilt runs table (pandas DataFrame).
    """

    path: Path
    total: int
    skipped: int
    computed: int
    failed: int
    wall_time_s: float
    runs: object


def _same_gearcore_in_workers() -> None:
    """Make spawned worker processes import the gearcore this process runs.

    A spawned process starts from this process's ``sys.path``.  An FMU loaded in this
    process (pythonfmu puts its extracted ``resources/`` first on ``sys.path``) would make
    the workers import the FMU's bundled copy of gearcore instead, from a temporary folder;
    in that case the checkout's root goes first again.
    """
    import importlib.machinery

    import gearcore

    loaded = Path(gearcore.__file__).resolve()
    spec = importlib.machinery.PathFinder.find_spec("gearcore", sys.path)  # not sys.modules
    found = Path(spec.origin).resolve() if spec and spec.origin else None
    if found != loaded:
        sys.path.insert(0, str(loaded.parents[1]))


def make_client(scheduler: str | None = None, workers: int | None = None, allowed_failures: int = 1):
    """A Dask client: on ``scheduler`` (an address), else on a new process ``LocalCluster``.

    The local cluster has ``workers`` processes (default: the machine's cores) of one
    thread each (the engine holds the GIL).  Returns ``(client, cluster or None)``.
    """
    import dask
    from distributed import Client, LocalCluster

    if scheduler:
        client = Client(scheduler)
        if workers:
            client.wait_for_workers(workers)
        return client, None
    n = workers or max(1, os.cpu_count() or 1)
    _same_gearcore_in_workers()
    # the worker processes start with SIGINT ignored (a process inherits that, and Python then
    # leaves it so): a terminal's Ctrl-C reaches the whole process group, and workers dying of
    # it under a running task left the client waiting for ever; the client stops them instead
    main = threading.current_thread() is threading.main_thread()
    old_int = _signal.signal(_signal.SIGINT, _signal.SIG_IGN) if main else None
    try:
        with dask.config.set({"distributed.scheduler.allowed-failures": allowed_failures}):
            cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                                   # a free port for the scheduler's HTTP server, no dashboard
                                   dashboard_address="127.0.0.1:0", scheduler_kwargs={"dashboard": False},
                                   silence_logs=logging.ERROR)
    finally:
        if main:
            _signal.signal(_signal.SIGINT, old_int)
    return Client(cluster), cluster


def _completed_batches(pending: dict, stop):
    """Lists of the futures in ``pending`` that have completed (empty while none has), looking at
    ``stop`` (a signal's name once one came) every 50 ms: a SIGINT or SIGTERM then raises
    KeyboardInterrupt here, between two commits (a wait inside Dask's own loop would hold
    it until the next run ends).  Only the futures still in ``pending`` are referenced."""
    from distributed import as_completed

    ac = as_completed(list(pending.values()))
    while not ac.is_empty():
        if stop:
            raise KeyboardInterrupt(stop[0])
        if not ac.has_ready():
            time.sleep(0.05)
            yield []  # the caller's chance to commit what waits
            continue
        yield ac.next_batch(block=False)


def run_sweep(spec: SweepSpec, out, scheduler: str | None = None, workers: int | None = None,
              progress: bool = True, fmu_dir=None, task=None, allowed_failures: int = 1,
              client=None) -> SweepSummary:
    """Run the sweep's missing or failed runs on Dask and write the dataset ``out``.

    Parameters
    ----------
    spec : SweepSpec
        The sweep; the system of every run still to compute is built first (a bad run
        raises :class:`~gearcore.base.errors.ParameterError` before anything runs).
    out : path
        Dataset folder (created; reopened to resume).
    scheduler : str, optional
        Address of an existing Dask scheduler.
    workers : int, optional
        Worker processes of the local cluster (default: the cores); with ``scheduler``,
        wait for that many workers.
    progress : bool
        Show a progress bar on stderr.
    fmu_dir : path, optional
        fmi engine: the FMU folder shared by the workers (default ``DATASET/fmus``).
    task : callable, optional
        The task function (default :func:`execute_run`; tests wrap it).
    allowed_failures : int
        Local cluster: times a run may take its worker down before it is recorded failed.
    client : distributed.Client, optional
        Use this client (left open).

    Returns
    -------
    SweepSummary
        Counts, wall time and the rebuilt runs table.
    """
    # the workers resolve a relative path in their own folder: only an absolute one is shared
    out = Path(out).expanduser().resolve()
    with _dataset_lock(out, progress):
        return _run_sweep(spec, out, scheduler, workers, progress, fmu_dir, task, allowed_failures, client)


@contextlib.contextmanager
def _dataset_lock(out: Path, progress: bool):
    """One sweep at a time on a dataset: an exclusive lock on ``.<dataset>.lock`` beside it
    (inside, it would make a new folder look like something else's).  A second sweep waits,
    then finds the first one's runs done; without it both computed everything, and each one's
    start removed the other's temporary files."""
    import fcntl

    if not out.parent.is_dir():
        raise ParameterError("--out", str(out), "its parent folder does not exist")
    with open(out.parent / f".{out.name}.lock", "a") as lock:
        try:
            fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            if progress:
                print(f"gearcosim: waiting for another sweep on {out} to finish", file=sys.stderr)
            fcntl.flock(lock, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(lock, fcntl.LOCK_UN)


def _probe_write(path: str, token: str) -> str:
    """Run on a worker: write a file holding ``token`` into ``path``; return its name."""
    name = Path(path) / f".reach-{token}-{os.getpid()}-{uuid.uuid4().hex[:8]}"
    name.write_text(token)
    return str(name)


def check_workers_reach(client, out: Path) -> None:
    """Refuse a dataset folder that a worker cannot write or that the client does not share.

    Every worker writes a probe file into ``out``; the client must then see each one with
    its content.  A worker on another machine (or in another folder: a relative path) would
    otherwise write the runs where the client never looks.

    Raises
    ------
    ParameterError
        Naming the folder and the first worker that failed.
    """
    token = uuid.uuid4().hex
    try:
        written = client.run(_probe_write, str(out), token)
    except Exception as exc:  # a worker raised (no such folder, read-only, ...)
        raise ParameterError("--out", str(out), f"a Dask worker cannot write there ({type(exc).__name__}: "
                             f"{exc}); give a folder every worker and this client share") from None
    if not written:
        raise ParameterError("--scheduler", str(client.scheduler.address if client.scheduler else None),
                             "has no workers")
    try:
        for worker, name in written.items():
            p = Path(name)
            try:
                seen = p.read_text() == token
            except OSError:
                seen = False
            if not seen:
                raise ParameterError("--out", str(out), f"is not shared: worker {worker} wrote {name} there, "
                                     "which this client does not see; give a folder every worker and "
                                     "this client share")
    finally:
        for name in written.values():
            with contextlib.suppress(OSError):
                Path(name).unlink()


def _confirmed(rec: dict, run: RunSpec, out: Path) -> dict:
    """The record as reported, or a failed one when its signals are not in ``out``."""
    if rec.get("status") == "ok" and not store.signals_path(out, run.run_id).is_file():
        return _died_record(run, f"the worker {rec.get('worker')} reported the run done, but its signals "
                                 f"are not in the dataset ({store.signals_path(out, run.run_id).name} "
                                 "missing): the worker does not share the dataset folder")
    return rec


def _run_sweep(spec, out, scheduler, workers, progress, fmu_dir, task, allowed_failures, client):
    store.recover(out)
    runs = spec.runs()
    done = store.completed(out) if (out / store.MANIFEST).is_file() else set()
    todo = [r for r in runs if r.run_id not in done]
    spec.validate(runs, skip=done)  # the done ones built and ran (the system's hash is in their id)
    store.prepare(out, spec, [r.run_id for r in runs])
    store.clean_temporary(out)
    records = {r["run_id"]: r for r in store.read_records(out)}
    if spec.engine == "fmi" and fmu_dir is None:
        fmu_dir = out / "fmus"
    task = task or execute_run
    t0 = time.perf_counter()
    failed = 0
    own = None
    created = False
    committer = store.Committer(out, records)
    pending = {}  # key -> future of the runs not yet stored; a stored one is released at once
    bar = SweepProgress(spec.name, len(todo)) if progress and todo else None
    old_handlers = {}
    stop = []  # the name of the first SIGINT or SIGTERM: the loop below stops at it
    if threading.current_thread() is threading.main_thread():
        def _stop(signum, frame):
            if stop:  # a second one: at once
                raise KeyboardInterrupt(stop[0])
            stop.append(_signal.Signals(signum).name)
        old_handlers = {s: _signal.signal(s, _stop) for s in (_signal.SIGINT, _signal.SIGTERM)}
    try:
        if todo:
            if spec.engine == "fmi":
                _locked_build(fmu_dir)  # once here, so workers find the FMUs up to date
            if client is None:
                created = True
                client, own = make_client(scheduler, min(workers or os.cpu_count() or 1, len(todo))
                                          if not scheduler else workers, allowed_failures)
            check_workers_reach(client, out)
            by_key = {}
            batch = uuid.uuid4().hex[:12]  # keys unique per sweep: no stale erred task is reused
            for r in todo:
                f = client.submit(task, r, str(out), None if fmu_dir is None else str(fmu_dir),
                                  key=f"gearcosim-run-{r.run_id}-{batch}", pure=False)
                by_key[f.key] = r
                pending[f.key] = f
            for futs in _completed_batches(pending, stop):
                new = []
                for fut in futs:
                    run = by_key.pop(fut.key)
                    try:
                        rec = _confirmed(fut.result(), run, out)
                    except Exception as exc:  # KilledWorker, or a task that raised
                        name = type(exc).__name__
                        why = ("its worker process died while running it" if name == "KilledWorker"
                               else "the task raised")
                        rec = _died_record(run, f"{why} ({name}: {exc})")
                    del pending[fut.key]
                    fut.release()  # the scheduler forgets it: a dead worker cannot take it back
                    new.append(rec)
                committer.add(new)
                for rec in new:
                    failed += rec["status"] != "ok"
                    if bar:
                        bar.update(rec["status"] != "ok")
    finally:
        committer.flush()  # the results in hand are stored even on an interruption
        if bar:
            bar.close()
        for f in pending.values():
            if not f.done():
                f.cancel()
        if created:
            client.close(timeout=30)
        if own is not None:
            own.close(timeout=30)
        for s, h in old_handlers.items():
            _signal.signal(s, h)
        table = store.rebuild_runs(out)
        store.write_card(out)
    return SweepSummary(out, len(runs), len(runs) - len(todo), len(todo), failed,
                        time.perf_counter() - t0, table)
