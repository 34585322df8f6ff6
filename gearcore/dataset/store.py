"""The sweep dataset on disk: per-run records and signals, the runs table, the manifest.

Layout of a dataset folder::

    DATASET/
      manifest.json            sweep file and its hash, system description, versions, times
      runs.parquet             one row per run; rebuilt from records/ (never the only copy)
      records/<run_id>.json    one per finished run (status ok or failed), the commit marker
      signals/<run_id>.parquet time_s and the kept signals of that run

Every file is written to a temporary name in its folder and renamed into place, so a
reader (or a killed sweep) sees a whole file or none.  A run's signals are written before
its record, so a record with status ``ok`` always has its signals.  The runs table is a
cache of the records: :func:`rebuild_runs` makes it again from them, which is what a
sweep does at its end, on Ctrl-C and on SIGTERM, and :func:`open_dataset` does when the
table is missing or out of date.

Signals are one Parquet file per run (``time_s`` first, float64, row groups of
:data:`ROW_GROUP` samples with min/max statistics): workers write their runs independently
with no shared writer or lock; a run is added, replaced or deleted as one file (resume
works per run); a reader takes one run and some columns without touching the others, and
a time window reads only the row groups that overlap it.  The cost is one file per run,
fine up to some 10^5 runs.
"""

from __future__ import annotations

import datetime
import json
import math
import os
import time as _time
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..base.errors import ParameterError

MANIFEST = "manifest.json"
RUNS = "runs.parquet"
RECORDS = "records"
SIGNALS = "signals"
#: Samples per Parquet row group of a run's signals (0.16 s at 25.6 kHz): the unit of a
#: time-sliced read.
ROW_GROUP = 4096
#: Columns that come first in the runs table, in this order.
LEAD_COLUMNS = ["run_id", "status", "message", "split", "split_group", "condition_id", "replicate",
                "system", "engine", "scenario", "duration_s", "sample_rate_Hz", "noise_snr_dB",
                "noise_seed"]
#: Suffix of a record staged by :class:`Committer` (renamed into place once the runs table
#: holds it).
STAGED = ".staged"
_UNITS = ("m_per_s2", "m_per_s", "rad_per_s2", "rad_per_s", "N_per_m", "N_m", "N", "J", "m", "rad")
#: Unit texts of the signal-name suffixes (for the signal files' metadata).
UNIT_TEXT = {"m_per_s2": "m/s^2", "m_per_s": "m/s", "rad_per_s2": "rad/s^2", "rad_per_s": "rad/s",
             "N_per_m": "N/m", "N_m": "N.m", "N": "N", "J": "J", "m": "m", "rad": "rad", "": "1"}


def _atomic_write(path: Path, write) -> None:
    """Call ``write(tmp_path)`` then rename the temporary file to ``path``."""
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        write(tmp)
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()


def write_json(path: Path, data: dict) -> None:
    """Write ``data`` as JSON atomically."""
    _atomic_write(Path(path), lambda p: p.write_text(json.dumps(data, indent=1, default=_jsonable) + "\n"))


def _jsonable(v):
    if isinstance(v, (np.floating, np.integer)):
        return v.item()
    if isinstance(v, Path):
        return str(v)
    return str(v)


def signal_unit(name: str) -> str:
    """The SI unit suffix of a signal name (``stage2.dte_m`` -> ``m``; empty if none)."""
    for u in _UNITS:
        if name.endswith("_" + u):
            return u
    return ""


def signature_columns(sig: dict) -> dict:
    """Flatten ``result_signature(...).as_dict()`` into runs-table columns.

    Per mesh ``M``: ``M.mesh_frequency_Hz``, ``M.shaft_frequency_Hz``, ``M.gmf{k}_<unit>``
    (the mesh line k f_m), ``M.gmf{k}{+n}_<unit>`` (its sidebands at n times the shaft
    frequency), ``M.shaft{k}x_<unit>`` (shaft harmonics) and the condition indicators
    ``M.<indicator>`` (``M.rms_<unit>``); plus ``signal_rms_<unit>``.  ``<unit>`` is the
    analysed signal's unit.
    """
    u = signal_unit(sig["signal"])
    us = f"_{u}" if u else ""
    out = {"analysed_signal": sig["signal"], f"signal_rms{us}": sig["rms"]}
    for m in sig["meshes"]:
        p = m["mesh"]
        out[f"{p}.mesh_frequency_Hz"] = m["mesh_frequency_Hz"]
        out[f"{p}.shaft"] = m["shaft"]
        out[f"{p}.shaft_frequency_Hz"] = m["shaft_frequency_Hz"]
        for r in m["sidebands"]:
            n = "" if r["order"] == 0 else f"{r['order']:+d}"
            out[f"{p}.gmf{r['harmonic']}{n}{us}"] = r["amplitude"]
        for k, h in enumerate(m["shaft_harmonics"], start=1):
            out[f"{p}.shaft{k}x{us}"] = h["amplitude"]
        for k, v in m["indicators"].items():
            out[f"{p}.{k}{us}" if k == "rms" else f"{p}.{k}"] = v
    return out


