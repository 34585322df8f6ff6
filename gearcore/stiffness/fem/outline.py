"""The transverse section of one gear as a planar straight-line graph, and its triangle mesh.

The outline is generated from the same geometry as the potential-energy model
(:meth:`gearcore.geometry.cylindrical.Gear.profile_points`: the exact trochoid fillet of the
generating rack, the involute flank, profile shift, tip and root circles), for every tooth
of the gear, with the hub bore as a hole.

Frame: the gear centre at the origin; a point at radius r and angle ``a`` (measured from
the +y axis toward +x) is ``r (sin a, cos a)``.  Tooth k's centre line is at
``a_k = 2 pi k / z``; its **active flank** (the one loaded by the mating gear) is the one on
its +a side, so the contact force on it points toward -a and into the tooth.  Pair-tooth
indices of the mesh model are mapped to FE teeth by :meth:`GearOutline.fe_tooth`.

Element sizes (boundary spacing; Triangle's quality refinement grades the interior from
them): ``h_contact`` on the active involute flank of the refined teeth (the faulty tooth and
its neighbours, which carry every load of the mesh positions computed), ``h_fillet`` on
their fillets and root arcs, ``4 h_contact`` on their passive flanks and tips, and
``h_coarse`` on every other tooth and on the bore.

Faults enter as geometry: a root crack is a cut of zero width (its nodes are doubled after
meshing, so no element bridges it), chipping truncates the tooth at a radius, breakage
removes it down to the root circle.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ...base.errors import ParameterError, mm, require

#: Growth of the element size with the distance from a refined feature (size per length).
GRADING = 0.35

#: Number of teeth on each side of the reference tooth that are refined and may be loaded.
REFINED_NEIGHBOURS = 2


def _area(h):
    """Area of an equilateral triangle of side h (Triangle's area constraint)."""
    return 0.25 * math.sqrt(3.0) * np.asarray(h) ** 2


def _resample(x, y, h, keep_first=True):
    """Points every ~h along the polyline (x, y), end points kept (first optional)."""
    seg = np.hypot(np.diff(x), np.diff(y))
    s = np.concatenate([[0.0], np.cumsum(seg)])
    n = max(1, int(math.ceil(s[-1] / h)))
    t = np.linspace(0.0, s[-1], n + 1)
    px, py = np.interp(t, s, x), np.interp(t, s, y)
    if not keep_first:
        px, py = px[1:], py[1:]
    return px, py


@dataclass(frozen=True)
class CrackCut:
    """A straight crack: start on the active-flank fillet, direction into the tooth, length."""

    start: tuple
    direction: tuple
    length: float


@dataclass
class GearOutline:
    """The PSLG of one gear section and the data needed to load and mesh it.

    Parameters
    ----------
    gear : Gear
        Transverse geometry (a spur gear, or the transverse section of a slice).
    role : {"pinion", "gear"}
        The pinion's pair teeth follow each other toward -a, the gear's toward +a.
    inner_radius : float
        Radius of the clamped inner boundary (the hub bore for R-FEM).
    h_contact, h_fillet, h_coarse : float
        Element sizes, m.
    fault_tooth : int
        Pair-tooth index of the reference tooth (the faulty one; 0 when healthy).
    chip_radius : float or None
        Tooth ``fault_tooth`` ends at this radius (chipping).
    broken : bool
        Tooth ``fault_tooth`` is removed down to the root circle.
    crack : (depth, angle) or None
        A root crack on tooth ``fault_tooth`` (RootCrack's geometry).
    """

    gear: object
    role: str
    inner_radius: float
    h_contact: float
    h_fillet: float
    h_coarse: float
    fault_tooth: int = 0
    chip_radius: float | None = None
    broken: bool = False
    crack: tuple | None = None

    def __post_init__(self):
        g = self.gear
        self.z = int(g.teeth)
        self.sign = -1 if self.role == "pinion" else 1
        px, py = g.profile_points(n_fillet=600, n_involute=1200)
        self._rp = np.hypot(px, py)
        self._ap = np.arctan2(px, py)
        self.root_radius = float(self._rp[0])
        self.form_radius = float(g.form_radius)
        self.tip_radius = float(g.tip_radius)
        require(self.inner_radius < self.root_radius - 2.0 * self.h_fillet, "bore_radius",
                self.inner_radius, f"must be below the root circle {mm(self.root_radius)} by more "
                f"than two fillet elements ({mm(2 * self.h_fillet)}) for a finite-element body")
        self.crack_cut = self._crack_cut() if self.crack is not None else None
        # inside a refined tooth: resolve bending through the thickness (about 12 elements)
        self.h_tooth = min(self.h_coarse, 0.12 * self.gear.normal_module)

    # --- teeth ------------------------------------------------------------------------
    def fe_tooth(self, pair_tooth):
        """FE tooth slot k (centre line at 2 pi k / z) of pair-tooth index ``pair_tooth``."""
        return np.mod(self.sign * (np.asarray(pair_tooth) - self.fault_tooth), self.z)

    def slot_angle(self, offset: int) -> float:
        """Centre-line angle of the tooth ``offset`` places after the reference tooth."""
        return 2.0 * math.pi * ((self.sign * offset) % self.z) / self.z

    def refined_slots(self):
        return {(self.sign * d) % self.z for d in range(-REFINED_NEIGHBOURS, REFINED_NEIGHBOURS + 1)}

    # --- the active flank ---------------------------------------------------------------
    def flank_point(self, roll, offset: int = 0):
        """Points of the active involute flank at roll distances ``roll`` (from the base
        tangency), on the tooth ``offset`` places after the reference tooth, and their unit
        normals pointing into the tooth (the direction of the contact force: toward the
        base-circle tangency point, along the line of action)."""
        g = self.gear
        rb = g.base_radius
        s = np.asarray(roll, dtype=float)
        r = np.hypot(rb, s)
        alpha = np.arctan2(s, rb)
        a = self.slot_angle(offset) + g.half_angle(r)
        p = np.stack([r * np.sin(a), r * np.cos(a)])
        at = a - alpha
        t = np.stack([rb * np.sin(at), rb * np.cos(at)])
        n = (t - p) / np.where(s > 0, s, 1.0)
        return p, n

    def roll_limits(self):
        """Roll distances of the involute flank: form circle to tip (or chip) circle."""
        rb = self.gear.base_radius
        lo = math.sqrt(max(self.form_radius ** 2 - rb ** 2, 0.0))
        hi = math.sqrt(self.tip_radius ** 2 - rb ** 2)
        return lo, hi

    # --- geometry of faults -----------------------------------------------------------------
    def _crack_cut(self) -> CrackCut:
        depth, angle = self.crack
        xc, yc = self.gear.critical_section_point()
        # tooth frame (x half-thickness toward the active side, y along the centre line)
        # -> FE frame of the reference tooth (centre line on +y, active side +x): identical
        return CrackCut((xc, yc), (-math.sin(angle), -math.cos(angle)), depth)

    # --- the PSLG -------------------------------------------------------------------------
    def _tooth_half(self, h_fillet, h_flank, r_top, crack_here):
        """One half-profile (root to r_top) as (r, a) samples, resampled at the two sizes."""
        rp, ap = self._rp, self._ap
        keep = rp <= r_top
        rp, ap = rp[keep], ap[keep]
        if r_top > rp[-1] + 1e-12:
            at = float(np.interp(r_top, self._rp, self._ap))
            rp, ap = np.append(rp, r_top), np.append(ap, at)
        x, y = rp * np.sin(ap), rp * np.cos(ap)
        split = int(np.searchsorted(rp, self.form_radius))
        split = min(max(split, 1), rp.size - 1)
        pieces = []
        fx, fy = x[:split + 1], y[:split + 1]
        if crack_here is not None:
            cx, cy = crack_here
            d = np.hypot(fx - cx, fy - cy)
            k = int(np.argmin(d))
            # insert the crack start as an exact vertex of the fillet polyline
            seg = np.hypot(np.diff(fx), np.diff(fy))
            s = np.concatenate([[0.0], np.cumsum(seg)])
            # projection parameter of the start on the polyline
            j = min(max(k, 1), fx.size - 1)
            s_c = s[j - 1] + np.hypot(cx - fx[j - 1], cy - fy[j - 1])
            s_c = min(max(s_c, s[1] * 0.5), s[-1] - 0.5 * (s[-1] - s[-2]))
            before = s < s_c
            ax = np.append(fx[before], cx)
            ay = np.append(fy[before], cy)
            bx = np.insert(fx[~before], 0, cx)
            by = np.insert(fy[~before], 0, cy)
            pieces.append(_resample(ax, ay, h_fillet))
            pieces.append(_resample(bx, by, h_fillet, keep_first=False))
        else:
            pieces.append(_resample(fx, fy, h_fillet))
        pieces.append(_resample(x[split:], y[split:], h_flank, keep_first=False))
        hx = np.concatenate([p[0] for p in pieces])
        hy = np.concatenate([p[1] for p in pieces])
        return np.hypot(hx, hy), np.arctan2(hx, hy)

    def boundary(self):
        """Outer boundary points (closed polygon, increasing angle) and the crack points."""
        z = self.z
        refined = self.refined_slots()
        pts = []
        r_root = self.root_radius
        a_root = float(self._ap[0])
        for k in range(z):
            a_k = 2.0 * math.pi * k / z
            fine = k in refined
            ref = k == 0
            hc = self.h_contact if fine else self.h_coarse
            hf = self.h_fillet if fine else self.h_coarse
            hp = 4.0 * self.h_contact if fine else self.h_coarse
            if ref and self.broken:
                pass  # the tooth is gone: the root arc below runs across its place
            else:
                r_top = self.chip_radius if (ref and self.chip_radius is not None) else self.tip_radius
                crack = self.crack_cut.start if (ref and self.crack_cut is not None) else None
                lr, la = self._tooth_half(hf, hp, r_top, None)       # passive flank (-a side)
                rr, ra = self._tooth_half(hf, hc, r_top, crack)      # active flank (+a side)
                pts.append(np.stack([lr, a_k - la], axis=1))
                a_tip = float(ra[-1])
                n_tip = max(2, int(math.ceil(2 * a_tip * r_top / hp)))
                ta = np.linspace(-a_tip, a_tip, n_tip + 1)[1:-1]
                pts.append(np.stack([np.full(ta.size, r_top), a_k + ta], axis=1))
                pts.append(np.stack([rr[::-1], a_k + ra[::-1]], axis=1))
            # root arc to the next tooth (or across a broken one)
            nxt = (k + 1) % z
            # a broken tooth's place is bridged by the root circle from its left junction
            a_start = a_k + (-a_root if (ref and self.broken) else a_root)
            a_end = 2.0 * math.pi * (k + 1) / z - a_root
            h_arc = self.h_fillet if (k in refined or nxt in refined) else self.h_coarse
            n_arc = max(2, int(math.ceil((a_end - a_start) * r_root / h_arc)))
            ta = np.linspace(a_start, a_end, n_arc + 1)
            ta = ta[:-1] if (ref and self.broken) else ta[1:-1]
            pts.append(np.stack([np.full(ta.size, r_root), ta], axis=1))
        ra = np.concatenate(pts)
        xy = np.stack([ra[:, 0] * np.sin(ra[:, 1]), ra[:, 0] * np.cos(ra[:, 1])], axis=1)
        # drop coincident neighbours (piece joints)
        d = np.hypot(*(xy - np.roll(xy, -1, axis=0)).T)
        return xy[d > 1e-12 * self.tip_radius]

    def crack_points(self):
        c = self.crack_cut
        if c is None:
            return np.zeros((0, 2))
        n = max(2, int(math.ceil(c.length / (0.5 * self.h_fillet))))
        t = np.linspace(0.0, c.length, n + 1)[1:]
        return np.stack([c.start[0] + t * c.direction[0], c.start[1] + t * c.direction[1]], axis=1)

    def triangulate(self):
        """Quality triangle mesh (Triangle, min angle 30 deg) with the crack cut open.

        Returns ``(points (n, 2), triangles (m, 3))``.
        """
        import triangle

        outer = self.boundary()
        n_o = outer.shape[0]
        r_in = self.inner_radius
        n_b = max(24, int(math.ceil(2 * math.pi * r_in / self.h_coarse)))
        tb = np.linspace(0.0, 2 * math.pi, n_b, endpoint=False)
        bore = np.stack([r_in * np.sin(tb), r_in * np.cos(tb)], axis=1)
        seg_o = np.stack([np.arange(n_o), (np.arange(n_o) + 1) % n_o], axis=1)
        seg_b = n_o + np.stack([np.arange(n_b), (np.arange(n_b) + 1) % n_b], axis=1)
        verts = [outer, bore]
        segs = [seg_o, seg_b]
        crack = self.crack_points()
        if crack.shape[0]:
            start = np.array(self.crack_cut.start)
            i0 = int(np.argmin(np.hypot(*(outer - start).T)))
            require(np.hypot(*(outer[i0] - start)) < 1e-9, "fault", "crack",
                    "internal error: the crack start is not a vertex of the outline")
            base = n_o + n_b
            idx = np.concatenate([[i0], base + np.arange(crack.shape[0])])
            verts.append(crack)
            segs.append(np.stack([idx[:-1], idx[1:]], axis=1))
        data = {"vertices": np.concatenate(verts), "segments": np.concatenate(segs),
                "holes": np.array([[0.0, 0.0]])}
        out = triangle.triangulate(data, f"pq30a{_area(self.h_coarse):.6e}")
        # graded refinement toward the loaded flanks, fillets and crack: element size
        # h_i + GRADING d_i from each source, at most h_coarse
        size = self._size_field()
        for _ in range(6):
            p, t = out["vertices"], out["triangles"]
            want = _area(size(p[t].mean(axis=1)))
            u, v = p[t[:, 1]] - p[t[:, 0]], p[t[:, 2]] - p[t[:, 0]]
            have = 0.5 * np.abs(u[:, 0] * v[:, 1] - u[:, 1] * v[:, 0])
            if np.all(have <= 1.5 * want):
                break
            out["triangle_max_area"] = want
            out = triangle.triangulate(out, "rpq30a")
        p, t = out["vertices"], out["triangles"]
        if self.crack_cut is not None:
            p, t = self._open_crack(p, t)
        return p, t

    def _size_field(self):
        """Element size wanted at any point: the smallest h_i + GRADING d_i over the sources."""
        from scipy.spatial import cKDTree

        sources = []
        lo, hi = self.roll_limits()
        for d in range(-REFINED_NEIGHBOURS, REFINED_NEIGHBOURS + 1):
            roll = np.linspace(lo, hi, 200)
            pts, _ = self.flank_point(roll, d)
            sources.append((pts.T, self.h_contact))
            a = self.slot_angle(d)
            ys = np.linspace(self.root_radius - 0.5 * self.gear.normal_module, self.tip_radius, 40)
            sources.append((np.stack([ys * np.sin(a), ys * np.cos(a)], axis=1), self.h_tooth))
        crack = self.crack_points()
        if crack.shape[0]:
            sources.append((crack, 0.5 * self.h_fillet))
        trees = [(cKDTree(pts), h) for pts, h in sources]

        def size(x):
            h = np.full(x.shape[0], self.h_coarse)
            for tree, h0 in trees:
                dist, _ = tree.query(x)
                h = np.minimum(h, h0 + GRADING * dist)
            return h
        return size

    def _open_crack(self, p, t):
        """Double the crack's nodes (all but the tip) for the elements on one side."""
        c = self.crack_cut
        s0 = np.array(c.start)
        d = np.array(c.direction)
        rel = p - s0
        along = rel @ d
        across = rel[:, 0] * d[1] - rel[:, 1] * d[0]
        tol = 1e-7 * self.h_fillet
        on = (np.abs(across) < tol) & (along > -tol) & (along < c.length - tol)
        nodes = np.nonzero(on)[0]
        if nodes.size == 0:
            raise ParameterError("fault", "crack", "could not be represented by the mesh")
        new_index = np.full(p.shape[0], -1)
        new_index[nodes] = p.shape[0] + np.arange(nodes.size)
        cen = p[t].mean(axis=1) - s0
        side = cen[:, 0] * d[1] - cen[:, 1] * d[0] > 0.0
        touch = on[t].any(axis=1)
        t = t.copy()
        rows = np.nonzero(touch & side)[0]
        sub = t[rows]
        dup = on[sub]
        sub[dup] = new_index[sub[dup]]
        t[rows] = sub
        return np.concatenate([p, p[nodes]]), t
