"""Healthy-against-faulty diagnostic report of a simulation result (``gearcosim report``).

:class:`ReportData` gathers, from a result and an optional baseline (healthy) result, what
a gear-diagnostics engineer reads first: the faulty tooth's passes in time, the spectrum
around every mesh harmonic with its sideband family, the time-synchronous average of the
faulty shaft with its difference signal and order spectrum, the envelope spectrum around
the strongest mesh harmonic, the mesh stiffness over one revolution, and the condition
indicators against the baseline.  All of it is computed by the library's own functions
(:func:`gearcore.signals.analysis.result_signature`, :mod:`gearcore.signals`); the figures are
drawn by :mod:`gearcore.app.plotting`.  :func:`write_report` writes one self-contained HTML
page: every figure is a PNG data URI, the CSS is inline, and nothing is loaded at view time.

Conventions: the angle of a shaft is integrated from its speed column
(``<mesh>.<gear>.speed_rad_per_s``) from 0 at t = 0, where tooth 0 of every gear enters
the mesh (the library's convention), so tooth k of a gear with z teeth enters at
360 k / z degrees of its shaft.
"""

from __future__ import annotations

import base64
import datetime as _dt
import html
import io
import json
import math
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from ..signals.analysis import analysis_start, fault_text, result_signature
from ..base.errors import ParameterError
from ..signals import (
    amplitude_spectrum,
    difference_signal,
    envelope_spectrum,
    order_amplitudes,
    time_synchronous_average,
)


INDICATORS = {
    "rms": ("RMS of the TSA", "amplitude"),
    "crest_factor": ("crest factor of the TSA", "ratio"),
    "kurtosis": ("kurtosis of the TSA (3 for a Gaussian signal)", "ratio"),
    "fm0": ("FM0: peak-to-peak TSA / sum of mesh harmonics", "ratio"),
    "fm4": ("FM4: kurtosis of the difference signal (about 3 healthy)", "ratio"),
    "m6a": ("M6A: 6th moment of the difference signal", "ratio"),
    "m8a": ("M8A: 8th moment of the difference signal", "ratio"),
    "na4": ("NA4: kurtosis of the residual signal (about 3 healthy)", "ratio"),
    "er": ("ER: energy ratio, difference / regular signal", "ratio"),
    "slf": ("SLF: sideband level factor", "ratio"),
    "ser": ("SER: sideband energy ratio", "ratio"),
}
"""Indicator key -> (description, kind); kind "amplitude" changes are given in dB."""


def parse_faults(info: dict) -> list:
    """The faults of a result's provenance as (mesh, gear, tooth, kind) tuples.

    Parameters
    ----------
    info : dict
        A result's ``info`` (its JSON sidecar): ``info["meshes"][mesh]["faults"]`` holds
        each fault as data, ``{"kind": "chipping", "gear": "pinion", "tooth": 0}``
        (gearcore.scenario.mesh_kinematics).

    Returns
    -------
    list of tuple
    """
    out = []
    for mesh, mk in (info.get("meshes") or {}).items():
        for i, f in enumerate(mk.get("faults", [])):
            if not (isinstance(f, dict) and {"kind", "gear", "tooth"} <= set(f)):
                raise ParameterError(f"meshes.{mesh}.faults[{i}]", f, "must be a table with kind, gear and "
                                     "tooth (the result's JSON sidecar; write the result again)")
            out.append((mesh, f["gear"], int(f["tooth"]), f["kind"]))
    return out


def shaft_angle(result, mesh: str, gear: str, frequency_Hz: float) -> np.ndarray:
    """Angle of a gear's shaft over the record, rad, 0 at t = 0.

    Parameters
    ----------
    result : gearcore.dynamics.result.SimulationResult
    mesh, gear : str
        The mesh and "pinion" or "gear".
    frequency_Hz : float
        Nominal shaft frequency, used when the result has no speed column for the gear.

    Returns
    -------
    numpy.ndarray
        The trapezoidal integral of ``<mesh>.<gear>.speed_rad_per_s``, else
        ``2 pi f t``.
    """
    from scipy.integrate import cumulative_trapezoid

    col = f"{mesh}.{gear}.speed_rad_per_s"
    if col in result.signals and result.time.size > 1:
        return cumulative_trapezoid(result[col], result.time, initial=0.0) + result[col][0] * result.time[0]
    return 2.0 * math.pi * frequency_Hz * result.time


def _crossings(theta, t, angles) -> np.ndarray:
    """Times at which a monotonic angle reaches the given values (inside the record)."""
    angles = np.asarray(angles, dtype=float)
    angles = angles[(angles >= theta[0]) & (angles <= theta[-1])]
    return np.interp(angles, theta, t)


