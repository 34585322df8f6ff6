"""Spectra, envelope analysis and zero-phase Butterworth filters.

All frequencies are in Hz and all times in s.  Amplitude spectra are
single-sided and scaled so that a sinusoid of amplitude ``A`` produces a
peak of height ``A`` (in the unit of the signal), which is the convention
used for reading gear-mesh and sideband amplitudes off a spectrum.

This module also holds the small input-checking helpers shared by the rest
of :mod:`gearcore.signals`, so that every public function reports bad input
with the same one-line ``ValueError`` style.
"""

from __future__ import annotations

import math
from dataclasses import dataclass


import numpy as np
import scipy.fft
import scipy.signal

from ..base.errors import InputError, ParameterError
from ..base.fields import check_number

__all__ = [
    "Spectrum",
    "PowerSpectralDensity",
    "amplitude_spectrum",
    "power_spectral_density",
    "envelope_spectrum",
    "butter_lowpass",
    "butter_bandpass",
]


# ---------------------------------------------------------------------------
# Input checking shared by the signals package
# ---------------------------------------------------------------------------


def _positive_float(value, name: str, what: str, unit: str = "") -> float:
    """Return ``value`` as a float, or raise if it is not positive and finite.

    Parameters
    ----------
    value : object
        Candidate value.
    name : str
        Parameter name quoted in the error message.
    what : str
        Description of the quantity for the error message, e.g. ``"sample rate"``.
    unit : str, optional
        SI unit quoted in the error message, e.g. ``"Hz"``.

    Returns
    -------
    float
        The validated value.

    Raises
    ------
    ValueError
        If ``value`` is not a real, positive, finite number.
    """
    # ``what`` is the docstring's word; the message is the one-line form of every check
    return check_number(name, value, unit, min=0.0, min_open=True)


def _check_fs(fs) -> float:
    """Validate a sample rate in Hz and return it as a float."""
    return _positive_float(fs, "fs", "sample rate", "Hz")


def _positive_int(value, name: str, what: str, minimum: int = 1) -> int:
    """Return ``value`` as an int, or raise if it is not an integer >= ``minimum``.

    Parameters
    ----------
    value : object
        Candidate value.
    name : str
        Parameter name quoted in the error message.
    what : str
        Description of the quantity for the error message.
    minimum : int, optional
        Smallest allowed value.

    Returns
    -------
    int
        The validated value.

    Raises
    ------
    ValueError
        If ``value`` is not an integer or is below ``minimum``.
    """
    return check_number(name, value, min=minimum, integer=True)


def _as_signal(x, name: str = "x", min_len: int = 1) -> np.ndarray:
    """Return ``x`` as a finite 1-D float array, or raise ``ValueError``.

    Parameters
    ----------
    x : array_like
        Candidate signal.
    name : str, optional
        Parameter name quoted in the error message.
    min_len : int, optional
        Minimum number of samples.

    Returns
    -------
    numpy.ndarray
        1-D ``float64`` array (a copy only if a conversion was needed).

    Raises
    ------
    ValueError
        If ``x`` is not 1-D, is shorter than ``min_len`` or holds NaN/inf.
    """
    try:
        a = np.asarray(x, dtype=float)
    except (TypeError, ValueError):
        raise InputError(f"{name}: signal must be a 1-D array of real numbers") from None
    if a.ndim != 1:
        raise InputError(f"{name}: signal must be 1-D, got an array of shape {a.shape}")
    if a.size < min_len:
        raise InputError(
            f"{name}: signal has {a.size} samples; at least {min_len} required"
        )
    if not np.all(np.isfinite(a)):
        bad = int(np.count_nonzero(~np.isfinite(a)))
        raise InputError(f"{name}: signal holds {bad} NaN/inf samples; all samples must be finite")
    return a


def _readonly(a: np.ndarray) -> np.ndarray:
    """Mark an array read-only so frozen result dataclasses stay immutable."""
    a = np.asarray(a)
    a.flags.writeable = False
    return a


def _check_cutoff(value, name: str, fs: float) -> float:
    """Validate a filter corner frequency: 0 < value < fs/2."""
    v = _positive_float(value, name, "corner frequency", "Hz")
    nyquist = 0.5 * fs
    if v >= nyquist:
        raise ParameterError(name, value, f"must be below the Nyquist frequency fs/2 = {nyquist:g} Hz")
    return v


