"""Plots of gearcore results (matplotlib, imported only when a plot is asked for).

Every axis label comes from :func:`signal_label`, which maps a column name with its SI
unit in the name (``stage2.pinion.y_acceleration_m_per_s2``) to a quantity, a symbol and a
unit written as people read them ("stage-2 pinion acceleration y [m/s²]"), with the scale
the plot uses (DTE and displacements in µm, stiffness in N/µm).  Faulty traces are drawn in
red over the baseline (healthy) trace in grey, and every figure is saved as PNG and SVG.
"""

from __future__ import annotations

import math
import re
import textwrap
from dataclasses import dataclass
from pathlib import Path

import numpy as np

FAULTY = "#c0392b"
"""Colour of the faulty (analysed) trace."""
BASELINE = "0.2"
"""Colour of the baseline (healthy) trace, drawn thin over the faulty one: the faulty
trace shows where it departs from the baseline."""
FAULT_MARK = "#e67e22"
"""Colour of the faulty tooth's marks (passes, angular span)."""


def _pyplot():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    plt.rcParams.update({"font.size": 10, "axes.titlesize": 11, "axes.labelsize": 10,
                         "legend.fontsize": 9, "figure.titlesize": 12,
                         "svg.fonttype": "none", "axes.grid": True, "grid.alpha": 0.25})
    return plt


# ---------------------------------------------------------------------------------------
# Column names -> quantity, symbol, unit
# ---------------------------------------------------------------------------------------


@dataclass(frozen=True)
class SignalLabel:
    """How a result column is shown on an axis.

    Attributes
    ----------
    where : str
        The component, e.g. "stage-2 pinion", "motor", "" for the time column.
    quantity : str
        The quantity, e.g. "acceleration y", "DTE".
    unit : str
        Display unit, e.g. "m/s²", "µm".
    scale : float
        Factor from the column's SI value to the display unit (1e6 for m -> µm).
    symbol : str
        The usual symbol, e.g. "a_y", "λ", "k" ("" when there is none).
    """

    where: str
    quantity: str
    unit: str
    scale: float = 1.0
    symbol: str = ""

    @property
    def name(self) -> str:
        """Component and quantity without the unit."""
        return f"{self.where} {self.quantity}".strip()

    @property
    def text(self) -> str:
        """The axis label: component, quantity and the unit in brackets."""
        return f"{self.name} [{self.unit}]" if self.unit else self.name

    def __str__(self) -> str:
        return self.text


# suffix -> (SI unit, display unit, scale); longest suffixes first
_UNITS = [
    ("_m_per_s2", "m/s²", 1.0), ("_rad_per_s2", "rad/s²", 1.0), ("_m_per_s", "mm/s", 1e3),
    ("_rad_per_s", "rad/s", 1.0), ("_N_per_m", "N/µm", 1e-6), ("_N_per_um", "N/µm", 1.0),
    ("_N_m", "N·m", 1.0), ("_Hz", "Hz", 1.0), ("_deg", "°", 1.0), ("_rad", "rad", 1.0),
    ("_J", "J", 1.0), ("_N", "N", 1.0), ("_s", "s", 1.0), ("_m", "µm", 1e6),
]

# quantity stem -> (words, symbol)
_QUANTITIES = {
    "dte": ("DTE", "λ"), "dte_velocity": ("DTE velocity", "λ̇"),
    "dte_acceleration": ("DTE acceleration", "λ̈"), "force": ("mesh force", "F"),
    "stiffness": ("mesh stiffness", "k"), "mesh_stiffness": ("mesh stiffness", "k"),
    "healthy_mesh_stiffness": ("healthy mesh stiffness", "k₀"),
    "speed": ("speed", "ω"), "angular_acceleration": ("angular acceleration", "α"),
    "torque": ("torque", "T"), "time": ("time", "t"), "pinion_angle": ("pinion angle", "θ₁"),
    "gear_angle": ("gear angle", "θ₂"), "angle": ("angle", "θ"),
}


def _where(prefix: str) -> str:
    parts = [p for p in prefix.split(".") if p]
    words = []
    for p in parts:
        m = re.fullmatch(r"stage(\d+)", p)
        words.append(f"stage-{m.group(1)}" if m else p.replace("_", " "))
    return " ".join(words)


def signal_label(name: str) -> SignalLabel:
    """Quantity, symbol and display unit of a result column.

    Parameters
    ----------
    name : str
        Column name with its SI unit as suffix, as :class:`~gearcore.dynamics.result.
        SimulationResult` and the ``tvms`` CSV write them, e.g.
        ``stage2.pinion.y_acceleration_m_per_s2``, ``stage2.dte_m``, ``time_s``,
        ``mesh_stiffness_N_per_m``.

    Returns
    -------
    SignalLabel
        ``signal_label("stage2.pinion.y_acceleration_m_per_s2").text`` is
        "stage-2 pinion acceleration y [m/s²]"; ``signal_label("stage2.dte_m")`` is
        "stage-2 DTE [µm]" with ``scale`` 1e6.  A name without a known unit suffix keeps
        its words and gets no unit.
    """
    prefix, _, last = name.rpartition(".")
    unit, scale, stem = "", 1.0, last
    for suffix, u, s in _UNITS:
        if last.endswith(suffix) and len(last) > len(suffix):
            unit, scale, stem = u, s, last[: -len(suffix)]
            break
    if prefix.startswith("energy") or prefix == "energy":
        return SignalLabel("energy", stem.replace("_", " "), unit, scale, "E")
    axis = ""
    m = re.fullmatch(r"([xyz])(?:_(.*))?", stem)
    if m:
        axis, rest = m.group(1), m.group(2) or ""
        words = {"": "displacement", "velocity": "velocity", "acceleration": "acceleration"}.get(
            rest, rest.replace("_", " "))
        sym = {"displacement": "", "velocity": "v", "acceleration": "a"}.get(words, "")
        symbol = f"{sym or axis}_{axis}" if sym else axis
        return SignalLabel(_where(prefix), f"{words} {axis}", unit, scale, symbol)
    words, symbol = _QUANTITIES.get(stem, (stem.replace("_", " "), ""))
    return SignalLabel(_where(prefix), words, unit, scale, symbol)


