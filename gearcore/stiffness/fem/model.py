"""Finite-element mesh stiffness of a spur, helical or straight bevel pair (seed 004 secs.
2.3-2.4; bevel pairs by their virtual spur slices, seed 001).

Both gear bodies are plane finite-element models (:mod:`.body`) generated from the same
geometry as the potential-energy model (:mod:`.outline`).  A mesh position is solved by
compatibility along the line of action with the compliance matrices of the bodies: for
every contact c (a tooth pair in contact in one face slice)

    sum_d (C1_cd + C2_cd) F_d / b_c + H_c(F_c) = r_b1 dtheta,      sum_c F_c = T / r_b1,

with ``C1``, ``C2`` the bodies' flank compliances (per unit face width; contacts on
different slices do not interact, as in the slicing of the potential-energy model) and
``dtheta`` the rotation of the pinion's hub reference under the torque T, the gear's bore
held.  The mesh stiffness along the line of action is the seed's torsional stiffness
converted by the pinion's base radius (seed 004 eq. 9):

    k_t = T / (dtheta r_b1^2) = sum_c F_c / (r_b1 dtheta).

Contact compliance.  The bodies are loaded by Hertzian pressures of a fixed half-width
``a_ref`` that the mesh resolves; the physical half-width is a = sqrt(8 F' R / (pi E'))
(Hertz, cylinders of the involutes' radii of curvature R_1 = s_1, R_2 = s_2 at the contact,
1/R = 1/R_1 + 1/R_2; F' per unit face width; Johnson, Contact Mechanics, eq. 4.43).  Changing
a Hertzian pressure's width from a_ref to a moves its pressure-weighted surface
displacement by exactly 2 F' / (pi E') ln(a_ref / a) on each body (the elastic half-plane,
Johnson eq. 2.25b: the displacement under a pressure scaled in width differs by a constant
times its resultant), so

    H_c(F) = 4 F' / (pi E') ln(a_ref / a(F')).

This term makes the stiffness load dependent (it rises with the torque); it is valid while
a and a_ref are small against the radii of curvature (a_ref / R < 0.02 for the seed pairs).

Methods (seed 004 sec. 2.4):

- ``rfem``: each body is clamped at its hub bore: the bore is rigidly coupled to its hub
  reference point, so the pinion's reference point rotation carries the body's torsional
  compliance and the hub radius counts.
- ``cfem``: the load acts at the teeth only: each body is clamped on a circle
  ``CFEM_RIM_MODULES`` modules below its root circle (the conventional tooth-and-rim model),
  so the body beyond the rim and the hub radius do not count.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import time
from dataclasses import dataclass
from typing import ClassVar
from pathlib import Path

import numpy as np

from ...base.errors import ParameterError, mm, require
from ...base.fields import check_fields, check_number
from ...geometry.bevel import BevelPair
from ...geometry.cylindrical import CylindricalPair
from ..material import Material
from ..model_fields import FEM_FIELDS, POINTS_PER_MESH
from . import body as _body  # noqa: F401  (bundled into FMUs with the rest of the method)
from .outline import REFINED_NEIGHBOURS, GearOutline

METHODS = FEM_FIELDS[0].choices
PLANES = FEM_FIELDS[1].choices

#: C-FEM: depth of the rim below the root circle, in modules, where the body is clamped.
CFEM_RIM_MODULES = 3.0

#: Samples of the contact roll range at which the flank compliances are tabulated.
ROLL_POINTS = 31

#: Teeth loaded on either side of a faulty tooth (contacts within this reach of the fault
#: use the faulty body; a healthy body is loaded on its reference tooth only and the rest
#: follows from its rotational symmetry and reciprocity).
FAULT_REACH = 1

#: Version of the finite-element results (part of the cache key).
RESULTS_VERSION = 1


@dataclass(frozen=True)
class FemOptions:
    """Load and discretisation of the finite-element mesh stiffness.

    Parameters
    ----------
    load : {"rfem", "cfem"}
        Load application (module docstring).
    plane : {"strain", "stress"}
        Plane model of the transverse section.  Default plane strain: the seed pairs' face
        widths are 10 modules and more, several times the tooth thickness, so the section is
        held against transverse contraction except within about a tooth thickness of the
        end faces.
    torque : float
        Torque on the pinion, N.m (seed 004 compares its methods at 100 N.m and runs stage 2 at
        11.73 N.m).
    element_size : float or None
        Element size at the loaded flanks, m (None: m_n / 30; converged, docs/validation.md).
    fillet_size : float or None
        Element size at the fillets and crack, m (None: 3.2 x element_size, at most m_n / 8).
    coarse_size : float or None
        Largest element size in the body, m (None: 60 x element_size = 2 m_n).
    patch_half_width : float or None
        a_ref, m (None: 3 x element_size).
    """

    load: str = "rfem"
    plane: str = "strain"
    torque: float = 10.0
    element_size: float | None = None
    fillet_size: float | None = None
    coarse_size: float | None = None
    patch_half_width: float | None = None

    FIELDS: ClassVar[tuple] = FEM_FIELDS

    def __post_init__(self):
        check_fields(self, self.FIELDS)

    def sizes(self, module: float):
        hc = self.element_size or module / 30.0
        hf = self.fillet_size or min(3.2 * hc, module / 8.0)
        hb = self.coarse_size or 60.0 * hc
        a = self.patch_half_width or 3.0 * hc
        require(hc <= module / 10.0, "element_size", hc,
                f"must be <= m_n / 10 = {mm(module / 10)} to resolve the tooth flank")
        require(hf <= module / 8.0, "fillet_size", hf,
                f"must be <= m_n / 8 = {mm(module / 8)} to resolve the root fillet "
                f"(rack tip radius 0.38 m_n)")
        require(a >= 2.0 * hc, "patch_half_width", a,
                f"must be >= 2 x element_size = {mm(2 * hc)}: the mesh must resolve the pressure patch")
        require(a <= module / 5.0, "patch_half_width", a, f"must be <= m_n / 5 = {mm(module / 5)}")
        require(hb >= hf, "coarse_size", hb, f"must be >= fillet_size {mm(hf)}")
        return hc, hf, hb, a

    def model(self, pair, material, faults, slices):
        """The :class:`FemStiffnessModel` these options describe, for a pair the caller has
        checked already (:class:`gearcore.stiffness.mesh.MeshStiffnessModel` asks for it this
        way, so the potential-energy module needs no import of the finite elements above it).
        """
        return FemStiffnessModel(pair, material, faults, self, slices, checked=True)


class FemStiffnessModel:
    """Finite-element mesh stiffness of a spur, helical or straight bevel pair.

    A bevel pair's slices are its virtual spur pair at the mean cone distance scaled by
    mu_i = R_i / R_m: a plane body scaled keeps its compliance per unit width, while its
    radii of curvature, patch width and approach scale with mu_i; compatibility on slice i
    reads ``... = mu_i u`` and the torque ``T = r_bm sum mu_i F_i`` (u the approach along the
    line of action at the mean section, r_bm = r_m cos(alpha)), so the stiffness is referred
    to the mean section as the potential-energy model refers it, sum k_i mu_i^2.

    Parameters
    ----------
    pair : CylindricalPair or BevelPair
    material : Material
    faults : sequence of faults
        At most one crack, chip or breakage per gear (any number of spalls); uniform depth.
    options : FemOptions
    slices : int or None
        Face slices for helical pairs (default 100, as the potential-energy model); spur
        pairs use one slice per face part with one fault state.
    cache_dir : path or None
        Folder of cached compliance tables (default ``$XDG_CACHE_HOME/gearcosim/fem``);
        ``False`` disables the cache.
    """

    def __init__(self, pair, material: Material | None = None, faults=(), options=None,
                 slices=None, cache_dir=None, progress=None, checked=False):
        require(isinstance(pair, (CylindricalPair, BevelPair)), "pair", type(pair).__name__,
                "must be a CylindricalPair or a BevelPair")
        self.pair = pair
        self.is_bevel = isinstance(pair, BevelPair)
        # the transverse section the bodies and the contact path are computed on: the pair
        # itself, or a bevel pair's virtual spur pair at its mean cone distance (seed 001),
        # whose slices are that section scaled by R_i / R_m
        self.ref = pair.mean_virtual_pair if self.is_bevel else pair
        self.material = material or Material()
        self.options = options or FemOptions()
        self.faults = tuple(faults)
        self.progress = progress
        # each fault's finite-element form, from its own class (ToothFault.fe_geometry)
        self.geometry = []
        for k, f in enumerate(self.faults):
            i = self._gear_index(f)
            g = (self.ref.pinion, self.ref.gear)[i]
            pitch = g.base_radius * math.tan(self.ref.working_pressure_angle)
            try:
                geo = f.fe_geometry(g, pitch)
                # a bevel slice is the mean section scaled: a fault of one physical size is a
                # different geometry on every slice, which one body cannot represent
                require(not (self.is_bevel and (geo.cut is not None or geo.top_radius is not None)),
                        "kind", f.kind, "the finite-element method takes breakage and spalls on a "
                        'bevel pair (a crack or chip scales with each slice): use method = "pe"')
                self.geometry.append(geo)
            except ParameterError as err:
                raise err.renamed(f"fault[{k}].{err.name}") from None
        for gear in ("pinion", "gear"):
            n = sum(1 for f, geo in zip(self.faults, self.geometry)
                    if f.gear == gear and geo.changes_body)
            require(n <= 1, "fault", f"{n} crack/chip/breakage faults on the {gear}",
                    "the finite-element method takes at most one per gear (spalls: any number)")
        self.teeth = tuple(pair.teeth) if self.is_bevel else (pair.pinion.teeth, pair.gear.teeth)
        self.helical = abs(self.ref.pinion.helix_angle) > 0.0
        module = self.ref.pinion.normal_module
        self.h_contact, self.h_fillet, self.h_coarse, self.a_ref = self.options.sizes(module)
        if not checked:
            self._check_faults()
        self.groups = self._groups(slices)
        self.cache_dir = self._cache_dir(cache_dir)
        self.timings = {}
        self._tables = {}
        self.bodies_info = {}

    # --- set-up -------------------------------------------------------------------------
    def _check_faults(self):
        from ..mesh import MeshStiffnessModel

        # the potential-energy model's checks are the geometry's: same faults, same limits
        MeshStiffnessModel(self.pair, self.material, self.faults,
                           slices=4 if (self.helical or self.is_bevel) else 1)

    def _cache_dir(self, cache_dir):
        if cache_dir is False:
            return None
        if cache_dir is not None:
            return Path(cache_dir)
        base = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache")
        return base / "gearcosim" / "fem"

    def _groups(self, slices):
        """Face parts of constant fault state: (z_lo, z_hi, phase, faults covering it)."""
        b = self.pair.face_width
        cuts = {0.0, b}
        for f in self.faults:
            lo, hi = f.face_range(b)
            cuts.update((min(max(lo, 0.0), b), min(max(hi, 0.0), b)))
        edges = np.array(sorted(cuts))
        if self.helical or self.is_bevel:
            n = 100 if slices is None else int(slices)
            require(1 <= n <= 400, "slices", n, "must be an integer in [1, 400] for the "
                    "finite-element method")
            edges = np.union1d(edges, np.linspace(0.0, b, n + 1))
        groups = []
        tb = math.tan(self.ref.base_helix_angle)
        for lo, hi in zip(edges[:-1], edges[1:]):
            if hi - lo <= 1e-12 * b:
                continue
            mid = 0.5 * (lo + hi)
            covering = tuple(k for k, f in enumerate(self.faults)
                             if f.face_range(b)[0] <= mid <= f.face_range(b)[1])
            # bevel: the slice's size relative to the mean section (face positions from the toe)
            scale = ((self.pair.inner_cone_distance + mid) / self.pair.mean_cone_distance
                     if self.is_bevel else 1.0)
            groups.append((lo, hi, -mid * tb, covering, scale))
        return groups

    def _lost_rolls(self, k, scale):
        """Rolls (in the reference section) where fault k's tooth has no contact, on a slice of
        relative size ``scale``: the fault's own form on that slice's geometry, referred back."""
        lost = self.geometry[k].lost_rolls
        if not self.is_bevel or lost is None or scale == 1.0:
            return lost
        f = self.faults[k]
        i = self._gear_index(f)
        vp = self.pair.virtual_pair_at(self.pair.mean_cone_distance * scale)
        g = (vp.pinion, vp.gear)[i]
        lo, hi = f.fe_geometry(g, g.base_radius * math.tan(vp.working_pressure_angle)).lost_rolls
        return lo / scale, hi / scale

    def memory_estimate(self) -> float:
        """Bytes the largest body's factorisation needs, estimated before meshing.

        Measured on the seed pairs (docs/validation.md): Triangle's graded meshes have 11-20
        elements per boundary point, P2 vector elements 4.2 free DOFs per element, and
        SuperLU's factors (COLAMD) 8e-6 MB x DOFs^1.5; assembly adds a third.
        """
        worst = 0.0
        for i in range(2):
            g = self._gear(i)
            profile = 1.3 * (g.tip_radius - g.root_radius) + math.pi * g.root_radius / g.teeth
            refined = (2 * REFINED_NEIGHBOURS + 1) * (profile / self.h_contact + profile / self.h_fillet)
            rest = g.teeth * 2 * profile / self.h_coarse
            dofs = 4.2 * 20.0 * (refined + rest)
            worst = max(worst, 1.33 * 8e-6 * dofs ** 1.5 * 1e6)
        return worst

    def check_memory(self, available=None) -> None:
        """Refuse a mesh whose factorisation would not fit in the machine's free memory."""
        if available is None:
            try:
                available = os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
            except (ValueError, OSError, AttributeError):
                return
        need = self.memory_estimate()
        require(need <= 0.8 * available, "element_size", self.h_contact,
                f"needs about {need / 1e9:.3g} GB for the finite-element factorisation, more than "
                f"80 % of the {available / 1e9:.3g} GB free: raise the element size")

    # --- bodies and their tables ------------------------------------------------------------
    def _gear(self, i):
        return (self.ref.pinion, self.ref.gear)[i]

    def _roll_range(self, i):
        """Own-involute roll range of gear i's contacts on the path of contact."""
        p = self.ref
        if i == 0:
            return p.contact_start, p.contact_end
        lt = p.line_of_action_length
        return lt - p.contact_end, lt - p.contact_start

    def _outline(self, i, fault):
        g = self._gear(i)
        m = g.normal_module
        if self.options.load == "rfem":
            r_in = g.bore_radius
            require(r_in > 0.0, f"pair.bore_radius[{i}]", r_in,
                    "R-FEM needs the hub bore radius (> 0) of both gears: the torque enters there")
        else:
            r_in = max(g.bore_radius, g.root_radius - CFEM_RIM_MODULES * m)
        kw = {}
        if fault is not None:
            geo = self._geometry_of(fault)
            kw = {"fault_tooth": fault.tooth, "crack": geo.cut, "chip_radius": geo.top_radius,
                  "broken": geo.removed}
        return GearOutline(g, ("pinion", "gear")[i], r_in, self.h_contact, self.h_fillet,
                           self.h_coarse, **kw)

    def _key(self, i, fault):
        from . import body, outline

        src = hashlib.sha256()
        for mod in (body, outline):
            src.update(Path(mod.__file__).read_bytes())
        info = {"version": RESULTS_VERSION, "gear": repr(self._gear(i)), "role": i,
                "material": repr(self.material), "method": self.options.load,
                "plane": self.options.plane, "sizes": [self.h_contact, self.h_fillet,
                                                       self.h_coarse, self.a_ref],
                "fault": repr(fault), "rolls": list(self._roll_range(i)), "points": ROLL_POINTS,
                "source": src.hexdigest()}
        return hashlib.sha256(json.dumps(info, sort_keys=True).encode()).hexdigest()[:32]

    def table(self, i, fault=None):
        """Flank compliance table of gear i (healthy, or with the geometric ``fault``).

        Returns ``(rolls, C)`` with C[a, p, b, q] the compliance (m per N/m of face width)
        between a unit patch at roll ``rolls[p]`` on the tooth ``a - R`` places after the
        reference tooth and one at ``rolls[q]`` on tooth ``b - R`` (R = REFINED_NEIGHBOURS).
        Entries of a removed flank are NaN.
        """
        k = (i, repr(fault))
        if k in self._tables:
            return self._tables[k]
        key = self._key(i, fault)
        path = self.cache_dir / f"{key}.npz" if self.cache_dir is not None else None
        if path is not None and path.is_file():
            try:
                with np.load(path) as data:
                    out = (data["rolls"], data["C"])
                    self.bodies_info[k] = json.loads(str(data["info"]))
                self._tables[k] = out
                return out
            except (OSError, ValueError, KeyError):
                pass  # a damaged cache file is recomputed
        self.check_memory()
        t0 = time.perf_counter()
        from .body import GearBody

        outline = self._outline(i, fault)
        gearbody = GearBody(outline, self.material.youngs_modulus, self.material.poisson_ratio,
                            self.options.plane)
        t1 = time.perf_counter()
        lo, hi = self._roll_range(i)
        lo_f, hi_f = outline.roll_limits()
        rolls = np.linspace(max(lo, lo_f), min(hi, hi_f), ROLL_POINTS)
        n_t = 2 * REFINED_NEIGHBOURS + 1
        reach = 0 if fault is None else FAULT_REACH
        loaded = range(REFINED_NEIGHBOURS - reach, REFINED_NEIGHBOURS + reach + 1)
        loads = []
        valid = []
        for a in range(n_t):
            off = a - REFINED_NEIGHBOURS
            ok = np.ones(ROLL_POINTS, bool)
            top = None
            if off == 0 and outline.broken:
                ok[:] = False
            elif off == 0 and outline.chip_radius is not None:
                rb = outline.gear.base_radius
                top = math.sqrt(max(outline.chip_radius ** 2 - rb ** 2, 0.0))
                ok = rolls <= top  # beyond the chip there is no flank and no contact
            f_t = np.zeros((gearbody.dofs, ROLL_POINTS))
            if ok.any():   # a removed flank carries no load: its columns stay zero
                f_t[:, ok] = gearbody.load_vectors(rolls[ok], off, self.a_ref, top)
            loads.append(f_t)
            valid.append(ok)
        f_all = np.concatenate(loads, axis=1)
        f_loaded = np.concatenate([loads[a] for a in loaded], axis=1)
        # responses of every patch to the loaded teeth's patches: C = F_all^T K^-1 F_loaded
        resp = (f_all.T @ gearbody.lu.solve(f_loaded)).reshape(n_t, ROLL_POINTS, len(loaded),
                                                                 ROLL_POINTS)
        c = np.full((n_t, ROLL_POINTS, n_t, ROLL_POINTS), np.nan)
        for col, b in enumerate(loaded):
            c[:, :, b, :] = resp[:, :, col, :]
            c[b, :, :, :] = np.transpose(resp[:, :, col, :], (2, 0, 1))   # reciprocity
        ok = np.concatenate(valid).reshape(n_t, ROLL_POINTS)
        c = np.where(ok[:, :, None, None] & ok[None, None, :, :], c, np.nan)
        t2 = time.perf_counter()
        info = {"dofs": gearbody.dofs, "elements": gearbody.elements,
                "factor_MB": gearbody.memory_bytes / 1e6, "mesh_and_factor_s": t1 - t0,
                "loads_s": t2 - t1}
        self.bodies_info[k] = info
        if path is not None:
            try:
                path.parent.mkdir(parents=True, exist_ok=True)
                tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
                with open(tmp, "wb") as fh:
                    np.savez(fh, rolls=rolls, C=c, info=json.dumps(info))
                os.replace(tmp, path)
            except OSError:
                pass  # an unwritable cache only costs the recomputation
        self._tables[k] = (rolls, c)
        return rolls, c

    # --- evaluation -------------------------------------------------------------------------
    def _interpolants(self, i, fault):
        from scipy.interpolate import CubicSpline, RectBivariateSpline

        rolls, c = self.table(i, fault)
        c = c.copy()
        n_t = c.shape[0]
        if fault is None:
            # healthy: only the reference tooth is loaded; tooth a to tooth b is the
            # reference tooth to tooth b - a (rotational symmetry of the body)
            ref = REFINED_NEIGHBOURS
            sym = np.zeros_like(c)
            for a in range(n_t):
                for b in range(n_t):
                    if 0 <= ref + b - a < n_t:
                        sym[a, :, b, :] = c[ref, :, ref + b - a, :]
            c = sym
        for a in range(n_t):
            for b in range(n_t):
                blk = c[a, :, b, :]
                if np.isnan(blk).all():
                    c[a, :, b, :] = 0.0
                    continue
                # removed flank (chip): hold the last valid row/column; never used for a contact
                rows = ~np.isnan(blk).all(axis=1)
                cols = ~np.isnan(blk).all(axis=0)
                ri, ci = np.nonzero(rows)[0], np.nonzero(cols)[0]
                blk = blk[np.clip(np.searchsorted(ri, np.arange(blk.shape[0])), 0, ri.size - 1)][:, :]
                blk = blk[:, ci[np.clip(np.searchsorted(ci, np.arange(blk.shape[1])), 0, ci.size - 1)]]
                c[a, :, b, :] = blk
        diag = [CubicSpline(rolls, np.diagonal(c[a, :, a, :]).copy()) for a in range(n_t)]
        mutual = {(a, b): RectBivariateSpline(rolls, rolls, c[a, :, b, :], kx=3, ky=3)
                  for a in range(n_t) for b in range(n_t) if a != b}
        return diag, mutual

    def _faulty_tooth(self, i):
        """The fault that changes gear i's body (at most one), or None."""
        for f, geo in zip(self.faults, self.geometry):
            if self._gear_index(f) == i and geo.changes_body:
                return f
        return None

    def _geometry_of(self, fault):
        return self.geometry[next(k for k, f in enumerate(self.faults) if f is fault)]

    @staticmethod
    def _gear_index(f):
        return 0 if f.gear == "pinion" else 1

    def _wrap(self, i, d):
        z = self.teeth[i]
        return (d + z // 2) % z - z // 2

    def compute(self, points_per_mesh: int = POINTS_PER_MESH.default, mesh_periods: int | None = None,
                smoothing_sigma: float = 0.0):
        """Mesh stiffness over whole revolutions, sampled as the potential-energy model's.

        Returns a :class:`gearcore.stiffness.mesh.MeshStiffness` whose ``source`` names the
        method; ``healthy_stiffness`` is the finite-element curve of the healthy pair.
        """
        from ..mesh import MeshStiffness
        from ..tabulated import gwma

        POINTS_PER_MESH.check(points_per_mesh)
        z1, z2 = self.teeth
        if mesh_periods is None:
            gears = {f.gear for f in self.faults}
            mesh_periods = {frozenset(): z1, frozenset({"pinion"}): z1, frozenset({"gear"}): z2}.get(
                frozenset(gears), z1 * z2 // math.gcd(z1, z2))
        # a tenth of the potential-energy model's bound: every period solves contacts
        check_number("mesh_periods", mesh_periods, min=1, max=20000, integer=True)
        t0 = time.perf_counter()
        interp = {}
        for i in range(2):
            interp[(i, None)] = self._interpolants(i, None)
            f = self._faulty_tooth(i)
            if f is not None:
                interp[(i, repr(f))] = self._interpolants(i, f)
        t1 = time.perf_counter()
        n = int(points_per_mesh) * int(mesh_periods)
        theta = np.arange(n) * (2.0 * math.pi / z1) / points_per_mesh
        pair = self.ref
        pb = pair.transverse_base_pitch
        rb1 = pair.pinion.base_radius
        s_a, s_e = pair.contact_start, pair.contact_end
        # a bevel pinion turning by theta turns its virtual spur pinion by theta cos(delta_1)
        theta_v = theta * (math.cos(self.pair.pitch_cone_angles[0]) if self.is_bevel else 1.0)
        phases = np.array([g[2] for g in self.groups])
        n_pairs = int(math.floor((s_e - s_a - min(phases.min(), 0.0)) / pb)) + 2
        # the torque's force along the line of action: T / r_b1 (bevel: at the mean section,
        # r_m cos(alpha) = the virtual pinion's base radius x cos(delta_1))
        force = self.options.torque / (rb1 * (math.cos(self.pair.pitch_cone_angles[0])
                                              if self.is_bevel else 1.0))
        total = np.empty(n)
        healthy = np.empty(n)
        pair_k = np.zeros((n, n_pairs))
        pair_len = np.zeros((n, n_pairs))
        pair_index = np.empty((n, n_pairs), dtype=np.int64)
        healthy_cache = {}
        for m in range(n):
            travel = rb1 * theta_v[m]
            n0 = int(math.floor(travel / pb + 1e-12))
            s0 = s_a + (travel - n0 * pb)
            pairs = n0 - np.arange(n_pairs)
            pair_index[m] = pairs
            roll = s0 + np.arange(n_pairs) * pb
            p_mod = m % points_per_mesh
            if p_mod not in healthy_cache:
                healthy_cache[p_mod] = self._solve(interp, pairs, roll, force, healthy=True)
            kh, _, lens = healthy_cache[p_mod]
            healthy[m] = kh
            pair_len[m] = lens
            if self._touches_fault(pairs, roll):
                k, kp, _ = self._solve(interp, pairs, roll, force, healthy=False)
            else:
                k, kp = kh, healthy_cache[p_mod][1]
            total[m] = k
            pair_k[m] = kp
            if self.progress is not None and m % 256 == 0:
                self.progress(m / n)
        t2 = time.perf_counter()
        self.timings = {"tables_s": t1 - t0, "positions_s": t2 - t1, "positions": n}
        if smoothing_sigma > 0.0:
            step = float(theta[1] - theta[0])
            total = gwma(total, smoothing_sigma / step, True)
            healthy = gwma(healthy, smoothing_sigma / step, True)
        cr = {"transverse": self.pair.transverse_contact_ratio,
              "axial": self.pair.axial_contact_ratio, "total": self.pair.total_contact_ratio}
        source = f"finite elements ({self.options.load}, plane {self.options.plane}, " \
                 f"T = {self.options.torque:g} N.m)"
        return MeshStiffness(theta, total, healthy, pair_index, pair_k, pair_len, (z1, z2),
                             int(mesh_periods), cr, self.faults, source)

    def _touches_fault(self, pairs, roll):
        for f in self.faults:
            i = self._gear_index(f)
            d = self._wrap(i, np.mod(pairs, self.teeth[i]) - f.tooth)
            if np.any(np.abs(d) <= REFINED_NEIGHBOURS + 1):
                return True
        return False

    def _contacts(self, pairs, roll, healthy):
        """Contacts of one position: (group, pair slot, roll 1, roll 2, width) and the
        table (body) and tooth offset to use on each gear."""
        pair = self.ref
        s_a, s_e = pair.contact_start, pair.contact_end
        lt = pair.line_of_action_length
        out = []
        for gi, (lo, hi, phase, covering, scale) in enumerate(self.groups):
            s = roll + phase
            inside = (s >= s_a - 1e-15) & (s <= s_e + 1e-15)
            faults = () if healthy else tuple(k for k in covering if self.geometry[k].lost_rolls)
            for j in np.nonzero(inside)[0]:
                n = int(pairs[j])
                s1, s2 = float(s[j]), lt - float(s[j])
                lost = False
                for k in faults:
                    f = self.faults[k]
                    i = self._gear_index(f)
                    if n % self.teeth[i] != f.tooth:
                        continue
                    r_lo, r_hi = self._lost_rolls(k, scale)
                    own = s1 if i == 0 else s2
                    lost |= r_lo - 1e-12 <= own <= r_hi
                if not lost:
                    out.append((gi, j, n, s1, s2, hi - lo, scale))
        return out

    def _solve(self, interp, pairs, roll, force, healthy):
        healthy_contacts = self._contacts(pairs, roll, True)
        contacts = healthy_contacts if healthy else self._contacts(pairs, roll, False)
        n_pairs = pairs.size
        lens = np.zeros(n_pairs)
        for c in healthy_contacts:
            lens[c[1]] += c[5]
        m = len(contacts)
        if m == 0:
            return 0.0, np.zeros(n_pairs), lens
        ep = self._plane_modulus()
        a_mat = np.zeros((m, m))
        group = np.array([c[0] for c in contacts])
        # pairs of distinct contacts on one slice (contacts on different slices do not interact)
        cc, dd = np.nonzero((group[:, None] == group[None, :]) & ~np.eye(m, dtype=bool))
        for i in range(2):
            fault = None if healthy else self._faulty_tooth(i)
            z = self.teeth[i]
            teeth = np.array([c[2] % z for c in contacts])
            rolls_i = np.array([c[3] if i == 0 else c[4] for c in contacts])
            use_fault = False
            if fault is not None:
                offs = self._wrap(i, teeth - fault.tooth)
                use_fault = bool(np.all(np.abs(offs) <= FAULT_REACH))
            if not use_fault:
                ref = int(np.sort(teeth)[teeth.size // 2])
                offs = self._wrap(i, teeth - ref)
                fault = None
            diag, mutual = interp[(i, None if fault is None else repr(fault))]
            slot = offs + REFINED_NEIGHBOURS
            for a in np.unique(slot):
                sel = slot == a
                a_mat[sel, sel] += diag[a](rolls_i[sel])
            if cc.size:
                sa, sb = slot[cc], slot[dd]
                for a, b in set(zip(sa.tolist(), sb.tolist())):
                    if a == b:
                        continue
                    sel = (sa == a) & (sb == b)
                    a_mat[cc[sel], dd[sel]] += mutual[(a, b)].ev(rolls_i[cc[sel]], rolls_i[dd[sel]])
        width = np.array([c[5] for c in contacts])
        a_mat /= width[:, None]
        # a slice of relative size mu: radii of curvature mu s (the rolls are the reference
        # section's), its bodies' patch half-width mu a_ref, its approach mu u
        mu = np.array([c[6] for c in contacts])
        r_star = mu * np.array([c[3] * c[4] / (c[3] + c[4]) for c in contacts])
        active = np.ones(m, bool)
        for _ in range(m + 1):
            idx = np.nonzero(active)[0]
            f, u = self._newton(a_mat[np.ix_(idx, idx)], width[idx], r_star[idx], force, ep, mu[idx])
            if np.all(f > 0.0):
                break
            active[idx[f <= 0.0]] = False
        forces = np.zeros(m)
        forces[idx] = f
        pk = np.zeros(n_pairs)
        for c, cont in enumerate(contacts):
            pk[cont[1]] += mu[c] * forces[c] / u
        return force / u, pk, lens

    def _plane_modulus(self):
        from .body import plane_moduli

        return plane_moduli(self.material.youngs_modulus, self.material.poisson_ratio,
                            self.options.plane)[2]

    def _newton(self, a_mat, width, r_star, force, ep, mu):
        """Contact forces F and approach u of ``a_mat F + H(F) = mu u``, ``mu . F = force``."""
        m = a_mat.shape[0]
        k = np.zeros((m + 1, m + 1))
        k[:m, :m] = a_mat
        k[:m, m] = -mu
        k[m, :m] = mu
        rhs = np.zeros(m + 1)
        rhs[m] = force
        x = np.linalg.solve(k, rhs)
        fac = 4.0 / (math.pi * ep * width)
        a_ref = self.a_ref * mu
        for _ in range(50):
            f = np.maximum(x[:m], force * 1e-12)
            a = np.sqrt(8.0 * (f / width) * r_star / (math.pi * ep))
            log = np.log(a_ref / a)
            res = np.concatenate([a_mat @ f + fac * f * log - mu * x[m], [mu @ f - force]])
            jac = k.copy()
            jac[np.arange(m), np.arange(m)] += fac * (log - 0.5)
            dx = np.linalg.solve(jac, -res)
            x = x + dx
            if np.max(np.abs(dx[:m])) < 1e-13 * force:
                break
        return x[:m], x[m]