# ---------------------------------------------------------------------------
# Result containers
# ---------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class Spectrum:
    """Single-sided amplitude spectrum.

    Attributes
    ----------
    frequency_Hz : numpy.ndarray
        Bin frequencies, 0 .. fs/2, Hz.
    amplitude : numpy.ndarray
        Peak amplitude per bin, in the unit of the signal; a sinusoid of
        amplitude ``A`` centred on a bin reads ``A``.
    fs_Hz : float
        Sample rate of the analysed record, Hz.
    n_samples : int
        Record length the spectrum was computed from.
    window : str
        Name (or repr) of the analysis window.
    """

    frequency_Hz: np.ndarray
    amplitude: np.ndarray
    fs_Hz: float
    n_samples: int
    window: str

    @property
    def resolution_Hz(self) -> float:
        """Bin spacing ``fs / n_samples`` in Hz."""
        return self.fs_Hz / self.n_samples


@dataclass(frozen=True, eq=False)
class PowerSpectralDensity:
    """Single-sided Welch power spectrum.

    Attributes
    ----------
    frequency_Hz : numpy.ndarray
        Bin frequencies, Hz.
    psd : numpy.ndarray
        Power spectral density, (signal unit)^2/Hz, or power spectrum,
        (signal unit)^2, when ``scaling == "spectrum"``.
    fs_Hz : float
        Sample rate, Hz.
    nperseg : int
        Welch segment length, samples.
    scaling : str
        ``"density"`` or ``"spectrum"`` as passed to :func:`scipy.signal.welch`.
    """

    frequency_Hz: np.ndarray
    psd: np.ndarray
    fs_Hz: float
    nperseg: int
    scaling: str

    @property
    def resolution_Hz(self) -> float:
        """Bin spacing ``fs / nperseg`` in Hz."""
        return self.fs_Hz / self.nperseg


# ---------------------------------------------------------------------------
# Spectra
# ---------------------------------------------------------------------------


def amplitude_spectrum(x, fs, window="hann", detrend="constant") -> Spectrum:
    """Single-sided, coherent-gain-corrected amplitude spectrum.

    Parameters
    ----------
    x : array_like
        Real signal, 1-D.
    fs : float
        Sample rate, Hz.
    window : str or tuple, optional
        Window specification accepted by :func:`scipy.signal.get_window`
        (DFT-even, i.e. periodic, form).  ``"boxcar"`` gives the plain DFT.
    detrend : {"constant", "linear", None, False}, optional
        Trend removed before windowing (:func:`scipy.signal.detrend`);
        ``None``/``False`` keeps the mean, which then appears in bin 0.

    Returns
    -------
    Spectrum
        Frequencies ``k fs / n`` for ``k = 0 .. n//2`` and amplitudes

        ``A_k = c_k |sum_i w_i x_i exp(-2j pi k i / n)| / sum_i w_i``

        with ``c_k = 1`` for DC (and Nyquist when ``n`` is even) and ``2``
        elsewhere.  Dividing by the window sum (the coherent gain times
        ``n``) makes a bin-centred sinusoid of amplitude ``A`` read ``A``;
        off-bin it reads low by at most the window's scalloping loss
        (1.42 dB for Hann).

    Raises
    ------
    ValueError
        For a non-positive ``fs``, an empty or non-finite signal, or an
        unknown ``detrend`` option.
    """
    fs = _check_fs(fs)
    x = _as_signal(x, "x", min_len=2)
    n = x.size
    if detrend in (None, False):
        xd = x
    elif detrend in ("constant", "linear"):
        xd = scipy.signal.detrend(x, type=detrend)
    else:
        raise InputError(
            f"detrend = {detrend!r}: must be 'constant', 'linear', None or False"
        )
    w = scipy.signal.get_window(window, n, fftbins=True)
    amp = np.abs(scipy.fft.rfft(xd * w)) / np.sum(w)
    # Fold the negative-frequency half onto the positive one; DC and the
    # Nyquist bin have no mirror image and must not be doubled.
    amp[1:] *= 2.0
    if n % 2 == 0:
        amp[-1] *= 0.5
    freq = scipy.fft.rfftfreq(n, d=1.0 / fs)
    name = window if isinstance(window, str) else repr(window)
    return Spectrum(_readonly(freq), _readonly(amp), fs, n, name)


