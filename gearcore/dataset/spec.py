"""Sweep files: a system, an engine, what to keep, and a design of runs.

A sweep file (TOML) names one system, the engine, the duration, the signals to keep and
their sample rate, and the design: grids (cartesian products of ``--set``-style keys and
scenarios) and/or seeded random draws, optionally with measurement noise::

    [sweep]
    name = "chip severity"
    system = "two_stage_spur"       # a packaged system under system_models/, or a folder
    engine = "reference"            # reference | fmi
    duration_s = 0.5
    sample_rate_Hz = 25600.0        # default: the system's
    signals = ["stage2.pinion.y_acceleration_m_per_s2"]   # default: the system's signal
    signal = "stage2.pinion.y_acceleration_m_per_s2"      # analysed (default: the system's
                                                          # if kept, else the first kept)
    settle_s = 0.1                  # analysis start (default: the system's, at most half the run)

    [set]                           # fixed overrides of every run
    "load.torque_N_m" = 28.448

    [[grid]]                        # one or more grids; the runs are their union
    scenario = ["chipped"]
    "fault[0].height_fraction" = [0.1, 0.3, 0.5]
    "system.input_speed_rpm" = [1500.0, 2896.0138]

    [random]                        # count seeded draws; crossed with the grid points
    count = 4
    seed = 1
    [random.params]
    "load.torque_N_m" = { uniform = [10.0, 40.0] }
    "stage2.mesh_damping_ratio" = { log_uniform = [0.02, 0.1] }
    "stage2.backlash_um" = { choice = [0.0, 5.0] }
    "fault[0].tooth" = { integers = [0, 35] }    # inclusive

    [noise]                         # optional white measurement noise on the kept signals
    snr_dB = 20.0
    seed = 7

``[sweep] replicates = N`` gives N records of every condition; ``noise.snr_dB`` may be a
list or ``{ start, stop, step }`` (an axis); ``[variability]`` (``seed``, ``params`` as in
``[random]``) draws keys anew for every record; ``[fluctuation]`` (``component``, ``terms``,
``amplitude``, ``frequency_range_Hz``, ``seed``) draws a slow load or speed fluctuation for
every record; ``[transfer]`` (``modes``,
``frequency_range_Hz``, ``damping_ratio``, ``seed``) puts a housing transfer path before the
sensor; ``[split]`` (``train``, ``validation``, ``test``, ``seed``, ``by``) sets the split
drawn by group; ``tachometer = false`` leaves out the shaft angle and pulse channels
(docs/datasets.md).

A grid given as a table (``[grid]``) is one grid.  Without a grid the random draws are the
runs; with both, every grid point is run with every draw (the same draws for every grid
point, so points compare at equal random parameters).  ``scenario`` defaults to
``healthy``.  Everything is converted to SI on reading; all values are checked when the
sweep is created, and :meth:`SweepSpec.validate` builds every run's system.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import math
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from ..scenario import ENGINES
from ..base.errors import ParameterError
from ..stiffness.spec import read_toml

#: Folder of the packaged systems.
SYSTEM_MODELS = Path(__file__).resolve().parents[2] / "system_models"
TOP_KEYS = {"sweep", "set", "grid", "random", "noise", "variability", "fluctuation", "transfer", "split"}
SWEEP_KEYS = {"name", "system", "engine", "duration_s", "sample_rate_Hz", "signals", "signal",
              "settle_s", "steps_per_sample", "replicates", "tachometer"}
SPLITS = ("train", "validation", "test")
DISTRIBUTIONS = ("uniform", "log_uniform", "choice", "integers")


def _is_number(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def toml_value(value) -> str:
    """Write a parameter value as the TOML text ``--set KEY=VALUE`` reads back unchanged."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value)
    if isinstance(value, (int, str)):
        return json.dumps(value)
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(toml_value(v) for v in value) + "]"
    raise ParameterError("value", value, "must be a number, string, boolean or list of them")


def _check_key(where: str, key) -> str:
    if not isinstance(key, str) or not key or "=" in key:
        raise ParameterError(where, key, "must be a --set key, e.g. load.torque_N_m or fault[0].depth_mm")
    return key


def _check_value(where: str, value):
    if isinstance(value, float) and not math.isfinite(value):
        raise ParameterError(where, value, "must be finite")
    if isinstance(value, dict):
        raise ParameterError(where, value, "must be a number, string, boolean or list, not a table")
    if isinstance(value, list):
        for v in value:
            _check_value(where, v)
    return value


def derived_seed(*parts) -> int:
    """A record's seed from the sweep's seed and what identifies the record: the first 32 bits
    of the SHA-256 of the parts joined by ':', so every draw is reproducible from the sweep
    file alone and independent of the order the runs are made in.

    >>> derived_seed(7, "c0", 1) == derived_seed(7, "c0", 1) != derived_seed(7, "c0", 2)
    True
    """
    return int(hashlib.sha256(":".join(str(p) for p in parts).encode()).hexdigest()[:8], 16)