def locate_fault(result, mesh: str, rev_times, teeth: int, threshold: float = 0.2):
    """Angular span over which a faulty tooth changes the mesh stiffness.

    The stiffness column ``<mesh>.stiffness_N_per_m`` is averaged synchronously over the
    revolutions given (:func:`~gearcore.signals.time_synchronous_average`); its residual
    (:func:`~gearcore.signals.residual_signal`: the mean and the mesh harmonics removed)
    vanishes for teeth that are all alike and shows the one tooth that differs.

    Parameters
    ----------
    result : gearcore.dynamics.result.SimulationResult
    mesh : str
    rev_times : array_like
        Revolution start times of the faulty gear's shaft (angle 0 mod 2 pi), s.
    teeth : int
        Teeth of that gear.
    threshold : float
        Fraction of the residual's peak that bounds the span.

    Returns
    -------
    tuple of float or None
        (start, width) in degrees of the shaft from the revolution start, or ``None``
        when the column is missing or no tooth differs by 1 % of the mean stiffness.
    """
    from ..signals import residual_signal

    col = f"{mesh}.stiffness_N_per_m"
    rev_times = np.asarray(rev_times, dtype=float)
    if col not in result.signals or rev_times.size < 2:
        return None
    ts = time_synchronous_average(result[col], result.sample_rate,
                                  rev_times_s=rev_times - result.time[0])
    res = np.abs(residual_signal(ts, teeth))
    if not res.max() > 0.01 * abs(float(np.mean(ts.average))):
        return None
    deg = np.degrees(ts.angle_rad)
    i = int(np.argmax(res))
    pitch = 360.0 / teeth
    rel = ((deg - deg[i] + 180.0) % 360.0) - 180.0
    hit = (res > threshold * res[i]) & (np.abs(rel) <= 2.0 * pitch)
    start = (deg[i] + rel[hit].min()) % 360.0
    return float(start), float(rel[hit].max() - rel[hit].min())


