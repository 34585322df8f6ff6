"""The operating point every engine starts from (docs/architecture.md, "Data flow").

Solved once by :class:`gearcore.dynamics.reference.ReferenceModel` (speeds along the drive
train, static deflection under the operating load with mean mesh stiffness, the torque laws at
the operating speeds, the speed controller's feed-forward torque); the FMU master, the SSP and
OSP exports and the plausibility checks read it here by name, not from the kernel's slots.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class OperatingPoint:
    """Steady operating point of a system.

    Attributes
    ----------
    dof_names : tuple of str
        Degrees of freedom (``motor.phi``, ``stage1.pinion.phi``, ``stage1.pinion.y`` ...).
    speed : ndarray
        Speed of each DOF, rad/s or m/s (translations: 0).
    deflection : ndarray
        Static displacement of each DOF, rad or m (the motor's rotation held at 0).
    source_names : tuple of str
        Torque sources (motors and loads).
    source_torque : ndarray
        Each source's torque at the operating speeds, N.m (a speed-controlled motor: the
        reaction it supplies).
    feed_forward : dict
        Speed-controlled source -> its feed-forward torque, N.m (the PI starts at zero error).
    mesh_names : tuple of str
    mesh_force : ndarray
        Static mesh force of each mesh, N.

    Examples
    --------
    >>> from gearcore.dynamics.description import load_description
    >>> from gearcore.dynamics.reference import ReferenceModel
    >>> op = ReferenceModel(load_description("system_models/two_stage_spur").build()).operating_point
    >>> round(op.speed_of("stage2.pinion.phi"), 3), round(op.mesh_force_of("stage2"))
    (87.948, 448)
    """

    dof_names: tuple
    speed: np.ndarray
    deflection: np.ndarray
    source_names: tuple
    source_torque: np.ndarray
    feed_forward: dict
    mesh_names: tuple
    mesh_force: np.ndarray

    def _dof(self, name: str) -> int:
        return self.dof_names.index(name)

    def speed_of(self, dof: str) -> float:
        """Speed of a DOF by name, rad/s or m/s."""
        return float(self.speed[self._dof(dof)])

    def deflection_of(self, dof: str) -> float:
        """Static displacement of a DOF by name, rad or m."""
        return float(self.deflection[self._dof(dof)])

    def source_torque_of(self, source: str) -> float:
        """Torque of a motor or load at the operating point, N.m."""
        return float(self.source_torque[self.source_names.index(source)])

    def mesh_force_of(self, mesh: str) -> float:
        """Static force of a mesh, N."""
        return float(self.mesh_force[self.mesh_names.index(mesh)])
