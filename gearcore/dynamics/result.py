"""Simulation results: named SI signals over time, with provenance and completeness."""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np


@dataclass
class SimulationResult:
    """Signals of a run sampled at a fixed rate.

    Attributes
    ----------
    time : ndarray
        Sample times, s.
    signals : dict
        Column name (with its SI unit in the name, e.g. ``stage2.dte_m``) -> array.
    sample_rate : float
        Output sample rate, Hz.
    info : dict
        Provenance: system, scenario, engine, parameters that were overridden, run time.
    partial : bool
        True when the run stopped before its end (divergence, interruption, FMU error);
        the samples before the stop are kept.
    message : str
        Why the run is partial (empty otherwise).
    """

    time: np.ndarray
    signals: dict
    sample_rate: float
    info: dict = field(default_factory=dict)
    partial: bool = False
    message: str = ""

    def __getitem__(self, name: str) -> np.ndarray:
        if name == "time_s":
            return self.time
        try:
            return self.signals[name]
        except KeyError:
            raise KeyError(f"no signal {name!r}; have: {', '.join(self.signals)}") from None

    @property
    def names(self) -> list:
        return ["time_s", *self.signals]

    @property
    def duration(self) -> float:
        return float(self.time.size / self.sample_rate)

    def after(self, t_start: float) -> "SimulationResult":
        """The part of the result from ``t_start`` on (e.g. to drop the start-up)."""
        keep = self.time >= t_start - 0.5 / self.sample_rate
        return SimulationResult(self.time[keep], {k: v[keep] for k, v in self.signals.items()},
                                self.sample_rate, dict(self.info), self.partial, self.message)

    def to_csv(self, path) -> None:
        """Write a CSV with a header of the signal names; a partial result starts with a
        ``# partial result: <why>`` comment line."""
        path = Path(path)
        data = np.column_stack([self.time, *self.signals.values()]) if self.time.size else \
            np.empty((0, len(self.signals) + 1))
        header = ",".join(self.names)
        if self.partial:
            header = f"# partial result: {self.message}\n" + header
        from ..base.outputs import atomic_path

        meta = {"sample_rate_Hz": self.sample_rate, "samples": int(self.time.size),
                "status": "partial" if self.partial else "complete", "message": self.message,
                **self.info}
        # both written before either is renamed (the JSON last): a failure leaves the previous
        # pair, never a new CSV beside an old JSON
        with atomic_path(path.with_suffix(".json")) as side:
            side.write_text(json.dumps(meta, indent=2, default=str) + "\n", encoding="utf-8")
            with atomic_path(path) as tmp:  # a reader never sees half a file
                np.savetxt(tmp, data, delimiter=",", header=header, comments="", fmt="%.10e")

    @classmethod
    def from_csv(cls, path) -> "SimulationResult":
        """Read a CSV written by :meth:`to_csv` (or any CSV with a ``time_s`` column)."""
        from ..base.errors import ParameterError
        path = Path(path)
        if not path.is_file():
            raise ParameterError("RESULT", str(path), "must be an existing CSV file")
        try:
            lines = path.read_text(encoding="utf-8").splitlines()
        except UnicodeDecodeError:
            raise ParameterError("RESULT", str(path), "is not a UTF-8 text CSV") from None
        partial = bool(lines) and lines[0].startswith("# partial result:")
        message = lines[0].split(":", 1)[1].strip() if partial else ""
        body = [ln for ln in lines if not ln.startswith("#")]
        if not body:
            raise ParameterError("RESULT", str(path), "is empty")
        names = [h.strip() for h in body[0].split(",")]
        if "time_s" not in names:
            raise ParameterError("RESULT", str(path), "needs a time_s column")
        try:
            data = np.loadtxt(body[1:], delimiter=",", ndmin=2) if len(body) > 1 else \
                np.empty((0, len(names)))
        except ValueError as exc:
            raise ParameterError("RESULT", str(path), f"has a row that is not numeric ({exc})") from None
        it = names.index("time_s")
        time = data[:, it]
        fs = 1.0 / float(np.median(np.diff(time))) if time.size > 1 else math.nan
        signals = {n: data[:, i] for i, n in enumerate(names) if i != it}
        info = {}
        side = path.with_suffix(".json")
        if side.is_file():
            try:
                info = json.loads(side.read_text())
            except json.JSONDecodeError:
                info = {}
        return cls(time, signals, fs, info, partial, message)