@dataclass
class ReportData:
    """Everything the report's figures and table show, computed once.

    Build it with :meth:`ReportData.build`.  The attributes named ``baseline_*`` are
    ``None`` when there is no baseline.

    Attributes
    ----------
    result, baseline : SimulationResult
        The analysed (faulty) result and the baseline (healthy) one or ``None``.
    signal : str
        The analysed column.
    label : gearcore.app.plotting.SignalLabel
        Its display label.
    name, baseline_name : str
        Legend names (scenario names, else file names).
    title : str
        "system: scenario against baseline".
    settle : float
        Start-up time left out of the analysis, s.
    mesh : str
        The faulty mesh (the last mesh when the result has no fault).
    gear_name : str
        "pinion" or "gear": the faulty gear.
    tooth : int or None
        The faulty tooth (None without fault).
    teeth : int
        Teeth of the faulty gear.
    fr, fm : float
        Its shaft frequency and the mesh frequency, Hz.
    faults : list
        (mesh, gear, tooth, kind) of every fault.
    passes : numpy.ndarray
        Times at which the faulty tooth enters the mesh (revolution starts without fault).
    zoom_window : tuple
        Two revolutions of the faulty shaft after the settling time, (start, end) s.
    same_grid : bool
        The baseline is sampled on the same time grid (the difference trace is drawn).
    signature, baseline_signature : gearcore.signals.analysis.SignalSignature
        Lines, sidebands (of the faulty shaft) and indicators.
    spectrum, baseline_spectrum : gearcore.signals.Spectrum
        Amplitude spectra after the settling time.
    harmonics : int
        Mesh harmonics shown and tabulated.
    tsa, baseline_tsa : gearcore.signals.SynchronousAverage
        TSA of the faulty shaft, revolutions starting at tooth 0 of the faulty gear.
    difference, baseline_difference : numpy.ndarray
        Their difference signals.
    orders, baseline_orders : numpy.ndarray
        Their order spectra.
    envelope, baseline_envelope : gearcore.signals.Spectrum
        Envelope spectra of the signal band-passed around ``envelope_harmonic`` x f_m.
    envelope_band : tuple
        The band, Hz.
    envelope_harmonic : int
        The strongest mesh harmonic of the faulty mesh in the analysed signal.
    stiffness_curve, baseline_stiffness_curve : tuple or None
        (shaft angle deg, stiffness N/m) over the first whole revolution after settling.
    tooth_span_deg : tuple
        Angular span of the faulty tooth: where the stiffness column shows it
        (:func:`locate_fault`); the angle origin is then put k pitches before its start, so
        the faulty tooth k lies at 360 k / z degrees.  Without a stiffness change, its tooth
        pitch from its entry into the mesh at angle 0 (the library's convention).
    files : dict
        Figure key -> the PNG and SVG files saved by :func:`render_figures`.
    located : bool
        The faulty tooth was located from the stiffness column.
    """

    result: object
    baseline: object
    signal: str
    label: object
    name: str
    baseline_name: str
    title: str
    settle: float
    mesh: str
    gear_name: str
    tooth: int | None
    teeth: int
    fr: float
    fm: float
    faults: list
    passes: np.ndarray
    zoom_window: tuple
    same_grid: bool
    signature: object
    baseline_signature: object
    spectrum: object
    baseline_spectrum: object
    harmonics: int
    tsa: object
    baseline_tsa: object
    difference: np.ndarray
    baseline_difference: object
    orders: np.ndarray
    baseline_orders: object
    envelope: object
    baseline_envelope: object
    envelope_band: tuple
    envelope_harmonic: int
    stiffness_curve: object
    baseline_stiffness_curve: object
    tooth_span_deg: tuple
    files: dict = field(default_factory=dict)
    located: bool = False

    @property
    def angle_text(self) -> str:
        """x label of the shaft-angle axes: where the angle origin is."""
        if self.located:
            return (f"{self.shaft_text} angle [°] (origin {self.tooth} tooth pitches before the "
                    f"faulty tooth's stiffness change)" if self.tooth else
                    f"{self.shaft_text} angle [°] from the start of the faulty tooth's stiffness change")
        return f"{self.shaft_text} angle [°] from {self.gear_name} tooth 0 entering the mesh"

    @property
    def shaft_text(self) -> str:
        """E.g. "stage-2 pinion shaft"."""
        from .plotting import signal_label
        return f"{signal_label(self.mesh + '.x').where} {self.gear_name} shaft"

    @property
    def tooth_text(self) -> str:
        """E.g. "pinion tooth 0", or "revolution start" without fault."""
        return f"{self.gear_name} tooth {self.tooth}" if self.tooth is not None else "revolution start"

    # ------------------------------------------------------------------------------------

    @classmethod
    def build(cls, result, baseline=None, signal: str | None = None, settle: float | None = None,
              harmonics: int = 3, orders: int = 3, names: tuple = ("", "")) -> "ReportData":
        """Analyse a result (and a baseline) for the report.

        Parameters
        ----------
        result : gearcore.dynamics.result.SimulationResult
            The analysed run, with its JSON provenance.
        baseline : SimulationResult, optional
            The healthy run of the same system.
        signal : str, optional
            Column to analyse (default: the system's measured signal).
        settle : float, optional
            Start-up time to leave out, s (default: the system's).
        harmonics, orders : int
            Mesh harmonics and sideband orders.
        names : tuple of str
            Fallback legend names (file names) of the result and the baseline.

        Returns
        -------
        ReportData

        Raises
        ------
        gearcore.base.errors.ParameterError
            For a result without provenance, an unknown signal, a baseline of another system
            or sample rate, or a record without a whole revolution of the faulty shaft after
            the settling time.
        """
        from .plotting import signal_label

        info = result.info
        kin = info.get("meshes")
        if not kin:
            raise ParameterError("RESULT", names[0] or "result", "the result's .json sidecar "
                                 "(written by gearcosim run) is needed for the mesh and shaft data")
        signal = signal or info.get("default_signal")
        if not signal or signal not in result.signals:
            raise ParameterError("--signal", signal, f"no such column; have {', '.join(result.signals)}")
        if baseline is not None:
            _check_baseline(result, baseline, signal, names[1] or "baseline")
        settle, settle_name = analysis_start(info, result.duration, settle)
        if not 0.0 <= settle < result.duration:
            raise ParameterError(settle_name, settle, f"must lie in [0, {result.duration:.4g}) s")
        faults = parse_faults(info)
        if faults:
            mesh, gear, tooth, _ = faults[0]
        else:
            mesh, gear, tooth = list(kin)[-1], "pinion", None
        mk = kin[mesh]
        fr = float(mk["pinion_shaft_Hz"] if gear == "pinion" else mk["gear_shaft_Hz"])
        teeth = int(mk["teeth"][0 if gear == "pinion" else 1])
        fm = float(mk["mesh_frequency_Hz"])

        # sidebands of the faulty shaft on every mesh that turns with it
        shafts = {}
        for m, k in kin.items():
            own = [g for (fmesh, g, _, _) in faults if fmesh == m]
            if own:
                shafts[m] = own[0]
            else:
                for g, key in (("pinion", "pinion_shaft_Hz"), ("gear", "gear_shaft_Hz")):
                    if math.isclose(float(k[key]), fr, rel_tol=1e-9):
                        shafts[m] = g
                        break

        def analysed(r):
            meshes = {m: dict(k, **({"shaft": shafts[m]} if m in shafts else {}))
                      for m, k in (r.info.get("meshes") or kin).items()}
            return replace(r, info=dict(r.info, meshes=meshes))

        sig = result_signature(analysed(result), signal, settle, harmonics=harmonics, orders=orders)
        sig_b = (result_signature(analysed(baseline), signal, settle, harmonics=harmonics,
                                  orders=orders) if baseline is not None else None)
        fs = result.sample_rate
        part = result.after(settle)
        spec = amplitude_spectrum(part[signal], fs)
        spec_b = amplitude_spectrum(baseline.after(settle)[signal], baseline.sample_rate) \
            if baseline is not None else None

        # the faulty shaft's angle, the tooth passes, the two-revolution zoom
        period = 1.0 / fr
        pitch = 360.0 / teeth
        theta = shaft_angle(result, mesh, gear, fr)
        k0 = tooth if tooth is not None else 0

        def revolutions(r, th, offset):
            n0 = math.ceil((np.interp(settle, r.time, th) - offset) / (2 * math.pi) - 1e-9)
            n1 = math.floor((th[-1] - offset) / (2 * math.pi) + 1e-9)
            return _crossings(th, r.time, offset + 2 * math.pi * np.arange(n0, n1 + 1)), n0

        taus, n0 = revolutions(result, theta, 0.0)
        if taus.size < 2:
            raise ParameterError(settle_name, settle, f"leaves {result.duration - settle:.4g} s, "
                                 f"less than one whole revolution of the {gear} shaft of {mesh} "
                                 f"({period:.4g} s) for the TSA")
        # where the faulty tooth acts: located from the stiffness column (else tooth k at 360 k/z)
        located = locate_fault(result, mesh, taus, teeth) if tooth is not None else None
        if located is not None:
            start, width = located
            offset = math.radians(start - k0 * pitch)
            span = (k0 * pitch, k0 * pitch + width)
        else:
            offset, span = 0.0, (k0 * pitch, (k0 + 1) * pitch)
        if offset:
            taus, n0 = revolutions(result, theta, offset)
        turns = np.arange(-1, int(theta[-1] / (2 * math.pi)) + 2)
        passes = _crossings(theta, result.time, offset + 2 * math.pi * (turns + k0 / teeth))
        after = passes[passes >= settle]
        t_end = float(result.time[-1])
        lo = (after[0] if after.size else settle) - 0.25 * period
        hi = lo + 2.0 * period
        if hi > t_end:
            hi, lo = t_end, max(float(result.time[0]), t_end - 2.0 * period)
        lo = max(lo, float(result.time[0]))

        tsa = time_synchronous_average(result[signal], fs, rev_times_s=taus - result.time[0])
        tsa_b = diff_b = ord_b = env_b = stiff_b = None
        if baseline is not None:
            theta_b = shaft_angle(baseline, mesh, gear, fr)
            taus_b, n0_b = revolutions(baseline, theta_b, offset)
            if taus_b.size < 2:
                raise ParameterError("--baseline", names[1] or "baseline", "holds no whole revolution "
                                     "of the faulty shaft after the settling time")
            tsa_b = time_synchronous_average(baseline[signal], baseline.sample_rate,
                                             rev_times_s=taus_b - baseline.time[0],
                                             samples_per_rev=tsa.samples_per_rev)
            diff_b = difference_signal(tsa_b, teeth)
            ord_b = order_amplitudes(tsa_b)

        # envelope around the strongest harmonic of the faulty mesh
        ms = sig.mesh(mesh)
        h_env = max(range(1, harmonics + 1), key=lambda h: ms.line(h, 0))
        half = min(0.45 * fm, 12.5 * fr)
        band = (h_env * fm - half, min(h_env * fm + half, 0.49 * fs))
        env = envelope_spectrum(part[signal], fs, band=band)
        if baseline is not None:
            env_b = envelope_spectrum(baseline.after(settle)[signal], baseline.sample_rate, band=band)

        # the stiffness column over one revolution against the shaft angle
        col = f"{mesh}.stiffness_N_per_m"

        def one_rev(r, th, tau, n):
            if col not in r.signals:
                return None
            keep = (r.time >= tau[0]) & (r.time < tau[1])
            return np.degrees(th[keep] - offset - 2 * math.pi * n), r[col][keep]

        stiff = one_rev(result, theta, taus, n0)
        if baseline is not None:
            stiff_b = one_rev(baseline, theta_b, taus_b, n0_b)

        same = (baseline is not None and math.isclose(baseline.sample_rate, fs, rel_tol=1e-9)
                and baseline.time.size > 0 and abs(baseline.time[0] - result.time[0]) < 0.5 / fs)
        name = info.get("scenario") or names[0] or "result"
        bname = ((baseline.info.get("scenario") or names[1] or "baseline") if baseline is not None
                 else "")
        if bname == name:
            bname = f"{bname} (baseline)"
        title = f"{info.get('system', '')}: {name}" + (f" against {bname}" if baseline is not None else "")
        view = cls(result, baseline, signal, signal_label(signal), name, bname, title.strip(": "),
                   settle, mesh, gear, tooth, teeth, fr, fm, faults, passes, (lo, hi), same, sig, sig_b,
                   spec, spec_b, harmonics, tsa, tsa_b, difference_signal(tsa, teeth), diff_b,
                   order_amplitudes(tsa), ord_b, env, env_b, band, h_env, stiff, stiff_b, span)
        view.located = located is not None
        return view

    # ------------------------------------------------------------------------------------

    def table(self) -> list:
        """Rows of the healthy-against-faulty table.

        Returns
        -------
        list of dict
            ``group``, ``mesh`` (the mesh the row belongs to), ``name``, ``unit``, ``baseline``,
            ``value``, ``ratio``, ``dB`` (for amplitudes; ``None`` otherwise) and ``flag`` (a
            change of 2x / 6 dB or more).
        """
        unit = self.label.unit
        sc = self.label.scale
        rows = []

        def add(group, mesh, name, kind, value, base):
            ratio = (value / base) if (base is not None and base not in (0.0,) and
                                      np.isfinite(base) and np.isfinite(value)) else None
            db = (20.0 * math.log10(ratio) if kind == "amplitude" and ratio and ratio > 0 else None)
            flag = ratio is not None and (ratio >= 2.0 or ratio <= 0.5)
            rows.append({"group": group, "mesh": mesh, "name": name, "unit": unit if kind == "amplitude" else "",
                         "baseline": base, "value": value, "ratio": ratio, "dB": db, "flag": flag})

        sig, sb = self.signature, self.baseline_signature
        for m in sig.meshes:
            mb = sb.mesh(m.mesh) if sb is not None else None
            grp = f"{m.mesh} spectrum lines (sidebands at ± n × {m.shaft} shaft {m.shaft_frequency_Hz:.3f} Hz)"
            for h in range(1, self.harmonics + 1):
                add(grp, m.mesh, f"{h} × f_m = {h * m.mesh_frequency_Hz:.2f} Hz", "amplitude",
                    m.line(h, 0) * sc, mb.line(h, 0) * sc if mb else None)
                add(grp, m.mesh, f"sidebands of {h} × f_m, Σ n = ±1..3", "amplitude",
                    m.sideband_sum(h, 3) * sc, mb.sideband_sum(h, 3) * sc if mb else None)
            if m.mesh == self.mesh:
                for i, (_, a) in enumerate(m.shaft_harmonics, start=1):
                    ab = mb.shaft_harmonics[i - 1][1] if mb else None
                    add(grp, m.mesh, f"{i} × f_r = {i * m.shaft_frequency_Hz:.2f} Hz ({m.shaft} shaft)",
                        "amplitude",
                        a * sc, ab * sc if ab is not None else None)
        ind = sig.mesh(self.mesh).indicators
        ind_b = sb.mesh(self.mesh).indicators if sb is not None else {}
        grp = f"condition indicators (TSA of the {self.shaft_text})"
        for key, (text, kind) in INDICATORS.items():
            if key in ind:
                v = ind[key] * (sc if kind == "amplitude" else 1.0)
                b = ind_b.get(key)
                add(grp, self.mesh, text, kind, v, (b * (sc if kind == "amplitude" else 1.0)) if b is not None else None)
        return rows

    def findings(self) -> list:
        """Short sentences: the largest changes and where the fault lies.

        Returns
        -------
        list of str
        """
        out = []
        if self.faults:
            out.append("Fault in the provenance: " + "; ".join(
                f"{k} on {g} tooth {t} of {m}" for m, g, t, k in self.faults) + ".")
        else:
            out.append("The result's provenance lists no fault.")
        d = np.abs(self.difference)
        peak_deg = float(np.degrees(self.tsa.angle_rad[int(np.argmax(d))]))
        text = f"The TSA difference signal peaks at {peak_deg:.1f}° of the {self.shaft_text}"
        if self.tooth is not None:
            lo, hi = self.tooth_span_deg
            pitch = 360.0 / self.teeth
            if lo - 0.5 * pitch <= peak_deg <= hi + 0.5 * pitch:
                text += (f", where {self.tooth_text} is in the mesh ({lo:.1f}–{hi:.1f}°): "
                         "the fault is located")
            else:
                away = ((peak_deg - lo + 180.0) % 360.0) - 180.0
                text += f", {away / pitch:+.1f} tooth pitches from {self.tooth_text}"
        if self.baseline_difference is not None:
            r = float(d.max() / max(np.abs(self.baseline_difference).max(), 1e-300))
            text += f", {r:.3g} × the baseline's peak"
        out.append(text + ".")
        if self.baseline is not None:
            rows = [r for r in self.table() if r["ratio"] is not None and r["ratio"] > 0]
            rows.sort(key=lambda r: -abs(math.log(r["ratio"])))
            for r in rows[:4]:
                change = f"{r['dB']:+.1f} dB" if r["dB"] is not None else f"{r['ratio']:.3g} ×"
                # two meshes have lines of the same name: the bullet says whose it is
                out.append(f"{r['mesh']}, {r['name']}: {_fmt(r['value'])} against "
                           f"{_fmt(r['baseline'])} ({change}).")
        return out


