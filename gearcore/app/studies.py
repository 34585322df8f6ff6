"""Seed 004's sensitivity studies of the mesh stiffness (sec. 2.5) and its method comparison
(sec. 2.4), on the seed's Table 1 pair.

Each study varies one input over the values below, computes one mesh period of the healthy
pair (its curve is periodic) and reports the mean, the single-contact minimum and the
double-contact maximum:

- ``torque``: 6 to 100 N.m on the pinion (seed 004 Fig. 14);
- ``center``: the centre distance from the zero-backlash 80 mm up to 80.5 mm (Fig. 16; the
  seed's 79.85 and 79.95 mm make the teeth interpenetrate, which a rigid-geometry contact
  path cannot represent, and are refused by the geometry);
- ``bore``: the gear's bore radius, the pinion's held at 17.5 mm (Fig. 20);
- ``mesh``: the element size at the loaded flanks (Fig. 22);
- ``methods``: R-FEM, C-FEM and the potential-energy method with independent and coupled
  fillet foundations (Fig. 13, sec. 2.4).

Examples
--------
>>> from gearcore.app.studies import STUDIES
>>> sorted(STUDIES)
['bore', 'center', 'mesh', 'methods', 'torque']
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..stiffness.model_fields import POINTS_PER_MESH

MM = 1e-3

#: Seed 004's reference torque for its method comparison (sec. 2.4), N.m.
REFERENCE_TORQUE = 100.0


def table1_pair(gear_bore: float = 17.5 * MM, center_distance=None):
    """Seed 004 Table 1: 19/31 teeth, m 3.2 mm, 20 deg, b 38.1 mm; bores 17.5 mm (sec. 2.5.4)."""
    from ..geometry import CylindricalPair

    return CylindricalPair.from_teeth((19, 31), 3.2 * MM, 38.1 * MM,
                                      bore_radius=(17.5 * MM, gear_bore),
                                      center_distance=center_distance)


def table1_material():
    """Seed 004 Table 1's steel: E = 206.8 GPa, nu = 0.3."""
    from ..stiffness.material import Material

    return Material(206.8e9, 0.3)


@dataclass(frozen=True)
class Case:
    """One curve of a study: its label and what it changes.

    Attributes
    ----------
    label : str
    method : {"rfem", "cfem", "pe", "pe-coupled"}
        Finite elements (R-FEM, C-FEM) or the potential-energy method (independent or
        coupled fillet foundations).
    torque : float
        Pinion torque, N.m.
    gear_bore : float
        The gear's bore radius, m (the pinion's stays 17.5 mm).
    center_distance : float or None
        Operating centre distance, m (None: zero backlash, 80 mm).
    element_size : float or None
        Flank element size, m (None: the default m_n / 30).
    """

    label: str
    method: str = "rfem"          # rfem, cfem, pe, pe-coupled
    torque: float = REFERENCE_TORQUE
    gear_bore: float = 17.5 * MM
    center_distance: float | None = None
    element_size: float | None = None


STUDIES = {
    "torque": [Case(f"{t:g} N.m", torque=t) for t in (6.0, 25.0, 50.0, 100.0)],
    "center": [Case(f"{a / MM:g} mm", center_distance=a) for a in (80.0 * MM, 80.05 * MM,
                                                                     80.2 * MM, 80.5 * MM)],
    "bore": [Case(f"gear bore {r / MM:g} mm", gear_bore=r) for r in (10 * MM, 17.5 * MM,
                                                                    25 * MM, 32.5 * MM)],
    "mesh": [Case(f"element {h / MM:.3g} mm", element_size=h)
             for h in (3.2 * MM / 15, 3.2 * MM / 30, 3.2 * MM / 60)],
    "methods": [Case("R-FEM"), Case("C-FEM", method="cfem"), Case("PE", method="pe"),
                Case("PE coupled", method="pe-coupled")],
}


def run_case(case: Case, points_per_mesh: int = POINTS_PER_MESH.default, cache_dir=None):
    """The mesh stiffness over one mesh period for one case."""
    from ..stiffness.mesh import MeshStiffnessModel
    from ..stiffness.fem.model import FemOptions, FemStiffnessModel

    pair = table1_pair(case.gear_bore, case.center_distance)
    mat = table1_material()
    if case.method.startswith("pe"):
        model = MeshStiffnessModel(pair, mat, foundation="coupled" if case.method == "pe-coupled"
                                   else "independent")
        return model.compute(points_per_mesh, 1)
    opts = FemOptions(load=case.method, torque=case.torque, element_size=case.element_size)
    return FemStiffnessModel(pair, mat, options=opts, cache_dir=cache_dir).compute(points_per_mesh, 1)


def features(res) -> dict:
    """Mean, single-contact minimum and double-contact maximum, N/m."""
    k = res.stiffness
    return {"mean": float(np.mean(k)), "single": float(np.min(k)), "double": float(np.max(k)),
            "contact ratio": res.contact_ratios["transverse"]}


def run_study(name: str, points_per_mesh: int = POINTS_PER_MESH.default, cache_dir=None,
              progress=None) -> dict:
    """Label -> result of each case of study ``name``."""
    out = {}
    cases = STUDIES[name]
    for k, case in enumerate(cases):
        out[case.label] = run_case(case, points_per_mesh, cache_dir)
        if progress is not None:
            progress((k + 1) / len(cases))
    return out


def study_table(name: str, results: dict) -> str:
    """A text table of a study: mean, single-contact minimum, double-contact maximum and
    their change from the first case."""
    labels = list(results)
    feats = {n: features(results[n]) for n in labels}
    ref = feats[labels[0]]
    lines = [f"study {name}: seed 004 Table 1 pair (19/31, m 3.2 mm, b 38.1 mm), one mesh period",
             f"{'case':<22} {'mean N/m':>11} {'single N/m':>11} {'double N/m':>11} {'eps_a':>6}"
             f"  change from {labels[0]} (mean, single, double)"]
    for n in labels:
        f = feats[n]
        row = f"{n:<22} {f['mean']:11.4e} {f['single']:11.4e} {f['double']:11.4e} {f['contact ratio']:6.3f}"
        if n != labels[0]:
            row += "  " + "  ".join(f"{100 * (f[q] / ref[q] - 1):+6.2f} %" for q in ("mean", "single", "double"))
        lines.append(row)
    return "\n".join(lines)


def plot_study(name: str, results: dict, path) -> list:
    """Curves of a study over one mesh period (PNG and SVG)."""
    from .plotting import _pyplot, save_figure, signal_label

    plt = _pyplot()
    lab = signal_label("mesh_stiffness_N_per_m")
    fig, ax = plt.subplots(figsize=(9, 5), constrained_layout=True)
    for c, (label, res) in enumerate(results.items()):
        deg = np.degrees(res.pinion_angle)
        ax.plot(deg, res.stiffness * lab.scale, color=f"C{c}", lw=1.3, label=label)
    ax.set_xlabel("pinion angle θ₁ [°] over one mesh period")
    ax.set_ylabel(f"{lab.name} k [{lab.unit}]")
    ax.legend(fontsize=8)
    ax.set_title(f"seed 004 sec. 2.5 sensitivity: {name}", loc="left")
    files = save_figure(fig, path, dpi=120)
    plt.close(fig)
    return files