def _default_nperseg(n: int) -> int:
    """Largest power of two <= n/4, or ``n`` itself for records under 32 samples.

    With the default 50 % overlap that gives about seven averaged segments,
    a usual compromise between variance and resolution for machinery data.
    """
    if n < 32:
        return n
    return int(2 ** math.floor(math.log2(n / 4)))


def power_spectral_density(
    x,
    fs,
    nperseg=None,
    window="hann",
    noverlap=None,
    detrend="constant",
    scaling="density",
) -> PowerSpectralDensity:
    """Welch-averaged single-sided power spectral density.

    Thin validated wrapper around :func:`scipy.signal.welch`.

    Parameters
    ----------
    x : array_like
        Real signal, 1-D.
    fs : float
        Sample rate, Hz.
    nperseg : int, optional
        Segment length in samples.  Default: the largest power of two not
        exceeding ``len(x)/4`` (about seven 50 %-overlapped segments), or the
        whole record when it is shorter than 32 samples.
    window : str or tuple, optional
        Window passed to :func:`scipy.signal.welch`.
    noverlap : int, optional
        Overlap in samples; default ``nperseg // 2``.
    detrend : {"constant", "linear", False}, optional
        Per-segment detrending passed to :func:`scipy.signal.welch`.
    scaling : {"density", "spectrum"}, optional
        ``"density"`` gives (unit)^2/Hz whose integral over frequency is the
        signal variance; ``"spectrum"`` gives (unit)^2 per bin.

    Returns
    -------
    PowerSpectralDensity
        Frequencies and PSD values.

    Raises
    ------
    ValueError
        For a non-positive ``fs``, an empty or non-finite signal, an
        ``nperseg`` outside ``1 .. len(x)`` or an unknown ``scaling``.
    """
    fs = _check_fs(fs)
    x = _as_signal(x, "x", min_len=2)
    if nperseg is None:
        nperseg = _default_nperseg(x.size)
    else:
        nperseg = _positive_int(nperseg, "nperseg", "segment length in samples")
        if nperseg > x.size:
            raise InputError(
                f"nperseg = {nperseg}: segment length must not exceed the signal "
                f"length {x.size} samples"
            )
    if scaling not in ("density", "spectrum"):
        raise InputError(f"scaling = {scaling!r}: must be 'density' or 'spectrum'")
    f, p = scipy.signal.welch(
        x,
        fs=fs,
        window=window,
        nperseg=nperseg,
        noverlap=noverlap,
        detrend=detrend,
        scaling=scaling,
    )
    return PowerSpectralDensity(_readonly(f), _readonly(p), fs, nperseg, scaling)


def envelope_spectrum(x, fs, band=None, window="hann", order=4) -> Spectrum:
    """Amplitude spectrum of the Hilbert envelope (demodulation analysis).

    Parameters
    ----------
    x : array_like
        Real signal, 1-D.
    fs : float
        Sample rate, Hz.
    band : tuple of float, optional
        ``(low_Hz, high_Hz)`` pass band applied with :func:`butter_bandpass`
        before demodulation, to isolate a resonance excited by the fault
        impacts.  ``None`` demodulates the whole signal.
    window : str or tuple, optional
        Window for the spectrum of the envelope.
    order : int, optional
        Butterworth order of the band-pass filter.

    Returns
    -------
    Spectrum
        Amplitude spectrum of ``e(t) - mean(e)`` where
        ``e(t) = |x(t) + j H{x}(t)|`` is the magnitude of the analytic signal
        (:func:`scipy.signal.hilbert`).  For
        ``x = (1 + m cos 2 pi f_r t) cos 2 pi f_c t`` with ``m <= 1`` the
        envelope is ``1 + m cos 2 pi f_r t``, so the spectrum shows a line of
        amplitude ``m`` at ``f_r``.

    Raises
    ------
    ValueError
        For bad ``fs``, signal, or band edges.
    """
    fs = _check_fs(fs)
    x = _as_signal(x, "x", min_len=2)
    if band is not None:
        try:
            low, high = band
        except (TypeError, ValueError):
            raise InputError(
                f"band = {band!r}: must be a (low_Hz, high_Hz) pair or None"
            ) from None
        x = butter_bandpass(x, fs, low, high, order=order)
    env = np.abs(scipy.signal.hilbert(x))
    # The envelope mean is the carrier level, not a modulation line.
    return amplitude_spectrum(env, fs, window=window, detrend="constant")


