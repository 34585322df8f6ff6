"""Straight bevel gear pairs and their virtual (Tredgold) spur gears per face-width slice.

Seed 001 (sec. 2) computes the mesh stiffness of a straight bevel pair by cutting the
face width into thin slices, each treated as the spur gear of its back-cone development
(Tredgold's approximation): at cone distance R, the module is m(R) = m_e R / R_e, the
virtual tooth count z_v = z / cos(delta) and the virtual pitch radius r_v = r(R) / cos(delta).
Tooth depth is proportional to the cone distance (tapered-depth teeth), so every slice
is the same virtual tooth scaled by R / R_e.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from ..base.errors import mm, GeometryWarning, require
from .declarations import BEVEL_RANGES, check_ranges
from .cylindrical import CylindricalPair, Gear, _is_int


@dataclass(frozen=True)
class BevelPair:
    """A straight bevel gear pair.

    Parameters
    ----------
    teeth : tuple of int
        (z_1, z_2), pinion and gear.
    outer_module : float
        Outer transverse module m_e at the heel (outer cone distance R_e), m.
    face_width : float
        Face width b along the cone element, m.
    pressure_angle : float
        Pressure angle alpha, rad.
    shaft_angle : float
        Shaft angle Sigma, rad (default pi/2).
    profile_shift, addendum_coefficient, dedendum_coefficient, rack_tip_radius_coefficient,
    bore_radius : tuple
        Per gear (pinion, gear), as for :class:`~gearcore.geometry.cylindrical.Gear`,
        in units of the local module (bore radius in m).
    """

    teeth: tuple
    outer_module: float
    face_width: float
    pressure_angle: float = math.radians(20.0)
    shaft_angle: float = math.pi / 2
    profile_shift: tuple = (0.0, 0.0)
    addendum_coefficient: tuple = (1.0, 1.0)
    dedendum_coefficient: tuple = (1.25, 1.25)
    rack_tip_radius_coefficient: tuple = (0.38, 0.38)
    bore_radius: tuple = (0.0, 0.0)

    def __post_init__(self):
        for attr in ("teeth", *(a for a, f in BEVEL_RANGES.items() if f.per_gear == "either")):
            v = getattr(self, attr)
            require(isinstance(v, (tuple, list)) and len(v) == 2, attr, v,
                    "must be a pair of values (pinion, gear)")
        check_ranges(self, BEVEL_RANGES)
        re = self.outer_cone_distance
        require(self.face_width < 0.5 * re, "face_width", self.face_width,
                f"must be below half the outer cone distance ({mm(0.5 * re)})")
        for i, name in enumerate(("pinion", "gear")):
            rf_toe = self.root_radius_at(self.inner_cone_distance, i)
            require(self.bore_radius[i] < 0.95 * rf_toe, f"{name}.bore_radius",
                    self.bore_radius[i], f"must be below the root radius at the toe "
                    f"{mm(rf_toe)} (keep a rim)")
        # Building the virtual gears validates shifts, addenda and the contact ratio.
        self.virtual_pair

    def check(self) -> None:
        """Warnings: face width beyond the usual R_e / 3, undercut of the virtual gears."""
        if self.face_width > self.outer_cone_distance / 3.0 * 1.0001:
            warnings.warn(f"bevel face width {self.face_width * 1e3:.4g} mm exceeds R_e/3 = "
                          f"{self.outer_cone_distance / 3e-3:.4g} mm, the usual design limit",
                          GeometryWarning, stacklevel=3)
        self.virtual_pair.check()

    @property
    def pitch_cone_angles(self) -> tuple:
        """(delta_1, delta_2): tan(delta_1) = sin(Sigma) / (cos(Sigma) + z_2/z_1)."""
        z1, z2 = self.teeth
        d1 = math.atan2(math.sin(self.shaft_angle), math.cos(self.shaft_angle) + z2 / z1)
        return d1, self.shaft_angle - d1

    @property
    def outer_cone_distance(self) -> float:
        """R_e = m_e z_1 / (2 sin(delta_1))."""
        return self.outer_module * self.teeth[0] / (2.0 * math.sin(self.pitch_cone_angles[0]))

    @property
    def inner_cone_distance(self) -> float:
        """R_i = R_e - b (toe)."""
        return self.outer_cone_distance - self.face_width

    @property
    def mean_cone_distance(self) -> float:
        """R_m = R_e - b / 2."""
        return self.outer_cone_distance - 0.5 * self.face_width

    @property
    def mean_module(self) -> float:
        """m_m = m_e R_m / R_e."""
        return self.outer_module * self.mean_cone_distance / self.outer_cone_distance

    @property
    def virtual_teeth(self) -> tuple:
        """(z_v1, z_v2) with z_v = z / cos(delta)."""
        return tuple(z / math.cos(d) for z, d in zip(self.teeth, self.pitch_cone_angles))

    def pitch_radius_at(self, cone_distance: float, i: int) -> float:
        """Pitch radius of gear i (0 pinion, 1 gear) at cone distance R: R sin(delta_i)."""
        return cone_distance * math.sin(self.pitch_cone_angles[i])

    def root_radius_at(self, cone_distance: float, i: int) -> float:
        """Radius of the root cone at cone distance R: r(R) - (h_f* - x) m(R) cos(delta)."""
        m = self.outer_module * cone_distance / self.outer_cone_distance
        d = self.pitch_cone_angles[i]
        return cone_distance * math.sin(d) \
            - (self.dedendum_coefficient[i] - self.profile_shift[i]) * m * math.cos(d)

    def virtual_pair_at(self, cone_distance: float) -> CylindricalPair:
        """The virtual spur pair of the transverse section at cone distance R.

        Bore radii are those of the back-cone development, r_int / cos(delta), so that the
        ratio root radius / bore radius of the physical section is kept.
        """
        m = self.outer_module * cone_distance / self.outer_cone_distance
        gears = []
        for i, name in enumerate(("pinion", "gear")):
            d = self.pitch_cone_angles[i]
            gears.append(Gear(self.teeth[i] / math.cos(d), m, self.pressure_angle, 0.0,
                              self.profile_shift[i], self.addendum_coefficient[i],
                              self.dedendum_coefficient[i], self.rack_tip_radius_coefficient[i],
                              self.bore_radius[i] / math.cos(d), name=name, virtual=True))
        return CylindricalPair(gears[0], gears[1], self.face_width)

    @cached_property
    def virtual_pair(self) -> CylindricalPair:
        """Virtual spur pair at the outer cone distance (heel): the reference slice."""
        return self.virtual_pair_at(self.outer_cone_distance)

    @property
    def mean_virtual_pair(self) -> CylindricalPair:
        """Virtual spur pair at the mean cone distance."""
        return self.virtual_pair_at(self.mean_cone_distance)

    @property
    def transverse_contact_ratio(self) -> float:
        """Contact ratio of the virtual spur pair (the same at every cone distance)."""
        return self.virtual_pair.transverse_contact_ratio

    @property
    def axial_contact_ratio(self) -> float:
        return 0.0

    @property
    def total_contact_ratio(self) -> float:
        return self.transverse_contact_ratio

    @property
    def gear_ratio(self) -> float:
        return self.teeth[1] / self.teeth[0]

    def slice_cone_distances(self, n: int) -> np.ndarray:
        """Mid cone distances of n equal slices from toe to heel."""
        return self.inner_cone_distance + (np.arange(n) + 0.5) * self.face_width / n

    def summary(self) -> dict:
        d1, d2 = self.pitch_cone_angles
        return {
            "pitch_cone_angle_pinion_rad": d1,
            "pitch_cone_angle_gear_rad": d2,
            "outer_cone_distance_m": self.outer_cone_distance,
            "mean_cone_distance_m": self.mean_cone_distance,
            "mean_module_m": self.mean_module,
            "virtual_teeth_pinion": self.virtual_teeth[0],
            "virtual_teeth_gear": self.virtual_teeth[1],
            "transverse_contact_ratio": self.transverse_contact_ratio,
            "total_contact_ratio": self.total_contact_ratio,
        }