# ---------------------------------------------------------------------------------------
# Helpers shared by the figures
# ---------------------------------------------------------------------------------------


def axes_labels(fig) -> list:
    """Title, x and y label of every axes of a figure (for captions and checks).

    Parameters
    ----------
    fig : matplotlib.figure.Figure

    Returns
    -------
    list of dict
        ``{"title", "xlabel", "ylabel"}`` per visible axes, in drawing order.
    """
    out = []
    for ax in fig.axes:
        if not ax.get_visible() or not ax.has_data():
            continue
        out.append({"title": ax.get_title() or ax.get_title(loc="left"),
                    "xlabel": ax.get_xlabel(), "ylabel": ax.get_ylabel()})
    return out


def check_labelled(fig) -> None:
    """Raise :class:`ValueError` unless the figure has a title and every axes both labels.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
    """
    title = fig.get_suptitle() if hasattr(fig, "get_suptitle") else ""
    labels = axes_labels(fig)
    if not labels:
        raise ValueError("figure has no axes with data")
    if not (title or labels[0]["title"]):
        raise ValueError("figure has no title")
    for i, a in enumerate(labels):
        if not a["xlabel"] or not a["ylabel"]:
            raise ValueError(f"axes {i} ({a['title']!r}) lacks an axis label: {a}")


def save_figure(fig, stem, formats=("png", "svg"), dpi: int = 110) -> list:
    """Save a figure as ``<stem>.png`` and ``<stem>.svg`` (after :func:`check_labelled`).

    Parameters
    ----------
    fig : matplotlib.figure.Figure
    stem : str or Path
        Output path without suffix (a given ``.png``/``.svg`` suffix is replaced).
    formats : tuple of str
        File formats.
    dpi : int
        Resolution of the raster formats.

    Returns
    -------
    list of Path
        The files written.
    """
    check_labelled(fig)
    stem = Path(stem)
    if stem.suffix.lower() in (".png", ".svg"):
        stem = stem.with_suffix("")
    files = []
    for fmt in formats:
        path = stem.parent / f"{stem.name}.{fmt}"
        _atomic_savefig(fig, path, dpi)
        files.append(path)
    return files


def _atomic_savefig(fig, path, dpi) -> None:
    """Save in the format of the suffix through a temporary file renamed over ``path``."""
    from ..base.outputs import atomic_path

    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=dpi, format=Path(path).suffix[1:].lower())


def noise_floor(amplitude) -> float:
    """Spectral floor: the median amplitude of the lines shown (robust against peaks).

    Parameters
    ----------
    amplitude : array_like
        Amplitudes of the displayed frequency range.

    Returns
    -------
    float
        A positive floor (the smallest positive amplitude when the median is zero).
    """
    a = np.asarray(amplitude, dtype=float)
    a = a[np.isfinite(a) & (a > 0)]
    if a.size == 0:
        return 1e-12
    return float(np.median(a))


def _log_limits(ax, amplitude, floor=None, headroom: float = 2.5) -> None:
    """y limits of a log amplitude axis from a third of the floor to just above the peak."""
    a = np.asarray(amplitude, dtype=float)
    floor = noise_floor(a) if floor is None else floor
    top = float(np.nanmax(a)) if a.size else 1.0
    ax.set_ylim(floor / 3.0, max(top * headroom, floor * 10.0))


def _in(x, lo, hi):
    return (x >= lo) & (x <= hi)


def _tooth_span(ax, view, label=True, unit="deg"):
    """Shade the faulty tooth's angular span on a shaft-angle axis."""
    if view.tooth is None:
        return
    lo, hi = view.tooth_span_deg
    ax.axvspan(lo, hi, color=FAULT_MARK, alpha=0.18, lw=0, zorder=0)
    if label:
        ax.text(lo, 0.97, f" {view.gear_name} tooth {view.tooth}", color="#a04000",
                transform=ax.get_xaxis_transform(), ha="left", va="top", fontsize=9,
                fontweight="bold")


def _legend(ax, inside: bool = False, **kw):
    """Legend above the axes' top right corner, outside the data (titles are left), or
    inside the upper right corner."""
    loc = kw.pop("loc", "upper right")
    handles, labels = ax.get_legend_handles_labels()
    if handles and inside:
        ax.legend(loc=loc, framealpha=0.9, fontsize=8.5, **kw)
    elif handles:
        ax.legend(loc="lower right", bbox_to_anchor=(1.0, 1.0), framealpha=0.9, borderaxespad=0.2,
                  ncol=kw.pop("ncol", len(handles)), fontsize=8.5, **kw)


# ---------------------------------------------------------------------------------------
# The report's figures (``view`` is a gearcore.app.report.ReportData)
# ---------------------------------------------------------------------------------------