def fault_labels(faults: list) -> dict:
    """Label columns of a run from its effective fault tables (scenario faults with overrides).

    ``fault_count``; ``fault_kind`` (``healthy`` without faults, kinds joined by ``+``),
    ``fault_component``, ``fault_gear``, ``fault_tooth`` of the first fault; and every
    numeric key of every fault as ``fault[i].<key>`` (the severity: ``depth_mm``,
    ``height_fraction``, ...), the keys the fault table leaves out at their defaults
    (NaN for a default that depends on the geometry, such as the face width).
    """
    out = {"fault_count": len(faults),
           "fault_kind": "+".join(str(f.get("kind")) for f in faults) if faults else "healthy",
           "fault_component": faults[0].get("component") if faults else None,
           "fault_gear": faults[0].get("gear") if faults else None,
           "fault_tooth": faults[0].get("tooth") if faults else None}
    from ..base.fields import REQUIRED
    from ..stiffness.faults import FAULT_TYPES

    for i, f in enumerate(faults):
        cls = FAULT_TYPES.get(f.get("kind"))
        for fld in (cls.FIELDS if cls else ()):  # the kind's defaults, in file units
            if fld.key not in ("gear",) and fld.default is not REQUIRED and not isinstance(fld.default, str):
                out[f"fault[{i}].{fld.key}"] = (math.nan if fld.default is None
                                                 else fld.default / fld.scale)
        for k, v in f.items():
            if k not in ("kind", "component", "gear") and not isinstance(v, (dict, list)):
                out[f"fault[{i}].{k}"] = v
    return out


def records_dir(out) -> Path:
    """``DATASET/records``."""
    return Path(out) / RECORDS


def signals_path(out, run_id: str) -> Path:
    """``DATASET/signals/<run_id>.parquet``."""
    return Path(out) / SIGNALS / f"{run_id}.parquet"


def describe_signal(name: str) -> str:
    """A sentence saying what a signal column holds."""
    if name == "time_s":
        return "sample time from the start of the run"
    if name.endswith(".tacho_pulse"):
        return (f"once-per-revolution tachometer of {name[:-len('.tacho_pulse')]}: 1 at the first "
                "sample of each revolution, else 0")
    if name.endswith(".angle_rad"):
        return f"angle of {name[:-len('.angle_rad')]}, integrated from its speed, 0 at the start"
    return f"simulated {name} (SI unit in the name)"


def signal_metadata(run, kept, extra) -> dict:
    """Key-value metadata of a run's signal file: run id, sample rate, units, descriptions,
    and what was added to the kept signals (transfer path, noise)."""
    chans = {}
    for name in ["time_s", *kept, *extra]:
        unit = "s" if name == "time_s" else UNIT_TEXT.get(signal_unit(name), "1")
        how = []
        if name in kept and run.transfer is not None and signal_unit(name) == "m_per_s2":
            how.append("housing transfer path")
        if name in kept and run.noise_snr_dB is not None:
            how.append(f"white noise at {run.noise_snr_dB:g} dB SNR, seed {run.noise_seed}")
        chans[name] = {"unit": unit, "description": describe_signal(name), "added": how}
    return {"gearcosim.run_id": run.run_id, "gearcosim.condition_id": run.condition_id,
            "gearcosim.sample_rate_Hz": repr(float(run.sample_rate)),
            "gearcosim.system": Path(run.system_dir).name, "gearcosim.scenario": run.scenario,
            "gearcosim.channels": json.dumps(chans)}