def _check_baseline(result, baseline, signal: str, name: str) -> None:
    """Raise ParameterError unless the baseline is a run of the same system."""
    ri, bi = result.info, baseline.info
    if not bi.get("meshes"):
        raise ParameterError("--baseline", name, "needs its .json sidecar (written by gearcosim run)")
    if ri.get("system") and bi.get("system") and ri["system"] != bi["system"]:
        raise ParameterError("--baseline", name, f"is a run of system {bi['system']!r}; the result is "
                             f"of {ri['system']!r}: give a run of the same system")
    if set(ri["meshes"]) != set(bi["meshes"]) or any(
            not math.isclose(ri["meshes"][m]["mesh_frequency_Hz"], bi["meshes"][m]["mesh_frequency_Hz"],
                             rel_tol=1e-6) for m in ri["meshes"]):
        raise ParameterError("--baseline", name, "has other meshes or mesh frequencies than the result: "
                             "give a run of the same system at the same speed")
    if not math.isclose(result.sample_rate, baseline.sample_rate, rel_tol=1e-6):
        raise ParameterError("--baseline", name, f"is sampled at {baseline.sample_rate:.6g} Hz, the result "
                             f"at {result.sample_rate:.6g} Hz: they must match")
    if signal not in baseline.signals:
        raise ParameterError("--baseline", name, f"has no column {signal}")


