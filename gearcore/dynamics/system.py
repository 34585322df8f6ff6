"""A gearbox as components connected port to port.

The same :class:`System` feeds the monolithic reference engine
(:mod:`gearcore.dynamics.reference`), the FMU co-simulation master and the SSP export,
so the connections are stated once.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ..base.errors import ParameterError, require
from .components import Bearing, GearStage, Load, Motor, Shaft

BODY_TYPES = (Motor, Load, GearStage)


@dataclass(frozen=True)
class Connection:
    """A connection between two ports, each written ``component.port``."""

    a: str
    b: str

    def ends(self):
        out = []
        for end in (self.a, self.b):
            comp, sep, port = end.partition(".")
            if not sep or not comp or not port:
                raise ParameterError("connection", end, "must be written 'component.port'")
            out.append((comp, port))
        return out


@dataclass(frozen=True)
class System:
    """Components and the connections between their ports.

    Parameters
    ----------
    name : str
    components : dict
        Component name -> Motor, Shaft, GearStage, Bearing or Load.
    connections : tuple of Connection
    input_speed : float
        Operating speed of the driving motor, rad/s (initial condition; for a
        speed-controlled motor its reference).
    description : str
    """

    name: str
    components: dict
    connections: tuple
    input_speed: float
    description: str = ""

    def __post_init__(self):
        require(isinstance(self.input_speed, (int, float)) and math.isfinite(self.input_speed)
                and self.input_speed > 0, "input_speed", self.input_speed, "must be > 0 rad/s")
        motors = [n for n, c in self.components.items() if isinstance(c, Motor)]
        require(len(motors) >= 1, "components", sorted(self.components), "need at least one Motor")
        self.port_links()  # validates

    @property
    def motor_name(self) -> str:
        return next(n for n, c in self.components.items() if isinstance(c, Motor))

    @property
    def stages(self) -> dict:
        return {n: c for n, c in self.components.items() if isinstance(c, GearStage)}

    def port_links(self) -> dict:
        """Map every connected port ``(component, port)`` to the port it is connected to.

        Checks that every port exists, that each is connected at most once, that a shaft
        joins two body flanges, a bearing a gear centre, and that every gear centre has
        a bearing.
        """
        links = {}
        for k, con in enumerate(self.connections):
            ends = con.ends()
            for comp, port in ends:
                if comp not in self.components:
                    raise ParameterError(f"connections[{k}]", f"{comp}.{port}",
                                         f"unknown component; have {', '.join(sorted(self.components))}")
                ports = self.components[comp].ports
                if port not in ports:
                    raise ParameterError(f"connections[{k}]", f"{comp}.{port}",
                                         f"unknown port; {comp} has {', '.join(ports)}")
                if (comp, port) in links:
                    raise ParameterError(f"connections[{k}]", f"{comp}.{port}", "is connected twice")
            (ca, pa), (cb, pb) = ends
            ta = self.components[ca].ports[pa]
            tb = self.components[cb].ports[pb]
            if ta != tb:
                raise ParameterError(f"connections[{k}]", f"{ca}.{pa} -> {cb}.{pb}",
                                     f"joins a {ta} port to a {tb} port")
            bodies = [isinstance(self.components[c], BODY_TYPES) for c in (ca, cb)]
            if all(bodies):
                raise ParameterError(f"connections[{k}]", f"{ca}.{pa} -> {cb}.{pb}",
                                     "joins two bodies directly; put a Shaft between them")
            if not any(bodies):
                raise ParameterError(f"connections[{k}]", f"{ca}.{pa} -> {cb}.{pb}",
                                     "joins two compliances; each must end on a body")
            links[(ca, pa)] = (cb, pb)
            links[(cb, pb)] = (ca, pa)
        for name, comp in self.components.items():
            if isinstance(comp, (Shaft, Bearing)):
                for port in comp.ports:
                    if (name, port) not in links:
                        raise ParameterError(f"{name}.{port}", "unconnected",
                                             "every port of a compliance must be connected")
            if isinstance(comp, GearStage):
                for port in ("pinion_center", "gear_center"):
                    if port in comp.ports and (name, port) not in links:
                        raise ParameterError(f"{name}.{port}", "unconnected",
                                             f"dof = '{comp.dof}' moves the gear centre: connect a Bearing")
        return links