def read_signal_metadata(path) -> dict:
    """The ``gearcosim.*`` metadata of a signal file (the channels table decoded)."""
    import pyarrow.parquet as pq

    meta = pq.read_schema(path).metadata or {}
    out = {k.decode(): v.decode() for k, v in meta.items() if k.startswith(b"gearcosim.")}
    if "gearcosim.channels" in out:
        out["gearcosim.channels"] = json.loads(out["gearcosim.channels"])
    return out


def write_signals(out, run_id: str, time: np.ndarray, signals: dict, metadata: dict | None = None) -> Path:
    """Write a run's signals (``time_s`` first) as Parquet, atomically, with ``metadata``
    (:func:`signal_metadata`) in the file's key-value metadata."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    cols = {"time_s": np.asarray(time, dtype=np.float64)}
    cols.update({k: np.asarray(v, dtype=np.float64) for k, v in signals.items()})
    table = pa.table(cols)
    if metadata:
        table = table.replace_schema_metadata({k: str(v) for k, v in metadata.items()})
    path = signals_path(out, run_id)
    path.parent.mkdir(parents=True, exist_ok=True)
    _atomic_write(path, lambda p: pq.write_table(table, p, row_group_size=ROW_GROUP,
                                                 write_statistics=True))
    return path


def write_record(out, record: dict) -> Path:
    """Write a run's record (``records/<run_id>.json``), atomically: the run is then done."""
    d = records_dir(out)
    d.mkdir(parents=True, exist_ok=True)
    path = d / f"{record['run_id']}.json"
    write_json(path, record)
    return path


def read_records(out) -> list:
    """Every readable run record of a dataset (unreadable ones are skipped)."""
    recs = []
    d = records_dir(out)
    if not d.is_dir():
        return recs
    for p in sorted(d.glob("*.json")):
        try:
            recs.append(json.loads(p.read_text()))
        except (OSError, json.JSONDecodeError):
            continue
    return recs


def completed(out) -> set:
    """Run ids whose record says ``ok`` and whose signals file exists."""
    return {r["run_id"] for r in read_records(out)
            if r.get("status") == "ok" and signals_path(out, r["run_id"]).is_file()}


def clean_temporary(out) -> None:
    """Remove the temporary files a killed writer left behind."""
    for sub in (RECORDS, SIGNALS, "."):
        d = Path(out) / sub
        if d.is_dir():
            for p in d.glob(".*.tmp"):
                try:
                    p.unlink()
                except OSError:
                    pass


def _row(rec: dict) -> dict:
    row = {"run_id": rec["run_id"], "status": rec["status"], "message": rec.get("message", "")}
    row.update(rec.get("params", {}))
    row.update(rec.get("labels", {}))
    row.update(rec.get("signature", {}))
    for k in ("wall_time_s", "run_time_s", "samples", "attempts", "worker", "finished_at"):
        if k in rec:
            row[k] = rec[k]
    return row


def _arrow_safe(df):
    """Make object columns of mixed Python types storable (mixed or list values become text)."""
    for c in df.columns:
        if df[c].dtype != object:
            continue
        vals = [v for v in df[c] if v is not None and not (isinstance(v, float) and np.isnan(v))]
        kinds = {("num" if isinstance(v, (int, float)) and not isinstance(v, bool) else type(v).__name__)
                 for v in vals}
        if len(kinds) > 1 or kinds & {"list", "dict"}:
            df[c] = [None if v is None else (json.dumps(v) if isinstance(v, (list, dict)) else str(v))
                     for v in df[c]]
        elif kinds == {"num"}:
            df[c] = df[c].astype(float)
    return df


def runs_frame(records: list):
    """The runs table (a pandas DataFrame, one row per record, sorted by run id)."""
    import pandas as pd

    rows = [_row(r) for r in records]
    df = pd.DataFrame(rows)
    if df.empty:
        df = pd.DataFrame(columns=LEAD_COLUMNS)
    order = list(LEAD_COLUMNS)
    for group in ("params", "labels", "signature"):
        for r in records:
            order += [c for c in r.get(group, {}) if c not in order]
    order = [c for c in order if c in df.columns]
    df = df[order + [c for c in df.columns if c not in order]]
    df = df.sort_values("run_id", kind="stable").reset_index(drop=True)
    return _arrow_safe(df)