def summary_figure(view):
    """The report's main figure: four panels that show a local tooth fault at a glance.

    (a) what the fault adds to the signal over two revolutions of the faulty shaft (faulty
    minus baseline on the same time grid; the faulty signal alone without a baseline), the
    faulty tooth's entries into the mesh dashed; (b) the TSA difference signal of the faulty
    shaft with the faulty tooth shaded; (c) the spectrum around the strongest harmonic of the
    faulty mesh with its sideband family labelled by order; (d) the envelope spectrum of
    that band with the shaft harmonics dashed.

    Parameters
    ----------
    view : gearcore.app.report.ReportData

    Returns
    -------
    matplotlib.figure.Figure
    """
    plt = _pyplot()
    lab, r, b = view.label, view.result, view.baseline
    fig, axes = plt.subplots(2, 2, figsize=(13, 8), constrained_layout=True)
    (a1, a2), (a3, a4) = axes
    lo, hi = view.zoom_window
    t = r.time
    k = _in(t, lo, hi)
    x = r[view.signal] * lab.scale
    if b is not None and view.same_grid:
        n = min(t.size, b.time.size)
        d = np.full(t.size, np.nan)
        d[:n] = x[:n] - b[view.signal][:n] * lab.scale
        a1.plot(t[k], d[k], lw=0.8, color=FAULTY, label=f"{view.name} − {view.baseline_name}")
        a1.set_ylabel(f"Δ {lab.symbol or 'x'} [{lab.unit}]")
        a1.set_title(f"(a) {view.name} minus {view.baseline_name}: what the fault adds", loc="left")
    else:
        a1.plot(t[k], x[k], lw=0.6, color=FAULTY, label=view.name)
        a1.set_ylabel(lab.text)
        a1.set_title(f"(a) {lab.name}", loc="left")
    for p in view.passes[_in(view.passes, lo, hi)]:
        a1.axvline(p, color=FAULT_MARK, lw=1.4, ls="--", zorder=0)
        a1.text(p, 0.98, f" {view.tooth_text}", color="#a04000", transform=a1.get_xaxis_transform(),
                ha="left", va="top", fontsize=9, fontweight="bold")
    a1.set_xlim(lo, hi)
    a1.set_xlabel(f"time [s] (two revolutions of the {view.shaft_text})")
    _legend(a1, inside=True, loc="lower right")

    deg = np.degrees(view.tsa.angle_rad)
    for j in range(view.teeth):
        a2.axvline(360.0 * j / view.teeth, color="0.88", lw=0.5, zorder=0)
    _tooth_span(a2, view)
    a2.plot(deg, view.difference * lab.scale, lw=0.8, color=FAULTY, label=view.name)
    if view.baseline_difference is not None:
        a2.plot(np.degrees(view.baseline_tsa.angle_rad), view.baseline_difference * lab.scale, lw=0.6,
                color=BASELINE, zorder=3, label=view.baseline_name)
    a2.set_xlim(0, 360)
    a2.set_xticks(np.arange(0, 361, 45))
    a2.set_xlabel(view.angle_text)
    a2.set_ylabel(f"difference signal [{lab.unit}]")
    a2.set_title(f"(b) TSA difference signal, {view.tsa.n_revs} revolutions", loc="left")
    _legend(a2, inside=True)

    m = view.signature.mesh(view.mesh)
    h = view.envelope_harmonic
    fr = m.shaft_frequency_Hz
    fh = h * m.mesh_frequency_Hz
    orders = max((abs(sb.order) for sb in m.sidebands), default=3)
    flo, fhi = fh - (orders + 1.5) * fr, fh + (orders + 1.5) * fr
    f, a = view.spectrum.frequency_Hz, view.spectrum.amplitude * lab.scale
    kk = _in(f, flo, fhi)
    a3.semilogy(f[kk], a[kk], lw=1.1, color=FAULTY, label=view.name)
    floor = noise_floor(a[kk])
    if view.baseline_spectrum is not None:
        fb, ab = view.baseline_spectrum.frequency_Hz, view.baseline_spectrum.amplitude * lab.scale
        kb = _in(fb, flo, fhi)
        a3.semilogy(fb[kb], ab[kb], lw=0.7, color=BASELINE, zorder=3, label=view.baseline_name)
        floor = min(floor, noise_floor(ab[kb]))
    top = float(np.nanmax(a[kk])) if kk.any() else 1.0
    a3.set_ylim(floor / 3.0, top * 12.0)
    for sb in m.sidebands:
        if sb.harmonic != h:
            continue
        y = max(sb.amplitude * lab.scale, floor)
        if sb.order == 0:
            a3.text(sb.frequency_Hz, y * 1.6, f"{h}×f$_m$", ha="center", va="bottom", fontsize=9,
                    fontweight="bold")
        else:
            a3.plot(sb.frequency_Hz, y * 1.35, "v", color="C0", ms=6)
            a3.text(sb.frequency_Hz, y * 2.0, f"{sb.order:+d}", ha="center", va="bottom", fontsize=9,
                    color="C0")
    a3.set_xlim(flo, fhi)
    a3.set_xlabel(f"frequency [Hz] (sidebands {h}×f_m + n × {fr:.2f} Hz)")
    a3.set_ylabel(f"amplitude [{lab.unit}]")
    a3.set_title(f"(c) spectrum around {h}×f_m of {view.mesh} ({fh:.1f} Hz)", loc="left")
    _legend(a3, inside=True)

    env = view.envelope
    fmax = 12.5 * view.fr
    ke = _in(env.frequency_Hz, 0.0, fmax)
    a4.plot(env.frequency_Hz[ke], env.amplitude[ke] * lab.scale, lw=1.1, color=FAULTY, label=view.name)
    if view.baseline_envelope is not None:
        eb = view.baseline_envelope
        kb = _in(eb.frequency_Hz, 0.0, fmax)
        a4.plot(eb.frequency_Hz[kb], eb.amplitude[kb] * lab.scale, lw=0.7, color=BASELINE, zorder=3,
                label=view.baseline_name)
    for n in range(1, 13):
        a4.axvline(n * view.fr, color=FAULT_MARK, lw=0.8, ls="--", alpha=0.6, zorder=0)
    a4.set_xlim(0, fmax)
    shown = ke & (env.frequency_Hz >= 0.5 * view.fr)
    a4.set_ylim(0, 1.15 * float(np.nanmax(env.amplitude[shown] * lab.scale)) if shown.any() else None)
    a4.set_xlabel(f"frequency [Hz] (dashed: n × f_r = n × {view.fr:.3f} Hz)")
    a4.set_ylabel(f"envelope amplitude [{lab.unit}]")
    a4.set_title(f"(d) envelope spectrum of the band {view.envelope_band[0]:.0f}–"
                 f"{view.envelope_band[1]:.0f} Hz", loc="left")
    _legend(a4, inside=True)
    fig.suptitle(f"{view.title} — {lab.name}, fault on the {view.shaft_text}"
                 if view.tooth is not None else f"{view.title} — {lab.name}", fontweight="bold")
    return fig


