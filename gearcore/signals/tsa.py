"""Time-synchronous averaging and the derived regular/difference/residual signals.

The time-synchronous average (TSA) resamples every revolution of the shaft
of interest onto the same angular grid and averages them: components
synchronous with that shaft add coherently, everything else (other shafts,
bearings, noise) averages towards zero, white noise by ``1/sqrt(R)`` for ``R``
revolutions.

One averaged revolution is exactly one period of every shaft-synchronous
component, so in its DFT bin ``m`` *is* shaft order ``m`` and no window is
needed.  The regular, difference and residual signals used by the gear
condition indicators are formed by keeping or zeroing whole orders in that
DFT (McFadden 1987; Zakrajsek, Townsend & Decker, NASA TM-105950, 1993;
Lebold et al., 54th MFPT, 2000).  With ``N`` teeth the mesh harmonics are
orders ``k N``, ``k = 1, 2, ...``, and the ``n``-th sidebands are orders
``k N +/- n``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.fft
import scipy.interpolate

from ..base.errors import InputError
from .spectra import _as_signal, _check_fs, _positive_float, _positive_int, _readonly

__all__ = [
    "SynchronousAverage",
    "time_synchronous_average",
    "order_amplitudes",
    "regular_signal",
    "difference_signal",
    "residual_signal",
]

# Relative slack when deciding whether a revolution ends inside the record,
# so that an exactly integer number of revolutions is not lost to rounding.
_EDGE_RTOL = 1e-9


@dataclass(frozen=True, eq=False)
class SynchronousAverage:
    """One synchronously averaged shaft revolution.

    Attributes
    ----------
    average : numpy.ndarray
        Averaged revolution, ``samples_per_rev`` samples, unit of the signal.
    angle_rad : numpy.ndarray
        Shaft angle of each sample, ``2 pi j / samples_per_rev``, rad.
    n_revs : int
        Number of revolutions averaged.
    samples_per_rev : int
        Angular samples per revolution.
    shaft_frequency_Hz : float
        Shaft frequency used (mean over the averaged revolutions when tacho
        times were given), Hz.
    """

    average: np.ndarray
    angle_rad: np.ndarray
    n_revs: int
    samples_per_rev: int
    shaft_frequency_Hz: float

    @property
    def time_s(self) -> np.ndarray:
        """Time within the revolution at the mean shaft speed, s."""
        return self.angle_rad / (2.0 * math.pi * self.shaft_frequency_Hz)


def time_synchronous_average(
    x,
    fs,
    shaft_frequency_Hz=None,
    n_revs=None,
    samples_per_rev=None,
    *,
    rev_times_s=None,
    interpolation="cubic",
) -> SynchronousAverage:
    """Time-synchronous average by angular resampling.

    Revolution ``r`` is sampled at times
    ``t_rj = tau_r + (j / M) (tau_{r+1} - tau_r)``, ``j = 0 .. M-1``, by
    interpolating the record, and the TSA is
    ``y_j = (1/R) sum_r x(t_rj)``.  Without tacho times
    ``tau_r = r / f_r`` (constant speed from ``t = 0``); with tacho times the
    speed is taken constant within each revolution only.

    Parameters
    ----------
    x : array_like
        Vibration record, 1-D, sampled uniformly from ``t = 0``.
    fs : float
        Sample rate, Hz.
    shaft_frequency_Hz : float, optional
        Rotation frequency of the shaft to average on, Hz.  Required unless
        ``rev_times_s`` is given; the two are mutually exclusive.
    n_revs : int, optional
        Number of revolutions to average (the first ``n_revs`` complete
        ones).  Default: every complete revolution in the record.
    samples_per_rev : int, optional
        Angular samples per revolution ``M``.  Default
        ``ceil(fs / f_r)`` (for tacho input, from the longest revolution),
        so the angular grid is never coarser than the time grid; when
        ``fs / f_r`` is an integer the grid falls on the original samples
        and no interpolation error is introduced.
    rev_times_s : array_like, optional
        Once-per-revolution tacho times, s, strictly increasing.
        Revolutions not wholly inside the record are skipped.
    interpolation : {"cubic", "linear"}, optional
        Interpolant for the resampling: a not-a-knot cubic spline
        (:class:`scipy.interpolate.CubicSpline`, far less high-frequency
        attenuation) or piecewise-linear (:func:`numpy.interp`).

    Returns
    -------
    SynchronousAverage
        The averaged revolution, its angle grid and the revolution count.

    Raises
    ------
    ValueError
        For bad ``fs``/signal, both or neither of ``shaft_frequency_Hz`` and
        ``rev_times_s``, a record shorter than one revolution, ``n_revs``
        larger than the number of complete revolutions, or
        ``samples_per_rev < 4``.
    """
    fs = _check_fs(fs)
    x = _as_signal(x, "x", min_len=2)
    t_end = (x.size - 1) / fs
    if (shaft_frequency_Hz is None) == (rev_times_s is None):
        raise InputError(
            "shaft_frequency_Hz/rev_times_s: give exactly one of the shaft "
            "frequency (constant speed) or the tacho times"
        )
    if interpolation not in ("cubic", "linear"):
        raise InputError(f"interpolation = {interpolation!r}: must be 'cubic' or 'linear'")

    if rev_times_s is not None:
        tau = _as_signal(rev_times_s, "rev_times_s", min_len=2)
        if np.any(np.diff(tau) <= 0.0):
            raise InputError("rev_times_s: tacho times must be strictly increasing")
        periods = np.diff(tau)
        starts = tau[:-1]
    else:
        fr = _positive_float(shaft_frequency_Hz, "shaft_frequency_Hz", "shaft frequency", "Hz")
        period = 1.0 / fr
        if t_end + 1.0 / fs < period * (1.0 - _EDGE_RTOL):
            raise InputError(
                f"x: signal lasts {x.size / fs:g} s, shorter than one revolution "
                f"1/shaft_frequency_Hz = {period:g} s; the TSA needs at least one"
            )
        n_all = int(math.floor((t_end + 1.0 / fs) / period * (1.0 + _EDGE_RTOL)))
        starts = np.arange(n_all) * period
        periods = np.full(n_all, period)

    if samples_per_rev is None:
        m = int(math.ceil(fs * float(np.max(periods)) * (1.0 - _EDGE_RTOL)))
        m = max(m, 4)
    else:
        m = _positive_int(samples_per_rev, "samples_per_rev", "samples per revolution", minimum=4)

    # A revolution is usable when its first and last angular sample lie
    # inside the record (no extrapolation).
    last = starts + periods * (m - 1) / m
    slack = _EDGE_RTOL * np.maximum(periods, 1.0 / fs)
    complete = (starts >= -slack) & (last <= t_end + slack)
    starts, periods = starts[complete], periods[complete]
    n_avail = starts.size
    if n_avail == 0:
        raise InputError(
            f"x: signal of {x.size / fs:g} s holds no complete revolution "
            f"{'between the tacho times' if rev_times_s is not None else ''}".rstrip()
        )
    if n_revs is None:
        n_use = n_avail
    else:
        n_use = _positive_int(n_revs, "n_revs", "number of revolutions")
        if n_use > n_avail:
            raise InputError(
                f"n_revs = {n_revs}: only {n_avail} complete revolutions are in the record"
            )
    starts, periods = starts[:n_use], periods[:n_use]

    frac = np.arange(m) / m
    t_grid = starts[:, None] + periods[:, None] * frac[None, :]
    # Rounding can push the very last grid point a hair past the record end.
    t_grid = np.clip(t_grid, 0.0, t_end)
    t = np.arange(x.size) / fs
    if interpolation == "cubic" and x.size >= 4:
        resampled = scipy.interpolate.CubicSpline(t, x)(t_grid)
    else:
        resampled = np.interp(t_grid, t, x)
    average = resampled.mean(axis=0)
    angle = 2.0 * math.pi * frac
    return SynchronousAverage(
        _readonly(average),
        _readonly(angle),
        int(n_use),
        int(m),
        float(1.0 / np.mean(periods)),
    )


# ---------------------------------------------------------------------------
# Order-domain operations on one averaged revolution
# ---------------------------------------------------------------------------


def _revolution(tsa, name: str = "tsa") -> np.ndarray:
    """Averaged revolution as an array, from a SynchronousAverage or array."""
    if isinstance(tsa, SynchronousAverage):
        return np.asarray(tsa.average, dtype=float)
    return _as_signal(tsa, name, min_len=4)


def _check_teeth(n_teeth, m: int) -> int:
    """Validate a tooth count against the orders a revolution of ``m`` samples holds."""
    n = _positive_int(n_teeth, "n_teeth", "number of teeth")
    if n > m // 2:
        raise InputError(
            f"n_teeth = {n_teeth}: mesh order {n} is above the highest order {m // 2} "
            f"of a {m}-sample revolution; use more samples per revolution"
        )
    return n


def order_amplitudes(tsa) -> np.ndarray:
    """Amplitude of each shaft order in one averaged revolution.

    Parameters
    ----------
    tsa : SynchronousAverage or array_like
        One averaged revolution of ``M`` samples.

    Returns
    -------
    numpy.ndarray
        ``A_m`` for orders ``m = 0 .. M//2``: ``|X_0|/M`` at DC, ``2|X_m|/M``
        above (``|X_{M/2}|/M`` at an even-``M`` Nyquist order), so that
        ``a cos(m theta + phi)`` reads ``a`` at order ``m``.
    """
    y = _revolution(tsa)
    m = y.size
    a = np.abs(scipy.fft.rfft(y)) / m
    a[1:] *= 2.0
    if m % 2 == 0:
        a[-1] *= 0.5
    return a


def _mesh_orders(m: int, n_teeth: int, sidebands: int) -> np.ndarray:
    """Boolean mask over orders ``0 .. m//2``: mesh harmonics ``k N`` and ``kN +/- s``, ``|s| <= sidebands``."""
    n_orders = m // 2 + 1
    mask = np.zeros(n_orders, dtype=bool)
    for centre in range(n_teeth, n_orders, n_teeth):
        lo = max(1, centre - sidebands)
        hi = min(n_orders - 1, centre + sidebands)
        mask[lo : hi + 1] = True
    return mask