def write_table(out, df) -> None:
    """Write the runs table ``df`` as ``runs.parquet``, atomically."""
    _atomic_write(Path(out) / RUNS, lambda p: df.to_parquet(p, index=False))


class Committer:
    """The client's writer of records and runs table, kept consistent with each other.

    A batch of records is first staged (``records/.<id>.json.staged``), then the runs
    table holding them replaces the old one, then the staged files are renamed into place:
    a kill at any point leaves at most staged files, which :func:`recover` renames (their
    runs are in the table) or removes (they are not).  Rewriting the table costs time in
    the number of runs, so a batch waits until four times the last commit's cost has passed
    (the commits take at most a fifth of the client's time; at most 10 s); :meth:`flush` commits at once.

    Parameters
    ----------
    out : path
        The dataset folder.
    records : dict
        Run id -> record of the runs already in the dataset.
    """

    def __init__(self, out, records: dict):
        import pandas  # noqa: F401 - imported here, not inside the first commit's cost

        self.out = Path(out)
        self.records = dict(records)
        self.buffer = []
        self.cost = 0.0
        self.last = -math.inf

    def add(self, records: list) -> None:
        """Take a batch of records; commit when the last commit is long enough ago."""
        self.buffer += records
        if self.buffer and _time.monotonic() - self.last >= min(4.0 * self.cost, 10.0):
            self.flush()

    def flush(self) -> None:
        """Commit the records taken so far."""
        if not self.buffer:
            return
        t0 = _time.perf_counter()
        d = records_dir(self.out)
        d.mkdir(parents=True, exist_ok=True)
        staged = []
        for rec in self.buffer:
            path = d / f".{rec['run_id']}.json{STAGED}"
            write_json(path, rec)
            staged.append((path, d / f"{rec['run_id']}.json"))
            self.records[rec["run_id"]] = rec
        write_table(self.out, runs_frame(list(self.records.values())))
        for a, b in staged:
            os.replace(a, b)
        self.buffer = []
        self.cost = _time.perf_counter() - t0
        self.last = _time.monotonic()


def _staged(out) -> list:
    d = records_dir(out)
    return sorted(d.glob(f".*.json{STAGED}")) if d.is_dir() else []


def _table_ids(out):
    import pyarrow.parquet as pq

    path = Path(out) / RUNS
    try:
        return set(pq.read_table(path, columns=["run_id"]).column("run_id").to_pylist())
    except (OSError, KeyError, ValueError):
        return None


def recover(out) -> None:
    """Finish or undo a commit a killed client left (see :class:`Committer`), and rebuild
    the runs table when it does not hold exactly the recorded runs."""
    out = Path(out)
    if not (out / MANIFEST).is_file():
        return
    staged = _staged(out)
    ids = _table_ids(out) or set()
    for path in staged:
        rid = path.name[1:-len(".json" + STAGED)]
        if rid in ids:
            os.replace(path, records_dir(out) / f"{rid}.json")
        else:
            path.unlink()
    have = {p.stem for p in records_dir(out).glob("*.json")} if records_dir(out).is_dir() else set()
    if _table_ids(out) != have:
        rebuild_runs(out)


def rebuild_runs(out):
    """Rebuild ``runs.parquet`` from the records (atomically) and return it as a DataFrame."""
    clean_temporary(out)
    df = runs_frame(read_records(out))
    write_table(out, df)
    return df


def package_versions() -> dict:
    """Versions of Python and of the packages a dataset depends on."""
    from importlib import metadata

    out = {"python": sys.version.split()[0]}
    for name in ("gearcosim", "numpy", "scipy", "numba", "dask", "distributed", "pandas", "pyarrow",
                 "fmpy", "pythonfmu"):
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = None
    import gearcore

    out["gearcore"] = gearcore.__version__
    return out


def _now() -> str:
    return datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds")