def time_figure(view):
    """Time signal over the run and a zoom on two revolutions of the faulty shaft.

    Rows: the whole record (grey: settling, left out of the analysis; triangles: the
    faulty tooth's passes); two revolutions of the faulty shaft, faulty over baseline, with
    each pass of the faulty tooth marked; faulty minus baseline in the same window (when
    the baseline is sampled on the same time grid); the DTE of the faulty mesh.

    Parameters
    ----------
    view : gearcore.app.report.ReportData

    Returns
    -------
    matplotlib.figure.Figure
    """
    plt = _pyplot()
    r, b, lab = view.result, view.baseline, view.label
    t = r.time
    x = r[view.signal] * lab.scale
    zoom_lo, zoom_hi = view.zoom_window
    dte = f"{view.mesh}.dte_m" if f"{view.mesh}.dte_m" in r.signals else None
    diff = view.same_grid and b is not None
    rows = 2 + int(diff) + int(dte is not None)
    fig, axes = plt.subplots(rows, 1, figsize=(12, 2.5 * rows + 0.6), constrained_layout=True,
                             gridspec_kw={"height_ratios": [1.0] + [1.25] * (rows - 1)})
    ax = axes[0]
    ax.plot(t, x, lw=0.4, color=FAULTY, label=view.name)
    ax.axvspan(t[0], view.settle, color="0.88", zorder=0, label="settling (not analysed)")
    ax.axvspan(zoom_lo, zoom_hi, color="#3498db", alpha=0.15, zorder=0, label="zoom below")
    if view.passes.size:
        top = np.nanmax(x)
        ax.plot(view.passes, np.full(view.passes.size, top * 1.08), "v", color=FAULT_MARK, ms=6,
                label=f"{view.tooth_text} passes")
    ax.set_xlim(t[0], t[-1])
    ax.set_title(f"{lab.name}: the whole record of {view.name}", loc="left")
    ax.set_xlabel("time [s]")
    # this row is the lowest: the full label would run into the next row's; the title names
    # the signal, the axis keeps its symbol and unit
    ax.set_ylabel(f"{lab.symbol} [{lab.unit}]" if lab.symbol else textwrap.fill(lab.text, 24))
    _legend(ax, ncol=4, loc="lower right")

    def zoom(ax, y_f, y_b, ylab, title):
        k = _in(t, zoom_lo, zoom_hi)
        if y_b is not None:
            kb = _in(b.time, zoom_lo, zoom_hi)
            ax.plot(b.time[kb], y_b[kb], lw=0.6, color=BASELINE, label=view.baseline_name, zorder=3)
        ax.plot(t[k], y_f[k], lw=0.9, color=FAULTY, label=view.name)
        for p in view.passes[_in(view.passes, zoom_lo, zoom_hi)]:
            ax.axvline(p, color=FAULT_MARK, lw=1.4, ls="--", zorder=0)
            ax.text(p, 0.98, f" {view.tooth_text}", color="#a04000", transform=ax.get_xaxis_transform(),
                    ha="left", va="top", fontsize=9, fontweight="bold")
        ax.set_xlim(zoom_lo, zoom_hi)
        ax.set_xlabel(f"time [s] (two revolutions of the {view.shaft_text}, "
                      f"{1.0 / view.fr * 1e3:.2f} ms each)")
        ax.set_ylabel(ylab)
        ax.set_title(title, loc="left")
        _legend(ax, loc="lower right", ncol=2)

    i = 1
    yb = b[view.signal] * lab.scale if b is not None else None
    zoom(axes[i], x, yb, lab.text, f"{lab.name}: two revolutions of the {view.shaft_text}; "
         f"dashed: {view.tooth_text}")
    if diff:
        i += 1
        n = min(t.size, b.time.size)
        d = np.full(t.size, np.nan)
        d[:n] = x[:n] - yb[:n]
        ax = axes[i]
        k = _in(t, zoom_lo, zoom_hi)
        ax.plot(t[k], d[k], lw=0.9, color=FAULTY, label=f"{view.name} − {view.baseline_name}")
        for p in view.passes[_in(view.passes, zoom_lo, zoom_hi)]:
            ax.axvline(p, color=FAULT_MARK, lw=1.4, ls="--", zorder=0)
        ax.set_xlim(zoom_lo, zoom_hi)
        ax.set_xlabel("time [s]")
        ax.set_ylabel(f"Δ {lab.symbol or 'x'} [{lab.unit}]")
        ax.set_title(f"{view.name} minus {view.baseline_name}, same time grid: what the fault adds",
                     loc="left")
        _legend(ax, loc="lower right")
    if dte is not None:
        i += 1
        dl = signal_label(dte)
        zoom(axes[i], r[dte] * dl.scale, b[dte] * dl.scale if b is not None and dte in b.signals else None,
             dl.text, f"{dl.name} (dynamic transmission error λ)")
    fig.suptitle(f"Time signal — {view.title}", fontweight="bold")
    return fig