@dataclass(frozen=True)
class Distribution:
    """A random draw of one parameter.

    Attributes
    ----------
    key : str
        The ``--set`` key drawn (or ``scenario``).
    kind : {"uniform", "log_uniform", "choice", "integers"}
        ``uniform``: ``low + (high - low) U``; ``log_uniform``: uniform in log between two
        positive bounds; ``choice``: one of ``values`` with equal probability; ``integers``:
        an integer in [low, high] inclusive.
    values : tuple
        (low, high) for the ranges, the choices for ``choice``.
    section : str
        The sweep file's table it comes from (``random`` or ``variability``), for messages.
    """

    key: str
    kind: str
    values: tuple
    section: str = field(default="random", compare=False)

    def __post_init__(self):
        where = f"{self.section}.params.{self.key}.{self.kind}"
        if self.kind not in DISTRIBUTIONS:
            raise ParameterError(f"{self.section}.params.{self.key}", self.kind,
                                 f"unknown distribution; allowed: {', '.join(DISTRIBUTIONS)}")
        v = self.values
        if self.kind == "choice":
            if len(v) == 0:
                raise ParameterError(where, list(v), "must list at least one value")
            for x in v:
                _check_value(where, x)
            return
        if len(v) != 2 or not all(_is_number(x) for x in v):
            raise ParameterError(where, list(v), "must be [low, high], two finite numbers")
        low, high = v
        if not low <= high:
            raise ParameterError(where, list(v), "must have low <= high")
        if self.kind == "log_uniform" and not low > 0:
            raise ParameterError(where, list(v), "must have 0 < low <= high")
        if self.kind == "integers" and not all(float(x).is_integer() for x in v):
            raise ParameterError(where, list(v), "must be two integers")

    def draw(self, rng: np.random.Generator):
        """One value (a Python number or the chosen value) from ``rng``."""
        if self.kind == "uniform":
            return float(rng.uniform(self.values[0], self.values[1]))
        if self.kind == "log_uniform":
            return float(math.exp(rng.uniform(math.log(self.values[0]), math.log(self.values[1]))))
        if self.kind == "integers":
            return int(rng.integers(int(self.values[0]), int(self.values[1]), endpoint=True))
        return self.values[int(rng.integers(len(self.values)))]


@dataclass(frozen=True)
class Noise:
    """White Gaussian measurement noise added to every kept signal.

    Attributes
    ----------
    snr_dB : float or tuple
        Signal-to-noise ratio(s), dB (several: an axis of the sweep): the noise variance is the signal's variance (over the
        whole record, mean removed) divided by ``10 ** (snr_dB / 10)``.
    seed : int
        Base seed; each run's noise seed is derived from it and the run id (recorded).
    """

    snr_dB: float | tuple
    seed: int

    @property
    def levels(self) -> tuple:
        """The SNRs of the sweep, dB (an axis: every point is run at each)."""
        return tuple(self.snr_dB) if isinstance(self.snr_dB, (tuple, list)) else (self.snr_dB,)

    def __post_init__(self):
        for v in self.levels:
            if not _is_number(v):
                raise ParameterError("noise.snr_dB", self.snr_dB, "must be a finite number, dB, a list of "
                                     "them or { start, stop, step }")
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or self.seed < 0:
            raise ParameterError("noise.seed", self.seed, "must be an integer >= 0")


@dataclass(frozen=True)
class Transfer:
    """The housing's transfer path from the gear centre to the sensor: a few seeded modes.

    The sensor sees the sum of ``modes`` digital resonators (:func:`scipy.signal.iirpeak`,
    unit gain at the mode's frequency, ``Q = 1 / (2 zeta)``), each scaled by a residue
    drawn uniformly in [0.5, 1], the frequencies uniform in ``frequency_range_Hz`` and the
    damping ratios uniform in ``damping_ratio`` (modal superposition of a lightly damped
    structure; docs/datasets.md).  One draw, from ``seed``, for the whole sweep (one rig).

    Attributes
    ----------
    modes : int
        Number of modes.
    frequency_range_Hz : tuple
        (low, high) of the modal frequencies, Hz (below the Nyquist frequency).
    damping_ratio : tuple
        (low, high) of the modal damping ratios.
    seed : int
        Seed of the draw.
    """

    modes: int = 3
    frequency_range_Hz: tuple = (2000.0, 8000.0)
    damping_ratio: tuple = (0.02, 0.05)
    seed: int = 0

    def __post_init__(self):
        if isinstance(self.modes, bool) or not isinstance(self.modes, int) or not 1 <= self.modes <= 20:
            raise ParameterError("transfer.modes", self.modes, "must be an integer from 1 to 20")
        for key, (v, lo) in {"frequency_range_Hz": (self.frequency_range_Hz, 0.0),
                             "damping_ratio": (self.damping_ratio, 0.0)}.items():
            if len(v) != 2 or not all(_is_number(x) for x in v) or not lo < v[0] <= v[1]:
                raise ParameterError(f"transfer.{key}", list(v), "must be [low, high] with 0 < low <= high")
        if self.damping_ratio[1] >= 0.5:
            raise ParameterError("transfer.damping_ratio", list(self.damping_ratio), "must be below 0.5")
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or self.seed < 0:
            raise ParameterError("transfer.seed", self.seed, "must be an integer >= 0")

    def draw(self, sample_rate: float) -> dict:
        """The modes: ``{"frequency_Hz": [...], "damping_ratio": [...], "residue": [...]}``."""
        if self.frequency_range_Hz[1] >= 0.5 * sample_rate:
            raise ParameterError("transfer.frequency_range_Hz", list(self.frequency_range_Hz),
                                 f"must stay below the Nyquist frequency {0.5 * sample_rate:g} Hz")
        rng = np.random.default_rng(self.seed)
        f = np.sort(rng.uniform(*self.frequency_range_Hz, self.modes))
        z = rng.uniform(*self.damping_ratio, self.modes)
        r = rng.uniform(0.5, 1.0, self.modes)
        return {"frequency_Hz": [float(x) for x in f], "damping_ratio": [float(x) for x in z],
                "residue": [float(x) for x in r]}


