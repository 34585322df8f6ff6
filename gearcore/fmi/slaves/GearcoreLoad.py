"""Load FMU: inertia with a resisting torque law (a body)."""

from gearcore.fmi.framework.rotor import RotorSlave, rotor_variables
from gearcore.fmi.framework.variables import shared


class GearcoreLoad(RotorSlave):
    """Driven machine: J w' = -T_law(w) + tau_shaft (gearcore Load, TorqueLaw, RotorBody)."""

    description = ("Load: inertia with a resisting torque law (constant, polynomial brake and fan, curve); "
                   "takes the shaft torque, gives motion")
    VARIABLES = shared("Load", rotor_variables(0.05, "constant_torque", 28.448, 35.19, "resisting"))
    SIGN = -1.0
