"""Bearing FMU: linear spring-damper supports of a gear centre in x, y, z (a compliance)."""

from gearcore.fmi.framework.slave import GearcoreSlave, require_packages
from gearcore.fmi.framework.variables import INPUT, OUTPUT, Var, field_kwargs, field_var, fmi_names, shared

from gearcore.dynamics.components import Bearing  # pure declarations

try:  # a package missing from the host's Python is reported at initialisation, by name
    from gearcore.dynamics.laws import spring_damper
    _MISSING = None
except ImportError as _exc:
    _MISSING = _exc

_AXES = ("x", "y", "z")


class GearcoreBearing(GearcoreSlave):
    """Support force f = -(k x + c v) on the gear centre, per direction (seed 000, 004 k_b, c_b)."""

    description = "Linear bearing support of a gear centre in x, y, z (gearcore Bearing); takes motion, gives force and its partials"
    VARIABLES = shared("Bearing", (
        # start values: seed 004 Table 3 (6.56e8 N/m, 1.8e3 N.s/m)
        *[field_var(f, {"stiffness": 6.56e8, "damping": 1.8e3}.get(f.name)) for f in Bearing.FIELDS],
        *[Var(f"body.{a}", INPUT, "Real", 1.0e-6 * (i + 1), "m", f"displacement of the gear centre along {a}")
          for i, a in enumerate(_AXES)],
        *[Var(f"body.v{a}", INPUT, "Real", 0.0, "m/s", f"velocity of the gear centre along {a}") for a in _AXES],
        *[Var(f"body.f_{a}", OUTPUT, "Real", 0.0, "N", f"support force on the gear centre along {a}: -(k {a} + c v{a})") for a in _AXES],
        Var("body.c", OUTPUT, "Real", 0.0, "N/m", "-d(f)/d(x) = k, for linear-implicit coupling"),
        Var("body.d", OUTPUT, "Real", 0.0, "N.s/m", "-d(f)/d(v) = c, for linear-implicit coupling"),
    ))
    FEEDTHROUGH = True
    PARAMETER_OUTPUTS = ("body.c", "body.d")

    def build(self):
        require_packages(_MISSING)
        try:
            self.bearing = Bearing(**field_kwargs(self.values, Bearing.FIELDS))
        except ValueError as exc:
            raise ValueError(fmi_names(str(exc), Bearing.FIELDS)) from None

    def update_outputs(self):
        v = self.values
        k, c = self.bearing.stiffness, self.bearing.damping
        for a in _AXES:
            v[f"body.f_{a}"] = -spring_damper.py_func(k, c, v[f"body.{a}"], v[f"body.v{a}"])
        v["body.c"], v["body.d"] = k, c
