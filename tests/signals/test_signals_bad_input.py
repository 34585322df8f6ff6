"""Invalid input raises a one-line ValueError naming the parameter."""

import numpy as np
import pytest

from gearcore import signals as gs

FS = 1000.0
X = np.sin(2 * np.pi * 50.0 * np.arange(2000) / FS)
SP = gs.amplitude_spectrum(X, FS)
Y = np.cos(2 * np.pi * 10 * np.arange(256) / 256)  # one revolution, 256 samples

CASES = [
    ("fs = -1.0", lambda: gs.amplitude_spectrum(X, -1.0)),
    ("fs = 0", lambda: gs.power_spectral_density(X, 0)),
    ("fs = nan", lambda: gs.envelope_spectrum(X, float("nan"))),
    ("fs = True", lambda: gs.butter_lowpass(X, True, 10.0)),
    ("x: signal has 0 samples", lambda: gs.amplitude_spectrum([], FS)),
    ("x: signal holds 1 NaN/inf", lambda: gs.amplitude_spectrum(np.r_[X[:-1], np.inf], FS)),
    ("x: signal must be 1-D", lambda: gs.amplitude_spectrum(np.ones((4, 4)), FS)),
    ("detrend = 'quadratic'", lambda: gs.amplitude_spectrum(X, FS, detrend="quadratic")),
    ("nperseg = 5000", lambda: gs.power_spectral_density(X, FS, nperseg=5000)),
    ("nperseg = 0", lambda: gs.power_spectral_density(X, FS, nperseg=0)),
    ("scaling = 'psd'", lambda: gs.power_spectral_density(X, FS, scaling="psd")),
    ("cutoff_Hz = 600.0: must be below the Nyquist", lambda: gs.butter_lowpass(X, FS, 600.0)),
    ("cutoff_Hz = -5", lambda: gs.butter_lowpass(X, FS, -5)),
    ("order = 0", lambda: gs.butter_lowpass(X, FS, 100.0, order=0)),
    ("low_Hz = 200.0: lower band edge must be below high_Hz", lambda: gs.butter_bandpass(X, FS, 200.0, 100.0)),
    ("high_Hz = 500.0", lambda: gs.butter_bandpass(X, FS, 100.0, 500.0)),
    ("band = 100.0", lambda: gs.envelope_spectrum(X, FS, band=100.0)),
    ("x: signal has 10 samples; zero-phase filtering", lambda: gs.butter_lowpass(X[:10], FS, 100.0)),
    ("tol_Hz = 0", lambda: gs.peak_near(SP, 50.0, 0)),
    ("f_Hz = -3", lambda: gs.peak_near(SP, -3, 1.0)),
    ("tol_Hz = 0.1: no spectral bin", lambda: gs.peak_near(SP, 50.25, 0.1)),
    ("mesh_frequency_Hz = 0", lambda: gs.mesh_sideband_table(SP, 0, 10.0)),
    ("harmonics = 0", lambda: gs.mesh_sideband_table(SP, 50.0, 10.0, harmonics=0)),
    ("shaft_frequency_Hz = -25.0", lambda: gs.time_synchronous_average(X, FS, -25.0)),
    ("x: signal lasts 2 s, shorter than one revolution", lambda: gs.time_synchronous_average(X, FS, 0.4)),
    ("shaft_frequency_Hz/rev_times_s", lambda: gs.time_synchronous_average(X, FS)),
    ("shaft_frequency_Hz/rev_times_s", lambda: gs.time_synchronous_average(X, FS, 10.0, rev_times_s=[0, 0.1])),
    ("rev_times_s: tacho times must be strictly increasing", lambda: gs.time_synchronous_average(X, FS, rev_times_s=[0.2, 0.1, 0.3])),
    ("n_revs = 100: only 20 complete revolutions", lambda: gs.time_synchronous_average(X, FS, 10.0, n_revs=100)),
    ("samples_per_rev = 2", lambda: gs.time_synchronous_average(X, FS, 10.0, samples_per_rev=2)),
    ("interpolation = 'nearest'", lambda: gs.time_synchronous_average(X, FS, 10.0, interpolation="nearest")),
    ("n_teeth = 0", lambda: gs.regular_signal(Y, 0)),
    ("n_teeth = 200: mesh order 200 is above the highest order 128", lambda: gs.difference_signal(Y, 200)),
    ("n_teeth = 2.5", lambda: gs.residual_signal(Y, 2.5)),
    ("sidebands = -1", lambda: gs.regular_signal(Y, 10, sidebands=-1)),
    ("harmonic = 20: mesh order 200", lambda: gs.sideband_energy_ratio(Y, 10, harmonic=20)),
    ("residuals: need at least one", lambda: gs.na4([])),
    ("residuals[1]: signal holds 1 NaN/inf", lambda: gs.na4([Y, np.r_[Y[:-1], np.nan]])),
    ("difference: signal has 0 samples", lambda: gs.fm4([])),
    ("regular: signal holds", lambda: gs.energy_ratio(Y, np.full(4, np.nan))),
    ("fs = -2", lambda: gs.condition_indicators(X, -2, 10.0, 5)),
]


@pytest.mark.parametrize("expected, call", CASES, ids=[c[0] for c in CASES])
def test_bad_input_raises_value_error_naming_parameter(expected, call):
    with pytest.raises(ValueError) as info:
        call()
    msg = str(info.value)
    assert msg.startswith(expected), msg
    assert "\n" not in msg  # one clear line


def test_fs_message_states_what_is_allowed():
    with pytest.raises(ValueError) as info:
        gs.amplitude_spectrum(X, -1.0)
    assert str(info.value) == "fs = -1.0: must be a number > 0 Hz"