def spectrum_figure(view):
    """Amplitude spectrum, faulty over baseline, and a zoom on every mesh harmonic.

    The overview is on a log scale that starts at the spectral floor (a third of the median
    amplitude); each zoom spans +/- (orders + 1.5) shaft frequencies around a mesh harmonic,
    marks the sideband family k f_m + n f_r of the faulty shaft (triangles at the found
    peaks, labelled with the order n) and has its own floor.

    Parameters
    ----------
    view : gearcore.app.report.ReportData

    Returns
    -------
    matplotlib.figure.Figure
    """
    plt = _pyplot()
    lab, spec, specb = view.label, view.spectrum, view.baseline_spectrum
    sig = view.signature
    meshes = sig.meshes
    nh = view.harmonics
    fig = plt.figure(figsize=(13, 3.4 + 2.9 * len(meshes)), constrained_layout=True)
    gs = fig.add_gridspec(1 + len(meshes), nh, height_ratios=[1.25] + [1.0] * len(meshes))
    ax = fig.add_subplot(gs[0, :])
    fmax = min(spec.frequency_Hz[-1], (nh + 0.5) * max(m.mesh_frequency_Hz for m in meshes))
    f, a = spec.frequency_Hz, spec.amplitude * lab.scale
    k = _in(f, 0.0, fmax)
    if specb is not None:
        kb = _in(specb.frequency_Hz, 0.0, fmax)
        ab = specb.amplitude * lab.scale
        ax.semilogy(specb.frequency_Hz[kb], ab[kb], lw=0.5, color=BASELINE, label=view.baseline_name, zorder=3)
    ax.semilogy(f[k], a[k], lw=0.6, color=FAULTY, alpha=0.9, label=view.name)
    floor = noise_floor(a[k])
    if specb is not None:
        floor = min(floor, noise_floor(ab[kb]))
    _log_limits(ax, a[k], floor, headroom=30.0)
    for c, m in enumerate(meshes):
        for h in range(1, nh + 1):
            fh = h * m.mesh_frequency_Hz
            if fh < fmax:
                ax.text(fh, 0.97 - 0.09 * c, f"{h}×f$_{{m}}$ {m.mesh}", transform=ax.get_xaxis_transform(),
                        ha="center", va="top", fontsize=8, color=f"C{c}", zorder=5,
                        bbox={"fc": "white", "ec": "none", "alpha": 0.8, "pad": 0.5})
    ax.axhline(floor, color="0.3", lw=0.8, ls=":", label="spectral floor (median)")
    ax.set_xlim(0, fmax)
    ax.set_xlabel("frequency [Hz]")
    ax.set_ylabel(f"amplitude [{lab.unit}]")
    ax.set_title(f"{lab.name} spectrum after {view.settle:g} s ({spec.resolution_Hz:.2f} Hz "
                 f"resolution)", loc="left")
    _legend(ax, ncol=3)
    for row, m in enumerate(meshes, start=1):
        fr = m.shaft_frequency_Hz
        orders = max((abs(s.order) for s in m.sidebands), default=3)
        for h in range(1, nh + 1):
            ax = fig.add_subplot(gs[row, h - 1])
            fh = h * m.mesh_frequency_Hz
            lo, hi = fh - (orders + 1.5) * fr, fh + (orders + 1.5) * fr
            if lo >= f[-1]:
                ax.set_visible(False)
                continue
            k = _in(f, lo, hi)
            if specb is not None:
                kb = _in(specb.frequency_Hz, lo, hi)
                ax.semilogy(specb.frequency_Hz[kb], ab[kb], lw=0.7, color=BASELINE, zorder=3)
            ax.semilogy(f[k], a[k], lw=1.0, color=FAULTY)
            top = float(np.nanmax(a[k])) if k.any() else 1.0
            zfloor = noise_floor(a[k])
            if specb is not None:
                zfloor = min(zfloor, noise_floor(ab[kb]))
            ax.set_ylim(zfloor / 3.0, top * 12.0)
            for s in m.sidebands:
                if s.harmonic != h:
                    continue
                y = max(s.amplitude * lab.scale, zfloor)
                if s.order == 0:
                    ax.axvline(s.nominal_Hz, color="0.2", lw=0.6, ls=":", zorder=0)
                    ax.text(s.frequency_Hz, y * 1.6, f"{h}×f$_m$", ha="center", va="bottom",
                            fontsize=8, fontweight="bold")
                else:
                    ax.plot(s.frequency_Hz, y * 1.35, "v", color=f"C{row - 1}", ms=5)
                    ax.text(s.frequency_Hz, y * 2.0, f"{s.order:+d}", ha="center", va="bottom",
                            fontsize=8, color=f"C{row - 1}")
            ax.set_xlim(lo, hi)
            ax.set_xlabel("frequency [Hz]")
            ax.set_ylabel(f"amplitude [{lab.unit}]")
            ax.set_title(f"{m.mesh}: {h}×f$_m$ = {fh:.1f} Hz ± n×{fr:.2f} Hz ({m.shaft})",
                         fontsize=9, loc="left")
    fig.suptitle(f"Spectrum — {view.title}   (red: {view.name}, black: "
                 f"{view.baseline_name if specb is not None else 'no baseline'}; "
                 "triangles: sidebands of order n)", fontweight="bold")
    return fig


