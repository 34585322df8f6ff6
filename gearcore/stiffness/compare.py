"""Mesh stiffness curves of several methods side by side: table, CSV.

The curves share their sampling (the same pinion angles), so they compare point by point.
"""

from __future__ import annotations

import numpy as np

from ..base.errors import require


def _features(res) -> dict:
    """Mean, minimum and maximum of a curve, and of its healthy reference."""
    k, h = res.stiffness, res.healthy_stiffness
    return {"mean": float(np.mean(k)), "min": float(np.min(k)), "max": float(np.max(k)),
            "healthy mean": float(np.mean(h)), "healthy min": float(np.min(h)),
            "healthy max": float(np.max(h))}


def comparison_table(results: dict) -> str:
    """A text table of each method's mean/min/max (N/m) and its difference from the first.

    Examples
    --------
    >>> from types import SimpleNamespace
    >>> import numpy as np
    >>> a = SimpleNamespace(stiffness=np.array([1e8, 2e8]), healthy_stiffness=np.array([1e8, 2e8]))
    >>> b = SimpleNamespace(stiffness=np.array([1.1e8, 2e8]), healthy_stiffness=np.array([1.1e8, 2e8]))
    >>> print(comparison_table({"pe": a, "fem": b}).splitlines()[3])
    fem      1.5500e+08  1.1000e+08  2.0000e+08  +3.33 %  +10.00 %  +0.00 %
    """
    names = list(results)
    feats = {n: _features(results[n]) for n in names}
    ref = feats[names[0]]
    lines = [f"{'method':<7} {'mean N/m':>11} {'min N/m':>11} {'max N/m':>11}  "
             f"difference from {names[0]} (mean, min, max)",
             "-" * 78]
    for n in names:
        f = feats[n]
        row = f"{n:<7} {f['mean']:11.4e} {f['min']:11.4e} {f['max']:11.4e}"
        if n != names[0]:
            row += "  " + "  ".join(f"{100 * (f[q] / ref[q] - 1):+.2f} %" for q in ("mean", "min", "max"))
        lines.append(row)
    return "\n".join(lines)


def write_methods_csv(results: dict, path) -> None:
    """One CSV with the pinion angle and each method's curve (and healthy curve)."""
    from ..base.outputs import atomic_path

    names = list(results)
    first = results[names[0]]
    for n in names[1:]:
        require(np.array_equal(results[n].pinion_angle, first.pinion_angle), "method", n,
                "curves to compare must share their sampling")
    cols = [first.pinion_angle, first.gear_angle]
    head = ["pinion_angle_rad", "gear_angle_rad"]
    for n in names:
        r = results[n]
        cols.append(r.stiffness)
        head.append(f"{n}_mesh_stiffness_N_per_m")
        if r.faults:
            cols.append(r.healthy_stiffness)
            head.append(f"{n}_healthy_mesh_stiffness_N_per_m")
    with atomic_path(path) as tmp:
        np.savetxt(tmp, np.column_stack(cols), delimiter=",", header=",".join(head), comments="",
                   fmt="%.10e")