@dataclass(frozen=True)
class Fluctuation:
    """A slow fluctuation of a Motor's or Load's torque law, drawn anew for every record.

    Each record gets ``terms`` sinusoids of the law's fluctuation
    ``g(t) = 1 + sum_k a_k sin(2 pi f_k t + phi_k)`` (``TorqueLaw.fluctuation*``): a_k
    uniform in ``amplitude``, f_k uniform in ``frequency_range_Hz``, phi_k uniform in
    [0, 360) deg, from the record's own seed (derived from ``seed``, its condition and its
    replicate; recorded as ``fluctuation_seed``).  The draws are applied as the record's
    ``<component>.fluctuation<k>_*`` overrides (columns ``variability.<key>``).

    Attributes
    ----------
    component : str
        The Motor or Load whose law fluctuates (its set speed for a speed law, else its torque).
    terms : int
        Number of sinusoids, 1 to 3.
    amplitude : tuple
        (low, high) of each relative amplitude a_k, with ``terms * high < 1``.
    frequency_range_Hz : tuple
        (low, high) of the frequencies, Hz (0 < low <= high; keep them well below the shaft
        rates: a slow fluctuation).
    seed : int
        Base seed.
    """

    component: str = "load"
    terms: int = 2
    amplitude: tuple = (0.01, 0.05)
    frequency_range_Hz: tuple = (0.5, 5.0)
    seed: int = 0

    def __post_init__(self):
        if not isinstance(self.component, str) or not self.component:
            raise ParameterError("fluctuation.component", self.component, "must name a Motor or Load component")
        if isinstance(self.terms, bool) or not isinstance(self.terms, int) or not 1 <= self.terms <= 3:
            raise ParameterError("fluctuation.terms", self.terms, "must be an integer from 1 to 3")
        a = self.amplitude
        if len(a) != 2 or not all(_is_number(x) for x in a) or not 0.0 <= a[0] <= a[1] \
                or not self.terms * a[1] < 1.0:
            raise ParameterError("fluctuation.amplitude", list(a), f"must be [low, high] with 0 <= low <= high "
                                 f"and terms x high < 1 (terms = {self.terms}): fractions of the mean")
        f = self.frequency_range_Hz
        if len(f) != 2 or not all(_is_number(x) for x in f) or not 0.0 < f[0] <= f[1]:
            raise ParameterError("fluctuation.frequency_range_Hz", list(f), "must be [low, high] with 0 < low <= high, Hz")
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or self.seed < 0:
            raise ParameterError("fluctuation.seed", self.seed, "must be an integer >= 0")

    def record_seed(self, condition_id: str, replicate: int) -> int:
        """The seed of one record's draw: from the base seed, its condition and replicate."""
        return derived_seed("fluctuation", self.seed, condition_id, replicate)

    def draw(self, seed: int) -> tuple:
        """The ``(key, value)`` overrides of one record (file units: Hz, deg), from ``seed``."""
        rng = np.random.default_rng(seed)
        out = []
        for k in range(1, self.terms + 1):
            a = float(rng.uniform(*self.amplitude))
            f = float(rng.uniform(*self.frequency_range_Hz))
            ph = float(rng.uniform(0.0, 360.0))
            out += [(f"{self.component}.fluctuation{k}_amplitude", a),
                    (f"{self.component}.fluctuation{k}_frequency_Hz", f),
                    (f"{self.component}.fluctuation{k}_phase_deg", ph)]
        return tuple(out)


@dataclass(frozen=True)
class Split:
    """Train/validation/test fractions, drawn by group so no group is in two splits.

    Attributes
    ----------
    fractions : tuple
        Fractions of the groups in train, validation, test (sum 1).
    seed : int
        Seed of the shuffle of the groups.
    by : tuple
        Keys whose values form a group (e.g. the operating point); empty: the condition
        (everything but replicate, noise and variability).
    """

    fractions: tuple = (0.7, 0.15, 0.15)
    seed: int = 0
    by: tuple = ()

    def __post_init__(self):
        if len(self.fractions) != 3 or not all(_is_number(x) and x >= 0 for x in self.fractions) \
                or abs(sum(self.fractions) - 1.0) > 1e-9:
            raise ParameterError("split", dict(zip(SPLITS, self.fractions)),
                                 "train, validation and test must be numbers >= 0 summing to 1")
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or self.seed < 0:
            raise ParameterError("split.seed", self.seed, "must be an integer >= 0")

    def assign(self, groups: list) -> dict:
        """Group -> split name: the distinct groups (in first-seen order) shuffled with the
        seed, then the first ``round(train n)`` train, the next ``round(validation n)``
        validation, the rest test."""
        uniq = list(dict.fromkeys(groups))
        order = np.random.default_rng(self.seed).permutation(len(uniq))
        n = len(uniq)
        n_train = int(round(self.fractions[0] * n))
        n_val = min(n - n_train, int(round(self.fractions[1] * n)))
        out = {}
        for rank, i in enumerate(order):
            out[uniq[i]] = "train" if rank < n_train else "validation" if rank < n_train + n_val else "test"
        return out


