"""The rotor bodies (Motor and Load FMUs): one base for both slaves."""

from __future__ import annotations

from ...dynamics.components import ROTOR_INERTIA, TorqueLaw  # pure declarations
from ..interface import rotation_start
from .ports import coupling_warnings, measured_port_vars, read_ports, rotational_port_vars, sensor_variable
from .slave import GearcoreSlave, require_packages
from .variables import OUTPUT, PARAMETER, Var, field_kwargs, field_var, fmi_names

#: The FMU offers no "curve" law: a torque-speed table has no place among scalar parameters.
LAWS = "constant_torque | speed_control | induction | polynomial"
_LAW = next(f for f in TorqueLaw.FIELDS if f.fmu == "law")
_START = rotation_start("flange")
_ROTOR_PORT = ("flange.tau", "flange.c", "flange.d", "flange.phi_far", "flange.w_far", "flange.a_far",
               "flange.t_far")


def rotor_variables(inertia, law, torque, speed, role):
    """Variables of a rotor FMU (role: 'driving' for the Motor, 'resisting' for the Load);
    the parameters from the Motor / Load and TorqueLaw declarations, with these start values."""
    starts = {"law": law, "torque": torque, "speed": speed, "kp": 1.0, "ki": 10.0, "torque_limit": 1.0e6}
    return (
        field_var(ROTOR_INERTIA, inertia),
        *[field_var(f, starts.get(f.fmu), description=f"{role} {f.description}, one of {LAWS}" if f.fmu == "law" else None)
          for f in TorqueLaw.FIELDS if f.fmu],
        Var(_START[0], PARAMETER, "Real", 0.0, "rad", "initial rotation"),
        Var(_START[1], PARAMETER, "Real", speed, "rad/s", "initial speed"),
        sensor_variable(),
        *rotational_port_vars("flange", "rotor"),
        *measured_port_vars("flange", "rotor"),
        Var("law_torque", OUTPUT, "Real", 0.0, "N.m", f"{role} torque of the law (through the sensor filter)"),
    )


class RotorSlave(GearcoreSlave):
    """A rotor body FMU (Motor, Load): J w' = SIGN T_law(w) + tau_shaft (gearcore RotorModel);
    a subclass gives its VARIABLES (:func:`rotor_variables`) and SIGN."""

    SIGN = 1.0

    def build(self):
        try:
            from ...dynamics.coupled import RotorModel
        except ImportError as exc:
            require_packages(exc)

        v = self.values
        self.require(_LAW.from_fmu(v["law"]) != "curve", "law", v["law"],
                     f"the FMU offers {LAWS} (a torque-speed curve has no table input here)")
        try:
            law = TorqueLaw(**field_kwargs(v, TorqueLaw.FIELDS))
            ROTOR_INERTIA.check(v["inertia"])
        except ValueError as exc:
            raise ValueError(fmi_names(str(exc), TorqueLaw.FIELDS)) from None
        self.body = RotorModel(v["inertia"], law, self.SIGN)
        self.body.set_state([v[_START[0]]], [v[_START[1]]])
        self._warned = False
        read_ports(v, (_ROTOR_PORT,), *self.body.ports)
        self.body.couple_ports()
        self.body.set_sensor(v["sensor_cutoff"])

    def step(self, t, h):
        if not self._warned:
            self._warned = True
            coupling_warnings(self, [_ROTOR_PORT], ["flange phi, w, a, t"])
        read_ports(self.values, (_ROTOR_PORT,), *self.body.ports)
        self.body.advance_ports(h)

    def update_outputs(self):
        v = self.values
        b = self.body
        v["flange.phi"], v["flange.w"] = float(b.q[0]), float(b.v[0])
        v["flange.a"] = float(b.acceleration[0])
        v["flange.t"] = b.time
        v["flange.tau_coupling"] = b.coupling_force(0)
        sens = b.sensor
        v["flange.w_measured"] = float(sens.y[0, 1])
        v["flange.a_measured"] = float(sens.acc[0, 0])
        v["law_torque"] = float(sens.src[0, 0])

    # the fast step (GearcoreSlave._arm_fast): update_outputs, declared
    def fast_model(self):
        return self.body

    def fast_ports(self):
        return [_ROTOR_PORT]

    def fast_outputs(self):
        from ...dynamics import kernel as K

        return [("flange.phi", K.OUT_Q, 0), ("flange.w", K.OUT_V, 0), ("flange.a", K.OUT_ACC, 0),
                ("flange.t", K.OUT_TIME, 0), ("flange.tau_coupling", K.OUT_COUPLING, 0),
                ("flange.w_measured", K.OUT_SENSOR_Y, 1), ("flange.a_measured", K.OUT_SENSOR_ACC, 0),
                ("law_torque", K.OUT_SENSOR_SRC, 0)]

    def internal_state(self):
        return {"model": self.body.snapshot()}

    def restore_internal_state(self, s):
        self.body.restore(s["model"])
