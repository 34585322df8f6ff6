"""The assembly both engines share: the compiled kernel's arrays of a system's components.

The monolithic reference engine (:mod:`gearcore.dynamics.reference`) and the bodies the FMUs
run (:mod:`gearcore.dynamics.coupled`) build their kernels from these, so the meshes, the
torque sources and the spring-dampers enter both in one form.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..base.errors import require
from .components import FLUCTUATION_TERMS

MAX_MESH_DOFS = 8
#: Largest RK4 step, s, of both engines: 24 sub-steps per sample at 25.6 kHz.  A fixed step
#: beats with the stiffness table's nodes (the RK4 error depends on where a node falls in the
#: step) into spurious sidebands; measured on seed 004 against 0.55 us (docs/architecture.md,
#: "RK4 step"): at 3.3 us the chipped GMF2 +/- 14 Hz sidebands read 6.1 dB high and a 2 x GMF1
#: -/+ 48 Hz line appears 49 dB below its mesh line in the healthy gearbox; at 1.65 us the
#: chipped sidebands are within 0.22 dB and the healthy spurious lines 100 dB down.  Not
#: 1.1 us (36 per sample): it beats with stage 1 (chipped 2 x GMF1 sidebands 8 dB off).
MAX_RK4_STEP = 1.65e-6
_CURVE_PAD = 64
#: Columns of a torque source's parameter row: the law's 6, then (a, 2 pi f, phi) of each
#: fluctuation term (TorqueLaw.parameters).
S_PAR_COLUMNS = 6 + 3 * FLUCTUATION_TERMS
#: Leading columns of a mesh's transmission-error row: (a, h z_1, phase) of the harmonic and
#: (z_p, z_g) of the pitch deviations that follow (laws.pitch_error; z_p = 0: none).
TE_COLUMNS = 5


def mesh_arrays(stages: dict, index: dict) -> dict:
    """Kernel arrays of the gear meshes (stage name -> GearStage; DOF name -> index)."""
    nm = len(stages)
    ntab = max([st.table.pinion_angle.size for st in stages.values()] + [2])
    pitch = [st.pitch_deviations() for st in stages.values()]
    nte = TE_COLUMNS + max([sum(st.teeth) for st, (dp, dg) in zip(stages.values(), pitch) if dp.size or dg.size]
                           + [0])
    a = {"m_idx": -np.ones((nm, MAX_MESH_DOFS), dtype=np.int64), "m_coef": np.zeros((nm, MAX_MESH_DOFS)),
         "m_ang": np.zeros(nm, dtype=np.int64), "m_n": np.zeros(nm, dtype=np.int64),
         "m_rotp": np.zeros(nm, dtype=np.int64), "m_rotg": np.zeros(nm, dtype=np.int64),
         "m_tab": np.zeros((nm, ntab)), "m_arm1": np.zeros((nm, ntab)), "m_arm2": np.zeros((nm, ntab)),
         "m_period": np.zeros(nm), "m_damp_mode": np.zeros(nm, dtype=np.int64), "m_damp": np.zeros(nm),
         "m_b": np.zeros(nm), "m_te": np.zeros((nm, nte)), "m_fric": np.zeros(nm), "m_mean_k": np.zeros(nm)}
    for m, (name, st) in enumerate(stages.items()):
        coef = st.line_of_action_coefficients()
        for k, ((gear, d), v) in enumerate(coef.items()):
            a["m_idx"][m, k] = index[f"{name}.{gear}.{d}"]
            a["m_coef"][m, k] = v
        a["m_ang"][m] = a["m_rotp"][m] = index[f"{name}.pinion.phi"]
        a["m_rotg"][m] = index[f"{name}.gear.phi"]
        tab = st.table
        n = tab.pinion_angle.size
        a["m_n"][m] = n
        a["m_tab"][m, :n] = tab.stiffness
        a["m_period"][m] = n * (tab.pinion_angle[1] - tab.pinion_angle[0])
        a["m_mean_k"][m] = float(np.mean(tab.stiffness))
        if st.friction > 0:
            a1, a2 = st.friction_arms()
            a["m_arm1"][m, :n], a["m_arm2"][m, :n] = a1, a2
            a["m_fric"][m] = st.friction
        if st.mesh_damping_factor > 0:
            a["m_damp_mode"][m] = 1
            a["m_damp"][m] = st.mesh_damping_factor
        else:
            a["m_damp"][m] = st.damping_constant()
        a["m_b"][m] = 0.5 * st.backlash
        a["m_te"][m, :3] = (st.te_amplitude, st.te_harmonic * st.teeth[0], st.te_phase)
        dp, dg = pitch[m]
        if dp.size or dg.size:  # laws.pitch_error reads this row: z_p, z_g, then both tables
            zp, zg = st.teeth
            a["m_te"][m, 3:5] = zp, zg
            a["m_te"][m, TE_COLUMNS:TE_COLUMNS + zp] = dp if dp.size else 0.0
            a["m_te"][m, TE_COLUMNS + zp:TE_COLUMNS + zp + zg] = dg if dg.size else 0.0
    return a


def source_arrays(src: list) -> dict:
    """Kernel arrays of the torque sources: (name, TorqueLaw, sign, dof index) each."""
    ns = len(src)
    a = {"s_dof": np.array([d for _, _, _, d in src], dtype=np.int64),
         "s_code": np.array([law.code for _, law, _, _ in src], dtype=np.int64),
         "s_par": np.array([law.parameters() for _, law, _, _ in src], dtype=float).reshape(ns, S_PAR_COLUMNS),
         "s_sign": np.array([sg for _, _, sg, _ in src], dtype=float),
         "s_state": -np.ones(ns, dtype=np.int64),
         "s_cw": np.zeros((ns, _CURVE_PAD)), "s_ct": np.zeros((ns, _CURVE_PAD))}
    nc = 0
    for k, (name, law, _, _) in enumerate(src):
        if law.kind == "speed_control":
            a["s_state"][k] = nc
            nc += 1
        w, tq = law.curve()
        require(w.size <= _CURVE_PAD - 1, f"{name}.curve_speed", w.size, f"at most {_CURVE_PAD - 1} points")
        pad = _CURVE_PAD - w.size
        step = max(abs(w[-1]), 1.0)
        a["s_cw"][k] = np.concatenate([w, w[-1] + step * np.arange(1, pad + 1)])
        a["s_ct"][k] = np.concatenate([tq, np.full(pad, tq[-1])])
    return a


def spring_arrays(springs: list) -> dict:
    """Kernel arrays of the spring-dampers: (i, j or -1, stiffness, damping) each; anchors at rest."""
    return {"spr_i": np.array([s[0] for s in springs], dtype=np.int64),
            "spr_j": np.array([s[1] for s in springs], dtype=np.int64),
            "spr_k": np.array([s[2] for s in springs], dtype=float),
            "spr_c": np.array([s[3] for s in springs], dtype=float),
            "spr_anchor": np.zeros((len(springs), 4))}


@dataclass(frozen=True)
class Dof:
    """One degree of freedom of the monolithic model.

    Attributes
    ----------
    name : str
        ``component.phi`` or ``component.gear.direction``.
    owner : str
        Component that owns it.
    kind : str
        "phi" (rotation) or the translation "x", "y", "z".
    inertia : float
        Mass (kg) or moment of inertia (kg.m^2).
    """

    name: str
    owner: str
    kind: str          # "phi" or a translation "x", "y", "z"
    inertia: float
