"""The FMUs in the textbook master that users copy, ``system_models/cosim_fmpy.py``, imported
from there (written from FMPy's documented low-level API only, no gearcore master).

Each FMU is an ``fmpy.fmi2.FMU2Slave``, set up with ``instantiate``, ``setupExperiment``,
``enterInitializationMode``, ``setReal``/``setInteger``/``setString``,
``exitInitializationMode``, then driven with the FMU's own ``fmi2GetReal``, ``fmi2SetReal``
and ``fmi2DoStep`` (as FMPy binds them, each status checked) at the seed 004 sampling step,
1/25600 s.  The wiring is the list of connections a user would draw
(gearcore.fmi.interface.fmu_connections, the same list the SSP export writes) and the start
values are the FMUs' parameters at the operating point (as the SSP parameter sets).

* Jacobi: every input is set from the outputs at the start of the step, then every FMU
  steps: libcosim's and ecos' fixed-step algorithm.
* Gauss-Seidel: the FMUs step one after the other, each taking the newest outputs of the
  ones before it (values at the end of the step for those, at its start for the others); the
  bodies read the far end's time stamp (``t``) and extrapolate from it either way.

Both must stay within the 2 % of the dynamic part (standard deviation) of the
reference engine's DTE after the start-up, and 0.5 dB on the mesh lines and the chipped
stage-2 pinion's first sidebands (GMF2 -/+ 14.0 Hz: 0.4 s after the start-up resolve them).
"""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
import pytest
from cosim_fmpy import cosimulate   # system_models/ is on pytest's pythonpath (pyproject)
from gearcore.dynamics.description import load_description
from lines import assert_lines_agree

SYSTEMS = Path(__file__).resolve().parents[2] / "system_models"
FS = 25600.0
DURATION = 0.5


@pytest.mark.parametrize("order", ["jacobi", "gauss-seidel"])
def test_plain_loop_agrees_with_the_reference_engine(fmu_dir, order):   # conftest: built once
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        system = load_description(SYSTEMS / "two_stage_spur").build("chipped")
    reference, dte = cosimulate(system, FS, DURATION, fmu_dir, gauss_seidel=order == "gauss-seidel")
    ref = reference.simulate(DURATION, FS)
    k0 = int(0.1 * FS)
    for m, x in dte.items():
        a, b = ref[f"{m}.dte_m"][k0:], x[k0:]
        err = np.sqrt(np.mean((a - b) ** 2)) / np.std(a)
        assert err < 0.02, (order, m, err)
        assert_lines_agree(system, m, a, b, FS)


def test_a_refused_step_stops_the_loop_naming_the_fmu(fmu_dir):
    # 10 Hz: a 0.1 s step, past the 1 ms a gear stage takes; the first body in the list
    # that refuses it (fmi2Discard, 2) stops the loop with its name, the call and the status
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        system = load_description(SYSTEMS / "two_stage_spur").build("healthy")
    with pytest.raises(RuntimeError, match=r"^motor: fmi2DoStep at t = 0 s returned status 2 "):
        cosimulate(system, 10.0, 0.2, fmu_dir)
