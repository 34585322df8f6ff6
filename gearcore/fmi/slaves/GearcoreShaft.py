"""Shaft FMU: torsional spring-damper between two flanges (a compliance)."""

from gearcore.fmi.framework.slave import GearcoreSlave, require_packages
from gearcore.fmi.framework.variables import INPUT, OUTPUT, Var, field_kwargs, field_var, fmi_names, shared

from gearcore.dynamics.components import Shaft  # pure declarations

try:  # a package missing from the host's Python is reported at initialisation, by name
    from gearcore.dynamics.laws import spring_damper
    _MISSING = None
except ImportError as _exc:
    _MISSING = _exc


class GearcoreShaft(GearcoreSlave):
    """Torsional spring-damper: tau = k (phi_a - phi_b) + c (w_a - w_b) (seed 004 eq. 1)."""

    description = "Torsional spring-damper between two flanges (gearcore Shaft); gives its stiffness and damping to the bodies it joins (which compute its torque), and its torque from the flange motion"
    VARIABLES = shared("Shaft", (
        *[field_var(f, {"stiffness": 1.0e4, "damping": 0.0}.get(f.name)) for f in Shaft.FIELDS],
        Var("flange_a.phi", INPUT, "Real", 1.0e-3, "rad", "rotation of the body at flange a"),
        Var("flange_a.w", INPUT, "Real", 0.0, "rad/s", "speed of the body at flange a"),
        Var("flange_b.phi", INPUT, "Real", 0.0, "rad", "rotation of the body at flange b"),
        Var("flange_b.w", INPUT, "Real", 0.0, "rad/s", "speed of the body at flange b"),
        Var("tau", OUTPUT, "Real", 0.0, "N.m", "shaft torque k (phi_a - phi_b) + c (w_a - w_b), positive in twist a -> b"),
        Var("flange_a.tau", OUTPUT, "Real", 0.0, "N.m", "torque the shaft puts on the body at flange a (-tau)"),
        Var("flange_b.tau", OUTPUT, "Real", 0.0, "N.m", "torque the shaft puts on the body at flange b (+tau)"),
        Var("flange_a.c", OUTPUT, "Real", 0.0, "N.m/rad", "-d(flange_a.tau)/d(flange_a.phi) = k: connect to the body's c input, which then computes the shaft torque itself"),
        Var("flange_a.d", OUTPUT, "Real", 0.0, "N.m.s/rad", "-d(flange_a.tau)/d(flange_a.w) = c: connect to the body's d input"),
        Var("flange_b.c", OUTPUT, "Real", 0.0, "N.m/rad", "-d(flange_b.tau)/d(flange_b.phi) = k"),
        Var("flange_b.d", OUTPUT, "Real", 0.0, "N.m.s/rad", "-d(flange_b.tau)/d(flange_b.w) = c"),
    ))
    FEEDTHROUGH = True
    PARAMETER_OUTPUTS = ("flange_a.c", "flange_a.d", "flange_b.c", "flange_b.d")

    def build(self):
        require_packages(_MISSING)
        try:
            self.shaft = Shaft(**field_kwargs(self.values, Shaft.FIELDS))
        except ValueError as exc:
            raise ValueError(fmi_names(str(exc), Shaft.FIELDS)) from None

    def update_outputs(self):
        v = self.values
        k, c = self.shaft.stiffness, self.shaft.damping
        tau = spring_damper.py_func(k, c, v["flange_a.phi"] - v["flange_b.phi"], v["flange_a.w"] - v["flange_b.w"])
        v.update({"tau": tau, "flange_a.tau": -tau, "flange_b.tau": tau, "flange_a.c": k,
                  "flange_a.d": c, "flange_b.c": k, "flange_b.d": c})
