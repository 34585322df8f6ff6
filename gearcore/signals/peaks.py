"""Peak picking and gear-mesh sideband tables on amplitude spectra.

A gear fault that modulates the mesh once per revolution puts sidebands at
``k f_m + n f_r`` around every mesh harmonic ``k f_m`` (``f_r`` the shaft
frequency of the faulty gear).  :func:`mesh_sideband_table` reads those lines
off a :class:`~gearcore.signals.spectra.Spectrum` in one call.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from ..base.errors import InputError
from .spectra import Spectrum, _positive_float, _positive_int

__all__ = ["SidebandRow", "peak_near", "mesh_sideband_table", "format_sideband_table"]


def _interpolated_offset(amp: np.ndarray, i: int) -> float:
    """Fractional-bin offset of a peak from a parabola through log amplitudes.

    Fitting the parabola to ``ln A`` of the peak bin and its two neighbours
    is exact for a Gaussian main lobe and much less biased than a fit to
    linear amplitude for the Hann window.  The offset is clipped to half a
    bin, because a larger value means bin ``i`` was not the local maximum
    (it sat on the edge of the search window) and the fit is extrapolating.
    """
    if i <= 0 or i >= amp.size - 1:
        return 0.0
    a, b, c = amp[i - 1], amp[i], amp[i + 1]
    if a <= 0.0 or b <= 0.0 or c <= 0.0:
        return 0.0
    la, lb, lc = math.log(a), math.log(b), math.log(c)
    den = la - 2.0 * lb + lc
    if den >= 0.0:  # not concave: no maximum to interpolate
        return 0.0
    delta = 0.5 * (la - lc) / den
    return float(min(0.5, max(-0.5, delta)))


def peak_near(spectrum: Spectrum, f_Hz, tol_Hz) -> tuple[float, float]:
    """Largest spectral line within ``f_Hz +/- tol_Hz``.

    Parameters
    ----------
    spectrum : Spectrum
        Amplitude spectrum (any object with ``frequency_Hz`` and
        ``amplitude`` arrays on a uniform grid).
    f_Hz : float
        Nominal frequency, Hz, ``>= 0``.
    tol_Hz : float
        Half-width of the search window, Hz, ``> 0``.

    Returns
    -------
    frequency_Hz : float
        Frequency of the largest bin in the window, refined by a parabolic
        fit through the log amplitudes of that bin and its neighbours
        (at most half a bin from the bin centre).
    amplitude : float
        Amplitude of the largest bin (not interpolated, so it carries the
        window's scalloping loss for an off-bin line).

    Raises
    ------
    ValueError
        For a negative or non-finite ``f_Hz``, a non-positive ``tol_Hz``, or
        a window that contains no bin of the spectrum.
    """
    try:
        f_Hz_v = float(f_Hz)
    except (TypeError, ValueError):
        f_Hz_v = math.nan
    if not (math.isfinite(f_Hz_v) and f_Hz_v >= 0.0):
        raise InputError(f"f_Hz = {f_Hz!r}: nominal frequency must be a finite number >= 0 Hz")
    tol = _positive_float(tol_Hz, "tol_Hz", "search half-width", "Hz")
    freq = np.asarray(spectrum.frequency_Hz, dtype=float)
    amp = np.asarray(spectrum.amplitude, dtype=float)
    idx = np.flatnonzero(np.abs(freq - f_Hz_v) <= tol)
    if idx.size == 0:
        raise InputError(
            f"tol_Hz = {tol_Hz!r}: no spectral bin within {tol:g} Hz of f_Hz={f_Hz_v:g} Hz "
            f"(bins span {freq[0]:g}..{freq[-1]:g} Hz); widen the tolerance"
        )
    i = int(idx[np.argmax(amp[idx])])
    df = freq[1] - freq[0] if freq.size > 1 else 0.0
    f_peak = freq[i] + _interpolated_offset(amp, i) * df
    return float(f_peak), float(amp[i])


@dataclass(frozen=True)
class SidebandRow:
    """One line of a mesh-harmonic / sideband table.

    Attributes
    ----------
    harmonic : int
        Mesh harmonic ``k`` (1 = fundamental mesh frequency).
    order : int
        Sideband order ``n``: 0 for the carrier ``k f_m``, negative for lower
        and positive for upper sidebands at ``k f_m + n f_r``.
    nominal_Hz : float
        Expected frequency ``k f_m + n f_r``, Hz.
    frequency_Hz : float
        Frequency of the peak found near ``nominal_Hz``, Hz.
    amplitude : float
        Peak amplitude, unit of the signal.
    level_dB : float or None
        ``20 log10(amplitude / carrier amplitude)`` with the carrier of the
        same harmonic as reference (0 dB for the carrier itself); ``None``
        when either amplitude is zero, so that :meth:`as_dict` stays valid
        JSON.
    """

    harmonic: int
    order: int
    nominal_Hz: float
    frequency_Hz: float
    amplitude: float
    level_dB: float | None

    def as_dict(self) -> dict:
        """Plain ``dict`` of built-in types, ready for :func:`json.dumps`."""
        return asdict(self)


def mesh_sideband_table(
    spectrum: Spectrum,
    mesh_frequency_Hz,
    shaft_frequency_Hz,
    harmonics=3,
    orders=3,
    tol_Hz=None,
) -> list[SidebandRow]:
    """Mesh harmonics and their shaft-order sidebands read off a spectrum.

    Parameters
    ----------
    spectrum : Spectrum
        Amplitude spectrum of the vibration record.
    mesh_frequency_Hz : float
        Fundamental mesh frequency ``f_m = N f_r``, Hz.
    shaft_frequency_Hz : float
        Rotation frequency ``f_r`` of the gear whose sidebands are sought, Hz.
    harmonics : int, optional
        Number of mesh harmonics ``k = 1 .. harmonics``.
    orders : int, optional
        Sideband orders ``n = -orders .. orders`` around each harmonic.
    tol_Hz : float, optional
        Search half-width around each nominal line.  Default
        ``f_r / 4``, which keeps neighbouring sidebands (``f_r`` apart) out
        of each other's window.

    Returns
    -------
    list of SidebandRow
        Rows ordered by harmonic then order.  Lines whose nominal frequency
        is not inside ``(0, fs/2]`` are omitted, as is a whole harmonic whose
        carrier is above fs/2.

    Raises
    ------
    ValueError
        For non-positive frequencies or counts, or when the spectrum's bin
        spacing is coarser than ``f_r / 2``, in which case adjacent
        sidebands cannot be told apart.
    """
    fm = _positive_float(mesh_frequency_Hz, "mesh_frequency_Hz", "mesh frequency", "Hz")
    fr = _positive_float(shaft_frequency_Hz, "shaft_frequency_Hz", "shaft frequency", "Hz")
    harmonics = _positive_int(harmonics, "harmonics", "number of mesh harmonics")
    orders = _positive_int(orders, "orders", "number of sideband orders", minimum=0)
    freq = np.asarray(spectrum.frequency_Hz, dtype=float)
    df = freq[1] - freq[0]
    if fr < 2.0 * df:
        raise InputError(
            f"shaft_frequency_Hz = {fr:g}: sidebands {fr:g} Hz apart cannot be resolved "
            f"with a bin spacing of {df:g} Hz; need at least 2 bins between them "
            f"(use a longer record)"
        )
    tol = 0.25 * fr if tol_Hz is None else _positive_float(tol_Hz, "tol_Hz", "search half-width", "Hz")
    f_max = freq[-1]
    rows: list[SidebandRow] = []
    for k in range(1, harmonics + 1):
        fc = k * fm
        if fc > f_max:
            break
        fc_found, ac = peak_near(spectrum, fc, tol)
        for n in range(-orders, orders + 1):
            nominal = fc + n * fr
            if nominal <= 0.0 or nominal > f_max:
                continue
            if n == 0:
                f_found, a = fc_found, ac
            else:
                f_found, a = peak_near(spectrum, nominal, tol)
            level = 20.0 * math.log10(a / ac) if a > 0.0 and ac > 0.0 else None
            rows.append(SidebandRow(k, n, float(nominal), f_found, a, level))
    return rows


def format_sideband_table(rows) -> str:
    """Render sideband rows as a fixed-width text table.

    Parameters
    ----------
    rows : iterable of SidebandRow
        Output of :func:`mesh_sideband_table`.

    Returns
    -------
    str
        One header line and one line per row (no trailing newline).
    """
    lines = [f"{'k':>3} {'n':>4} {'nominal_Hz':>12} {'found_Hz':>12} {'amplitude':>12} {'level_dB':>9}"]
    for r in rows:
        level = "n/a" if r.level_dB is None else f"{r.level_dB:9.2f}"
        lines.append(
            f"{r.harmonic:>3d} {r.order:>+4d} {r.nominal_Hz:>12.3f} {r.frequency_Hz:>12.3f} "
            f"{r.amplitude:>12.4g} {level:>9}"
        )
    return "\n".join(lines)