def tsa_figure(view):
    """TSA of the faulty shaft, its difference signal and its order spectrum.

    The averaged revolution starts where the faulty tooth's revolution starts (tooth 0 of
    that gear entering the mesh), so tooth k lies at 360 k / z degrees; every tooth is a
    faint line and the faulty tooth's span is shaded.

    Parameters
    ----------
    view : gearcore.app.report.ReportData

    Returns
    -------
    matplotlib.figure.Figure
    """
    plt = _pyplot()
    lab = view.label
    fig, axes = plt.subplots(3, 1, figsize=(12, 9.5), constrained_layout=True)
    ts, tb = view.tsa, view.baseline_tsa
    deg = np.degrees(ts.angle_rad)
    for ax, yf, yb, title in ((axes[0], ts.average, None if tb is None else tb.average,
                               f"time-synchronous average ({ts.n_revs} revolutions)"),
                              (axes[1], view.difference, view.baseline_difference,
                               "difference signal (TSA without the mesh harmonics and their "
                               "first sidebands): the local tooth fault")):
        for k in range(view.teeth):
            ax.axvline(360.0 * k / view.teeth, color="0.85", lw=0.5, zorder=0)
        _tooth_span(ax, view)
        if yb is not None:
            ax.plot(np.degrees(view.baseline_tsa.angle_rad), yb * lab.scale, lw=0.6, color=BASELINE, zorder=3,
                    label=view.baseline_name)
        ax.plot(deg, yf * lab.scale, lw=0.9, color=FAULTY, label=view.name)
        ax.set_xlim(0, 360)
        ax.set_xticks(np.arange(0, 361, 30))
        ax.set_xlabel(view.angle_text)
        ax.set_ylabel(f"{lab.name} [{lab.unit}]" if ax is axes[0] else f"difference signal [{lab.unit}]")
        ax.set_title(title, loc="left")
        _legend(ax, loc="lower right", ncol=2)
    ax = axes[2]
    oa = view.orders * lab.scale
    n = np.arange(oa.size)
    omax = min(oa.size - 1, int((view.harmonics + 0.5) * view.teeth))
    k = n <= omax
    if view.baseline_orders is not None:
        ob = view.baseline_orders * lab.scale
        nb = np.arange(ob.size)
        ax.semilogy(nb[nb <= omax], ob[nb <= omax], lw=0, marker="o", ms=2.0, color=BASELINE, zorder=4,
                    label=view.baseline_name)
        ax.vlines(nb[nb <= omax], 1e-300, ob[nb <= omax], color=BASELINE, lw=0.6, zorder=3)
    ax.vlines(n[k], 1e-300, oa[k], color=FAULTY, lw=0.8)
    ax.semilogy(n[k], oa[k], lw=0, marker="o", ms=2.5, color=FAULTY, label=view.name)
    ofloor = noise_floor(oa[k][1:])
    if view.baseline_orders is not None:
        ofloor = min(ofloor, noise_floor(ob[nb <= omax][1:]))
    _log_limits(ax, oa[k][1:], ofloor)
    for h in range(1, view.harmonics + 1):
        if h * view.teeth <= omax:
            ax.axvline(h * view.teeth, color="0.3", lw=0.6, ls=":", zorder=0)
            ax.text(h * view.teeth, 1.0, f"{h}×z = {h * view.teeth}", transform=ax.get_xaxis_transform(),
                    ha="center", va="bottom", fontsize=8)
    ax.set_xlim(0, omax)
    ax.set_xlabel(f"order [per revolution of the {view.shaft_text}]")
    ax.set_ylabel(f"order amplitude [{lab.unit}]")
    ax.set_title("order spectrum of the TSA (mesh orders dotted): the fault spreads energy over "
                 "all orders", loc="left", pad=14)
    _legend(ax, loc="upper right", ncol=2)
    fig.suptitle(f"TSA of the {view.shaft_text} — {view.title}", fontweight="bold")
    return fig