class CsvStream:
    """Write a result to CSV as it is computed (a ``sink`` for the engines): constant memory.

    The rows go to a temporary file beside ``path`` as each chunk arrives; :meth:`finish`
    puts the file in place atomically (a partial result first gets its ``# partial result``
    line) with its JSON sidecar, as :meth:`SimulationResult.to_csv` writes them.  Running
    means and standard deviations of the columns are kept for the summary line.
    """

    def __init__(self, path, expected_samples: int | None = None):
        import tempfile

        self.path = Path(path)
        self.expected_samples = expected_samples
        fd, tmp = tempfile.mkstemp(prefix=f".{self.path.name}.", suffix=".part", dir=self.path.parent or ".")
        self._tmp = Path(tmp)
        self._fh = open(fd, "w", encoding="utf-8", newline="")
        self.names = None
        self.samples = 0
        self.sample_rate = math.nan
        self._sum = None
        self._sumsq = None
        self._checked = False

    def prepare(self, names: list) -> None:
        """Check, before the run starts, that a result of these columns fits on the disk."""
        self._check_space(len(names))
        self._checked = True

    def __call__(self, chunk: "SimulationResult") -> None:
        if self.names is None:
            self.names = chunk.names
            self.sample_rate = chunk.sample_rate
            if not self._checked:
                self._check_space(len(self.names))
            self._fh.write(",".join(self.names) + "\n")
            self._sum = np.zeros(len(self.names))
            self._sumsq = np.zeros(len(self.names))
        data = np.column_stack([chunk.time, *chunk.signals.values()])
        np.savetxt(self._fh, data, delimiter=",", fmt="%.10e")
        self.samples += data.shape[0]
        self._sum += data.sum(axis=0)
        self._sumsq += (data * data).sum(axis=0)

    def _check_space(self, columns: int) -> None:
        """Refuse a result that would not fit on the disk: rows of ``%.10e`` numbers
        (17 bytes with the comma) for the expected samples."""
        import shutil

        from ..base.errors import ParameterError

        if not self.expected_samples:
            return
        need = self.expected_samples * 17 * columns
        free = shutil.disk_usage(self.path.parent if str(self.path.parent) else ".").free
        if need > free:
            raise ParameterError("--out", str(self.path), f"the result needs about {need / 1e9:.3g} GB and its "
                                 f"disk has {free / 1e9:.3g} GB free (shorten --duration or lower --sample-rate)")

    def mean(self, name: str) -> float:
        return float(self._sum[self.names.index(name)] / max(self.samples, 1))

    def std(self, name: str) -> float:
        m = self.mean(name)
        return float(math.sqrt(max(self._sumsq[self.names.index(name)] / max(self.samples, 1) - m * m, 0.0)))

    def finish(self, result: "SimulationResult") -> Path:
        """Put the CSV and its JSON in place; ``result`` gives status, message and provenance."""
        import shutil

        from ..base.outputs import atomic_path, place

        meta = {"sample_rate_Hz": self.sample_rate, "samples": self.samples,
                "status": "partial" if result.partial else "complete", "message": result.message,
                **result.info}
        try:
            self._fh.close()  # flushes: a full disk shows here
            # the JSON is written first and renamed last (as to_csv): a failure leaves the
            # previous pair, never a new CSV beside an old JSON
            with atomic_path(self.path.with_suffix(".json")) as side:
                side.write_text(json.dumps(meta, indent=2, default=str) + "\n", encoding="utf-8")
                if result.partial:
                    with atomic_path(self.path) as final, open(final, "w", encoding="utf-8") as out, \
                            open(self._tmp, encoding="utf-8") as data:
                        out.write(f"# partial result: {result.message}\n")
                        shutil.copyfileobj(data, out)
                else:
                    place(self._tmp, self.path)
        finally:  # a failed write leaves no temporary file
            if self._tmp.exists():
                self._tmp.unlink()
        return self.path

    def abandon(self) -> None:
        """Remove the temporary file (nothing is put in place)."""
        try:
            self._fh.close()
        except OSError:  # the buffered rows do not fit on the disk: they are dropped anyway
            pass
        if self._tmp.exists():
            self._tmp.unlink()
