"""Standard gear condition indicators.

Notation used in the docstrings: ``x`` a signal of ``N`` samples with mean
``x_bar``; ``y`` the time-synchronous average (TSA) of one revolution;
``d`` the difference signal, ``r`` the residual signal and ``g`` the regular
signal of :mod:`gearcore.signals.tsa`; ``A_m`` the amplitude of shaft order
``m`` in the TSA (:func:`~gearcore.signals.tsa.order_amplitudes`); ``Z`` the
number of teeth, so the mesh harmonics are orders ``k Z``.

Main sources:

* P. D. Samuel, D. J. Pines, "A review of vibration-based techniques for
  helicopter transmission diagnostics", J. Sound Vib. 282 (2005) 475-508.
* J. J. Zakrajsek, D. P. Townsend, H. J. Decker, "An analysis of gear fault
  detection methods as applied to pitting fatigue failure data",
  NASA TM-105950 (1993).
* H. J. Decker, NASA/TM-2002-211491 (2002), NA4/NA4* for gear crack
  detection.
* M. Lebold, K. McClintic, R. Campbell, C. Byington, K. Maynard, "Review of
  vibration analysis methods for gearbox diagnostics and prognostics",
  Proc. 54th MFPT (2000) 623-634.
* J. Hanna, C. Hatch, M. Kalb, A. Weiss, H. Luo, "Detection of wind turbine
  gear tooth defects using sideband energy ratio", GE Bently Nevada (2011).

Normalised moments return ``nan`` for a signal of zero variance, where
they are undefined (e.g. the difference signal of a perfectly regular mesh).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from ..base.errors import InputError
from .peaks import mesh_sideband_table
from .spectra import _as_signal, _positive_int
from .tsa import (
    SynchronousAverage,
    _check_teeth,
    _revolution,
    difference_signal,
    order_amplitudes,
    regular_signal,
    residual_signal,
    time_synchronous_average,
)

__all__ = [
    "ConditionIndicators",
    "rms",
    "crest_factor",
    "kurtosis",
    "fm0",
    "fm4",
    "m6a",
    "m8a",
    "na4",
    "energy_ratio",
    "sideband_level_factor",
    "sideband_energy_ratio",
    "spectrum_sideband_energy_ratio",
    "condition_indicators",
    "condition_indicators_from_tsa",
]


def _normalised_moment(x: np.ndarray, p: int) -> float:
    """``mean((x - x_bar)^p) / mean((x - x_bar)^2)^(p/2)``, ``nan`` if the variance is 0."""
    c = x - x.mean()
    var = float(np.mean(c * c))
    if var == 0.0:
        return math.nan
    return float(np.mean(c**p) / var ** (p / 2))


def rms(x) -> float:
    """Root-mean-square value.

    ``RMS = sqrt( (1/N) sum_i x_i^2 )`` (mean not removed).

    Parameters
    ----------
    x : array_like
        Signal, 1-D.

    Returns
    -------
    float
        RMS in the unit of ``x``; ``A / sqrt(2)`` for a sine of amplitude ``A``.
    """
    x = _as_signal(x, "x")
    return float(np.sqrt(np.mean(x * x)))


def crest_factor(x) -> float:
    """Crest factor, peak over RMS.

    ``CF = max_i |x_i| / RMS(x)`` (Lebold et al. 2000); ``sqrt(2)`` for a
    sine sampled at its crest, ``nan`` for an all-zero signal.

    Parameters
    ----------
    x : array_like
        Signal, 1-D.

    Returns
    -------
    float
        Dimensionless crest factor.
    """
    x = _as_signal(x, "x")
    r = rms(x)
    if r == 0.0:
        return math.nan
    return float(np.max(np.abs(x)) / r)


def kurtosis(x) -> float:
    """Kurtosis, the normalised fourth central moment (not the excess).

    ``K = N sum_i (x_i - x_bar)^4 / ( sum_i (x_i - x_bar)^2 )^2``
    (Lebold et al. 2000), equal to ``scipy.stats.kurtosis(x, fisher=False)``:
    3 for Gaussian samples, 1.5 for a sine, 1 for a square wave.

    Parameters
    ----------
    x : array_like
        Signal, 1-D.

    Returns
    -------
    float
        Dimensionless kurtosis.
    """
    return _normalised_moment(_as_signal(x, "x"), 4)


def fm0(tsa, n_teeth, harmonics=None) -> float:
    """FM0, coarse-fault indicator (Stewart 1977).

    ``FM0 = PP(y) / sum_{k=1}^{H} A_{k Z}``, the peak-to-peak value of the
    TSA over the summed amplitudes of the mesh harmonics (Zakrajsek et al.
    1993; Lebold et al. 2000).  ``H`` is every harmonic inside the TSA
    bandwidth unless ``harmonics`` limits it.  A TSA made only of one mesh
    sine gives ``2 A / A = 2``.

    Parameters
    ----------
    tsa : SynchronousAverage or array_like
        One averaged revolution.
    n_teeth : int
        Number of teeth ``Z`` of the gear on the averaged shaft.
    harmonics : int, optional
        Number of mesh harmonics in the denominator; default all that fit.

    Returns
    -------
    float
        Dimensionless FM0; ``nan`` if the mesh harmonics are all zero.

    Raises
    ------
    ValueError
        For a bad revolution, tooth count or harmonic count.
    """
    y = _revolution(tsa)
    z = _check_teeth(n_teeth, y.size)
    a = order_amplitudes(y)
    mesh = a[z::z]
    if harmonics is not None:
        h = _positive_int(harmonics, "harmonics", "number of mesh harmonics")
        mesh = mesh[:h]
    denom = float(np.sum(mesh))
    if denom == 0.0:
        return math.nan
    return float((np.max(y) - np.min(y)) / denom)


def fm4(difference) -> float:
    """FM4, localised-fault indicator (Stewart 1977).

    Kurtosis of the difference signal (Zakrajsek et al. 1993):
    ``FM4 = N sum_i (d_i - d_bar)^4 / ( sum_i (d_i - d_bar)^2 )^2``.
    About 3 for a healthy gear (Gaussian-like difference signal); a single
    damaged tooth makes ``d`` peaky and FM4 large.

    Parameters
    ----------
    difference : array_like
        Difference signal from :func:`~gearcore.signals.tsa.difference_signal`.

    Returns
    -------
    float
        Dimensionless FM4.
    """
    return _normalised_moment(_as_signal(difference, "difference"), 4)


def m6a(difference) -> float:
    """M6A, surface-damage indicator (Martin 1989).

    Normalised sixth moment of the difference signal (Zakrajsek et al. 1993):
    ``M6A = N^2 sum_i (d_i - d_bar)^6 / ( sum_i (d_i - d_bar)^2 )^3``;
    15 for Gaussian ``d``.

    Parameters
    ----------
    difference : array_like
        Difference signal.

    Returns
    -------
    float
        Dimensionless M6A.
    """
    return _normalised_moment(_as_signal(difference, "difference"), 6)


def m8a(difference) -> float:
    """M8A, surface-damage indicator (Martin 1989).

    Normalised eighth moment of the difference signal (Zakrajsek et al. 1993):
    ``M8A = N^3 sum_i (d_i - d_bar)^8 / ( sum_i (d_i - d_bar)^2 )^4``;
    105 for Gaussian ``d``.

    Parameters
    ----------
    difference : array_like
        Difference signal.

    Returns
    -------
    float
        Dimensionless M8A.
    """
    return _normalised_moment(_as_signal(difference, "difference"), 8)


def na4(residuals) -> float:
    """NA4, trended kurtosis of the residual signal (Zakrajsek et al. 1993).

    For the current record ``M`` of a run ensemble ``j = 1 .. M``
    (Zakrajsek et al. 1993; Decker 2002)::

        NA4 = (1/N) sum_i (r_Mi - r_bar_M)^4
              / [ (1/M) sum_{j=1}^{M} (1/N) sum_i (r_ji - r_bar_j)^2 ]^2

    i.e. the fourth moment of the current residual normalised by the
    square of the residual variance averaged over all records so far,
    which lets the indicator keep growing as damage spreads instead of
    re-normalising itself.  With a single record it is the kurtosis of the
    residual (3 for Gaussian ``r``).

    Parameters
    ----------
    residuals : array_like or sequence of array_like
        One residual signal (1-D), or the residual signals of the run in
        time order (a 2-D array or a sequence of 1-D arrays); the *last* is
        the record being assessed.

    Returns
    -------
    float
        Dimensionless NA4; ``nan`` if the ensemble variance is zero.

    Raises
    ------
    ValueError
        If the input is empty or any residual is empty or non-finite.
    """
    if isinstance(residuals, np.ndarray) and residuals.ndim == 1:
        records = [residuals]
    elif isinstance(residuals, np.ndarray) and residuals.ndim == 2:
        records = list(residuals)
    elif isinstance(residuals, (list, tuple)) and residuals and np.ndim(residuals[0]) == 0:
        records = [residuals]
    else:
        records = list(residuals)
    if not records:
        raise InputError("residuals: need at least one residual signal")
    arrs = [_as_signal(r, f"residuals[{i}]") for i, r in enumerate(records)]
    variances = [float(np.var(a)) for a in arrs]
    mean_var = float(np.mean(variances))
    if mean_var == 0.0:
        return math.nan
    current = arrs[-1] - arrs[-1].mean()
    return float(np.mean(current**4) / mean_var**2)


def energy_ratio(difference, regular) -> float:
    """Energy ratio ER (Swansson 1980).

    ``ER = RMS(d) / RMS(g)``, difference-signal RMS over regular-signal RMS
    (Lebold et al. 2000).  Grows when distributed wear transfers energy out
    of the regular meshing components.

    Parameters
    ----------
    difference : array_like
        Difference signal.
    regular : array_like
        Regular signal.

    Returns
    -------
    float
        Dimensionless ER; ``nan`` if the regular signal is zero.
    """
    d = _as_signal(difference, "difference")
    g = _as_signal(regular, "regular")
    rg = rms(g)
    if rg == 0.0:
        return math.nan
    return float(rms(d) / rg)


def sideband_level_factor(tsa, n_teeth) -> float:
    """Sideband level factor SLF (Lebold et al. 2000).

    ``SLF = (A_{Z-1} + A_{Z+1}) / sigma(y)``: the first-order sideband
    amplitudes about the fundamental mesh order over the standard deviation
    of the TSA (its RMS with the mean removed).

    Parameters
    ----------
    tsa : SynchronousAverage or array_like
        One averaged revolution.
    n_teeth : int
        Number of teeth ``Z``.

    Returns
    -------
    float
        Dimensionless SLF; ``nan`` for a constant TSA.

    Raises
    ------
    ValueError
        For a bad revolution or tooth count.
    """
    y = _revolution(tsa)
    z = _check_teeth(n_teeth, y.size)
    a = order_amplitudes(y)
    upper = a[z + 1] if z + 1 < a.size else 0.0
    sigma = float(np.std(y))
    if sigma == 0.0:
        return math.nan
    return float((a[z - 1] + upper) / sigma)


def sideband_energy_ratio(tsa, n_teeth, orders=6, harmonic=1) -> float:
    """Sideband energy ratio SER on the TSA order spectrum (Hanna et al. 2011).

    ``SER = sum_{n=1}^{orders} (A_{kZ-n} + A_{kZ+n}) / A_{kZ}``: the summed
    amplitudes of the first ``orders`` sidebands on both sides of mesh
    harmonic ``k`` over the amplitude of that harmonic.  Sideband orders
    outside ``1 .. M//2`` are skipped.  For
    ``(1 + m cos theta) cos(Z theta)`` it is ``(m/2 + m/2)/1 = m``; a healthy
    mesh gives a value near 0.

    Parameters
    ----------
    tsa : SynchronousAverage or array_like
        One averaged revolution.
    n_teeth : int
        Number of teeth ``Z``.
    orders : int, optional
        Number of sideband orders on each side (Hanna et al. use 6).
    harmonic : int, optional
        Mesh harmonic ``k`` the ratio is formed about.

    Returns
    -------
    float
        Dimensionless SER; ``nan`` if the carrier amplitude is zero.

    Raises
    ------
    ValueError
        For a bad revolution, tooth count, or a harmonic outside the TSA.
    """
    y = _revolution(tsa)
    z = _check_teeth(n_teeth, y.size)
    n_orders = _positive_int(orders, "orders", "number of sideband orders")
    k = _positive_int(harmonic, "harmonic", "mesh harmonic number")
    a = order_amplitudes(y)
    centre = k * z
    if centre >= a.size:
        raise InputError(
            f"harmonic = {harmonic}: mesh order {centre} is above the highest order "
            f"{a.size - 1} of the revolution"
        )
    carrier = float(a[centre])
    if carrier == 0.0:
        return math.nan
    side = sum(
        float(a[o])
        for n in range(1, n_orders + 1)
        for o in (centre - n, centre + n)
        if 1 <= o < a.size
    )
    return side / carrier


def spectrum_sideband_energy_ratio(
    spectrum, mesh_frequency_Hz, shaft_frequency_Hz, orders=6, harmonic=1, tol_Hz=None
) -> float:
    """Sideband energy ratio SER read off an amplitude spectrum (Hanna et al. 2011).

    Same definition as :func:`sideband_energy_ratio`, with the carrier and
    sideband amplitudes taken as the largest lines within ``tol_Hz`` of
    ``k f_m`` and ``k f_m +/- n f_r`` (:func:`~gearcore.signals.peaks.mesh_sideband_table`),
    which is how the ratio is formed from a high-resolution spectrum of the
    raw signal in the original work.

    Parameters
    ----------
    spectrum : Spectrum
        Amplitude spectrum.
    mesh_frequency_Hz : float
        Fundamental mesh frequency, Hz.
    shaft_frequency_Hz : float
        Shaft frequency of the gear of interest, Hz.
    orders : int, optional
        Number of sideband orders on each side.
    harmonic : int, optional
        Mesh harmonic ``k``.
    tol_Hz : float, optional
        Peak search half-width, Hz; default ``f_r / 4``.

    Returns
    -------
    float
        Dimensionless SER; ``nan`` if the carrier amplitude is zero.

    Raises
    ------
    ValueError
        As :func:`~gearcore.signals.peaks.mesh_sideband_table`, or if the
        harmonic lies above fs/2.
    """
    k = _positive_int(harmonic, "harmonic", "mesh harmonic number")
    rows = mesh_sideband_table(
        spectrum, mesh_frequency_Hz, shaft_frequency_Hz, harmonics=k, orders=orders, tol_Hz=tol_Hz
    )
    rows = [r for r in rows if r.harmonic == k]
    if not rows:
        raise InputError(
            f"harmonic = {harmonic}: mesh harmonic at {k * float(mesh_frequency_Hz):g} Hz "
            f"is above the spectrum's highest frequency"
        )
    carrier = next(r.amplitude for r in rows if r.order == 0)
    if carrier == 0.0:
        return math.nan
    return float(sum(r.amplitude for r in rows if r.order != 0) / carrier)


@dataclass(frozen=True)
class ConditionIndicators:
    """The standard gear condition indicators of one record.

    Attributes
    ----------
    rms, crest_factor, kurtosis : float
        Of the TSA.
    fm0 : float
        :func:`fm0` of the TSA.
    fm4, m6a, m8a : float
        Of the difference signal.
    na4 : float
        Of the residual signal (over the supplied ensemble).
    er : float
        :func:`energy_ratio` of difference and regular signals.
    slf : float
        :func:`sideband_level_factor` of the TSA.
    ser : float
        :func:`sideband_energy_ratio` about the fundamental mesh order.
    """

    rms: float
    crest_factor: float
    kurtosis: float
    fm0: float
    fm4: float
    m6a: float
    m8a: float
    na4: float
    er: float
    slf: float
    ser: float

    def as_dict(self) -> dict[str, float]:
        """Indicators keyed by their short names."""
        return asdict(self)


def condition_indicators_from_tsa(
    tsa, n_teeth, *, sidebands=1, shaft_orders=0, ser_orders=6, residual_history=None
) -> ConditionIndicators:
    """All condition indicators of an already-computed TSA.

    Parameters
    ----------
    tsa : SynchronousAverage or array_like
        One averaged revolution.
    n_teeth : int
        Number of teeth of the gear on the averaged shaft.
    sidebands : int, optional
        Sideband order of the regular signal (1 = first-order sidebands, the
        standard FM4/M6A/M8A/ER definition).
    shaft_orders : int, optional
        Low shaft orders also removed from the difference and residual
        signals; default 0.
    ser_orders : int, optional
        Sideband orders per side in SER.
    residual_history : sequence of array_like, optional
        Residual signals of earlier records of the same run, oldest first,
        forming the NA4 ensemble together with this record's residual.

    Returns
    -------
    ConditionIndicators
        The eleven indicators.
    """
    y = _revolution(tsa)
    d = difference_signal(y, n_teeth, sidebands=sidebands, shaft_orders=shaft_orders)
    g = regular_signal(y, n_teeth, sidebands=sidebands)
    r = residual_signal(y, n_teeth, shaft_orders=shaft_orders)
    ensemble = [] if residual_history is None else list(residual_history)
    ensemble.append(r)
    return ConditionIndicators(
        rms=rms(y),
        crest_factor=crest_factor(y),
        kurtosis=kurtosis(y),
        fm0=fm0(y, n_teeth),
        fm4=fm4(d),
        m6a=m6a(d),
        m8a=m8a(d),
        na4=na4(ensemble),
        er=energy_ratio(d, g),
        slf=sideband_level_factor(y, n_teeth),
        ser=sideband_energy_ratio(y, n_teeth, orders=ser_orders),
    )


def condition_indicators(
    x,
    fs,
    shaft_frequency_Hz,
    n_teeth,
    *,
    n_revs=None,
    samples_per_rev=None,
    rev_times_s=None,
    sidebands=1,
    shaft_orders=0,
    ser_orders=6,
    residual_history=None,
) -> ConditionIndicators:
    """Condition indicators of a raw vibration record via its TSA.

    Computes :func:`~gearcore.signals.tsa.time_synchronous_average` on the
    shaft carrying the gear, then :func:`condition_indicators_from_tsa`.
    RMS, crest factor and kurtosis are those of the TSA, as in Zakrajsek et
    al. (1993) and Lebold et al. (2000), not of the raw record.

    Parameters
    ----------
    x : array_like
        Vibration record, 1-D.
    fs : float
        Sample rate, Hz.
    shaft_frequency_Hz : float or None
        Rotation frequency of the gear's shaft, Hz; ``None`` when
        ``rev_times_s`` is given.
    n_teeth : int
        Number of teeth of that gear.
    n_revs, samples_per_rev, rev_times_s
        Passed to :func:`~gearcore.signals.tsa.time_synchronous_average`.
    sidebands, shaft_orders, ser_orders, residual_history
        Passed to :func:`condition_indicators_from_tsa`.

    Returns
    -------
    ConditionIndicators
        The eleven indicators.

    Raises
    ------
    ValueError
        For any invalid input (see the functions called).
    """
    tsa: SynchronousAverage = time_synchronous_average(
        x,
        fs,
        shaft_frequency_Hz,
        n_revs=n_revs,
        samples_per_rev=samples_per_rev,
        rev_times_s=rev_times_s,
    )
    return condition_indicators_from_tsa(
        tsa,
        n_teeth,
        sidebands=sidebands,
        shaft_orders=shaft_orders,
        ser_orders=ser_orders,
        residual_history=residual_history,
    )
