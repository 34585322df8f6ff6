"""Plausibility of an operating point: warnings a run gives before it starts.

Kept apart from the system-file parser (which stays pure: no engine is built to read a file)
and run by the scenario layer (:mod:`gearcore.scenario`) on the model it builds anyway.
"""

from __future__ import annotations

import math
import warnings

import numpy as np

from ..base.errors import GeometryWarning
from ..geometry import BevelPair
from .components import GearStage


#: Nominal contact stress above which an operating point is reported as implausible
#: (beyond the strength of case-hardened steel, sigma_H,lim ~ 1.5 GPa, ISO 6336-5).
CONTACT_STRESS_LIMIT = 2.0e9


def nominal_contact_stress(stage: GearStage, pinion_torque: float) -> float:
    """ISO 6336-2 nominal contact stress sigma_H0 = Z_H Z_E Z_eps Z_beta sqrt(F_t (u+1) / (d_1 b u)), Pa.

    Z_E from the material, Z_H = sqrt(2 cos(beta_b) cos(alpha_wt) / (cos^2(alpha_t) sin(alpha_wt))),
    Z_eps = Z_beta = 1 (conservative); bevel pairs use their mean virtual spur pair.
    """
    pair = stage.pair
    mat = stage.stiffness.material
    ref = pair.mean_virtual_pair if isinstance(pair, BevelPair) else pair
    e_star = mat.youngs_modulus / (2.0 * (1.0 - mat.poisson_ratio ** 2))
    ze = math.sqrt(e_star / math.pi)
    at = ref.pinion.transverse_pressure_angle
    aw = ref.working_pressure_angle
    zh = math.sqrt(2.0 * math.cos(ref.base_helix_angle) * math.cos(aw) / (math.cos(at) ** 2 * math.sin(aw)))
    d1 = 2.0 * ref.pinion.pitch_radius
    u = ref.gear.teeth / ref.pinion.teeth
    ft = abs(pinion_torque) / ref.pinion.pitch_radius
    return zh * ze * math.sqrt(ft * (u + 1.0) / (d1 * pair.face_width * u))


def check_operating_point(model) -> None:
    """Warn when a mesh loses all contact or the operating torque makes an implausible
    contact stress (``model``: the :class:`~gearcore.dynamics.reference.ReferenceModel` of
    the run, whose static solution gives the stage torques)."""
    system = model.system
    for m, name in enumerate(model.mesh_names):
        stage = system.stages[name]
        k = stage.table.stiffness
        zero = float(np.mean(k <= 0.0))
        if zero > 0.0:
            warnings.warn(f"{name}: no tooth pair is in contact over {100 * zero:.2g} % of the "
                          f"revolution (mesh stiffness 0: a missing tooth with contact ratio "
                          f"{stage.pair.total_contact_ratio:.3f} < 2); the gears separate there and "
                          "the next pair re-engages at its nominal start of contact, an impact "
                          "that a model without premature contact overstates", GeometryWarning,
                          stacklevel=2)
        torque = model.operating_point.mesh_force_of(name) * stage.base_radii[0]
        sigma = nominal_contact_stress(stage, torque)
        if sigma > CONTACT_STRESS_LIMIT:
            warnings.warn(f"{name}: pinion torque {torque:.4g} N.m gives a nominal contact stress of "
                          f"{sigma / 1e6:.0f} MPa (ISO 6336-2), beyond what gear steel carries "
                          f"(about {CONTACT_STRESS_LIMIT / 1e6:.0f} MPa); the run goes on, the "
                          "results are those of a linear-elastic model", GeometryWarning, stacklevel=2)
