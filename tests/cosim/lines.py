"""The spectral agreement check shared by the co-simulation tests."""

import numpy as np

from gearcore.signals.analysis import faulty_shaft
from gearcore.signals import amplitude_spectrum, mesh_sideband_table


def assert_lines_agree(system, stage, ref, other, fs):
    """the mesh line and, on a faulty stage, its first sidebands (mesh line -/+ the
    faulty gear's rotation frequency) of the DTE within 0.5 dB of the reference engine,
    read with the library's sideband table within one bin."""
    from gearcore.dynamics.reference import ReferenceModel
    from gearcore.scenario import mesh_kinematics

    kin = mesh_kinematics(ReferenceModel(system))[stage]
    fr = kin["gear_shaft_Hz"] if faulty_shaft(kin) == "gear" else kin["pinion_shaft_Hz"]
    orders = 1 if kin["faults"] else 0
    sa, sb = amplitude_spectrum(ref, fs), amplitude_spectrum(other, fs)
    ra, rb = (mesh_sideband_table(sp, kin["mesh_frequency_Hz"], fr, harmonics=1, orders=orders,
                                  tol_Hz=sp.resolution_Hz) for sp in (sa, sb))
    assert len(ra) == 2 * orders + 1
    for x, y in zip(ra, rb):
        db = 20 * np.log10(y.amplitude / x.amplitude)
        assert abs(db) < 0.5, (stage, x.order, x.nominal_Hz, db)
