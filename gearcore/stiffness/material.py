"""Elastic material of the gear bodies."""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

from ..base.fields import Field, check_fields


@dataclass(frozen=True)
class Material:
    """Linear-elastic isotropic gear material.

    Parameters
    ----------
    youngs_modulus : float
        Young's modulus E in Pa.
    poisson_ratio : float
        Poisson's ratio nu, in (0, 0.5).
    """

    youngs_modulus: float = 206.8e9
    poisson_ratio: float = 0.3

    FIELDS: ClassVar[tuple] = (
        Field("youngs_modulus", "Pa", "Young's modulus E of both gears", default=206.8e9,
              file_unit="GPa", min=0.0, min_open=True),
        Field("poisson_ratio", "1", "Poisson's ratio nu of both gears", default=0.3, min=0.0,
              min_open=True, max=0.5, max_open=True),
    )

    def __post_init__(self):
        check_fields(self, self.FIELDS)

    @property
    def shear_modulus(self) -> float:
        """Shear modulus G = E / (2 (1 + nu)) in Pa."""
        return self.youngs_modulus / (2.0 * (1.0 + self.poisson_ratio))

    @classmethod
    def steel(cls) -> "Material":
        """Steel as in seed 004 Table 1 (E = 206.8 GPa, nu = 0.3)."""
        return cls(206.8e9, 0.3)
