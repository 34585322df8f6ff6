"""Fault signature of a simulated (or measured) signal: spectrum lines and indicators.

For each mesh: the amplitudes at the mesh harmonics and their sidebands at +/- k times
the shaft frequency of the gear of interest (the faulty gear when there is one), the
low-frequency shaft harmonics, and the gear condition indicators of the time-synchronous
average on that shaft (:mod:`gearcore.signals`).

Sidebands are printed against a floor (docs/architecture.md, "Noise floor of the printed
table"): a sideband weaker than :data:`NUMERICAL_FLOOR_DB` below its mesh line, or than the
mesh line's own Hann-window leakage at that offset (+6 dB), is no converged physics (a
healthy gear has no line there) and prints as ``< floor``; so do SLF and SER when they are
below what sidebands at that floor would give.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from ..base.errors import ParameterError
from . import (amplitude_spectrum, condition_indicators_from_tsa, mesh_sideband_table,
                      order_amplitudes, peak_near, time_synchronous_average)

#: Level, dB re the mesh line, below which a sideband is not converged physics.  Measured on
#: seed 004 (two_stage_spur, 1 s, every row analyze prints, docs/architecture.md): a fixed
#: RK4 step beats with the stiffness table into spurious lines up to -48 dB under their
#: mesh line, at every step tried from 3.3 to 0.275 us (each step at other lines); at the
#: 1.65 us step every sideband above -45 dB moves by at most 0.21 dB when the step goes to
#: 0.55 us and agrees between both engines within 0.05 dB, and the healthy gearbox has none
#: above -45 dB (its first sidebands, -73 dB at 1 s and -108 dB at 3 s, are window leakage
#: and start-up residue; they move by up to 12 dB between engines and steps).
NUMERICAL_FLOOR_DB = -45.0
#: SER's sideband orders per side (the condition_indicators default).
_SER_ORDERS = 6


def fault_text(fault: dict) -> str:
    """One fault of ``gearcore.scenario.mesh_kinematics`` for people: "chipping on pinion tooth 0"."""
    return f"{fault['kind']} on {fault['gear']} tooth {fault['tooth']}"


def faulty_shaft(mesh: dict):
    """The gear ("pinion" or "gear") whose rotation modulates a mesh of ``gearcore.scenario.mesh_kinematics``:
    the gear carrying its faults (the pinion when both do), or None for a healthy mesh."""
    gears = {f["gear"] for f in mesh.get("faults", [])}
    if not gears:
        return None
    return "gear" if gears == {"gear"} else "pinion"


def hann_leakage_dB(offset_Hz: float, resolution_Hz: float) -> float:
    """Sidelobe envelope of the Hann window at ``offset_Hz`` from a line, dB re the line:
    ``1 / (pi d (d^2 - 1))`` at ``d = offset / resolution`` bins (0 dB within 1.5 bins)."""
    d = abs(offset_Hz) / resolution_Hz
    if d <= 1.5:
        return 0.0
    return float(20.0 * np.log10(1.0 / (np.pi * d * (d * d - 1.0))))


def sideband_floor_dB(offset_Hz: float, resolution_Hz: float) -> float:
    """Floor of a sideband ``offset_Hz`` from its mesh line, dB re that line: the numerical
    floor, or the line's own window leakage there plus 6 dB (a reading at most twice the
    leakage), whichever is higher."""
    return max(NUMERICAL_FLOOR_DB, hann_leakage_dB(offset_Hz, resolution_Hz) + 6.0)


@dataclass(frozen=True)
class MeshSignature:
    """Spectrum lines and indicators of one mesh in one signal.

    Attributes
    ----------
    mesh : str
        Mesh name.
    mesh_frequency_Hz : float
    shaft : str
        "pinion" or "gear": the shaft whose sidebands and TSA are reported.
    shaft_frequency_Hz : float
    teeth : int
        Teeth of the gear on that shaft (for the TSA indicators).
    sidebands : list
        :class:`~gearcore.signals.SidebandRow` rows (harmonic k, order n).
    shaft_harmonics : list
        (frequency Hz, amplitude) at 1, 2, 3 x the shaft frequency.
    indicators : dict
        RMS, crest factor, kurtosis, FM0, FM4, M6A, M8A, NA4, ER, SLF, SER.
    resolution_Hz : float
        Bin spacing of the spectrum the lines were read from (for the sideband floor).
    indicator_floors : dict
        Indicator -> the value below which it is no converged physics (SLF, SER: the value
        sidebands at :data:`NUMERICAL_FLOOR_DB` would give).
    names : dict
        ``(k, n)`` -> the names of the line read there: its own first, then every other
        family (another mesh's line, a harmonic of a faulty shaft) at the same frequency
        within half a bin; a sideband with no line of its own, or one already reported in
        another mesh's table, reads 0 and says where its window's peak belongs
        (:func:`name_lines`).
    raw_sidebands : list
        The rows as read in each window before that check (the spectrum's values there,
        whoever's line they are).
    """

    mesh: str
    mesh_frequency_Hz: float
    shaft: str
    shaft_frequency_Hz: float
    teeth: int
    sidebands: list
    shaft_harmonics: list
    indicators: dict
    resolution_Hz: float = 0.0
    indicator_floors: dict = field(default_factory=dict)
    names: dict = field(default_factory=dict)
    raw_sidebands: list = field(default_factory=list)

    def floor_dB(self, order: int) -> float:
        """Floor of the sidebands of order ``order``, dB re their mesh line (0 for the line)."""
        if order == 0 or not self.resolution_Hz > 0:
            return -np.inf
        return sideband_floor_dB(order * self.shaft_frequency_Hz, self.resolution_Hz)

    def resolved(self, harmonic: int, order: int) -> bool:
        """Whether the line k f_m + n f_shaft stands above its floor (mesh lines always do)."""
        if order == 0:
            return True
        line, carrier = self.line(harmonic, order), self.line(harmonic, 0)
        if not (line > 0 and carrier > 0):
            return False
        return 20.0 * np.log10(line / carrier) >= self.floor_dB(order)

    def indicator_resolved(self, key: str) -> bool:
        """Whether an indicator stands above its floor (those without one always do)."""
        floor = self.indicator_floors.get(key)
        return floor is None or self.indicators.get(key, np.nan) >= floor

    def line_text(self, harmonic: int, order: int, fmt: str = ".4g") -> str:
        """The line's amplitude, or ``< floor`` with the floor in dB re the mesh line."""
        if self.resolved(harmonic, order):
            return format(self.line(harmonic, order), fmt)
        return f"< {self.floor_dB(order):.0f} dB"

    def indicator_text(self, key: str, fmt: str = ".4g") -> str:
        """The indicator's value, or ``< floor`` for SLF and SER below their floor."""
        if self.indicator_resolved(key):
            return format(self.indicators.get(key, float("nan")), fmt)
        return f"< {self.indicator_floors[key]:.2g}"

    def line(self, harmonic: int, order: int) -> float:
        """Amplitude of the line k f_m + n f_shaft (0 if not in the table)."""
        for r in self.sidebands:
            if r.harmonic == harmonic and r.order == order:
                return r.amplitude
        return 0.0

    def sideband_sum(self, harmonic: int = 1, orders: int = 1) -> float:
        """Sum of the sideband amplitudes of orders 1..``orders`` on both sides of a harmonic."""
        return sum(self.line(harmonic, n) + self.line(harmonic, -n) for n in range(1, orders + 1))

    def as_dict(self) -> dict:
        rows = [{**r.as_dict(), "floor_dB": None if r.order == 0 else self.floor_dB(r.order),
                 "below_floor": not self.resolved(r.harmonic, r.order),
                 "names": self.names.get((r.harmonic, r.order), [])} for r in self.sidebands]
        return {"mesh": self.mesh, "mesh_frequency_Hz": self.mesh_frequency_Hz, "shaft": self.shaft,
                "shaft_frequency_Hz": self.shaft_frequency_Hz, "teeth": self.teeth,
                "sidebands": rows,
                "shaft_harmonics": [{"frequency_Hz": f, "amplitude": a} for f, a in self.shaft_harmonics],
                "indicators": self.indicators, "indicator_floors": self.indicator_floors,
                "indicators_below_floor": [k for k in self.indicator_floors if not self.indicator_resolved(k)]}


@dataclass(frozen=True)
class SignalSignature:
    """The fault signature of one signal over all meshes.

    Attributes
    ----------
    signal : str
    sample_rate : float
        Hz.
    duration : float
        Analysed length, s.
    rms : float
    meshes : list of MeshSignature
    """

    signal: str
    sample_rate: float
    duration: float
    rms: float
    meshes: list = field(default_factory=list)

    def mesh(self, name: str) -> MeshSignature:
        for m in self.meshes:
            if m.mesh == name:
                return m
        raise KeyError(name)

    def as_dict(self) -> dict:
        return {"signal": self.signal, "sample_rate_Hz": self.sample_rate, "duration_s": self.duration,
                "rms": self.rms, "meshes": [m.as_dict() for m in self.meshes]}

    def format(self) -> str:
        lines = [f"signal {self.signal}: {self.duration:.4g} s at {self.sample_rate:.6g} Hz, "
                 f"rms {self.rms:.4g}"]
        for m in self.meshes:
            lines.append("")
            lines.append(f"mesh {m.mesh}: f_m = {m.mesh_frequency_Hz:.4f} Hz, sidebands at +/- k x "
                         f"{m.shaft} shaft {m.shaft_frequency_Hz:.4f} Hz")
            lines.append(f"{'k':>3} {'n':>4} {'nominal_Hz':>12} {'found_Hz':>12} {'amplitude':>12} {'dB_re_k':>8}"
                         "  (also / instead)")
            for r in m.sidebands:
                if m.resolved(r.harmonic, r.order):
                    lvl = "n/a" if r.level_dB is None else f"{r.level_dB:8.2f}"
                    amp = f"{r.amplitude:>12.4g}"
                else:  # below the floor: no converged line (docs/architecture.md)
                    lvl, amp = f"< {m.floor_dB(r.order):.0f}", f"{'-':>12}"
                names = m.names.get((r.harmonic, r.order), [])
                also = f"  {'; '.join(names[1:])}" if len(names) > 1 else ""
                lines.append(f"{r.harmonic:>3d} {r.order:>+4d} {r.nominal_Hz:>12.3f} "
                             f"{r.frequency_Hz:>12.3f} {amp} {lvl:>8}{also}")
            lines.append("shaft harmonics: " + ", ".join(f"{f:.3f} Hz: {a:.4g}" for f, a in m.shaft_harmonics))
            lines.append("indicators (TSA on the " + m.shaft + " shaft): " + ", ".join(
                f"{k} {m.indicator_text(k)}" for k in m.indicators))
        return "\n".join(lines)


def line_name(mesh: str, shaft: str, harmonic: int, order: int) -> str:
    """``stage1 GMF1 - 2 x pinion shaft`` (``stage1 GMF1`` for the mesh line itself)."""
    if order == 0:
        return f"{mesh} GMF{harmonic}"
    return f"{mesh} GMF{harmonic} {'+' if order > 0 else '-'} {abs(order)} x {shaft} shaft"


def name_lines(sigs: list, meshes: dict, resolution_Hz: float, fs: float) -> list:
    """Read each sideband only at its own frequency and name every line by all its families.

    A sideband's search window (one bin either side) may hold the flank of a stronger line
    next to it: the window's peak, refined, is then more than half a bin from the sideband's
    nominal frequency, and the sideband reads 0 (below its floor) with the name of the line
    the peak belongs to.  A line read at its own frequency gets, after its own name, the
    names of every other family within half a bin of it: the other meshes' lines and the
    harmonics of the faulty shafts (a local fault modulates every harmonic of its shaft).
    A sideband already read in an earlier mesh's table, or that is another mesh's carrier,
    is reported there only (it reads 0 here, naming where it is).
    """
    if not resolution_Hz > 0:
        return sigs
    half = 0.5 * resolution_Hz
    nyq = 0.5 * fs
    combs = {}  # faulty shafts: frequency -> name
    for mname, mk in meshes.items():
        sh = faulty_shaft(mk)
        if sh:
            combs.setdefault(round(mk["pinion_shaft_Hz" if sh == "pinion" else "gear_shaft_Hz"], 9),
                             f"{mname} {sh} shaft")
    lines = []  # (frequency, name, mesh index, (k, n))
    for i, m in enumerate(sigs):
        for r in m.sidebands:
            lines.append((r.nominal_Hz, line_name(m.mesh, m.shaft, r.harmonic, r.order), i,
                          (r.harmonic, r.order)))

    def families(f: float, own_mesh: int, own_shaft_Hz: float) -> list:
        out = [nm for fl, nm, i, _ in lines if i != own_mesh and abs(fl - f) <= half]
        for fsh, nm in combs.items():
            if abs(fsh - own_shaft_Hz) <= 1e-9 * fsh:
                continue  # the mesh's own shaft: every sideband is one of its harmonics
            h = int(round(f / fsh))
            if h >= 1 and h * fsh <= nyq and abs(h * fsh - f) <= half:
                out.append(f"{h} x {nm}")
        return out

    claimed = {}  # frequency bin of a sideband or carrier read -> its name
    for i, m in enumerate(sigs):
        for r in m.sidebands:
            if r.order == 0:
                claimed.setdefault(int(round(r.frequency_Hz / resolution_Hz)),
                                   line_name(m.mesh, m.shaft, r.harmonic, 0))
    out = []
    for i, m in enumerate(sigs):
        rows, names = [], {}
        for r in m.sidebands:
            own = line_name(m.mesh, m.shaft, r.harmonic, r.order)
            if r.order == 0:
                names[(r.harmonic, 0)] = [own] + families(r.frequency_Hz, i, m.shaft_frequency_Hz)
                rows.append(r)
                continue
            if abs(r.frequency_Hz - r.nominal_Hz) > half:
                other = families(r.frequency_Hz, i, m.shaft_frequency_Hz)
                names[(r.harmonic, r.order)] = [own] + [
                    f"no line of its own: the peak at {r.frequency_Hz:.3f} Hz is "
                    f"{' = '.join(other) if other else 'another line'}"]
                rows.append(replace(r, amplitude=0.0, level_dB=None))
                continue
            key = int(round(r.frequency_Hz / resolution_Hz))
            first = claimed.setdefault(key, own)
            if first != own:
                names[(r.harmonic, r.order)] = [own, f"reported as {first}"]
                rows.append(replace(r, amplitude=0.0, level_dB=None))
                continue
            names[(r.harmonic, r.order)] = [own] + families(r.frequency_Hz, i, m.shaft_frequency_Hz)
            rows.append(r)
        out.append(replace(m, sidebands=rows, names=names, raw_sidebands=list(m.sidebands)))
    return out


def signature(x, fs: float, meshes: dict, signal: str = "signal", harmonics: int = 3,
              orders: int = 3) -> SignalSignature:
    """Compute the fault signature of ``x`` sampled at ``fs`` for the given meshes.

    Parameters
    ----------
    x : array
        The signal (the start-up already removed).
    fs : float
        Sample rate, Hz.
    meshes : dict
        Mesh name -> dict with ``mesh_frequency_Hz``, ``pinion_shaft_Hz``,
        ``gear_shaft_Hz``, ``teeth`` [z1, z2] and optionally ``shaft`` ("pinion"/"gear";
        default: the gear carrying a fault, from ``faults`` texts, else the pinion).
    signal : str
        Name for the report.
    harmonics, orders : int
        Mesh harmonics and sideband orders to tabulate.
    """
    x = np.asarray(x, dtype=float)
    spec = amplitude_spectrum(x, fs)
    out = []
    for name, mk in meshes.items():
        shaft = mk.get("shaft")
        if shaft is None:
            shaft = faulty_shaft(mk) or "pinion"
        if shaft not in ("pinion", "gear"):
            raise ParameterError("--shaft", shaft, "must be 'pinion' or 'gear'")
        fr = mk["pinion_shaft_Hz"] if shaft == "pinion" else mk["gear_shaft_Hz"]
        teeth = int(mk["teeth"][0 if shaft == "pinion" else 1])
        fm = mk["mesh_frequency_Hz"]
        # The line frequencies are known from the kinematics: search only the nearest
        # bins, so a stronger neighbour (another mesh's sideband) is not taken instead.
        tol = min(0.25 * fr, 1.0 * spec.resolution_Hz)
        rows = mesh_sideband_table(spec, fm, fr, harmonics=harmonics, orders=orders, tol_Hz=tol)
        sh = [peak_near(spec, k * fr, tol) for k in (1, 2, 3)]
        ind, floors = {}, {}
        revs = int(np.floor(x.size / fs * fr))
        if revs >= 1:
            tsa = time_synchronous_average(x, fs, fr)
            ind = condition_indicators_from_tsa(tsa, teeth, ser_orders=_SER_ORDERS).as_dict()
            # SLF and SER are sums of TSA sidebands: below what sidebands at the floor give,
            # they are no converged physics either
            a, sigma = order_amplitudes(tsa), float(np.std(tsa.average))
            ratio = 10.0 ** (NUMERICAL_FLOOR_DB / 20.0)
            if teeth < a.size and sigma > 0:
                floors = {"slf": 2.0 * ratio * float(a[teeth]) / sigma, "ser": 2.0 * _SER_ORDERS * ratio}
        out.append(MeshSignature(name, fm, shaft, fr, teeth, rows, [(float(f), float(a)) for f, a in sh],
                                 {k: float(v) for k, v in ind.items()}, float(spec.resolution_Hz), floors))
    out = name_lines(out, meshes, float(spec.resolution_Hz), fs)
    return SignalSignature(signal, fs, x.size / fs, float(np.sqrt(np.mean((x - x.mean()) ** 2))), out)


#: The analysis of a run starts after the system's settling time, but at most half way
#: through the run: a run shorter than twice the settling time keeps half of its samples
#: instead of none.
SETTLE_FRACTION = 0.5


def default_settle(settle_s: float, duration: float) -> float:
    """The settling time a run of ``duration`` s leaves out by default: the system's
    ``settle_s``, at most :data:`SETTLE_FRACTION` of the run.

    >>> default_settle(0.1, 1.0), default_settle(0.1, 0.05)
    (0.1, 0.025)
    """
    return min(float(settle_s), SETTLE_FRACTION * float(duration))


def analysis_start(info: dict, duration: float, settle: float | None = None) -> tuple:
    """Where the analysis of a run starts, and the name a message gives it: the ``--settle``
    the user gave, else the run's default (:func:`default_settle` of its ``settle_s``)."""
    if settle is None:
        return (default_settle(info.get("settle_s", 0.0), duration),
                "settle (the default: the system's settle_s, at most half the run; set --settle)")
    return float(settle), "--settle"


def result_signature(result, signal: str | None = None, settle: float | None = None,
                     meshes: list | None = None, harmonics: int = 3, orders: int = 3) -> SignalSignature:
    """Fault signature of a :class:`~gearcore.dynamics.result.SimulationResult` signal.

    ``signal`` defaults to the system's documented measured signal, ``settle`` to its
    settling time; the mesh and shaft frequencies come from the result's provenance.
    """
    info = result.info
    signal = signal or info.get("default_signal")
    if not signal:
        raise ParameterError("--signal", None, f"needed; choose one of {', '.join(result.signals)}")
    if signal not in result.signals:
        raise ParameterError("--signal", signal, f"no such column; have {', '.join(result.signals)}")
    kin = info.get("meshes")
    if not kin:
        raise ParameterError("RESULT", "no mesh data", "the result's .json sidecar (written by "
                             "gearcosim run) is needed for the mesh and shaft frequencies")
    if meshes:
        for m in meshes:
            if m not in kin:
                raise ParameterError("--mesh", m, f"unknown; have {', '.join(kin)}")
        kin = {m: kin[m] for m in meshes}
    settle, settle_name = analysis_start(info, result.duration, settle)
    part = result.after(settle)
    if part.time.size < 16:
        raise ParameterError(settle_name, settle, f"leaves {part.time.size} samples; the run is "
                             f"{result.duration:.4g} s long")
    return signature(part[signal], result.sample_rate, kin, signal, harmonics, orders)
