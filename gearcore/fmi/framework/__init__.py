"""The framework every gearcore FMU slave is built on (bundled into the FMUs).

variables.py (one :class:`~gearcore.fmi.framework.variables.Var` per FMU variable, from the
``Field`` declarations), description.py (what pythonfmu leaves out of modelDescription.xml),
slave.py (:class:`~gearcore.fmi.framework.slave.GearcoreSlave`: checks, shared values, fast
step, FMU states), ports.py (the bodies' coupling ports), rotor.py (the Motor and Load
slaves' base).  The slave scripts themselves are package data in ``gearcore/fmi/slaves/``;
``slaves/bootstrap.py`` runs before any of this inside an FMU.
"""
