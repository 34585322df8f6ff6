"""Motor FMU: rotor inertia with a driving torque law (a body)."""

from gearcore.fmi.framework.rotor import RotorSlave, rotor_variables
from gearcore.fmi.framework.variables import shared


class GearcoreMotor(RotorSlave):
    """Driving machine: J w' = T_law(w) + tau_shaft (gearcore Motor, TorqueLaw, RotorBody)."""

    description = ("Motor: rotor inertia with a driving torque law (constant, PI speed control, curve, "
                   "induction); takes the shaft torque, gives motion")
    VARIABLES = shared("Motor", rotor_variables(6.63e-3, "speed_control", 0.0, 303.27, "driving"))
    SIGN = 1.0
