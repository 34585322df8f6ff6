"""One gear body by plane finite elements: assembly, one factorisation, flank compliances.

Linear elasticity of the transverse section (unit thickness), quadratic triangles
(scikit-fem ``ElementVector(ElementTriP2())``), clamped on the inner boundary (the hub bore:
a bore rigidly coupled to the hub reference point moves rigidly, so its rotation is the
reference point's and the deformation is that of the clamped body; seed 004 sec. 2.3).
The stiffness matrix is factorised once (SuperLU); every load is a back-substitution.

A load on the active flank is a Hertzian pressure over the half-width ``a_ref`` (arc length
along the involute), ``p(t) ~ sqrt(1 - (t / a_ref)^2)``, acting along the local inward
normal, integrated by Gauss-Chebyshev points of the second kind.  Its energy-conjugate
displacement (the pressure-weighted mean of the normal displacement) is the deflection of
the tooth at that contact; with both, the compliance between two loads i and j is
``c_ij = f_i^T K^-1 f_j`` (symmetric, m per N/m of face width).
"""

from __future__ import annotations

import math

import numpy as np

from ...base.errors import ParameterError

#: Quadrature points across a Hertzian pressure patch, at least; the gear bodies take 8 per
#: element the patch spans (the displacement's gradient jumps at element edges, so fewer
#: points per element act as point loads: the half-plane check in tests/fem converges to
#: 0.5 % with 8 and is 8 % off with 1.5).
PATCH_POINTS = 24
POINTS_PER_ELEMENT = 8


def plane_moduli(youngs_modulus: float, poisson_ratio: float, plane: str):
    """Lame parameters of the plane model and its plane modulus E'.

    Plane strain: lambda, mu of the solid, E' = E / (1 - nu^2).  Plane stress: lambda* =
    2 lambda mu / (lambda + 2 mu), E' = E (Timoshenko & Goodier, Theory of Elasticity, sec. 17).
    """
    e, nu = youngs_modulus, poisson_ratio
    lam = e * nu / ((1.0 + nu) * (1.0 - 2.0 * nu))
    mu = e / (2.0 * (1.0 + nu))
    if plane == "strain":
        return lam, mu, e / (1.0 - nu * nu)
    if plane == "stress":
        return 2.0 * lam * mu / (lam + 2.0 * mu), mu, e
    raise ParameterError("plane", plane, 'must be "strain" or "stress"')