# ---------------------------------------------------------------------------------------
# HTML
# ---------------------------------------------------------------------------------------

FIGURES = [
    ("summary", "summary_figure",
     "The fault at a glance: what the fault adds to the signal at each pass of the faulty tooth; "
     "the TSA difference signal of the faulty shaft with the faulty tooth shaded; the sideband "
     "family around the strongest mesh harmonic of the faulty mesh; the envelope spectrum's "
     "comb at the shaft frequency. The figures below give each view in full."),
    ("time", "time_figure",
     "Two revolutions of the faulty shaft: the dashed lines mark each pass of the faulty tooth "
     "(where its stiffness change starts, or its entry into the mesh); the impact it causes repeats once per revolution. The difference to the "
     "baseline (same time grid) isolates what the fault adds."),
    ("spectrum", "spectrum_figure",
     "Faulty (red) under baseline (black, thin) on a log scale from the spectral floor. Each zoom shows "
     "one mesh harmonic k × f_m with its sideband family k × f_m + n × f_r of the faulty shaft "
     "(triangles, labelled by the order n): a local tooth fault raises the whole family."),
    ("tsa", "tsa_figure",
     "Time-synchronous average of the faulty shaft; the angle origin is put so that the faulty "
     "tooth k lies at 360 k / z degrees (faint lines: the tooth pitches; shaded: where the faulty "
     "tooth changes the mesh stiffness). The difference "
     "signal removes the regular meshing; a local fault stands out at its tooth. The order "
     "spectrum shows the energy the fault spreads between the mesh orders."),
    ("envelope", "envelope_figure",
     "Envelope (demodulation) spectrum of the band around the strongest mesh harmonic: a fault "
     "that modulates the mesh once per revolution gives the comb n × f_r (dashed)."),
    ("stiffness", "stiffness_figure",
     "Mesh stiffness of the faulty mesh from the result's stiffness column, over the first whole "
     "revolution after the settling time against the shaft angle integrated from the shaft "
     "speed; the zoom shows the mesh periods around the faulty tooth."),
]
"""(key, plotting function, caption) of the report's figures, in page order."""