@dataclass(frozen=True)
class RunSpec:
    """One simulation of a sweep, identified by the hash of everything that determines it.

    Attributes
    ----------
    system_dir : str
        Folder holding ``system.toml``.
    system_hash : str
        SHA-256 of the ``system.toml`` text (a changed description is a different run).
    scenario : str
        Scenario name.
    overrides : tuple
        ``(key, value)`` pairs in a fixed order (sorted by key), applied as ``--set``.
    engine : str
        ``reference`` or ``fmi``.
    duration : float
        Simulated time, s.
    sample_rate : float
        Output sample rate, Hz.
    signals : tuple
        Names of the kept signals.
    signal : str
        The analysed signal.
    settle : float
        Analysis start, s.
    noise_snr_dB : float or None
        Measurement noise SNR, dB (None: no noise).
    noise_seed : int or None
        Seed of this run's noise.
    steps_per_sample : int or None
        fmi engine: communication steps per sample (None: the engine's default).
    replicate : int or None
        Index of the repeated record of one condition (None: the sweep has no replicates).
    variability : tuple
        ``(key, value)`` overrides drawn for this run alone (``[variability]``, and the
        ``[fluctuation]`` draws).
    transfer : dict or None
        The housing transfer path applied to the kept signals (``[transfer]``).
    tachometer : bool
        Store each shaft's integrated angle and once-per-revolution pulse.
    fluctuation_seed : int or None
        Seed of this run's ``[fluctuation]`` draw (None: no fluctuation).
    split : str or None
        ``train``, ``validation`` or ``test`` (a label, not part of the identity).
    group : str or None
        The split group this run belongs to (a label).
    """

    system_dir: str
    system_hash: str
    scenario: str
    overrides: tuple
    engine: str
    duration: float
    sample_rate: float
    signals: tuple
    signal: str
    settle: float
    noise_snr_dB: float | None = None
    noise_seed: int | None = None
    steps_per_sample: int | None = None
    replicate: int | None = None
    variability: tuple = ()
    transfer: dict | None = None
    tachometer: bool = False
    fluctuation_seed: int | None = None
    split: str | None = field(default=None, compare=False)
    group: str | None = field(default=None, compare=False)

    def identity(self) -> dict:
        """The parameters hashed into :attr:`run_id` (JSON-serialisable).

        The replicate, variability, transfer path and tachometer keys appear only when
        used, so the run ids of a sweep without them do not change."""
        ident = {"system": Path(self.system_dir).name, "system_sha256": self.system_hash,
                 "scenario": self.scenario, "overrides": [[k, v] for k, v in self.overrides],
                 "engine": self.engine, "duration_s": self.duration, "sample_rate_Hz": self.sample_rate,
                 "signals": list(self.signals), "signal": self.signal, "settle_s": self.settle,
                 "noise_snr_dB": self.noise_snr_dB, "noise_seed": self.noise_seed,
                 "steps_per_sample": self.steps_per_sample}
        if self.replicate is not None:
            ident["replicate"] = self.replicate
        if self.variability:
            ident["variability"] = [[k, v] for k, v in self.variability]
        if self.transfer is not None:
            ident["transfer"] = self.transfer
        if self.tachometer:
            ident["tachometer"] = True
        if self.fluctuation_seed is not None:
            ident["fluctuation_seed"] = self.fluctuation_seed
        return ident

    @property
    def condition_id(self) -> str:
        """16 hex digits naming the run's condition: the identity without the replicate,
        the noise (level and seed), the variability draws and the transfer path.  Runs of
        one condition share a split, so no condition is in two of them."""
        ident = self.identity()
        for k in ("replicate", "noise_snr_dB", "noise_seed", "variability", "transfer", "fluctuation_seed"):
            ident.pop(k, None)
        text = json.dumps(ident, sort_keys=True, separators=(",", ":"))
        return hashlib.sha256(text.encode()).hexdigest()[:16]

    @property
    def all_overrides(self) -> tuple:
        """The overrides with the variability draws applied (a draw replaces the same key)."""
        over = dict(self.overrides)
        over.update(dict(self.variability))
        return tuple(sorted(over.items()))

    @property
    def run_id(self) -> str:
        """16 hex digits of the SHA-256 of :meth:`identity` (canonical JSON)."""
        text = json.dumps(self.identity(), sort_keys=True, separators=(",", ":"))
        return hashlib.sha256(text.encode()).hexdigest()[:16]

    @property
    def set_texts(self) -> list:
        """The overrides as ``KEY=VALUE`` texts for :func:`~gearcore.scenario.run_scenario`."""
        return [f"{k}={toml_value(v)}" for k, v in self.all_overrides]

    def describe(self) -> str:
        """``scenario = "chipped", fault[0].height_fraction = 0.3`` (for messages)."""
        return ", ".join([f"scenario = {self.scenario!r}"] + [f"{k} = {v!r}" for k, v in self.overrides])