def prepare(out, spec, run_ids: list) -> dict:
    """Create (or reopen) a dataset folder for ``spec`` and write its manifest.

    A folder holding a dataset of another sweep (a different sweep-file hash) is refused.
    """
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise ParameterError("--out", str(out), "must be a folder (or not exist yet)")
    if not out.parent.exists():
        raise ParameterError("--out", str(out), "its parent folder does not exist")
    man_path = out / MANIFEST
    old = None
    if man_path.is_file():
        try:
            old = json.loads(man_path.read_text())
        except json.JSONDecodeError:
            old = None
        if old and old.get("sweep_sha256") != spec.sweep_hash:
            raise ParameterError("--out", str(out), "holds the dataset of another sweep file "
                                 f"({old.get('sweep_file')}, hash {str(old.get('sweep_sha256'))[:12]}); "
                                 "use a new folder")
    elif out.is_dir() and any(out.iterdir()):
        raise ParameterError("--out", str(out), "is a folder that is not a gearcosim dataset; use a new folder")
    out.mkdir(exist_ok=True)
    (out / RECORDS).mkdir(exist_ok=True)
    (out / SIGNALS).mkdir(exist_ok=True)
    system_toml = spec.system_dir / "system.toml"
    now = _now()
    manifest = {
        "format": "gearcosim-sweep-dataset/1",
        "name": spec.name,
        # names, not this machine's paths: the dataset is moved and shared
        "sweep_file": spec.path.name if spec.path else None,
        "sweep_sha256": spec.sweep_hash,
        "sweep": spec.text,
        "system": spec.system_dir.name,
        "system_dir": _system_dir_text(spec),
        "system_sha256": spec.system_hash,
        "system_description": system_toml.read_text(encoding="utf-8"),
        "engine": spec.engine,
        "duration_s": spec.duration,
        "sample_rate_Hz": spec.sample_rate,
        "signals": list(spec.signals),
        "analysed_signal": spec.signal,
        "settle_s": spec.settle,
        "noise": None if spec.noise is None else {"snr_dB": list(spec.noise.levels), "seed": spec.noise.seed},
        "replicates": spec.replicates,
        "tachometer": spec.tachometer,
        "variability": {"seed": spec.variability_seed,
                        "params": {d.key: {d.kind: list(d.values)} for d in spec.variability}},
        "fluctuation": None if spec.fluctuation is None else dict(spec.fluctuation.__dict__),
        "transfer": None if spec.transfer is None else {
            "model": spec.transfer.__dict__, "modes": spec.transfer.draw(spec.sample_rate)},
        "split": {"fractions": dict(zip(("train", "validation", "test"), spec.split.fractions)),
                  "seed": spec.split.seed, "by": list(spec.split.by) or "condition_id"},
        "run_ids": list(run_ids),
        "versions": package_versions(),
        "created": old.get("created", now) if old else now,
        "updated": now,
        "layout": {"runs": RUNS, "records": f"{RECORDS}/<run_id>.json",
                   "signals": f"{SIGNALS}/<run_id>.parquet"},
    }
    write_json(man_path, manifest)
    return manifest


def _system_dir_text(spec) -> str:
    """The system's folder as a packaged name or relative to the sweep file's folder."""
    from .spec import SYSTEM_MODELS

    if spec.system_dir.parent == SYSTEM_MODELS.resolve():
        return f"system_models/{spec.system_dir.name}"
    if spec.path is not None:
        try:
            return os.path.relpath(spec.system_dir, Path(spec.path).resolve().parent)
        except ValueError:
            pass
    return spec.system_dir.name


@dataclass(frozen=True)
class Dataset:
    """A sweep dataset opened for reading.

    Attributes
    ----------
    path : Path
        The dataset folder.
    manifest : dict
        ``manifest.json``: sweep file, hashes, system description, versions, times.
    runs : pandas.DataFrame
        One row per run: run id, status and message, parameters, labels, signature
        columns, wall time.
    """

    path: Path
    manifest: dict
    runs: object

    def signals(self, run_id: str, columns=None, t0: float | None = None, t1: float | None = None):
        """One run's signals as a DataFrame, optionally some columns and a time window.

        Parameters
        ----------
        run_id : str
            The run.
        columns : list of str, optional
            Signal columns to read (``time_s`` is always included).
        t0, t1 : float, optional
            Keep samples with ``t0 <= time_s < t1``, s; only the Parquet row groups that
            overlap the window are read.

        Returns
        -------
        pandas.DataFrame
            ``time_s`` and the signal columns (SI units in their names).
        """
        import pyarrow.parquet as pq

        path = signals_path(self.path, run_id)
        if not path.is_file():
            raise ParameterError("run_id", run_id, "has no signals in this dataset")
        cols = None
        if columns is not None:
            cols = ["time_s"] + [c for c in columns if c != "time_s"]
            have = set(pq.read_schema(path).names)
            for c in cols:
                if c not in have:
                    raise ParameterError("columns", c, f"no such signal; have {', '.join(sorted(have))}")
        filters = []
        if t0 is not None:
            filters.append(("time_s", ">=", float(t0)))
        if t1 is not None:
            filters.append(("time_s", "<", float(t1)))
        table = pq.read_table(path, columns=cols, filters=filters or None)
        return table.to_pandas()

    def record(self, run_id: str) -> dict:
        """The full record of a run (with the unflattened signature and warnings)."""
        p = records_dir(self.path) / f"{run_id}.json"
        if not p.is_file():
            raise ParameterError("run_id", run_id, "has no record in this dataset")
        return json.loads(p.read_text())