_CSS = """
body{font-family:"DejaVu Sans",Helvetica,Arial,sans-serif;margin:1.5em auto;max-width:1320px;
color:#222;line-height:1.4;padding:0 1em}
h1{font-size:1.6em;margin-bottom:.2em}h2{font-size:1.25em;border-bottom:1px solid #ccc;
padding-bottom:.2em;margin-top:1.6em}
table{border-collapse:collapse;font-size:.92em;margin:.5em 0}
td,th{border:1px solid #ddd;padding:.25em .6em;text-align:left;vertical-align:top}
th{background:#f3f3f3}td.num{text-align:right;font-variant-numeric:tabular-nums;white-space:nowrap}
tr.flag td{background:#fdecea}tr.flag td.change{font-weight:bold;color:#a93226}
tr.group td{background:#eef3f8;font-weight:bold}
figure{margin:1.2em 0 2em 0}figure img{max-width:100%;height:auto;border:1px solid #eee}
figcaption{font-size:.92em;color:#444;margin-top:.3em}
.findings li{margin:.2em 0}.muted{color:#777;font-size:.88em}
.legend span{display:inline-block;width:2em;height:.5em;margin:0 .3em 0 1em}
"""


def _fmt(v) -> str:
    if v is None:
        return "—"
    if isinstance(v, float):
        if not np.isfinite(v):
            return "—"
        return f"{v:.4g}"
    return html.escape(str(v))