def envelope_figure(view):
    """Envelope spectrum of the signal band-passed around the strongest mesh harmonic.

    Shaft harmonics n f_r of the faulty shaft are marked; a local tooth fault modulates
    the mesh once per revolution and shows as a comb of these lines.

    Parameters
    ----------
    view : gearcore.app.report.ReportData

    Returns
    -------
    matplotlib.figure.Figure
    """
    plt = _pyplot()
    lab = view.label
    env, envb = view.envelope, view.baseline_envelope
    fr = view.fr
    fmax = 12.5 * fr
    fig, ax = plt.subplots(figsize=(12, 4.4), constrained_layout=True)
    f, a = env.frequency_Hz, env.amplitude * lab.scale
    k = _in(f, 0.0, fmax)
    if envb is not None:
        kb = _in(envb.frequency_Hz, 0.0, fmax)
        ax.plot(envb.frequency_Hz[kb], envb.amplitude[kb] * lab.scale, lw=0.8, color=BASELINE, zorder=3,
                label=view.baseline_name)
    ax.plot(f[k], a[k], lw=1.0, color=FAULTY, label=view.name)
    shown = k & (f >= 0.5 * fr)
    top = float(np.nanmax(a[shown])) if shown.any() else 1.0
    if envb is not None:
        kb2 = kb & (envb.frequency_Hz >= 0.5 * fr)
        if kb2.any():
            top = max(top, float(np.nanmax(envb.amplitude[kb2] * lab.scale)))
    # every shown line is labelled, inside the axes' headroom: above the axes the legend
    # would hide the last ones
    for n in range(1, int(fmax / fr) + 1):
        ax.axvline(n * fr, color=FAULT_MARK, lw=0.8, ls="--", alpha=0.6, zorder=0)
        ax.text(n * fr, 0.985, f"{n}×", transform=ax.get_xaxis_transform(), ha="center", va="top",
                fontsize=8, color="#a04000", gid="harmonic-label",
                bbox={"facecolor": "white", "edgecolor": "none", "pad": 0.5, "alpha": 0.8})
    ax.set_xlim(0, fmax)
    ax.set_ylim(0, top * 1.2)
    lo, hi = view.envelope_band
    ax.set_xlabel(f"frequency [Hz] (dashed: n × f_r, the {view.shaft_text} at {fr:.3f} Hz)")
    ax.set_ylabel(f"envelope amplitude [{lab.unit}]")
    ax.set_title(f"envelope spectrum of {lab.name}, band {lo:.0f}–{hi:.0f} Hz around "
                 f"{view.envelope_harmonic}×f_m of {view.mesh} ({view.envelope_harmonic * view.fm:.1f} Hz)",
                 loc="left")
    _legend(ax)
    fig.suptitle(f"Envelope spectrum — {view.title}", fontweight="bold")
    return fig