@dataclass(frozen=True)
class SweepSpec:
    """A validated sweep file.

    Attributes
    ----------
    name : str
        Sweep name.
    system_dir : Path
        Folder holding the system's ``system.toml``.
    engine : str
        ``reference`` or ``fmi``.
    duration : float
        Simulated time of every run, s.
    sample_rate : float
        Output sample rate, Hz.
    signals : tuple
        Kept signals.
    signal : str
        Analysed signal (one of ``signals``).
    settle : float
        Analysis start, s.
    fixed : tuple
        ``(key, value)`` overrides of every run (``[set]``).
    grids : tuple
        Each grid as a tuple of ``(key, values)``; ``scenario`` may be a key.
    draws : tuple
        The random :class:`Distribution` s.
    draw_count : int
        Number of random draws (0: no random part).
    draw_seed : int
        Seed of the draws.
    noise : Noise or None
        Measurement noise.
    steps_per_sample : int or None
        fmi engine: communication steps per sample.
    text : str
        The sweep file as read (kept in the manifest).
    path : Path or None
        The sweep file.
    replicates : int
        Records per condition, each with its own noise seed and variability draw.
    tachometer : bool
        Store each shaft's angle and once-per-revolution pulse.
    variability : tuple
        :class:`Distribution` s drawn anew for every run (``[variability.params]``).
    variability_seed : int
        Base seed of those draws (each run's from it, its condition and replicate).
    transfer : Transfer or None
        Housing transfer path applied to the kept signals.
    fluctuation : Fluctuation or None
        Slow load or speed fluctuation drawn per record.
    split : Split
        The train/validation/test split.
    """

    name: str
    system_dir: Path
    engine: str
    duration: float
    sample_rate: float
    signals: tuple
    signal: str
    settle: float
    fixed: tuple = ()
    grids: tuple = ()
    draws: tuple = ()
    draw_count: int = 0
    draw_seed: int = 0
    noise: Noise | None = None
    steps_per_sample: int | None = None
    text: str = ""
    path: Path | None = field(default=None, compare=False)
    replicates: int = 1
    tachometer: bool = True
    variability: tuple = ()
    variability_seed: int = 0
    transfer: Transfer | None = None
    split: Split = field(default_factory=Split)
    fluctuation: Fluctuation | None = None

    def __post_init__(self):
        if isinstance(self.replicates, bool) or not isinstance(self.replicates, int) or self.replicates < 1:
            raise ParameterError("sweep.replicates", self.replicates, "must be an integer >= 1")
        if not isinstance(self.tachometer, bool):
            raise ParameterError("sweep.tachometer", self.tachometer, "must be true or false")
        if self.engine not in ENGINES:
            raise ParameterError("sweep.engine", self.engine, f"must be one of {', '.join(ENGINES)}")
        if not (_is_number(self.duration) and self.duration > 0):
            raise ParameterError("sweep.duration_s", self.duration, "must be a finite number > 0 s")
        if not (_is_number(self.sample_rate) and self.sample_rate > 0):
            raise ParameterError("sweep.sample_rate_Hz", self.sample_rate, "must be a finite number > 0 Hz")
        if not (_is_number(self.settle) and 0 <= self.settle < self.duration):
            raise ParameterError("sweep.settle_s", self.settle,
                                 f"must be >= 0 s and below the duration {self.duration:g} s")
        if self.signal not in self.signals:
            raise ParameterError("sweep.signal", self.signal,
                                 f"must be one of the kept signals: {', '.join(self.signals)}")
        if isinstance(self.draw_count, bool) or not isinstance(self.draw_count, int) or self.draw_count < 0:
            raise ParameterError("random.count", self.draw_count, "must be an integer >= 0")
        if self.draws and self.draw_count == 0:
            raise ParameterError("random.count", self.draw_count, "must be >= 1 when random.params are given")
        if not self.grids and not self.draw_count:
            raise ParameterError("grid", None, "the sweep needs a [grid] or a [random] design")
        if self.steps_per_sample is not None and (isinstance(self.steps_per_sample, bool) or not isinstance(
                self.steps_per_sample, int) or self.steps_per_sample < 1):
            raise ParameterError("sweep.steps_per_sample", self.steps_per_sample, "must be an integer >= 1")

    @property
    def system_hash(self) -> str:
        """SHA-256 of the system description text."""
        return hashlib.sha256((self.system_dir / "system.toml").read_bytes()).hexdigest()

    @property
    def sweep_hash(self) -> str:
        """SHA-256 of the sweep file text."""
        return hashlib.sha256(self.text.encode()).hexdigest()

    def points(self) -> list:
        """Every run's parameters as a dict (``scenario`` and override keys), in design order."""
        grid_points = []
        for grid in self.grids:
            keys = [k for k, _ in grid]
            for combo in itertools.product(*(vals for _, vals in grid)):
                grid_points.append(dict(zip(keys, combo)))
        draws = []
        if self.draw_count:
            rng = np.random.default_rng(self.draw_seed)
            draws = [{d.key: d.draw(rng) for d in self.draws} for _ in range(self.draw_count)]
        if grid_points and draws:
            return [{**g, **d} for g in grid_points for d in draws]
        return grid_points or draws

    def runs(self) -> list:
        """The :class:`RunSpec` of every point, noise level and replicate (duplicate points
        removed, first kept), with their split."""
        out, seen = [], set()
        system_hash = self.system_hash
        levels = self.noise.levels if self.noise is not None else (None,)
        transfer = self.transfer.draw(self.sample_rate) if self.transfer is not None else None
        for p in self.points():
            p = dict(p)
            scenario = p.pop("scenario", "healthy")
            if not isinstance(scenario, str):
                raise ParameterError("scenario", scenario, "must be a scenario name (a string)")
            over = dict(self.fixed)
            over.update(p)
            for snr in levels:
                for rep in range(self.replicates):
                    run = RunSpec(str(self.system_dir), system_hash, scenario, tuple(sorted(over.items())),
                                  self.engine, float(self.duration), float(self.sample_rate), self.signals,
                                  self.signal, float(self.settle), snr, None, self.steps_per_sample,
                                  rep if self.replicates > 1 else None, (), transfer, self.tachometer)
                    if self.variability:
                        rng = np.random.default_rng(derived_seed(self.variability_seed, run.condition_id, rep))
                        run = replace(run, variability=tuple(sorted((d.key, d.draw(rng))
                                                                    for d in self.variability)))
                    if self.fluctuation is not None:  # its own seed: the same draw whatever [variability] holds
                        fseed = self.fluctuation.record_seed(run.condition_id, rep)
                        drawn = dict(run.variability)
                        drawn.update(self.fluctuation.draw(fseed))
                        run = replace(run, variability=tuple(sorted(drawn.items())), fluctuation_seed=fseed)
                    if self.noise is not None:
                        run = replace(run, noise_seed=derived_seed(self.noise.seed, run.run_id))
                    if run.run_id not in seen:
                        seen.add(run.run_id)
                        out.append(run)
        groups = [self.group_of(r) for r in out]
        split = self.split.assign(groups)
        return [replace(r, split=split[g], group=g) for r, g in zip(out, groups)]

    def group_of(self, run: RunSpec) -> str:
        """The split group of a run: its condition id, or the values of ``split.by``."""
        if not self.split.by:
            return run.condition_id
        over = dict(run.overrides)
        vals = [run.scenario if k == "scenario" else over.get(k) for k in self.split.by]
        return json.dumps(vals)

    def validate(self, runs=None, skip=()) -> list:
        """Build every run's :class:`~gearcore.dynamics.system.System`; return the runs.

        ``runs`` defaults to :meth:`runs`; run ids in ``skip`` (runs already done) are not
        built.  A run is named by its index in ``runs``.

        Raises
        ------
        ParameterError
            On the first run that does not build, naming its parameters.
        """
        from ..dynamics.description import load_description

        desc = load_description(self.system_dir)
        runs = self.runs() if runs is None else runs
        for i, run in enumerate(runs):
            if run.run_id in skip:
                continue
            try:
                desc.build(run.scenario, run.set_texts)
            except ParameterError as err:
                raise ParameterError(err.name, err.value,
                                     f"{err.allowed} (run {i}: {run.describe()})") from None
        return runs


