"""Validation of the finite-element mesh stiffness: every figure of docs/validation.md's
finite-element sections, regenerated.

    python benchmarks/fem_validation.py            # print the tables
    python benchmarks/fem_validation.py --write    # and rewrite those sections of docs/validation.md

Sections: closed forms (annulus under torque, the half-plane law of the Hertz patch), mesh
convergence, healthy pairs by both methods (single and double contact), and faults on the
seed 004 stage-2 pinion by both methods.  Uses a fresh cache so that every table is computed.
"""

from __future__ import annotations

import argparse
import math
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests" / "fem"))

from gearcore.geometry import CylindricalPair  # noqa: E402
from gearcore.stiffness.material import Material  # noqa: E402
from gearcore.stiffness import Chipping, RootCrack, ToothBreakage, mesh_stiffness  # noqa: E402
from gearcore.stiffness.fem import FemOptions, FemStiffnessModel  # noqa: E402

MM = 1e-3
STEEL = Material(206.8e9, 0.3)
BEGIN = "<!-- fem-validation:begin (benchmarks/fem_validation.py --write) -->"
END = "<!-- fem-validation:end -->"


def stage2():
    return CylindricalPair.from_teeth((36, 90), 1.5 * MM, 15 * MM, bore_radius=(10 * MM, 15 * MM))


def stage1():
    return CylindricalPair.from_teeth((29, 100), 1.5 * MM, 15 * MM, bore_radius=(10 * MM, 15 * MM))


def helical000():
    """Seed 000's helical pair (helical_spall): 25/31, m_n 3 mm, alpha_t 20 deg, beta 22.5 deg."""
    from gearcore.stiffness.spec import parse_spec
    data = {"pair": {"kind": "helical", "teeth": [25, 31], "module_mm": 3.0,
                     "transverse_pressure_angle_deg": 20.0, "helix_angle_deg": 22.5,
                     "face_width_mm": 30.0, "bore_radius_mm": [15.0, 15.0]}}
    return parse_spec(data).pair


def bevel001():
    """Seed 001's straight bevel pair (bevel_crack): 18/36, m 4.25 mm, b 27.66 mm."""
    from gearcore.geometry import BevelPair
    return BevelPair((18, 36), 4.25 * MM, 27.66 * MM, bore_radius=(12.0 * MM, 25.0 * MM))


def table1():
    return CylindricalPair.from_teeth((19, 31), 3.2 * MM, 38.1 * MM, bore_radius=(17.5 * MM, 17.5 * MM))


def closed_forms() -> str:
    import test_fem_closed_form as cf

    from gearcore.stiffness.fem.body import PlaneBody, plane_moduli

    p, t = cf.annulus(0.5e-3)
    body = PlaneBody(p, t, cf.A_IN, cf.E, cf.NU, "stress")
    phi = cf.rim_rotation(body, cf.B_OUT)
    mu = cf.E / (2 * (1 + cf.NU))
    exact = 1 / (4 * math.pi * mu) * (1 / cf.A_IN ** 2 - 1 / cf.B_OUT ** 2)
    rows = ["| check | finite elements | closed form | difference |", "|---|---|---|---|",
            f"| annulus 10-25 mm clamped at the bore, rim turned by a torque (rad per N.m/m) | "
            f"{phi:.6e} | {exact:.6e} | {100 * (phi / exact - 1):+.3f} % |"]
    for plane in ("strain", "stress"):
        a1, a2 = 0.1e-3, 0.2e-3
        p, t = cf.annulus(0.6e-3, h_patch=a1 / 4)
        body = PlaneBody(p, t, cf.A_IN, cf.E, cf.NU, plane)

        def rimc(arc):
            ang = arc / cf.B_OUT
            pts = np.stack([cf.B_OUT * np.sin(ang), cf.B_OUT * np.cos(ang)])
            return pts, -pts / cf.B_OUT

        c1 = body.compliance(body.patch_loads(rimc, [0.0], a1, 1e-7, points=64))[0, 0]
        c2 = body.compliance(body.patch_loads(rimc, [0.0], a2, 1e-7, points=128))[0, 0]
        exact = 2.0 / (math.pi * plane_moduli(cf.E, cf.NU, plane)[2]) * math.log(a2 / a1)
        rows.append(f"| Hertz patch 0.1 -> 0.2 mm on a 25 mm rim, plane {plane}: drop of the mean "
                    f"displacement (m per N/m) | {c1 - c2:.6e} | {exact:.6e} | "
                    f"{100 * ((c1 - c2) / exact - 1):+.2f} % |")
    return "\n".join(rows)


def fem(pair, faults=(), periods=1, ppm=64, cache=None, slices=None, **opts):
    t0 = time.perf_counter()
    model = FemStiffnessModel(pair, STEEL, faults, FemOptions(**opts), slices=slices, cache_dir=cache)
    res = model.compute(ppm, periods)
    return res, time.perf_counter() - t0, model


def convergence(cache) -> str:
    rows = ["| element size at the flanks | DOFs (pinion, gear) | mean | single-contact min | "
            "double-contact max | change of mean, min from the next finer | time |",
            "|---|---|---|---|---|---|---|"]
    out = []
    for div in (15, 30, 60):
        h = 1.5 * MM / div
        res, dt, model = fem(stage2(), cache=cache, torque=11.379, element_size=h)
        dofs = [v["dofs"] for v in model.bodies_info.values()]
        out.append((div, h, dofs, res, dt))
    for k, (div, h, dofs, res, dt) in enumerate(out):
        change = ""
        if k + 1 < len(out):
            nxt = out[k + 1][3]
            change = f"{100 * (res.mean / nxt.mean - 1):+.3f} %, {100 * (res.minimum / nxt.minimum - 1):+.3f} %"
        rows.append(f"| m/{div} = {h / MM:.4f} mm{' (default)' if div == 30 else ''} | "
                    f"{', '.join(str(d) for d in dofs)} | {res.mean:.5e} | {res.minimum:.5e} | "
                    f"{res.maximum:.5e} | {change} | {dt:.1f} s |")
    return "\n".join(rows)


