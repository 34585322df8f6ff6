"""Load FMU: inertia with a resisting torque law (a body)."""

import fmu_base
from fmu_base import GearcoreSlave, rotor_variables, shared


class GearcoreLoad(GearcoreSlave):
    """Driven machine: J w' = -T_law(w) + tau_shaft (gearcore Load, TorqueLaw, RotorBody)."""

    description = ("Load: inertia with a resisting torque law (constant, polynomial brake and fan, curve); "
                   "takes the shaft torque, gives motion")
    VARIABLES = shared("Load", rotor_variables(0.05, "constant_torque", 28.448, 35.19, "resisting"))
    SIGN = -1.0

    # Shared rotor code (fmu_base), called from methods defined here.  (While pythonfmu 0.7
    # re-executed this script at every instantiation, these methods were what kept the
    # module's __dict__ alive against findClass's extra Py_DECREF; the FMU's entry script,
    # fmu_base.slave_entry, now makes up that reference.)
    def build(self):
        fmu_base.rotor_build(self)

    def step(self, t, h):
        fmu_base.rotor_step(self, t, h)

    def update_outputs(self):
        fmu_base.rotor_update_outputs(self)

    def internal_state(self):
        return fmu_base.rotor_internal_state(self)

    def restore_internal_state(self, state):
        fmu_base.rotor_restore_internal_state(self, state)