def _resolve_system(value, base: Path) -> Path:
    if not isinstance(value, str) or not value:
        raise ParameterError("sweep.system", value, "must name a packaged system or a folder")
    for cand in (base / value, Path(value), SYSTEM_MODELS / value):
        if (cand / "system.toml").is_file():
            return cand.resolve()
    have = ", ".join(sorted(p.name for p in SYSTEM_MODELS.iterdir() if (p / "system.toml").is_file()))
    raise ParameterError("sweep.system", value, f"no such system; packaged: {have}, or a folder holding system.toml")


def _values(where: str, v) -> tuple:
    if not isinstance(v, list) or not v:
        raise ParameterError(where, v, "must be a non-empty list of values")
    return tuple(_check_value(where, x) for x in v)


def parse_sweep(data: dict, base_dir=".", text: str = "", path=None) -> SweepSpec:
    """Validate a sweep given as a dict (the parsed TOML); paths are relative to ``base_dir``."""
    from ..dynamics.description import load_description

    base = Path(base_dir)
    for k in data:
        if k not in TOP_KEYS:
            raise ParameterError(k, data[k], f"unknown top-level key; allowed: {', '.join(sorted(TOP_KEYS))}")
    sw = data.get("sweep")
    if not isinstance(sw, dict):
        raise ParameterError("sweep", sw, "missing: a [sweep] table with at least system and duration_s")
    for k in sw:
        if k not in SWEEP_KEYS:
            raise ParameterError(f"sweep.{k}", sw[k], f"unknown key; allowed: {', '.join(sorted(SWEEP_KEYS))}")
    system_dir = _resolve_system(sw.get("system"), base)
    desc = load_description(system_dir)
    d = desc.defaults
    if "duration_s" not in sw:
        raise ParameterError("sweep.duration_s", None, "missing: the simulated time of each run, s")
    engine = sw.get("engine", "reference")
    sample_rate = sw.get("sample_rate_Hz", d["sample_rate"])
    signal = sw.get("signal", d["signal"])
    signals = sw.get("signals", [signal] if signal else None)
    if not isinstance(signals, list) or not signals or not all(isinstance(s, str) for s in signals):
        raise ParameterError("sweep.signals", signals, "must be a non-empty list of signal names")
    if len(set(signals)) != len(signals):
        raise ParameterError("sweep.signals", signals, "must not repeat a name")
    if "signal" not in sw and signal not in signals:
        signal = signals[0]
    _check_signals(system_dir, signals)
    settle = sw.get("settle_s")
    if settle is None:  # the system's, at most half of a short run, as for a single run
        from ..signals.analysis import default_settle

        settle = default_settle(d["settle"], sw["duration_s"]) if _is_number(sw["duration_s"]) else d["settle"]
    fixed = data.get("set", {})
    if not isinstance(fixed, dict):
        raise ParameterError("set", fixed, "must be a table of --set keys and values")
    fixed_t = tuple((_check_key("set", k), _check_value(f"set.{k}", v)) for k, v in fixed.items())
    grids_raw = data.get("grid", [])
    if isinstance(grids_raw, dict):
        grids_raw = [grids_raw]
    if not isinstance(grids_raw, list):
        raise ParameterError("grid", grids_raw, "must be a table or an array of tables ([[grid]])")
    grids = []
    for gi, g in enumerate(grids_raw):
        name = "grid" if len(grids_raw) == 1 else f"grid[{gi}]"
        if not isinstance(g, dict) or not g:
            raise ParameterError(name, g, "must be a table of key = [values]")
        grids.append(tuple((_check_key(name, k), _values(f"{name}.{k}", v)) for k, v in g.items()))
    for g in grids:
        for k, vals in g:
            if k == "scenario":
                for s in vals:
                    if s not in desc.scenarios:
                        raise ParameterError("grid.scenario", s, f"unknown; {desc.name} has {', '.join(desc.scenarios)}")
    rnd = data.get("random", {})
    if not isinstance(rnd, dict):
        raise ParameterError("random", rnd, "must be a table with count, seed and params")
    for k in rnd:
        if k not in ("count", "seed", "params"):
            raise ParameterError(f"random.{k}", rnd[k], "unknown key; allowed: count, params, seed")
    params = rnd.get("params", {})
    if not isinstance(params, dict):
        raise ParameterError("random.params", params, "must be a table of key = { distribution = ... }")
    draws = _distributions(params, "random")
    if rnd and not params:
        raise ParameterError("random.params", None, "missing: the drawn parameters")
    seed = rnd.get("seed", 0)
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise ParameterError("random.seed", seed, "must be an integer >= 0")
    noise = None
    if "noise" in data:
        nz = data["noise"]
        if not isinstance(nz, dict):
            raise ParameterError("noise", nz, "must be a table with snr_dB and seed")
        for k in nz:
            if k not in ("snr_dB", "seed"):
                raise ParameterError(f"noise.{k}", nz[k], "unknown key; allowed: seed, snr_dB")
        if "snr_dB" not in nz:
            raise ParameterError("noise.snr_dB", None, "missing: the signal-to-noise ratio, dB")
        noise = Noise(_snr_levels(nz["snr_dB"]), nz.get("seed", 0))
    variability, var_seed = _parse_draws(data.get("variability"), "variability")
    transfer = None
    if "transfer" in data:
        tr = data["transfer"]
        if not isinstance(tr, dict):
            raise ParameterError("transfer", tr, "must be a table: modes, frequency_range_Hz, damping_ratio, seed")
        allowed = ("modes", "frequency_range_Hz", "damping_ratio", "seed")
        for k in tr:
            if k not in allowed:
                raise ParameterError(f"transfer.{k}", tr[k], f"unknown key; allowed: {', '.join(allowed)}")
        transfer = Transfer(**{k: tuple(v) if isinstance(v, list) else v for k, v in tr.items()})
    fluctuation = None
    if "fluctuation" in data:
        fl = data["fluctuation"]
        if not isinstance(fl, dict):
            raise ParameterError("fluctuation", fl, "must be a table: component, terms, amplitude, "
                                 "frequency_range_Hz, seed")
        allowed = ("component", "terms", "amplitude", "frequency_range_Hz", "seed")
        for k in fl:
            if k not in allowed:
                raise ParameterError(f"fluctuation.{k}", fl[k], f"unknown key; allowed: {', '.join(allowed)}")
        for k in ("amplitude", "frequency_range_Hz"):
            if k in fl and not isinstance(fl[k], list):
                raise ParameterError(f"fluctuation.{k}", fl[k], "must be [low, high]")
        fluctuation = Fluctuation(**{k: tuple(v) if isinstance(v, list) else v for k, v in fl.items()})
        from ..dynamics.components import Load, Motor

        scen = "healthy" if "healthy" in desc.scenarios else next(iter(desc.scenarios))
        comps = desc.build(scen).components
        rotors = sorted(n for n, c in comps.items() if isinstance(c, (Motor, Load)))
        if fluctuation.component not in rotors:
            raise ParameterError("fluctuation.component", fluctuation.component,
                                 f"must be a Motor or Load of {desc.name}: {', '.join(rotors)}")
    split = Split()
    if "split" in data:
        sp = data["split"]
        if not isinstance(sp, dict):
            raise ParameterError("split", sp, "must be a table: train, validation, test, seed, by")
        for k in sp:
            if k not in (*SPLITS, "seed", "by"):
                raise ParameterError(f"split.{k}", sp[k], "unknown key; allowed: by, seed, test, train, validation")
        fr = tuple(sp.get(k, d) for k, d in zip(SPLITS, Split().fractions))
        by = sp.get("by", [])
        if isinstance(by, str):
            by = [by]
        if not isinstance(by, list) or not all(isinstance(k, str) for k in by):
            raise ParameterError("split.by", by, "must be a list of keys, e.g. [\"system.input_speed_rpm\"]")
        split = Split(fr, sp.get("seed", 0), tuple(by))
    spec = SweepSpec(
        name=str(sw.get("name", Path(path).stem if path else "sweep")), system_dir=system_dir,
        engine=engine, duration=sw["duration_s"], sample_rate=sample_rate, signals=tuple(signals),
        signal=signal, settle=settle, fixed=fixed_t, grids=tuple(grids), draws=tuple(draws),
        draw_count=rnd.get("count", 0) if rnd else 0, draw_seed=seed, noise=noise,
        steps_per_sample=sw.get("steps_per_sample"), text=text, path=Path(path) if path else None,
        replicates=sw.get("replicates", 1), tachometer=sw.get("tachometer", True),
        variability=tuple(variability), variability_seed=var_seed, transfer=transfer, split=split,
        fluctuation=fluctuation)
    return spec