def healthy(cache) -> str:
    rows = ["| pair (torque on the pinion) | method | single-contact min, N/m | vs R-FEM | "
            "double-contact max, N/m | vs R-FEM | mean, N/m | vs R-FEM |",
            "|---|---|---|---|---|---|---|---|"]
    for name, pair, torque in (("seed 004 Table 1, 19/31 (100 N.m)", table1(), 100.0),
                               ("seed 004 stage 1, 29/100 (3.3 N.m)", stage1(), 3.3),
                               ("seed 004 stage 2, 36/90 (11.379 N.m)", stage2(), 11.379),
                               ("seed 000 helical, 25/31, beta 22.5 deg (50 N.m), 100 slices",
                                helical000(), 50.0),
                               ("seed 001 straight bevel, 18/36 (50 N.m), 100 slices", bevel001(), 50.0)):
        from gearcore.stiffness import MeshStiffnessModel
        slices = MeshStiffnessModel(pair, STEEL).layout.count
        r = fem(pair, cache=cache, torque=torque, slices=slices)[0]
        c = fem(pair, cache=cache, torque=torque, load="cfem", slices=slices)[0]
        pe = mesh_stiffness(pair, STEEL, points_per_mesh=64, mesh_periods=1)
        pc = mesh_stiffness(pair, STEEL, points_per_mesh=64, mesh_periods=1, foundation="coupled")
        for label, x in (("R-FEM", r), ("C-FEM", c), ("PE (independent foundations)", pe),
                         ("PE (coupled foundations)", pc)):
            d = lambda a, b: "" if x is r else f"{100 * (a / b - 1):+.1f} %"
            rows.append(f"| {name} | {label} | {x.minimum:.4e} | {d(x.minimum, r.minimum)} | "
                        f"{x.maximum:.4e} | {d(x.maximum, r.maximum)} | {x.mean:.4e} | {d(x.mean, r.mean)} |")
    return "\n".join(rows)


def faults(cache) -> str:
    pair = stage2()
    h3 = (pair.pinion.tip_radius - pair.pinion.root_radius) / 3
    cases = {"root crack 1 mm, 90 deg": [RootCrack("pinion", 0, 1 * MM)],
             "root crack 2 mm, 90 deg": [RootCrack("pinion", 0, 2 * MM)],
             "chip, a third of the tooth height, whole face": [Chipping("pinion", 0, h3)],
             "corner chip, a third of the height, half the face": [Chipping("pinion", 0, h3, face_end=7.5 * MM)],
             "broken tooth": [ToothBreakage("pinion", 0)]}
    rows = ["| fault (stage-2 pinion tooth 0) | R-FEM: drop of mean | R-FEM: drop of single-contact min | "
            "PE: mean | PE: min | PE coupled: mean | PE coupled: min |", "|---|---|---|---|---|---|---|"]
    # means over the faulty tooth's passage (4 mesh periods from its entry), where the
    # signature lies; over a revolution every mean drop is 4/36 of these
    for name, f in cases.items():
        fe = fem(pair, f, periods=4, cache=cache, torque=11.379)[0]
        pe = mesh_stiffness(pair, STEEL, f, points_per_mesh=64, mesh_periods=4)
        pc = mesh_stiffness(pair, STEEL, f, points_per_mesh=64, mesh_periods=4, foundation="coupled")

        def drop(x):
            return (100 * (1 - x.stiffness.mean() / x.healthy_stiffness.mean()),
                    100 * (1 - x.stiffness.min() / x.healthy_stiffness.min()))
        a, b, c = drop(fe), drop(pe), drop(pc)
        rows.append(f"| {name} | {a[0]:.2f} % | {a[1]:.2f} % | {b[0]:.2f} % | {b[1]:.2f} % | "
                    f"{c[0]:.2f} % | {c[1]:.2f} % |")
    return "\n".join(rows)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--write", action="store_true", help="rewrite the sections in docs/validation.md")
    args = ap.parse_args(argv)
    with tempfile.TemporaryDirectory() as cache:
        parts = []
        for title, fn in (("Closed forms", closed_forms), ("Mesh convergence (seed 004 stage 2, R-FEM, "
                                                           "11.379 N.m, one mesh period)", convergence),
                          ("Healthy pairs by both methods (one mesh period)", healthy),
                          ("Faults by both methods (seed 004 stage 2, 11.379 N.m, the 4 mesh periods "
                           "from the faulty tooth's entry)", faults)):
            t0 = time.perf_counter()
            table = fn(cache) if fn is not closed_forms else fn()
            parts.append(f"### {title}\n\n{table}\n")
            print(parts[-1], flush=True)
            print(f"({time.perf_counter() - t0:.0f} s)\n", file=sys.stderr)
    if args.write:
        doc = ROOT / "docs" / "validation.md"
        text = doc.read_text()
        i, j = text.index(BEGIN) + len(BEGIN), text.index(END)
        doc.write_text(text[:i] + "\n\n" + "\n".join(parts) + "\n" + text[j:])
        print(f"wrote {doc}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