# ---------------------------------------------------------------------------
# Zero-phase Butterworth filters
# ---------------------------------------------------------------------------


def _sosfiltfilt_checked(sos: np.ndarray, x: np.ndarray) -> np.ndarray:
    """Run :func:`scipy.signal.sosfiltfilt` after checking the record length.

    scipy pads the record by odd reflection; it needs more samples than the
    pad length, and its own error message does not name our parameter.
    """
    ntaps = 2 * len(sos) + 1
    ntaps -= min(int((sos[:, 2] == 0).sum()), int((sos[:, 5] == 0).sum()))
    padlen = 3 * ntaps
    if x.size <= padlen:
        raise InputError(
            f"x: signal has {x.size} samples; zero-phase filtering with this "
            f"filter needs more than {padlen}"
        )
    return scipy.signal.sosfiltfilt(sos, x)


def butter_lowpass(x, fs, cutoff_Hz, order=4) -> np.ndarray:
    """Zero-phase Butterworth low-pass filter.

    The filter is applied forward and backward (:func:`scipy.signal.sosfiltfilt`),
    so the phase is zero and the magnitude response is the square of the
    single-pass one::

        |H_ff(f)| = |H(f)|^2 = 1 / (1 + (tan(pi f / fs) / tan(pi f_c / fs))^(2 n))

    which tends to ``1 / (1 + (f/f_c)^(2n))`` for ``f << fs`` (bilinear
    transform of the analogue prototype).  Note the corner is therefore
    -6 dB, not -3 dB.  The seed study low-passed its vibration records at
    1500 Hz.

    Parameters
    ----------
    x : array_like
        Real signal, 1-D.
    fs : float
        Sample rate, Hz.
    cutoff_Hz : float
        Corner frequency of the single-pass filter, 0 < cutoff_Hz < fs/2.
    order : int, optional
        Butterworth order ``n`` of the single-pass filter.

    Returns
    -------
    numpy.ndarray
        Filtered signal, same length as ``x``.

    Raises
    ------
    ValueError
        For bad ``fs``, signal, order, a cutoff at or above Nyquist, or a
        record too short for the filter's edge padding.
    """
    fs = _check_fs(fs)
    x = _as_signal(x, "x")
    cutoff_Hz = _check_cutoff(cutoff_Hz, "cutoff_Hz", fs)
    order = _positive_int(order, "order", "Butterworth filter order")
    sos = scipy.signal.butter(order, cutoff_Hz, btype="lowpass", fs=fs, output="sos")
    return _sosfiltfilt_checked(sos, x)


def butter_bandpass(x, fs, low_Hz, high_Hz, order=4) -> np.ndarray:
    """Zero-phase Butterworth band-pass filter.

    Designed with :func:`scipy.signal.butter` (``btype="bandpass"``; the
    resulting filter has order ``2*order``) and applied forward-backward
    with :func:`scipy.signal.sosfiltfilt`, so the magnitude response is the
    square of the single-pass response and the phase is zero.

    Parameters
    ----------
    x : array_like
        Real signal, 1-D.
    fs : float
        Sample rate, Hz.
    low_Hz, high_Hz : float
        Band edges, ``0 < low_Hz < high_Hz < fs/2``.
    order : int, optional
        Order of the low-pass prototype.

    Returns
    -------
    numpy.ndarray
        Filtered signal, same length as ``x``.

    Raises
    ------
    ValueError
        For bad ``fs``, signal, order or band edges.
    """
    fs = _check_fs(fs)
    x = _as_signal(x, "x")
    low_Hz = _check_cutoff(low_Hz, "low_Hz", fs)
    high_Hz = _check_cutoff(high_Hz, "high_Hz", fs)
    if not low_Hz < high_Hz:
        raise InputError(
            f"low_Hz = {low_Hz!r}: lower band edge must be below high_Hz={high_Hz!r}"
        )
    order = _positive_int(order, "order", "Butterworth filter order")
    sos = scipy.signal.butter(
        order, [low_Hz, high_Hz], btype="bandpass", fs=fs, output="sos"
    )
    return _sosfiltfilt_checked(sos, x)