def stiffness_figure(view):
    """Mesh stiffness of the faulty mesh over one revolution of the faulty shaft, faulty over
    baseline, and a zoom on three mesh periods around the faulty tooth.

    The curves are the result's ``<mesh>.stiffness_N_per_m`` column over the first whole
    revolution after the settling time, against the shaft angle integrated from the shaft's
    speed column (the sensor's low-pass included).

    Parameters
    ----------
    view : gearcore.app.report.ReportData

    Returns
    -------
    matplotlib.figure.Figure
    """
    plt = _pyplot()
    col = f"{view.mesh}.stiffness_N_per_m"
    lab = signal_label(col)
    fig, axes = plt.subplots(2, 1, figsize=(12, 7), constrained_layout=True)
    curves = [(view.stiffness_curve, view.name, FAULTY)]
    if view.baseline_stiffness_curve is not None:
        curves.append((view.baseline_stiffness_curve, view.baseline_name, BASELINE))
    period = 360.0 / view.teeth
    centre = (0.5 * sum(view.tooth_span_deg) if view.tooth is not None else 1.5 * period)
    lo, hi = max(0.0, centre - 1.5 * period), max(0.0, centre - 1.5 * period) + 3.0 * period
    for ax, zoom in ((axes[0], False), (axes[1], True)):
        for (deg, k), name, colour in curves:
            thin = colour == BASELINE
            ax.plot(deg, k * lab.scale, lw=(0.6 if thin else 1.2) if zoom else (0.5 if thin else 0.9),
                    color=colour, label=name, marker="." if zoom else None, ms=2 if thin else 3)
        _tooth_span(ax, view)
        if zoom:
            for j in range(int(lo // period), int(hi // period) + 2):
                ax.axvline(j * period, color="0.5", lw=0.8, ls="--", zorder=0)
            ax.set_xlim(lo, hi)
            ax.set_xlabel(f"{view.shaft_text} angle [°] (dashed lines one mesh period, {period:.2f}°, apart)")
            ax.set_title("three mesh periods around the faulty tooth", loc="left")
        else:
            ax.axvline(hi, color="#3498db", lw=1.0, ls="-.", zorder=0)
            ax.set_xlim(0, 360)
            ax.set_xticks(np.arange(0, 361, 30))
            ax.set_xlabel(view.angle_text)
            ax.set_title(f"one revolution of the {view.shaft_text} (zoom below: up to the dash-dotted line)",
                         loc="left")
        ax.set_ylabel(f"{lab.name} k [{lab.unit}]")
        _legend(ax, loc="lower right", ncol=2)
    fig.suptitle(f"Time-varying mesh stiffness of {view.mesh} — {view.title}", fontweight="bold")
    return fig


# ---------------------------------------------------------------------------------------
# Command plots: tvms --plot and run --plot
# ---------------------------------------------------------------------------------------


def _save_stiffness_figure(fig, path) -> list:
    """PNG and SVG beside ``path``, and ``path`` itself in its own format when it is another
    (a .pdf); the figure is closed."""
    path = Path(path)
    files = save_figure(fig, path, dpi=120)
    if path.suffix.lower() not in (".png", ".svg"):
        _atomic_savefig(fig, path, 120)
        files.append(path)
    _pyplot().close(fig)
    return files


def plot_mesh_stiffness(result, path, title: str = "") -> list:
    """Mesh stiffness over the revolution and a zoom on the faulty tooth's engagement.

    Healthy and faulty curves are drawn together when the result has faults; mesh
    periods are marked by vertical lines in the zoom (and in the overview when few).

    Parameters
    ----------
    result : gearcore.stiffness.mesh.MeshStiffnessResult
    path : str or Path
        Output file; the PNG and an SVG beside it are written.
    title : str
        First title line (the pair's name).

    Returns
    -------
    list of Path
        The PNG and SVG written.
    """
    plt = _pyplot()
    lab = signal_label("mesh_stiffness_N_per_m")
    deg = np.degrees(result.pinion_angle)
    period = math.degrees(result.mesh_period_angle)
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(11, 7), constrained_layout=True)
    faulty = result.has_faults
    for ax in (ax1, ax2):
        if faulty:
            ax.plot(deg, result.stiffness * lab.scale, color=FAULTY, lw=1.4, label="faulty")
            ax.plot(deg, result.healthy_stiffness * lab.scale, color=BASELINE, lw=0.7, label="healthy")
        else:
            ax.plot(deg, result.stiffness * lab.scale, color="C0", lw=1.2, label="healthy")
        ax.set_ylabel(f"{lab.name} k [{lab.unit}]")
    ax1.set_xlabel("pinion angle θ₁ [°] from pinion tooth 0 entering the mesh")
    ax1.set_xlim(deg[0], deg[-1] + (deg[1] - deg[0]))
    if result.mesh_periods <= 40:
        for k in range(result.mesh_periods + 1):
            ax1.axvline(k * period, color="0.85", lw=0.6, zorder=0)
    # zoom: three mesh periods around the largest loss, else the first three
    loss = result.healthy_stiffness - result.stiffness
    centre = deg[int(np.argmax(loss))] if faulty and np.max(loss) > 0 else 1.5 * period
    lo = max(deg[0], centre - 1.5 * period)
    hi = lo + 3.0 * period
    ax1.axvspan(lo, hi, color="#3498db", alpha=0.12, zorder=0)
    ax2.set_xlim(lo, hi)
    for k in range(int(lo // period), int(hi // period) + 2):
        ax2.axvline(k * period, color="0.5", lw=0.8, ls="--", zorder=0)
    ax2.set_xlabel(f"pinion angle θ₁ [°] (dashed: mesh periods of {period:.2f}°)")
    ax1.legend(loc="lower right")
    cr = result.contact_ratios
    ax1.set_title(f"one revolution (blue: zoom below); mean {result.mean * lab.scale:.4g} {lab.unit}, "
                  f"contact ratio {cr['total']:.3f}", loc="left")
    ax2.set_title("three mesh periods around the largest stiffness loss", loc="left")
    fig.suptitle(f"Time-varying mesh stiffness{' — ' + title if title else ''}", fontweight="bold")
    return _save_stiffness_figure(fig, path)


def file_stem(name: str, limit: int = 120) -> str:
    """``name`` (a signal, named after user-chosen components) as one plain file name inside
    its folder: every character but letters, digits, '.', '-' and '_' becomes '_', no leading
    dot, at most ``limit`` characters (a component named "/abs/path" or "../x" stays in DIR)."""
    import re

    stem = re.sub(r"[^A-Za-z0-9._-]", "_", name).lstrip(".")[:limit]
    return stem or "signal"


def plot_mesh_stiffness_methods(results: dict, path, title: str = "") -> list:
    """Mesh stiffness curves of several methods (e.g. potential energy and finite elements)
    over the revolution, and a zoom on three mesh periods around the largest loss.

    Parameters
    ----------
    results : dict
        Method name -> :class:`gearcore.stiffness.mesh.MeshStiffness` (same sampling).
    path : str or Path
        Output file; the PNG and an SVG beside it are written.
    title : str
        First title line.
    """
    plt = _pyplot()
    lab = signal_label("mesh_stiffness_N_per_m")
    first = next(iter(results.values()))
    deg = np.degrees(first.pinion_angle)
    period = math.degrees(first.mesh_period_angle)
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(11, 7), constrained_layout=True)
    for c, (name, res) in enumerate(results.items()):
        for ax in (ax1, ax2):
            ax.plot(deg, res.stiffness * lab.scale, color=f"C{c}", lw=1.2, label=f"{name}: {res.source}")
            if res.faults:
                ax.plot(deg, res.healthy_stiffness * lab.scale, color=f"C{c}", lw=0.6, ls="--",
                        label=f"{name} healthy")
    loss = first.healthy_stiffness - first.stiffness
    centre = deg[int(np.argmax(loss))] if first.faults and np.max(loss) > 0 else 1.5 * period
    ax2.set_xlim(max(deg[0], centre - 1.5 * period), centre + 1.5 * period)
    for ax in (ax1, ax2):
        ax.set_ylabel(f"{lab.name} k [{lab.unit}]")
        ax.set_xlabel("pinion angle θ₁ [°] from pinion tooth 0 entering the mesh")
    ax1.legend(fontsize=8, loc="lower right")
    ax1.set_title("one revolution", loc="left")
    ax2.set_title("three mesh periods around the largest stiffness loss", loc="left")
    fig.suptitle(f"Time-varying mesh stiffness by method{' — ' + title if title else ''}",
                 fontweight="bold")
    return _save_stiffness_figure(fig, path)