def _keep_orders(y: np.ndarray, keep: np.ndarray) -> np.ndarray:
    """Inverse DFT of ``y`` with every order outside ``keep`` zeroed."""
    spec = scipy.fft.rfft(y)
    spec[~keep] = 0.0
    return scipy.fft.irfft(spec, n=y.size)


def _shaft_order_mask(n_orders: int, shaft_orders: int) -> np.ndarray:
    """Mask of DC and shaft orders ``1 .. shaft_orders``."""
    mask = np.zeros(n_orders, dtype=bool)
    mask[: min(n_orders, shaft_orders + 1)] = True
    return mask


def regular_signal(tsa, n_teeth, sidebands=1) -> np.ndarray:
    """Regular meshing signal of an averaged revolution.

    Definition (McFadden 1987; Lebold et al. 2000): the inverse DFT of the
    TSA keeping only the mesh harmonics, orders ``k N`` for every
    ``k >= 1`` that fits in the revolution, and their sidebands up to order
    ``sidebands``, i.e. orders ``k N + s`` with ``|s| <= sidebands``.
    All other orders, including DC, are set to zero.

    Parameters
    ----------
    tsa : SynchronousAverage or array_like
        One averaged revolution of ``M`` samples.
    n_teeth : int
        Number of teeth ``N`` of the gear on the averaged shaft,
        ``1 <= N <= M//2``.
    sidebands : int, optional
        Highest sideband order kept around each mesh harmonic (``0`` keeps
        the mesh harmonics only).

    Returns
    -------
    numpy.ndarray
        Regular signal, ``M`` samples.

    Raises
    ------
    ValueError
        For a bad revolution, tooth count or sideband order.
    """
    y = _revolution(tsa)
    n = _check_teeth(n_teeth, y.size)
    s = _positive_int(sidebands, "sidebands", "sideband order", minimum=0)
    return _keep_orders(y, _mesh_orders(y.size, n, s))