def open_dataset(path) -> Dataset:
    """Open a sweep dataset: its manifest, runs table (pandas) and signal access.

    The runs table is read from ``runs.parquet`` when that holds exactly the recorded
    runs and is newer than every record, and rebuilt from the records otherwise (without
    writing).

    Parameters
    ----------
    path : path
        The dataset folder (``gearcosim sweep --out``).

    Returns
    -------
    Dataset
    """
    import pandas as pd

    p = Path(path)
    if not (p / MANIFEST).is_file():
        raise ParameterError("DATASET", str(path), "is not a gearcosim sweep dataset (no manifest.json)")
    manifest = json.loads((p / MANIFEST).read_text())
    recs = list(records_dir(p).glob("*.json"))
    ids = {q.stem for q in recs}
    staged = {q.name[1:-len(".json" + STAGED)]: q for q in _staged(p)}
    runs = None
    table = p / RUNS
    if table.is_file() and all(q.stat().st_mtime <= table.stat().st_mtime for q in recs):
        runs = pd.read_parquet(table)
        # a commit cut short after its table: its staged records are in
        if set(runs["run_id"]) != ids | (set(runs["run_id"]) & set(staged)):
            runs = None
    if runs is None:
        runs = runs_frame(read_records(p))
    return Dataset(p, manifest, runs)


CARD = "README.md"
CARD_JSON = "dataset_card.json"
LICENCE = ("CC0-1.0: the records are generated by a simulation and carry no third-party data; "
           "the gearcosim code that made them is under the MIT licence")


def card(out) -> dict:
    """The dataset card as a dict: what the dataset holds, how it was made, the labels,
    units, sample rate, splits, how to load it and the licence (from the manifest and runs)."""
    ds = open_dataset(out)
    m, runs = ds.manifest, ds.runs
    ok = runs[runs["status"] == "ok"] if "status" in runs else runs
    count = lambda col: ({str(k): int(v) for k, v in ok[col].value_counts().items()}  # noqa: E731
                         if col in ok else {})
    return {
        "name": m["name"], "format": m["format"], "licence": LICENCE,
        "generator": f"gearcosim {m['versions'].get('gearcore')} ({m['engine']} engine)",
        "system": m["system"], "system_sha256": m["system_sha256"], "sweep_file": m["sweep_file"],
        "sweep_sha256": m["sweep_sha256"], "created": m["created"], "updated": m["updated"],
        "runs": int(len(runs)), "runs_ok": int(len(ok)),
        "duration_s": m["duration_s"], "sample_rate_Hz": m["sample_rate_Hz"],
        "signals": {s: UNIT_TEXT.get(signal_unit(s), "1") for s in m["signals"]},
        "analysed_signal": m["analysed_signal"], "noise": m["noise"],
        "replicates": m.get("replicates"), "variability": m.get("variability"),
        "fluctuation": m.get("fluctuation"),
        "transfer": m.get("transfer"), "split": m.get("split"),
        "labels": {"fault_kind": count("fault_kind"), "scenario": count("scenario")},
        "splits": count("split"), "conditions": int(ok["condition_id"].nunique()) if "condition_id" in ok else None,
        "columns": [str(c) for c in runs.columns],
        "layout": m["layout"],
        "load": ["import pandas as pd", f"runs = pd.read_parquet('{RUNS}')",
                 "sig = pd.read_parquet(f'signals/{run_id}.parquet')  # time_s and the channels",
                 "import pyarrow.parquet as pq; pq.read_schema(path).metadata  # run id, units"],
    }