def _provenance_rows(result, path) -> dict:
    from .plotting import signal_label

    info = result.info
    faults = []
    for mesh, mk in (info.get("meshes") or {}).items():
        for f in mk.get("faults", []):
            faults.append(f"{mesh}: {fault_text(f) if isinstance(f, dict) else f}")
    meshes = "; ".join(
        f"{m}: z = {mk['teeth'][0]}/{mk['teeth'][1]}, f_m = {mk['mesh_frequency_Hz']:.3f} Hz, "
        f"pinion shaft {mk['pinion_shaft_Hz']:.3f} Hz, gear shaft {mk['gear_shaft_Hz']:.3f} Hz"
        for m, mk in (info.get("meshes") or {}).items())
    over = info.get("overrides") or []
    return {
        "file": str(path) if path else "",
        "system": info.get("system", ""),
        "scenario": info.get("scenario", ""),
        "description": info.get("description", ""),
        "faults": "; ".join(faults) or "none",
        "engine": info.get("engine", ""),
        "duration": f"{result.duration:.4g} s ({result.time.size} samples at {result.sample_rate:.6g} Hz)",
        "status": info.get("status", "partial" if result.partial else "complete") +
                  (f": {result.message}" if result.message else ""),
        "settling time left out": f"{info.get('settle_s', 0.0):g} s",
        "measured signal": (f"{signal_label(info['default_signal']).text} (column "
                            f"{info['default_signal']})" if info.get("default_signal") else ""),
        "meshes": meshes,
        "overrides": ", ".join(map(str, over)) if over else "none",
        "run time": f"{info['run_time_s']:.3g} s" if "run_time_s" in info else "",
    }


def figure_png(fig, dpi: int = 100) -> bytes:
    """PNG bytes of a matplotlib figure.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
    dpi : int

    Returns
    -------
    bytes
    """
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi)
    return buf.getvalue()


def render_figures(view: ReportData, directory=None) -> list:
    """Draw the report's figures; optionally save each as PNG and SVG in ``directory``.

    Parameters
    ----------
    view : ReportData
    directory : str or Path, optional
        Folder for ``<key>.png`` and ``<key>.svg`` (created).

    Returns
    -------
    list of dict
        Per figure: ``key``, ``title``, ``axes`` (title and labels of every axes, see
        :func:`gearcore.app.plotting.axes_labels`), ``caption`` and ``png`` (bytes).
    """
    from . import plotting

    plt = plotting._pyplot()
    out = []
    if directory is not None:
        Path(directory).mkdir(parents=True, exist_ok=True)
    for key, fn, caption in FIGURES:
        if key == "stiffness" and view.stiffness_curve is None:
            continue
        fig = getattr(plotting, fn)(view)
        plotting.check_labelled(fig)
        if directory is not None:
            view.files[key] = plotting.save_figure(fig, Path(directory) / key)
        out.append({"key": key, "title": fig.get_suptitle(), "axes": plotting.axes_labels(fig),
                    "caption": caption, "png": figure_png(fig)})
        plt.close(fig)
    return out


def plot_result(result, directory, signal: str | None = None, settle: float | None = None) -> list:
    """Time and spectrum plots of a simulation result; returns the files written.

    ``<signal>_time.png``/``.svg``: :func:`gearcore.app.plotting.time_figure` (the record, a zoom on two
    revolutions of the faulty shaft with the faulty tooth's passes, the DTE);
    ``<signal>_spectrum.png``/``.svg``: :func:`gearcore.app.plotting.spectrum_figure` (floor-based log scale,
    a zoom on every mesh harmonic with its sideband family).

    Parameters
    ----------
    result : gearcore.dynamics.result.SimulationResult
    directory : str or Path
        Output folder (created).
    signal : str, optional
        Column to plot (default: the system's measured signal).
    settle : float, optional
        Start-up time left out of the spectrum (default: the system's).

    Returns
    -------
    list of Path
    """
    from . import plotting

    plt = plotting._pyplot()
    out = Path(directory)
    out.mkdir(parents=True, exist_ok=True)
    view = ReportData.build(result, None, signal, settle)
    files = []
    for kind, make in (("time", plotting.time_figure), ("spectrum", plotting.spectrum_figure)):
        fig = make(view)
        files += plotting.save_figure(fig, out / f"{plotting.file_stem(view.signal)}_{kind}")
        plt.close(fig)
    return files