def _snr_levels(v):
    """``snr_dB``: a number, a list, or ``{ start, stop, step }`` (stop included)."""
    if isinstance(v, list):
        if not v:
            raise ParameterError("noise.snr_dB", v, "must list at least one SNR, dB")
        return tuple(v)
    if isinstance(v, dict):
        if set(v) != {"start", "stop", "step"} or not all(_is_number(x) for x in v.values()) \
                or not v["step"] > 0 or v["stop"] < v["start"]:
            raise ParameterError("noise.snr_dB", v, "a range must be { start, stop, step } with step > 0 "
                                 "and stop >= start, dB")
        n = int(math.floor((v["stop"] - v["start"]) / v["step"] + 1e-9)) + 1
        return tuple(float(v["start"] + i * v["step"]) for i in range(n))
    return v


def _distributions(params: dict, where: str) -> list:
    """The :class:`Distribution` s of a ``params`` table of the ``where`` section."""
    draws = []
    for k, spec in params.items():
        _check_key(f"{where}.params", k)
        if not isinstance(spec, dict) or len(spec) != 1:
            raise ParameterError(f"{where}.params.{k}", spec,
                                 f"must be one distribution, e.g. {{ uniform = [low, high] }}; "
                                 f"allowed: {', '.join(DISTRIBUTIONS)}")
        (kind, vals), = spec.items()
        if not isinstance(vals, list):
            raise ParameterError(f"{where}.params.{k}.{kind}", vals, "must be a list")
        draws.append(Distribution(k, kind, tuple(vals), where))
    return draws