class PlaneBody:
    """A meshed, factorised plane elastic body clamped inside ``clamp_radius``.

    Parameters
    ----------
    points : ndarray, shape (n, 2)
    triangles : ndarray, shape (m, 3)
    clamp_radius : float
        Every node at a radius <= ``clamp_radius`` (1e-7 relative) is held (the inner boundary).
    youngs_modulus, poisson_ratio : float
    plane : {"strain", "stress"}
    """

    def __init__(self, points, triangles, clamp_radius: float, youngs_modulus: float,
                 poisson_ratio: float, plane: str):
        from scipy.sparse.linalg import splu
        from skfem import Basis, ElementTriP2, ElementVector, MeshTri, asm
        from skfem.models.elasticity import linear_elasticity

        lam, mu, self.plane_modulus = plane_moduli(youngs_modulus, poisson_ratio, plane)
        self.mesh = MeshTri(np.ascontiguousarray(points.T), np.ascontiguousarray(triangles.T))
        self.basis = Basis(self.mesh, ElementVector(ElementTriP2()))
        k = asm(linear_elasticity(lam, mu), self.basis)
        fixed = self.basis.get_dofs(
            lambda x: np.hypot(x[0], x[1]) < clamp_radius * (1.0 + 1e-7)).all()
        self.free = np.setdiff1d(np.arange(self.basis.N), fixed)
        kff = k[self.free][:, self.free].tocsc()
        self.lu = splu(kff, permc_spec="COLAMD")
        self.dofs = int(self.free.size)
        self.elements = int(triangles.shape[0])
        self.memory_bytes = int(self.lu.L.data.nbytes + self.lu.U.data.nbytes
                                + self.lu.L.indices.nbytes + self.lu.U.indices.nbytes)

    def patch_loads(self, curve, centres, a_ref: float, inside: float, points: int = PATCH_POINTS):
        """Load vectors (free DOFs x loads) of unit Hertzian pressures on a boundary curve.

        ``curve(arc)`` gives the points (2, n) of the boundary at arc lengths ``arc`` and
        their unit inward normals (2, n); each load is p(t) ~ sqrt(1 - ((t - c) / a_ref)^2)
        over the arc lengths t around a centre c in ``centres``, with resultant 1 along the
        inward normal (per unit thickness).  The points are taken ``inside`` into the body
        (the mesh's boundary is the chord polygon of the curve).  The same vector is the
        measure of the pressure-weighted mean normal displacement, its energy conjugate.
        """
        from scipy.sparse import csr_matrix

        centres = np.atleast_1d(np.asarray(centres, dtype=float))
        i = np.arange(1, points + 1)
        xi = np.cos(i * math.pi / (points + 1))
        w = np.sin(i * math.pi / (points + 1)) ** 2
        w = w / w.sum()
        arcs = (centres[:, None] + a_ref * xi[None, :]).ravel()
        pts, nrm = curve(arcs)
        probes = self.basis.probes(pts + inside * nrm).tocsr()  # rows: x components, then y
        npts = arcs.size
        weights = np.tile(w, centres.size)
        f = probes[:npts].T.multiply(nrm[0] * weights).tocsc() \
            + probes[npts:].T.multiply(nrm[1] * weights).tocsc()
        groups = csr_matrix((np.ones(npts), (np.arange(npts), np.repeat(np.arange(centres.size),
                                                                          points))),
                            shape=(npts, centres.size))
        return (f @ groups).toarray()[self.free]

    def compliance(self, loads):
        """Compliance matrix F^T K^-1 F of the loads (columns of ``loads``), m per N/m."""
        return loads.T @ self.lu.solve(loads)


class GearBody(PlaneBody):
    """A gear section: its outline meshed, clamped on the inner boundary, loaded on flanks.

    Parameters
    ----------
    outline : GearOutline
        Geometry, faults and element sizes.
    youngs_modulus, poisson_ratio : float
    plane : {"strain", "stress"}
    """

    def __init__(self, outline, youngs_modulus: float, poisson_ratio: float, plane: str):
        self.outline = outline
        p, t = outline.triangulate()
        super().__init__(p, t, outline.inner_radius, youngs_modulus, poisson_ratio, plane)

    def load_vectors(self, roll, offset: int, a_ref: float, top=None):
        """Unit Hertzian patches on the active flank of the tooth ``offset`` places after the
        reference tooth, centred at roll distances ``roll``.

        A patch is kept on the flank: its centre is moved inward from the flank's ends
        (the form circle and the tip, or ``top``, a roll distance) by at most ``a_ref`` so
        that all of it bears on the involute.  The involute's arc length from the base circle
        is s^2 / (2 r_b) at roll distance s.
        """
        o = self.outline
        rb = o.gear.base_radius
        lo, hi = o.roll_limits()
        if top is not None:
            hi = min(hi, top)
        arc = lambda s: s * s / (2.0 * rb)
        roll = np.atleast_1d(np.asarray(roll, dtype=float))
        centre = np.clip(arc(roll), arc(lo) + a_ref, arc(hi) - a_ref)

        def flank(arcs):
            return o.flank_point(np.sqrt(2.0 * rb * arcs), offset)

        # the mesh's flank is the chord polygon of the involute, inside it by the sagitta
        # h^2 / (8 R) at most (R = s, the roll distance, is smallest at the form circle):
        # evaluate twice that plus a hundredth of an element inside
        h = o.h_contact
        inside = 0.01 * h + h * h / (4.0 * max(lo, h))
        points = max(PATCH_POINTS, int(math.ceil(POINTS_PER_ELEMENT * 2 * a_ref / o.h_contact)))
        return self.patch_loads(flank, centre, a_ref, inside, points)