def report_html(view: ReportData, paths=("", ""), figures: list | None = None) -> str:
    """The self-contained HTML page of a report.

    Parameters
    ----------
    view : ReportData
    paths : tuple
        File names of the result and the baseline, for the provenance table.
    figures : list, optional
        From :func:`render_figures` (drawn when not given).

    Returns
    -------
    str
    """
    from .. import __version__

    figures = render_figures(view) if figures is None else figures
    e = html.escape
    has_b = view.baseline is not None
    p = []
    p.append("<!DOCTYPE html><html lang='en'><head><meta charset='utf-8'>")
    p.append(f"<title>gearcosim report — {e(view.title)}</title>")
    p.append(f"<style>{_CSS}</style></head><body>")
    p.append(f"<h1>Gear diagnostics report — {e(view.title)}</h1>")
    p.append(f"<p class='muted'>{e(view.label.text)}, {e(view.signal)}; written by gearcosim "
             f"{e(__version__)} on {_dt.datetime.now().strftime('%Y-%m-%d %H:%M')}. "
             "<span class='legend'><span style='background:#c0392b'></span>analysed"
             + ("<span style='background:#333333'></span>baseline" if has_b else "") +
             "<span style='background:#e67e22'></span>faulty tooth</span></p>")
    p.append("<h2>At a glance</h2><ul class='findings'>")
    for f in view.findings():
        p.append(f"<li>{e(f)}</li>")
    p.append("</ul>")

    p.append("<h2>Run and provenance</h2><table><tr><th></th><th>analysed</th>"
             + ("<th>baseline</th>" if has_b else "") + "</tr>")
    pa = _provenance_rows(view.result, paths[0])
    pb = _provenance_rows(view.baseline, paths[1]) if has_b else {}
    for key in pa:
        p.append(f"<tr><th>{e(key)}</th><td>{e(str(pa[key]))}</td>"
                 + (f"<td>{e(str(pb.get(key, '')))}</td>" if has_b else "") + "</tr>")
    p.append("</table>")

    p.append("<h2>Spectrum lines and condition indicators</h2>")
    p.append(f"<p class='muted'>Amplitudes in {e(view.label.unit)} after {view.settle:g} s; change "
             "in dB (20 log<sub>10</sub> of the ratio) for amplitudes, as a ratio for indicators; "
             "rows changed 2× (6 dB) or more are marked.</p>")
    p.append("<table id='indicators'><tr><th>quantity</th><th>unit</th>"
             + ("<th>baseline</th>" if has_b else "") + "<th>analysed</th>"
             + ("<th>change</th>" if has_b else "") + "</tr>")
    group = None
    for r in view.table():
        if r["group"] != group:
            group = r["group"]
            p.append(f"<tr class='group'><td colspan='{5 if has_b else 3}'>{e(group)}</td></tr>")
        change = ""
        if r["dB"] is not None:
            change = f"{r['dB']:+.1f} dB"
        elif r["ratio"] is not None:
            change = f"{r['ratio']:.3g} ×"
        cls = " class='flag'" if (has_b and r["flag"]) else ""
        p.append(f"<tr{cls}><td>{e(r['name'])}</td><td>{e(r['unit'])}</td>"
                 + (f"<td class='num'>{_fmt(r['baseline'])}</td>" if has_b else "")
                 + f"<td class='num'>{_fmt(r['value'])}</td>"
                 + (f"<td class='num change'>{e(change)}</td>" if has_b else "") + "</tr>")
    p.append("</table>")

    p.append("<h2>Figures</h2>")
    for i, f in enumerate(figures, start=1):
        axes = "; ".join(f"{a['title']}: x {a['xlabel']}, y {a['ylabel']}" for a in f["axes"])
        data = base64.b64encode(f["png"]).decode("ascii")
        p.append(f"<figure id='fig-{f['key']}'><img src='data:image/png;base64,{data}' "
                 f"alt='{e(f['title'] + ' — ' + axes, quote=True)}' "
                 f"data-title='{e(f['title'], quote=True)}' "
                 f"data-axes='{e(json.dumps(f['axes'], ensure_ascii=False), quote=True)}'>"
                 f"<figcaption><b>Figure {i}. {e(f['title'])}.</b> {e(f['caption'])}</figcaption></figure>")
    p.append("</body></html>")
    return "\n".join(p)


def write_report(result_path, out, baseline_path=None, signal: str | None = None,
                 settle: float | None = None, figures_dir=None) -> ReportData:
    """Read a result (and a baseline) CSV and write the HTML report.

    Parameters
    ----------
    result_path : str or Path
        Result CSV written by ``gearcosim run`` (with its JSON sidecar).
    out : str or Path
        The HTML file.
    baseline_path : str or Path, optional
        The healthy run of the same system.
    signal : str, optional
        Column to analyse (default: the system's measured signal).
    settle : float, optional
        Start-up time to leave out, s.
    figures_dir : str or Path, optional
        Also save every figure there as PNG and SVG.

    Returns
    -------
    ReportData

    Raises
    ------
    gearcore.base.errors.ParameterError
        For a missing or unreadable file, a baseline of another system, or an output that
        cannot be written.
    """
    from ..dynamics.result import SimulationResult

    from ..base.outputs import check_file, write_text

    out = check_file(out, "--out", inputs=[result_path, baseline_path])
    result = SimulationResult.from_csv(result_path)
    baseline = None
    if baseline_path is not None:
        try:
            baseline = SimulationResult.from_csv(baseline_path)
        except ParameterError as err:
            raise err.renamed("--baseline") from None
    view = ReportData.build(result, baseline, signal, settle,
                            names=(Path(result_path).stem, Path(baseline_path).stem if baseline_path else ""))
    page = report_html(view, (str(result_path), str(baseline_path or "")),
                       render_figures(view, figures_dir))
    try:
        write_text(out, page)  # atomic: a browser never opens half a page
    except OSError as exc:
        raise ParameterError("--out", str(out), f"cannot be written ({exc.strerror or exc})") from None
    return view