def difference_signal(tsa, n_teeth, sidebands=1, shaft_orders=0) -> np.ndarray:
    """Difference signal of an averaged revolution (input to FM4, M6A, M8A).

    Definition (Stewart 1977 via Zakrajsek et al. 1993; Lebold et al. 2000):
    ``d = TSA - regular signal``, the regular signal holding the mesh
    harmonics and their first-order (``sidebands``) sidebands, see
    :func:`regular_signal`.  The mean (order 0) is removed as well, and
    optionally the low shaft orders ``1 .. shaft_orders`` (imbalance,
    misalignment), which some authors also count as regular components.

    Parameters
    ----------
    tsa : SynchronousAverage or array_like
        One averaged revolution.
    n_teeth : int
        Number of teeth of the gear on the averaged shaft.
    sidebands : int, optional
        Sideband order removed together with the mesh harmonics.
    shaft_orders : int, optional
        Also remove shaft orders ``1 .. shaft_orders``; default ``0``.

    Returns
    -------
    numpy.ndarray
        Difference signal, same length as the revolution.

    Raises
    ------
    ValueError
        For a bad revolution, tooth count or order counts.
    """
    y = _revolution(tsa)
    n = _check_teeth(n_teeth, y.size)
    s = _positive_int(sidebands, "sidebands", "sideband order", minimum=0)
    so = _positive_int(shaft_orders, "shaft_orders", "number of shaft orders", minimum=0)
    remove = _mesh_orders(y.size, n, s) | _shaft_order_mask(y.size // 2 + 1, so)
    return _keep_orders(y, ~remove)


def residual_signal(tsa, n_teeth, shaft_orders=0) -> np.ndarray:
    """Residual signal of an averaged revolution (input to NA4).

    Definition (Zakrajsek et al. 1993; Decker, NASA/TM-2002-211491): the
    TSA with the mesh harmonics, orders ``k N``, removed, but *keeping*
    their sidebands, so that the modulation a growing fault produces still
    shows.  The mean is removed, and optionally shaft orders
    ``1 .. shaft_orders`` (Lebold et al. 2000 also remove shaft orders 1-2).

    Parameters
    ----------
    tsa : SynchronousAverage or array_like
        One averaged revolution.
    n_teeth : int
        Number of teeth of the gear on the averaged shaft.
    shaft_orders : int, optional
        Also remove shaft orders ``1 .. shaft_orders``; default ``0``.

    Returns
    -------
    numpy.ndarray
        Residual signal, same length as the revolution.

    Raises
    ------
    ValueError
        For a bad revolution or tooth count.
    """
    y = _revolution(tsa)
    n = _check_teeth(n_teeth, y.size)
    so = _positive_int(shaft_orders, "shaft_orders", "number of shaft orders", minimum=0)
    remove = _mesh_orders(y.size, n, 0) | _shaft_order_mask(y.size // 2 + 1, so)
    return _keep_orders(y, ~remove)