def _parse_draws(table, where: str):
    """``[variability]``: ``seed`` and ``params`` of per-run draws -> (distributions, seed)."""
    if table is None:
        return [], 0
    if not isinstance(table, dict):
        raise ParameterError(where, table, "must be a table with seed and params")
    for k in table:
        if k not in ("seed", "params"):
            raise ParameterError(f"{where}.{k}", table[k], "unknown key; allowed: params, seed")
    params = table.get("params", {})
    if not isinstance(params, dict) or not params:
        raise ParameterError(f"{where}.params", params, "must be a table of key = { distribution = ... }")
    if "scenario" in params:
        raise ParameterError(f"{where}.params", "scenario", "the scenario is a condition, not a variability")
    draws = _distributions(params, where)
    seed = table.get("seed", 0)
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise ParameterError(f"{where}.seed", seed, "must be an integer >= 0")
    return draws, seed


def _check_signals(system_dir: Path, signals) -> None:
    """The kept signals must be outputs of the system (names from a 2-sample probe run)."""
    known = output_names(system_dir)
    for s in signals:
        if s not in known:
            raise ParameterError("sweep.signals", s, f"no such signal; {system_dir.name} has "
                                                      f"{', '.join(known)}")


def output_names(system_dir) -> list:
    """The signal names a run of the system writes (from a 2-sample run of its healthy state)."""
    from ..dynamics.description import load_description
    from ..dynamics.reference import ReferenceModel

    desc = load_description(system_dir)
    scen = "healthy" if "healthy" in desc.scenarios else next(iter(desc.scenarios))
    model = ReferenceModel(desc.build(scen))
    fs = desc.defaults["sample_rate"]
    return list(model.simulate(2.0 / fs, fs).signals)


def load_sweep(path) -> SweepSpec:
    """Read and validate a sweep file (TOML); the runs' systems are not built yet
    (:meth:`SweepSpec.validate`)."""
    p = Path(path)
    if not p.is_file():
        raise ParameterError("SWEEP", str(path), "must be an existing TOML file")
    data = read_toml(p, "SWEEP")
    return parse_sweep(data, p.parent, p.read_text(encoding="utf-8"), p)
