"""The enumerations the library and the command line share (a light module: no engine).

Every list here is the one the library validates against; the CLI takes its choices from it.
"""

#: Simulation engines of :func:`gearcore.scenario.run_scenario`.
ENGINES = ("reference", "fmi")
#: FMU kinds built by :mod:`gearcore.fmi.build` (one slave script each).
KINDS = ("Motor", "Shaft", "GearMesh", "Bearing", "Load")
#: Wirings of :func:`gearcore.fmi.interface.fmu_connections` and the SSP/OSP exports.
COUPLINGS = ("compliance", "explicit")