def write_card(out) -> dict:
    """Write the dataset card into the dataset: ``README.md`` and ``dataset_card.json``."""
    c = card(out)
    write_json(Path(out) / CARD_JSON, c)
    lines = [f"# {c['name']}: a simulated gear-fault dataset", "",
             f"{c['runs']} runs ({c['runs_ok']} ok) of the `{c['system']}` gearbox, each "
             f"{c['duration_s']:g} s sampled at {c['sample_rate_Hz']:g} Hz, made by {c['generator']} "
             f"from the sweep file `{c['sweep_file']}` (SHA-256 {c['sweep_sha256'][:12]}, kept in "
             "manifest.json with the system description).", "",
             "## Labels", "", "| fault_kind | runs |", "| --- | --- |",
             *[f"| {k} | {v} |" for k, v in c["labels"]["fault_kind"].items()], "",
             f"Splits (column `split`, drawn by group: {json.dumps((c['split'] or {}).get('by'))}, "
             f"seed {(c['split'] or {}).get('seed')}; no group in two splits): "
             + ", ".join(f"{k} {v}" for k, v in c["splits"].items()) + ".", "",
             f"Replicates per condition: {c['replicates']} (column `replicate`; `condition_id` "
             "names the condition).", "",
             "Severity common to every fault kind: `severity.mean_stiffness_drop` and "
             "`severity.min_stiffness_drop` (drop of the mean and minimum mesh stiffness).", "",
             "## Signals and units", "", "| signal | unit |", "| --- | --- |",
             *[f"| {k} | {v} |" for k, v in c["signals"].items()],
             "", "Every run's signal file also holds `<shaft>.angle_rad` and `<shaft>.tacho_pulse` "
             "(once per revolution) when the sweep keeps the tachometer; its Parquet metadata names "
             "the run id, the sample rate and each channel's unit and description.", "",
             f"Noise (white, per record seed in `noise_seed`): {json.dumps(c['noise'])}.  "
             f"Variability drawn per record: {json.dumps(c['variability'])}.  Slow load or speed "
             f"fluctuation drawn per record (seed in `fluctuation_seed`): {json.dumps(c['fluctuation'])}.  "
             "Housing transfer path: "
             f"{json.dumps(c['transfer'])}.", "",
             "## Layout and loading", "", "```",
             *[f"{k}: {v}" for k, v in c["layout"].items()], "```", "", "```python", *c["load"], "```", "",
             "## Licence", "", c["licence"], ""]
    _atomic_write(Path(out) / CARD, lambda p: p.write_text("\n".join(lines)))
    return c


def export_mat(out, dest) -> Path:
    """Write a dataset as one MATLAB file (``scipy.io.savemat``, format 5).

    ``runs``: a struct of the runs table's columns (text columns as cell arrays);
    ``signals``: a struct with one field per ok run (``r_<run_id>``), each a struct of its
    channels and ``time_s``; ``sample_rate_Hz`` and ``card`` (the JSON dataset card).
    Field names are the column names with every character other than letters, digits
    and ``_`` replaced by ``_``; ``names`` maps them back.
    """
    import re

    from scipy.io import savemat

    ds = open_dataset(out)
    fix = lambda c: re.sub(r"\W", "_", c)  # noqa: E731
    names = {}
    runs = {}
    for c in ds.runs.columns:
        col = ds.runs[c]
        key = fix(c)
        names[key] = c
        runs[key] = (col.to_numpy(dtype=float) if col.dtype.kind in "fiub"
                     else np.array([("" if v is None else str(v)) for v in col], dtype=object))
    sigs = {}
    for rid in ds.runs.loc[ds.runs["status"] == "ok", "run_id"]:
        df = ds.signals(rid)
        sigs[f"r_{rid}"] = {fix(c): df[c].to_numpy() for c in df.columns}
        names.update({fix(c): c for c in df.columns})
    dest = Path(dest)
    savemat(dest, {"runs": runs, "signals": sigs, "sample_rate_Hz": float(ds.manifest["sample_rate_Hz"]),
                   "card": json.dumps(card(out)), "names": json.dumps(names)},
            long_field_names=True, do_compression=True)
    return dest
