"""The coupling ports of the body FMUs (Motor, Load, GearMesh) and their sensor outputs.

docs/architecture.md, "Coupling": a body computes the force of the compliance at a port
from its own state, the compliance's stiffness and damping (inputs c, d) and the far end's
communicated motion (phi_far, w_far, a_far at time t_far), so no stale force enters.  An
explicit torque or force input is used only where c = d = 0.
"""

from __future__ import annotations

from pythonfmu.enums import Fmi2Status

from .variables import INPUT, OUTPUT, PARAMETER, Var

COUPLING_HINT = ("connect the compliance's stiffness and damping outputs to {p}.c and {p}.d and the "
                 "far body's {far} to {p}.phi_far, {p}.w_far, {p}.a_far, {p}.t_far")


def rotational_port_vars(p, what, tau_start=0.0):
    """Input and output variables of a rotational coupling port ``p`` (a flange of ``what``)."""
    return (
        Var(f"{p}.tau", INPUT, "Real", tau_start, "N.m", f"explicit torque on the {what}, held over the step; used only when {p}.c = {p}.d = 0"),
        Var(f"{p}.c", INPUT, "Real", 0.0, "N.m/rad", f"stiffness of the shaft at this flange (> 0: the {what} computes the shaft torque itself from the far end's motion)", 0.0),
        Var(f"{p}.d", INPUT, "Real", 0.0, "N.m.s/rad", "damping of the shaft at this flange", 0.0),
        Var(f"{p}.phi_far", INPUT, "Real", 0.0, "rad", "rotation of the shaft's far end (the other body's flange phi)"),
        Var(f"{p}.w_far", INPUT, "Real", 0.0, "rad/s", "speed of the shaft's far end"),
        Var(f"{p}.a_far", INPUT, "Real", 0.0, "rad/s2", "angular acceleration of the shaft's far end"),
        Var(f"{p}.t_far", INPUT, "Real", 0.0, "s", "time at which phi_far, w_far, a_far hold (the other body's flange t)"),
        Var(f"{p}.phi", OUTPUT, "Real", 0.0, "rad", f"rotation of the {what} (positive when driven)"),
        Var(f"{p}.w", OUTPUT, "Real", 0.0, "rad/s", f"speed of the {what}"),
        Var(f"{p}.a", OUTPUT, "Real", 0.0, "rad/s2", f"angular acceleration of the {what}"),
        Var(f"{p}.t", OUTPUT, "Real", 0.0, "s", "time at which phi, w, a hold (connect to the far body's t_far)"),
        Var(f"{p}.tau_coupling", OUTPUT, "Real", 0.0, "N.m", f"torque of the connected shaft (or the explicit torque) on the {what} now"),
    )


def sensor_variable(cutoff=7680.0):
    """The sensor-filter parameter of a body FMU (the reference engine's sensor model)."""
    return Var("sensor_cutoff", PARAMETER, "Real", cutoff, "Hz",
               "cutoff of the sensor model on the measured outputs: a causal 6th-order Butterworth "
               "run at every RK4 sub-step on each output's mean over the sub-step, so that sampling "
               "them does not alias (gearcore's reference engine applies the same); 0.3 x your "
               "sample rate, 0 for plain point values, else at least 1 Hz (a step whose RK4 "
               "sub-step h has cutoff x h < 1e-6 is refused: the filter would be singular)", 0.0)


def measured_port_vars(p, what):
    """The sensor outputs of port ``p`` (a flange of ``what``): its speed and acceleration
    through the sensor filter, for sampling."""
    return (
        Var(f"{p}.w_measured", OUTPUT, "Real", 0.0, "rad/s", f"speed of the {what} through the sensor filter (for sampling)"),
        Var(f"{p}.a_measured", OUTPUT, "Real", 0.0, "rad/s2", f"angular acceleration of the {what} through the sensor filter (for sampling)"),
    )


def read_ports(values, ports, force, stiffness, damping, anchor):
    """Fill the coupling arrays of a body's DOFs from the port inputs (in place: the body
    model's :attr:`~gearcore.dynamics.coupled.CoupledModel.ports`).

    ``ports`` holds per DOF the input names (f, c, d) of a translation or
    (tau, c, d, phi_far, w_far, a_far, t_far) of a rotation.
    """
    for i, names in enumerate(ports):
        k = values[names[1]]
        c = values[names[2]]
        stiffness[i] = k
        damping[i] = c
        if k != 0.0 or c != 0.0:
            force[i] = 0.0
            if len(names) > 3:
                anchor[i, 0] = values[names[6]]
                anchor[i, 1] = values[names[3]]
                anchor[i, 2] = values[names[4]]
                anchor[i, 3] = values[names[5]]
            else:
                anchor[i] = 0.0  # bearing: the housing is fixed
        else:
            force[i] = values[names[0]]
            anchor[i] = 0.0


def coupling_warnings(slave, ports, far_names):
    """One logged warning per port whose wiring cannot couple stably or is ambiguous."""
    v = slave.values
    for names, far in zip(ports, far_names):
        p = names[0].rsplit(".", 1)[0]
        k, c, f = v[names[1]], v[names[2]], v[names[0]]
        if k == 0.0 and c == 0.0:
            if f != 0.0:
                slave.log(f"{slave.instance_name}: {p} is coupled explicitly ({names[0]} only, {p}.c = {p}.d = 0): "
                          f"stable only for a soft element at a small step; for any step "
                          + COUPLING_HINT.format(p=p, far=far), Fmi2Status.warning)
        else:
            if f != 0.0:
                slave.log(f"{slave.instance_name}: {names[0]} = {f!r} is ignored: {p}.c or {p}.d is set, so the "
                          f"{p} computes the compliance force itself", Fmi2Status.warning)
            if len(names) > 3 and all(v[n] == 0.0 for n in names[3:]):
                slave.log(f"{slave.instance_name}: {p}.c is set but {p}.phi_far, w_far, a_far, t_far are all 0: "
                          + COUPLING_HINT.format(p=p, far=far), Fmi2Status.warning)
