"""Time-varying mesh stiffness of a gear pair by slicing and pair tracking.

Every tooth pair is followed through the mesh with exact involute kinematics: pair n
(pinion tooth n mod z_1 against gear tooth n mod z_2, numbered in the order they enter
the mesh) touches, in face slice i, at the roll distance from the pinion's base-circle
tangency point T_1

    s_n,i(theta) = s_A + r_b1 theta_v - n p_bt + phi_i,

where s_A is the start of contact, theta_v the pinion angle in the transverse plane of the
slice and phi_i the slice's phase: -z_i tan(beta_b) for a helical slice at face position z_i
(seed 000, slicing technique), zero for spur and straight-bevel slices.  A slice in contact
(s_A <= s <= s_E) is a spur tooth pair whose compliance is the series sum of Hertz,
bending, shear, axial and fillet-foundation terms of both teeth (seed 000 eq. K_spur;
seed 001 eq. 1/k_slice; seed 004 eq. 8).  Pairs and slices in contact act in parallel.

Straight bevel pairs use one virtual spur pair per slice (seed 001).  The slices are the
same tooth scaled by R_i / R_e, so their normalised compliances coincide and only the
fillet-foundation term (through the bore ratio) and the faults differ between slices.
The bevel mesh stiffness is referred to the line of action at the mean cone distance:
a slice of stiffness k_i acting at R_i contributes k_i (R_i / R_m)^2 to the torsional
stiffness seen at R_m; that differs from the plain sum of seed 001 by
(b / R_m)^2 / 12 (1.2 % for the seed 001 pair).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..base.errors import ParameterError, require
from ..geometry.bevel import BevelPair
from ..geometry.cylindrical import CylindricalPair
from .material import Material
from .energy import (ContactState, ToothSection, fillet_foundation_compliance,
                     hertz_compliance, structural_compliance)
from .faults import FAULT_TYPES
from .model_fields import MESH_PERIODS, POINTS_PER_MESH, SMOOTHING_SIGMA
from .tabulated import TabulatedStiffness, gwma

_TABLE_POINTS = 401
_CHUNK_ENTRIES = 1_500_000


@dataclass(frozen=True)
class SliceLayout:
    """The face width cut into slices.

    Attributes
    ----------
    z_lo, z_hi : ndarray
        Face positions of the slice edges, m.
    scale : ndarray
        Size of the slice's transverse section relative to the reference section (bevel:
        R_i / R_e; cylindrical: 1).
    phase : ndarray
        Roll-distance offset of the slice in the reference section, m.
    weight : ndarray
        Factor on the slice stiffness referring it to the pair's line of action.
    bore_ratio : ndarray
        h_fi = r_f / r_int per gear and slice, shape (2, n).
    """

    z_lo: np.ndarray
    z_hi: np.ndarray
    scale: np.ndarray
    phase: np.ndarray
    weight: np.ndarray
    bore_ratio: np.ndarray

    @property
    def width(self) -> np.ndarray:
        return self.z_hi - self.z_lo

    @property
    def z_mid(self) -> np.ndarray:
        return 0.5 * (self.z_lo + self.z_hi)

    @property
    def count(self) -> int:
        return self.z_lo.size


@dataclass(frozen=True)
class MeshStiffness:
    """Mesh stiffness along the line of action over whole revolutions.

    Attributes
    ----------
    pinion_angle : ndarray
        Pinion rotation, rad, from the start of contact of pair 0 (pinion tooth 0 with
        gear tooth 0) in the first slice; uniformly sampled, the end point excluded.
    stiffness : ndarray
        Mesh stiffness, N/m (with the faults).
    healthy_stiffness : ndarray
        The same pair without faults, N/m.
    pair_index : ndarray of int
        Tooth-pair number n of each tracked pair, shape (samples, pairs).
    pair_stiffness : ndarray
        Stiffness of each tracked pair, N/m, same shape (faults included).
    pair_contact_length : ndarray
        Healthy contact-line length of each tracked pair, m (seed 000's l_0(tau)).
    teeth : tuple
        (z_1, z_2).
    mesh_periods : int
        Number of mesh periods covered.
    contact_ratios : dict
        Transverse, axial and total contact ratios.
    faults : tuple
        Faults applied.
    source : str
        "potential energy", or "table <file>" when a tabulated curve replaced it.
    """

    pinion_angle: np.ndarray
    stiffness: np.ndarray
    healthy_stiffness: np.ndarray
    pair_index: np.ndarray
    pair_stiffness: np.ndarray
    pair_contact_length: np.ndarray
    teeth: tuple
    mesh_periods: int
    contact_ratios: dict
    faults: tuple = ()
    source: str = "potential energy"

    @property
    def mesh_period_angle(self) -> float:
        """Pinion angle of one mesh period, 2 pi / z_1."""
        return 2.0 * math.pi / self.teeth[0]

    @property
    def gear_angle(self) -> np.ndarray:
        """Gear rotation, rad: pinion angle z_1 / z_2."""
        return self.pinion_angle * self.teeth[0] / self.teeth[1]

    @property
    def points_per_mesh(self) -> int:
        return self.pinion_angle.size // self.mesh_periods

    @property
    def mean(self) -> float:
        return float(np.mean(self.stiffness))

    @property
    def minimum(self) -> float:
        return float(np.min(self.stiffness))

    @property
    def maximum(self) -> float:
        return float(np.max(self.stiffness))

    @property
    def fluctuation(self) -> float:
        """(max - min) / mean of the mesh stiffness."""
        return (self.maximum - self.minimum) / self.mean

    @property
    def has_faults(self) -> bool:
        return bool(self.faults) or self.source.startswith("table")

    def at(self, pinion_angle):
        """Mesh stiffness at arbitrary pinion angles (periodic linear interpolation), N/m."""
        period = self.pinion_angle.size * (self.pinion_angle[1] - self.pinion_angle[0])
        return np.interp(np.mod(pinion_angle, period), self.pinion_angle, self.stiffness,
                         period=period)

    def summary(self) -> str:
        cr = self.contact_ratios
        text = (f"mesh stiffness mean {self.mean:.4e} N/m, min {self.minimum:.4e} N/m, "
                f"max {self.maximum:.4e} N/m; contact ratio transverse "
                f"{cr['transverse']:.4f}, axial {cr['axial']:.4f}, total {cr['total']:.4f}")
        if self.has_faults:
            healthy = float(np.mean(self.healthy_stiffness))
            text += f"; healthy mean {healthy:.4e} N/m"
        return text

    def to_csv(self, path) -> None:
        """Write angle and stiffness columns (SI, unit in the column name)."""
        cols = [self.pinion_angle, self.gear_angle, self.stiffness]
        names = ["pinion_angle_rad", "gear_angle_rad", "mesh_stiffness_N_per_m"]
        if self.has_faults:
            cols.append(self.healthy_stiffness)
            names.append("healthy_mesh_stiffness_N_per_m")
        cols.append(np.count_nonzero(self.pair_stiffness > 0.0, axis=1))
        names.append("pairs_in_contact")
        data = np.column_stack(cols)
        from ..base.outputs import atomic_path

        with atomic_path(path) as tmp:
            np.savetxt(tmp, data, delimiter=",", header=",".join(names), comments="",
                       fmt=["%.10e"] * (len(names) - 1) + ["%d"])


class MeshStiffnessModel:
    """Potential-energy mesh stiffness of a spur, helical or straight bevel pair.

    Parameters
    ----------
    pair : CylindricalPair or BevelPair
        Geometry.
    material : Material
        Elastic constants of both gears.
    faults : sequence
        Tooth faults (any kind of ``gearcore.stiffness.faults.FAULT_TYPES``), or a single
        :class:`TabulatedStiffness` that replaces the computed curve (the potential-energy
        curve is still computed as the healthy reference).
    slices : int, optional
        Number of face-width slices.  Default: 100 for helical and bevel pairs (seed 001
        uses n = 100); 1 for a spur pair unless a fault covers only part of the face, then 100.
    fem : FemOptions, optional
        Compute the curve by finite elements instead (:mod:`gearcore.stiffness.fem`); the
        potential-energy tables stay the model's geometry (contact path, slices, checks).
    foundation : {"independent", "coupled"}
        "coupled": the tooth pairs in contact share each gear body's torsion
        (:func:`body_torsion_compliance`) instead of acting as independent springs.
    """

    def __init__(self, pair, material: Material | None = None, faults=(), slices: int | None = None,
                 fem=None, foundation: str = "independent"):
        self.pair = pair
        self.fem = fem
        require(foundation in ("independent", "coupled"), "foundation", foundation,
                'must be "independent" or "coupled"')
        self.foundation = foundation
        self.material = material or Material()
        faults = tuple(faults)
        tables = [f for f in faults if isinstance(f, TabulatedStiffness)]
        require(not tables or len(faults) == 1, "fault", f"{len(tables)} table(s) among "
                f"{len(faults)} faults", "a table replaces the whole curve: give it alone")
        self.table = tables[0] if tables else None
        self.faults = tuple(f for f in faults if not isinstance(f, TabulatedStiffness))
        self._check_kinds()
        self.is_bevel = isinstance(pair, BevelPair)
        require(self.is_bevel or isinstance(pair, CylindricalPair), "pair", type(pair).__name__,
                "must be a CylindricalPair or a BevelPair")
        self.ref = pair.virtual_pair if self.is_bevel else pair
        self.teeth = tuple(pair.teeth) if self.is_bevel else (pair.pinion.teeth, pair.gear.teeth)
        if not all(float(z).is_integer() for z in self.teeth):
            # A stand-alone virtual (Tredgold) pair has no whole revolution and no tooth
            # identity: curves then cover round(z_1) mesh periods and faults are refused.
            require(not faults, "fault", len(faults),
                    "tooth faults need whole tooth counts (a virtual pair has z = "
                    f"{self.teeth[0]:.4g}/{self.teeth[1]:.4g}); put them on the bevel pair")
            self.teeth = tuple(int(round(z)) for z in self.teeth)
        self.teeth = tuple(int(z) for z in self.teeth)
        self.face_width = pair.face_width
        if slices is None:
            slices = self._default_slices()
        require(isinstance(slices, (int, np.integer)) and not isinstance(slices, bool)
                and 1 <= slices <= 2000, "slices", slices, "must be an integer in [1, 2000]")
        self.layout = self._layout(int(slices))
        self.pair.check()
        self._check_faults()
        self._build_tables()
        if fem is not None:
            # the options build their model: the finite elements sit above this module
            require(callable(getattr(fem, "model", None)), "fem", type(fem).__name__,
                    "must be a gearcore.stiffness.fem.FemOptions")
            # refuses at once what the finite elements cannot represent
            # helical pairs: the same face slices as this model's layout
            self.fem_model = fem.model(pair, self.material, self.faults, self.layout.count)

    # --- set-up -------------------------------------------------------------------
    def _default_slices(self) -> int:
        if self.is_bevel or abs(self.ref.pinion.helix_angle) > 0.0:
            return 100
        b = self.face_width
        partial = any(f.varies_along_face(b) for f in self.faults)
        return 100 if partial else 1

    def _layout(self, n: int) -> SliceLayout:
        b = self.face_width
        edges = np.linspace(0.0, b, n + 1)
        z_lo, z_hi = edges[:-1], edges[1:]
        z_mid = 0.5 * (z_lo + z_hi)
        ref = self.ref
        if self.is_bevel:
            bev = self.pair
            cone = bev.inner_cone_distance + z_mid
            scale = cone / bev.outer_cone_distance
            phase = np.zeros(n)
            weight = (cone / bev.mean_cone_distance) ** 2
            ratio = np.empty((2, n))
            for i in range(2):
                rint = bev.bore_radius[i]
                rf = np.array([bev.root_radius_at(c, i) for c in cone])
                ratio[i] = rf / rint if rint > 0 else 7.0
        else:
            scale = np.ones(n)
            phase = -z_mid * math.tan(ref.base_helix_angle)
            weight = np.ones(n)
            ratio = np.empty((2, n))
            for i, g in enumerate((ref.pinion, ref.gear)):
                ratio[i] = g.root_radius / g.bore_radius if g.bore_radius > 0 else 7.0
        return SliceLayout(z_lo, z_hi, scale, phase, weight, ratio)

    def gear(self, i: int):
        """Geometry of gear i (0: pinion, 1: gear) in the reference transverse section."""
        return (self.ref.pinion, self.ref.gear)[i]

    def gear_index(self, fault) -> int:
        """0 for a fault on the pinion, 1 on the gear."""
        return 0 if fault.gear == "pinion" else 1

    @property
    def smallest_scale(self) -> float:
        """Size of the smallest slice's section relative to the reference section."""
        return float(self.layout.scale.min())

    def _check_kinds(self) -> None:
        for k, f in enumerate(self.faults):
            require(type(f) in FAULT_TYPES.values(), f"fault[{k}].kind", type(f).__name__,
                    f"must be a tooth fault: {', '.join(c.__name__ for c in FAULT_TYPES.values())}")

    def _check_faults(self) -> None:
        for k, f in enumerate(self.faults):
            try:
                f.check_on(self)
            except ParameterError as err:
                raise err.renamed(f"fault[{k}].{err.name}") from None

    def sections_half_thickness(self, i: int) -> float:
        """Half-thickness of gear i's tooth at the crack start (30-deg tangent point)."""
        return self.gear(i).critical_section_point()[0]

    def pitch_roll(self, i: int) -> float:
        """Roll distance of the operating pitch point on gear i's own involute."""
        g = self.gear(i)
        return g.base_radius * math.tan(self.ref.working_pressure_angle)

    def structural_compliance(self, i: int, crack_tip=None) -> np.ndarray:
        """Bending, shear and axial compliance of gear i's tooth along the contact path
        (normalised, E L / k), optionally with cracks (``energy.structural_compliance``)."""
        bnd, shr, axl = structural_compliance(self.sections[i], self.contacts[i],
                                              self.material.poisson_ratio, crack_tip=crack_tip)
        return bnd + shr + axl

    def _build_tables(self) -> None:
        ref = self.ref
        nu = self.material.poisson_ratio
        self.s_start = ref.contact_start
        self.s_end = ref.contact_end
        self.s_grid = np.linspace(self.s_start, self.s_end, _TABLE_POINTS)
        self.hertz = hertz_compliance(nu)
        r1, r2 = ref.contact_radii(self.s_grid)
        self.sections = (ToothSection(ref.pinion), ToothSection(ref.gear))
        self.contacts = (ContactState.on_involute(ref.pinion, r1),
                         ContactState.on_involute(ref.gear, r2))
        self.struct = []
        self.fillet = []
        for i in range(2):
            self.struct.append(self.structural_compliance(i))
            ratios = self.layout.bore_ratio[i]
            if np.allclose(ratios, ratios[0]):
                self.fillet.append(fillet_foundation_compliance(self.gear(i), self.contacts[i],
                                                                ratios[0]))
            else:
                self.fillet.append(fillet_foundation_compliance(
                    self.gear(i), self.contacts[i], ratios[:, None]))
        self._prepared = [f.prepare(self) for f in self.faults]

    # --- evaluation ---------------------------------------------------------------
    def _mesh_periods_default(self) -> int:
        gears = {f.gear for f in self.faults}
        z1, z2 = self.teeth
        if gears == {"gear"}:
            return z2
        if gears == {"pinion", "gear"}:
            return z1 * z2 // math.gcd(z1, z2)
        return z1

    def _lerp(self, table, idx, frac, slice_index=None):
        if table.ndim == 1:
            return table[idx] * (1.0 - frac) + table[idx + 1] * frac
        return table[slice_index, idx] * (1.0 - frac) + table[slice_index, idx + 1] * frac

    def compute(self, points_per_mesh: int = POINTS_PER_MESH.default, mesh_periods: int | None = None,
                smoothing_sigma: float = 0.0) -> MeshStiffness:
        """Mesh stiffness sampled uniformly in pinion angle over whole revolutions.

        Parameters
        ----------
        points_per_mesh : int
            Samples per mesh period (``POINTS_PER_MESH`` in gearcore.stiffness.model_fields).
        mesh_periods : int, optional
            Mesh periods to cover; default one revolution of the faulty gear (z_1 for a
            healthy pair or pinion faults, z_2 for gear faults, lcm(z_1, z_2) for both).
        smoothing_sigma : float
            Standard deviation, as a pinion angle in rad, of a Gaussian-weighted moving
            average applied to the final curve (seed 004 sec. 3.2); 0 leaves it as it is.
        """
        SMOOTHING_SIGMA.check(smoothing_sigma)
        POINTS_PER_MESH.check(points_per_mesh)
        if mesh_periods is None:
            mesh_periods = self._mesh_periods_default()
        MESH_PERIODS.check(mesh_periods)
        if self.fem is not None:
            require(self.table is None, "method", "fem", "a tabulated stiffness replaces the "
                    "computed curve: give the table or the finite-element method, not both")
            return self.fem_model.compute(int(points_per_mesh), int(mesh_periods), smoothing_sigma)
        z1, z2 = self.teeth
        n_samples = int(points_per_mesh) * int(mesh_periods)
        theta = np.arange(n_samples) * (2.0 * math.pi / z1) / points_per_mesh
        ref = self.ref
        pb = ref.transverse_base_pitch
        lay = self.layout
        n_pairs = int(math.floor((self.s_end - self.s_start - lay.phase.min()) / pb)) + 2
        chunk = max(1, _CHUNK_ENTRIES // (n_pairs * lay.count))
        out = [np.empty((n_samples, n_pairs)) for _ in range(3)]
        pair_index = np.empty((n_samples, n_pairs), dtype=np.int64)
        for lo in range(0, n_samples, chunk):
            hi = min(n_samples, lo + chunk)
            res = self._evaluate(theta[lo:hi], n_pairs)
            for arr, part in zip(out, res[:3]):
                arr[lo:hi] = part
            pair_index[lo:hi] = res[3]
        pair_k, pair_k_healthy, pair_len = out
        cr = {"transverse": self.pair.transverse_contact_ratio,
              "axial": self.pair.axial_contact_ratio, "total": self.pair.total_contact_ratio}
        if self.foundation == "coupled":
            c_t = sum(body_torsion_compliance(g, self.material, self.face_width)
                      for g in (ref.pinion, ref.gear))
            pair_k = _share_body(pair_k, c_t)
            pair_k_healthy = _share_body(pair_k_healthy, c_t)
        total = pair_k.sum(axis=1)
        healthy = pair_k_healthy.sum(axis=1)
        source = "potential energy" + (" (coupled foundations)" if self.foundation == "coupled" else "")
        if self.table is not None:
            # the pair arrays stay those of the potential-energy model
            total = self.table.resample(theta, z1)
            source = f"table {self.table.source}"
        if smoothing_sigma > 0.0:
            step = float(theta[1] - theta[0])
            periodic = True
            total = gwma(total, smoothing_sigma / step, periodic)
            healthy = gwma(healthy, smoothing_sigma / step, periodic)
        return MeshStiffness(theta, total, healthy, pair_index, pair_k, pair_len, (z1, z2),
                             int(mesh_periods), cr, self.faults, source)

    def _evaluate(self, theta, n_pairs):
        ref = self.ref
        lay = self.layout
        pb = ref.transverse_base_pitch
        rb1 = ref.pinion.base_radius
        theta_v = theta * (math.cos(self.pair.pitch_cone_angles[0]) if self.is_bevel else 1.0)
        travel = rb1 * theta_v
        n0 = np.floor(travel / pb + 1e-12).astype(np.int64)
        j = np.arange(n_pairs)
        pair_n = n0[:, None] - j[None, :]
        s = (self.s_start + (travel - n0 * pb))[:, None, None] + (j * pb)[None, :, None] \
            + lay.phase[None, None, :]
        # Share of each slice in contact: across a helical slice the roll varies by
        # dz tan(beta_b), so a slice enters and leaves the contact zone gradually; this
        # keeps the curve free of slice-count ripple and the contact length exact.
        half = (0.5 * lay.width * math.tan(ref.base_helix_angle) / lay.scale)[None, None, :]
        in_contact = _interval_share(s, half, self.s_start, self.s_end)
        pos = (np.clip(s, self.s_start, self.s_end) - self.s_start) / (self.s_grid[1] - self.s_grid[0])
        idx = np.minimum(pos.astype(np.int64), _TABLE_POINTS - 2)
        frac = pos - idx
        sl = np.broadcast_to(np.arange(lay.count)[None, None, :], s.shape)
        comp = [self._lerp(self.struct[i], idx, frac) + self._lerp(self.fillet[i], idx, frac, sl)
                for i in range(2)]
        scale_k = self.material.youngs_modulus * lay.width * lay.weight  # per slice
        healthy = in_contact * scale_k / (self.hertz + comp[0] + comp[1])
        contact_len = (in_contact * (lay.width / math.cos(ref.base_helix_angle))).sum(axis=2)
        if not self.faults:
            pk = healthy.sum(axis=2)
            return pk, pk, contact_len, pair_n
        hertz_share = np.ones_like(s)
        width_share = np.ones_like(s)
        teeth_of = (np.mod(pair_n, self.teeth[0]), np.mod(pair_n, self.teeth[1]))
        lt = ref.line_of_action_length
        for f, prepared in zip(self.faults, self._prepared):
            gi = self.gear_index(f)
            pair_hit = teeth_of[gi] == f.tooth
            rows = np.nonzero(pair_hit.any(axis=1))[0]  # samples where the faulty tooth is tracked
            if rows.size == 0:
                continue
            own_roll = s[rows] if gi == 0 else lt - s[rows]
            f.effect(ToothContact(self, gi, prepared, rows, pair_hit[rows][:, :, None], own_roll,
                                  half, idx[rows], frac[rows], comp[gi], hertz_share, width_share))
        total = self.hertz * np.where(hertz_share > 0, 1.0 / np.where(hertz_share > 0, hertz_share, 1.0), np.inf) \
            + comp[0] + comp[1]
        faulty = in_contact * width_share * scale_k / total
        return faulty.sum(axis=2), healthy.sum(axis=2), contact_len, pair_n


def body_torsion_compliance(gear, material, face_width: float) -> float:
    """Compliance along the line of action of a gear body's torsion between bore and root.

    An annulus r_int <= r <= r_f of thickness b twisted by a torque M carries the shear
    tau = M / (2 pi r^2 b) and turns its rim by M / (4 pi G b) (1/r_int^2 - 1/r_f^2)
    (Timoshenko & Goodier, sec. 32); a mesh force F = M / r_b then moves the contact by
    r_b^2 / (4 pi G b) (1/r_int^2 - 1/r_f^2) F.  A gear without a bore is taken with the
    potential-energy model's default ratio r_f / r_int = 7.
    """
    rf = gear.root_radius
    ri = gear.bore_radius if gear.bore_radius > 0 else rf / 7.0
    return gear.base_radius ** 2 / (4.0 * math.pi * material.shear_modulus * face_width) \
        * (1.0 / ri ** 2 - 1.0 / rf ** 2)


def _share_body(pair_k, c_t):
    """Pair stiffnesses when the pairs in contact share the body compliance c_t.

    Every pair's own compliance 1/k_j already holds its body's torsion under its own load
    (the fillet-foundation term); under the other pairs' loads the body turns too, so by
    compatibility, with F the pair forces and u the common approach,
    (diag(1/k) + c_t (J - I)) F = u 1; the pair stiffnesses become F_j / u.
    """
    k = np.asarray(pair_k, dtype=float)
    on = k > 0.0
    n = k.shape[1]
    eye = np.eye(n, dtype=bool)
    c = np.where(on[:, :, None] & on[:, None, :], c_t, 0.0)
    c = np.where(eye[None], np.where(on, 1.0 / np.where(on, k, 1.0), 1.0)[:, :, None], c)
    f = np.linalg.solve(c, on.astype(float)[:, :, None])[:, :, 0]
    return np.where(on, f, 0.0)


class ToothContact:
    """The contacts of one faulty tooth over a block of samples, and what its fault may change.

    The model builds one for each fault and block and passes it to the fault's
    :meth:`~gearcore.stiffness.faults.ToothFault.effect`.  Slice i of a tooth pair in contact
    has the stiffness

        k_i = w_i E b_i g_i / (h / s_i + C_pinion,i + C_gear,i),

    with the slice width b_i, its weight g_i (``SliceLayout.weight``), the normalised Hertz
    compliance h, the normalised tooth compliances C (structural: bending, shear and axial;
    plus the fillet foundation), the width share w_i (the part of the slice that carries
    load) and the Hertz share s_i (the part of the contact that keeps its Hertz stiffness;
    0: the slice carries nothing), both 1 for a healthy pair.  An effect changes them for
    the pairs that involve its tooth only; arrays have the shape (samples of the block,
    pairs, slices).

    Attributes
    ----------
    model : MeshStiffnessModel
        The model asking (its ``layout``, ``face_width``, ``gear(i)``, ...).
    gear_index : int
        0 if the faulty tooth is the pinion's, 1 if the gear's.
    gear : object
        Geometry of that gear in the reference section (radii, base radius).
    pitch_roll : float
        Roll distance of the operating pitch point on the faulty tooth's involute, m.
    prepared : object
        What the fault's ``prepare`` returned at set-up.
    """

    def __init__(self, model, gear_index, prepared, rows, hit, own_roll, half, idx, frac,
                 compliance, hertz_share, width_share):
        self.model = model
        self.gear_index = gear_index
        self.gear = model.gear(gear_index)
        self.pitch_roll = model.pitch_roll(gear_index)
        self.prepared = prepared
        self._rows = rows
        self._hit = hit
        self._own_roll = own_roll
        self._half = half
        self._idx = idx
        self._frac = frac
        self._compliance = compliance
        self._hertz_share = hertz_share
        self._width_share = width_share

    @property
    def layout(self) -> SliceLayout:
        return self.model.layout

    @property
    def face_width(self) -> float:
        return self.model.face_width

    def roll_share(self, slices, lo, hi) -> np.ndarray:
        """Share of each contact of the given slices lying between roll distances lo and hi
        on the faulty tooth's own involute (from its base-circle tangency point, in the
        reference section), m; lo and hi broadcast against (samples, pairs, slices)."""
        return _interval_share(self._own_roll[:, :, slices], self._half[:, :, slices], lo, hi)

    def _scale(self, share, slices, factor) -> None:
        part = share[self._rows]
        part[:, :, slices] *= np.where(self._hit > 0, factor, 1.0)
        share[self._rows] = part

    def scale_hertz(self, slices, factor) -> None:
        """Multiply the Hertz share of the faulty tooth's contacts in ``slices`` by ``factor``."""
        self._scale(self._hertz_share, slices, factor)

    def scale_width(self, slices, factor) -> None:
        """Multiply the width share of the faulty tooth's contacts in ``slices`` by ``factor``."""
        self._scale(self._width_share, slices, factor)

    def replace_structural(self, slices, table) -> None:
        """Give the faulty tooth in ``slices`` the structural compliance ``table`` (one row per
        slice, tabulated like ``model.struct`` along the contact path); its fillet foundation
        stays."""
        idx, frac = self._idx[:, :, slices], self._frac[:, :, slices]
        model = self.model
        which = np.broadcast_to(np.arange(slices.size)[None, None, :], idx.shape)
        own = np.broadcast_to(np.asarray(slices)[None, None, :], idx.shape)
        replaced = model._lerp(table, idx, frac, which) \
            + model._lerp(model.fillet[self.gear_index], idx, frac, own)
        c = self._compliance[self._rows]
        c[:, :, slices] = np.where(self._hit > 0, replaced, c[:, :, slices])
        self._compliance[self._rows] = c


def _interval_share(s, half, lo, hi):
    """Share of the roll interval [s - half, s + half] of a slice inside [lo, hi].

    Across a helical slice of width dz the roll distance varies by dz tan(beta_b), so a
    slice enters and leaves a zone (the contact zone, a spall, a chip) gradually; using
    that share keeps the curve free of slice-count ripple and the contact length exact.
    For spur and bevel slices (half = 0) it is the indicator of lo <= s <= hi.
    """
    half = np.asarray(half, dtype=float)
    if np.all(half <= 0.0):
        return ((s >= lo - 1e-15) & (s <= hi + 1e-15)).astype(float)
    safe = np.where(half > 0.0, half, 1.0)
    share = (np.minimum(s + half, hi) - np.maximum(s - half, lo)) / (2.0 * safe)
    point = ((s >= lo - 1e-15) & (s <= hi + 1e-15)).astype(float)
    return np.where(half > 0.0, np.clip(share, 0.0, 1.0), point)


def mesh_stiffness(pair, material=None, faults=(), slices=None, points_per_mesh=50,
                   mesh_periods=None, smoothing_sigma=0.0, foundation="independent") -> MeshStiffness:
    """Convenience wrapper: build a :class:`MeshStiffnessModel` and compute its curve.

    Examples
    --------
    Seed 004's second stage (36/90, module 1.5 mm, 15 mm face), healthy and with a 1 mm root
    crack on pinion tooth 0; the curve covers one pinion revolution, 50 points per mesh:

    >>> from gearcore.geometry import CylindricalPair
    >>> from gearcore.stiffness.material import Material
    >>> from gearcore.stiffness import RootCrack, mesh_stiffness
    >>> pair = CylindricalPair.from_teeth((36, 90), 1.5e-3, 15e-3, bore_radius=(10e-3, 15e-3))
    >>> healthy = mesh_stiffness(pair, Material(206.8e9, 0.3))
    >>> f"{healthy.mean:.3e} N/m over {healthy.mesh_periods} mesh periods"
    '2.841e+08 N/m over 36 mesh periods'
    >>> cracked = mesh_stiffness(pair, Material(206.8e9, 0.3), [RootCrack("pinion", 0, 1e-3)])
    >>> bool(cracked.minimum < healthy.minimum)
    True
    """
    return MeshStiffnessModel(pair, material, faults, slices, foundation=foundation).compute(
        points_per_mesh, mesh_periods, smoothing_sigma)
