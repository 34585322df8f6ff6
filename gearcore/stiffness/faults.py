"""Tooth faults, each on one chosen tooth of the pinion or the gear.

A fault acts on the slices of the face width it covers and changes the compliance of the
tooth pairs that involve its tooth.  Face positions are measured along the face width
from the end where the contact enters first (helical: the end whose slice reaches the
start of contact first; bevel: the inner end, the toe).

Each kind is one class deriving from :class:`ToothFault`: its parameters (``FIELDS``), its
geometry check (``check_on``) and its effect on the stiffness (``effect``).  Defining the
class registers it in :data:`FAULT_TYPES`, from which the file readers, the GearMesh FMU's
fault slots, the SSP parameter sets and docs/parameters.md take every kind; the stiffness
model (``gearcore.stiffness.mesh``) calls each fault's methods without knowing its kind.
"""

from __future__ import annotations

import abc
import math
from dataclasses import dataclass
from typing import ClassVar

try:
    import numpy as np
except ImportError:  # pragma: no cover - the declarations below still import (FMU variable
    np = None        # tables); the GearMesh FMU then reports the missing numpy by name

from ..base.errors import ParameterError, mm, require
from ..base.fields import Field, check_fields

GEAR_NAMES = ("pinion", "gear")
DEPTH_PROFILES = ("uniform", "linear", "parabolic")

# Fields several kinds share, declared once (gearcore.base.fields; docs/parameters.md).
GEAR = Field("gear", "1", "gear carrying the fault", type="String", default="pinion", choices=GEAR_NAMES)
TOOTH = Field("tooth", "1", "faulty tooth index (tooth 0 enters the mesh first)", type="Integer",
              default=0, min=0)
FACE_START = Field("face_start", "m", "start of the faulty part of the face width", default=0.0,
                   file_unit="mm", min=0.0)
FACE_END = Field("face_end", "m", "end of the faulty part of the face width (none: the far end)",
                 default=None, file_unit="mm", min=0.0, none_as=0.0)


def _check_face(fault) -> None:
    if fault.face_end is not None:
        require(fault.face_end > fault.face_start, "face_end", fault.face_end,
                f"must be > face_start ({mm(fault.face_start)})")


#: Every tooth-fault kind by its name: the file's ``kind``, the FMU's ``fault[i].kind``.
#: Filled by defining a :class:`ToothFault` subclass with a ``kind``; read it at use time.
FAULT_TYPES: dict = {}

#: Kind names taken by other things: an empty FMU fault slot and a tabulated stiffness.
_RESERVED_KINDS = ("none", "table")


@dataclass(frozen=True)
class FeGeometry:
    """What a fault does to a finite-element gear body and to its tooth's contacts.

    Attributes
    ----------
    cut : tuple or None
        (depth, angle): a straight cut of zero width from the loaded side's 30-deg fillet point
        into the tooth (a crack, as :class:`RootCrack` places it).
    top_radius : float or None
        The tooth ends at this radius (material above it removed).
    removed : bool
        The tooth is removed down to the root circle.
    lost_rolls : tuple or None
        (lo, hi): the faulty tooth has no contact where the contact's roll distance on its own
        involute lies in [lo, hi] (None: contact everywhere).
    """

    cut: tuple | None = None
    top_radius: float | None = None
    removed: bool = False
    lost_rolls: tuple | None = None

    @property
    def changes_body(self) -> bool:
        """The fault changes the body's mesh (else only its contacts)."""
        return self.cut is not None or self.top_radius is not None or self.removed


class ToothFault(abc.ABC):
    """A fault on one tooth: its parameters, its geometry check and its effect on the stiffness.

    A kind is a frozen dataclass deriving from this class, with

    - ``kind``, its name in files and FMUs, and ``FIELDS``, the declaration of its parameters
      (:class:`gearcore.base.fields.Field`, in the order of the dataclass fields; ``gear`` and
      ``tooth`` among them), checked by ``__post_init__`` through
      :func:`gearcore.base.fields.check_fields`;
    - :meth:`effect`, what it does to the stiffness (abstract: a kind without it cannot be
      defined, nor can it be constructed);
    - optionally :meth:`check_on` (its geometry check on the pair; by default: the tooth
      exists and the covered face lies on the face width), :meth:`prepare` (set-up once per
      stiffness model), :meth:`varies_along_face` and :meth:`fe_geometry`.

    Defining the class registers it in :data:`FAULT_TYPES`.  The stiffness model calls
    these methods on every fault without knowing its kind.

    Examples
    --------
    >>> from gearcore.stiffness.faults import FAULT_TYPES, ToothFault
    >>> FAULT_TYPES["crack"].__name__
    'RootCrack'
    >>> class Nothing(ToothFault):
    ...     kind = "nothing"
    ...     FIELDS = (GEAR, TOOTH)
    Traceback (most recent call last):
    ...
    TypeError: fault kind 'nothing' (Nothing) has no effect on the stiffness: define effect(contact)
    """

    kind: ClassVar[str]
    FIELDS: ClassVar[tuple] = ()

    def __init_subclass__(cls, **kwargs):
        super().__init_subclass__(**kwargs)
        if "kind" in cls.__dict__:  # a kind; a subclass without one is a shared base
            _register(cls)

    # --- what every kind has ---------------------------------------------------------
    @abc.abstractmethod
    def effect(self, contact) -> None:
        """Change the stiffness of the contacts of the faulty tooth.

        Parameters
        ----------
        contact : gearcore.stiffness.mesh.ToothContact
            The samples of one evaluation block in which the faulty tooth is in the mesh.  An
            effect changes, for the pairs that involve its tooth, one or more of the three
            things a slice's stiffness is built from: the structural compliance of the tooth
            (``contact.replace_structural``), the share of the contact that carries Hertz
            stiffness (``contact.scale_hertz``) and the share of the slice that carries load
            at all (``contact.scale_width``).
        """

    def check_on(self, model) -> None:
        """Refuse a fault that does not fit on the pair of ``model`` (a
        :class:`~gearcore.stiffness.mesh.MeshStiffnessModel`).

        The default checks that the tooth exists and that the covered part of the face lies
        on the face width; a kind with a size of its own extends it.
        """
        self.check_fits(model.face_width, model.teeth[model.gear_index(self)])

    def prepare(self, model):
        """What :meth:`effect` needs from the set-up of ``model``, computed once (default: nothing).

        The stiffness model hands the result back as ``contact.prepared``.
        """
        return None

    def fe_geometry(self, gear, pitch_roll: float) -> "FeGeometry":
        """The fault as geometry for the finite-element mesh stiffness (gearcore.stiffness.fem).

        A kind that has no finite-element form keeps this default, which refuses it by name.

        Parameters
        ----------
        gear : Gear
            The faulty gear's transverse geometry.
        pitch_roll : float
            Roll distance of the operating pitch point on its involute, m.
        """
        raise ParameterError("kind", self.kind, f"the finite-element method cannot represent "
                             f"fault kind {self.kind!r}")

    # --- the part of the face width the fault covers ---------------------------------
    def face_range(self, face_width: float) -> tuple:
        """Face positions (start, end) the fault covers, m: ``face_start`` to ``face_end``, the
        whole face for a kind without them."""
        start, end = getattr(self, "face_start", 0.0), getattr(self, "face_end", None)
        return float(start), float(face_width if end is None else end)

    def face_overlap(self, z_lo: np.ndarray, z_hi: np.ndarray, face_width: float) -> np.ndarray:
        """Fraction of each slice [z_lo, z_hi] covered by the fault."""
        a, b = self.face_range(face_width)
        cover = np.clip(np.minimum(z_hi, b) - np.maximum(z_lo, a), 0.0, None)
        return cover / (z_hi - z_lo)

    def covered_slices(self, layout, face_width: float) -> tuple:
        """The covered fraction of every slice of ``layout`` and the indices of those it touches."""
        cover = self.face_overlap(layout.z_lo, layout.z_hi, face_width)
        return cover, np.nonzero(cover > 0.0)[0]

    def varies_along_face(self, face_width: float) -> bool:
        """True if the fault changes along the face width (a spur pair then needs slices)."""
        a, e = self.face_range(face_width)
        return a > 0.0 or e < face_width * (1 - 1e-12)

    def check_fits(self, face_width: float, teeth: int) -> None:
        """Refuse a tooth index beyond ``teeth`` or a covered part beyond the face width."""
        require(self.tooth < teeth, "tooth", self.tooth,
                f"must be < {teeth}, the number of teeth of the {self.gear}")
        a, b = self.face_range(face_width)
        require(b <= face_width * (1 + 1e-9), "face_end", b,
                f"must be <= the face width {mm(face_width)}")
        require(a < face_width, "face_start", a, f"must be < the face width {mm(face_width)}")


def _register(cls) -> None:
    """Enter the kind ``cls`` in FAULT_TYPES, refusing one the rest of the code could not use."""
    kind = cls.__dict__["kind"]
    if not isinstance(kind, str) or not kind.isidentifier() or kind in _RESERVED_KINDS:
        raise TypeError(f"fault kind {kind!r} ({cls.__name__}): the kind must be a name, not "
                        f"{' or '.join(map(repr, _RESERVED_KINDS))}")
    missing = sorted(name for name in ToothFault.__abstractmethods__
                     if getattr(getattr(cls, name, None), "__isabstractmethod__", False))
    if missing:
        raise TypeError(f"fault kind {kind!r} ({cls.__name__}) has no effect on the stiffness: "
                        f"define {', '.join(m + '(contact)' for m in missing)}")
    names = [f.name for f in cls.FIELDS]
    if not {"gear", "tooth"} <= set(names):
        raise TypeError(f"fault kind {kind!r} ({cls.__name__}): FIELDS must declare gear and "
                        f"tooth (faults.GEAR, faults.TOOTH); it has {', '.join(names) or 'none'}")
    known = FAULT_TYPES.get(kind)
    if known is not None and (known.__module__, known.__qualname__) != (cls.__module__, cls.__qualname__):
        raise TypeError(f"fault kind {kind!r} ({cls.__name__}) is already {known.__qualname__} "
                        f"of {known.__module__}")
    FAULT_TYPES[kind] = cls
    try:
        fault_fields()
    except TypeError:
        if known is None:
            del FAULT_TYPES[kind]
        else:
            FAULT_TYPES[kind] = known
        raise


def fault_fields() -> dict:
    """Every fault field once (shared fields are one declaration), with the kinds using it."""
    out = {}
    for kind, cls in FAULT_TYPES.items():
        for f in cls.FIELDS:
            known, kinds = out.setdefault(f.name, (f, []))
            if known is not f:
                raise TypeError(f"fault field {f.name!r} declared twice differently ({kind})")
            kinds.append(kind)
    return out


@dataclass(frozen=True)
class RootCrack(ToothFault):
    """Tooth-root crack (seed 001 sec. 2, "Modeling Crack Faults").

    A straight crack starts on the loaded side at the point of the root fillet whose
    tangent makes 30 deg with the tooth centre line (the critical section of ISO 6336-3,
    where root cracks initiate) and runs into the tooth at ``angle`` to the centre line
    over ``depth``, toward the gear body for angles below 90 deg; its tip lies
    ``depth sin(angle)`` in from the surface.  The material beyond a line
    through the tip parallel to the centre line carries no load, reducing the area and
    the second moment of the sections in the bending and shear integrals (seed 001
    "dA_x = (h_c + h_x) dl, dI_x = (h_c + h_x)^3 dl / 12"; Chen & Shao 2011).  Hertz,
    axial compression and fillet foundation are unchanged, as in seed 001.

    Parameters
    ----------
    gear : {"pinion", "gear"}
    tooth : int
        Index of the cracked tooth (tooth 0 is the first to enter the mesh).
    depth : float
        Crack length q in m at its deepest.
    angle : float
        Angle to the tooth centre line, rad (pi/2: perpendicular to it).
    face_start, face_end : float
        Part of the face width the crack covers, m (``face_end=None``: to the far end).
    depth_profile : {"uniform", "linear", "parabolic"}
        Depth along the covered face: constant; falling linearly from ``depth`` at
        ``face_start`` to zero at ``face_end``; or parabolic front
        q(z) = depth sqrt((face_end - z) / (face_end - face_start)).
    """

    gear: str
    tooth: int
    depth: float
    angle: float = math.pi / 2
    face_start: float = 0.0
    face_end: float | None = None
    depth_profile: str = "uniform"

    kind: ClassVar[str] = "crack"
    FIELDS: ClassVar[tuple] = (
        GEAR, TOOTH,
        Field("depth", "m", "crack length q at its deepest", file_unit="mm", min=0.0, min_open=True,
              example=1e-3),
        Field("angle", "rad", "crack angle to the tooth centre line (90 deg: perpendicular to it)",
              default=math.pi / 2, file_unit="deg", min=math.radians(5.0), max=math.pi / 2),
        FACE_START, FACE_END,
        Field("depth_profile", "1", "crack depth along the covered face", type="String",
              default="uniform", choices=DEPTH_PROFILES),
    )

    def __post_init__(self):
        check_fields(self, self.FIELDS)
        _check_face(self)

    def depth_at(self, z: np.ndarray, face_width: float) -> np.ndarray:
        """Crack depth at face positions z (m); zero outside the covered part."""
        a, b = self.face_range(face_width)
        z = np.asarray(z, dtype=float)
        inside = (z >= a) & (z <= b)
        frac = np.clip((b - z) / (b - a), 0.0, 1.0)
        if self.depth_profile == "uniform":
            shape = np.ones_like(z)
        elif self.depth_profile == "linear":
            shape = frac
        else:
            shape = np.sqrt(frac)
        return np.where(inside, self.depth * shape, 0.0)

    def varies_along_face(self, face_width: float) -> bool:
        return super().varies_along_face(face_width) or self.depth_profile != "uniform"

    def check_on(self, model) -> None:
        """Refuse a crack that would cut through the whole root section.

        Faults are given in physical sizes, so the root is that of the smallest slice.
        """
        super().check_on(model)
        i = model.gear_index(self)
        root_half_thickness = model.sections_half_thickness(i) * model.smallest_scale
        inward = self.depth * math.sin(self.angle)
        require(inward < 2.0 * root_half_thickness * 0.98, "depth", self.depth,
                f"crack deeper than the tooth: at {math.degrees(self.angle):.4g} deg it must be "
                f"< {mm(2.0 * root_half_thickness * 0.98 / math.sin(self.angle))} "
                f"(root thickness {mm(2.0 * root_half_thickness)})")

    def prepare(self, model) -> tuple:
        """The slices the crack reaches and the cracked tooth's structural compliance in each,
        tabulated along the contact path: ``(slices, table)``, ``table[n]`` for ``slices[n]``."""
        i = model.gear_index(self)
        lay = model.layout
        q = self.depth_at(lay.z_mid, model.face_width)
        slices = np.nonzero(q > 0.0)[0]
        hq, uq = model.sections[i].crack_tip(q[slices] / lay.scale[slices], self.angle)
        # identical reference depths share one table (uniform cracks on spur/helical)
        _, first, inverse = np.unique(np.round(hq, 15), return_index=True, return_inverse=True)
        table = model.structural_compliance(i, crack_tip=(hq[first], uq[first]))
        return slices, table[inverse]

    def effect(self, contact) -> None:
        """The cracked tooth's bending and shear compliance replaces the healthy one."""
        contact.replace_structural(*contact.prepared)

    def fe_geometry(self, gear, pitch_roll: float) -> FeGeometry:
        """A cut of zero width along the crack's straight path; a crack of varying depth
        along the face is refused (each depth would need a body of its own)."""
        require(self.depth_profile == "uniform", "depth_profile", self.depth_profile,
                'the finite-element method cuts cracks of uniform depth only: use "uniform" '
                'or method = "pe"')
        return FeGeometry(cut=(self.depth, self.angle))


@dataclass(frozen=True)
class Spall(ToothFault):
    """Surface spall on the flank (seed 000, "Incorporating the Spalling Defect").

    The spall removes contact: slices whose contact point lies inside the spall lose the
    covered share of their contact length l, so the Hertz stiffness pi E l / (4 (1 - nu^2))
    falls with l_gb = l_0 - l_b while bending, shear, compression and foundation stay
    those of the healthy tooth (seed 000: "K_s = 1 / (1/K_b + 1/K_hb)").

    Seed 000's spall sizes A = 6 and 22 mm cannot lie along a 3 mm-module profile (the
    whole involute flank is about 6 mm long), so its "length" A is read as the extent
    along the face width (the length of the tooth) and its "width" B (2 mm) as the extent
    along the profile.  The keys name the directions to avoid the ambiguity.

    Parameters
    ----------
    gear, tooth
        As for :class:`RootCrack`.
    profile_extent : float
        Extent along the involute profile (arc length), m (seed 000's B).
    face_extent : float
        Extent along the face width, m (seed 000's A).
    profile_center : float
        Arc length along the involute from the operating pitch point to the spall centre,
        positive toward the tip, m (0: spall centred on the pitch line).
    face_center : float or None
        Face position of the spall centre, m (None: mid-face).
    """

    gear: str
    tooth: int
    profile_extent: float
    face_extent: float
    profile_center: float = 0.0
    face_center: float | None = None

    kind: ClassVar[str] = "spall"
    FIELDS: ClassVar[tuple] = (
        GEAR, TOOTH,
        Field("profile_extent", "m", "spall extent along the involute profile (seed 000's B)",
              file_unit="mm", min=0.0, min_open=True, example=2e-3),
        Field("face_extent", "m", "spall extent along the face width (seed 000's A)",
              file_unit="mm", min=0.0, min_open=True, example=5e-3),
        Field("profile_center", "m", "spall centre as involute arc length from the pitch point, "
              "+ toward the tip", default=0.0, file_unit="mm"),
        Field("face_center", "m", "spall centre along the face width (none: mid-face)",
              default=None, file_unit="mm", min=0.0, none_as=-1.0),
    )

    def __post_init__(self):
        check_fields(self, self.FIELDS)

    def face_range(self, face_width: float) -> tuple:
        c = 0.5 * face_width if self.face_center is None else float(self.face_center)
        return c - 0.5 * self.face_extent, c + 0.5 * self.face_extent

    def roll_range(self, base_radius: float, pitch_roll: float) -> tuple:
        """Roll distances (from the tooth's own base-circle tangency) the spall covers.

        Involute arc length from the base circle to roll distance s is s^2 / (2 r_b), so
        arc-length positions convert exactly to roll distances.
        """
        arc_pitch = pitch_roll ** 2 / (2.0 * base_radius)
        lo = arc_pitch + self.profile_center - 0.5 * self.profile_extent
        hi = arc_pitch + self.profile_center + 0.5 * self.profile_extent
        to_roll = lambda arc: math.sqrt(2.0 * base_radius * max(arc, 0.0))
        return to_roll(lo), to_roll(hi), lo, hi

    def check_on(self, model) -> None:
        """Refuse a spall that does not fit on the flank or the face width.

        Faults are given in physical sizes, so the flank is that of the smallest slice.
        """
        i = model.gear_index(self)
        g, smin = model.gear(i), model.smallest_scale
        teeth, face_width = model.teeth[i], model.face_width
        base_radius = g.base_radius * smin
        pitch_roll = model.pitch_roll(i) * smin
        form_roll = math.sqrt(max(g.form_radius ** 2 - g.base_radius ** 2, 0.0)) * smin
        tip_roll = math.sqrt(g.tip_radius ** 2 - g.base_radius ** 2) * smin
        require(self.tooth < teeth, "tooth", self.tooth,
                f"must be < {teeth}, the number of teeth of the {self.gear}")
        a, b = self.face_range(face_width)
        require(self.face_extent <= face_width * (1 + 1e-9), "face_extent", self.face_extent,
                f"spall larger than the flank: must be <= the face width {mm(face_width)}")
        require(a >= -1e-12 and b <= face_width * (1 + 1e-9), "face_center", self.face_center,
                f"puts the spall [{mm(a)}, {mm(b)}] outside the face [0, {mm(face_width)}]")
        arc = lambda s: s * s / (2.0 * base_radius)
        flank = arc(tip_roll) - arc(form_roll)
        require(self.profile_extent <= flank, "profile_extent", self.profile_extent,
                f"spall larger than the flank: the involute flank is {mm(flank)} long")
        _, _, lo, hi = self.roll_range(base_radius, pitch_roll)
        require(lo >= arc(form_roll) - 1e-12 and hi <= arc(tip_roll) + 1e-12, "profile_center",
                self.profile_center,
                f"puts the spall outside the involute flank: allowed centre from "
                f"{mm(arc(form_roll) - arc(pitch_roll) + 0.5 * self.profile_extent)} to "
                f"{mm(arc(tip_roll) - arc(pitch_roll) - 0.5 * self.profile_extent)}")

    def effect(self, contact) -> None:
        """The covered share of the contact inside the spall loses its Hertz stiffness."""
        cover, covered = self.covered_slices(contact.layout, contact.face_width)
        g, pitch = contact.gear, contact.pitch_roll
        lo, hi = np.empty(covered.size), np.empty(covered.size)
        for n, scale in enumerate(contact.layout.scale[covered]):
            a, b, _, _ = self.roll_range(g.base_radius * scale, pitch * scale)
            lo[n], hi[n] = a / scale, b / scale
        inside = contact.roll_share(covered, lo[None, None, :], hi[None, None, :])
        contact.scale_hertz(covered, 1.0 - cover[covered] * inside)

    def fe_geometry(self, gear, pitch_roll: float) -> FeGeometry:
        """Contact lost over the spall's extent along the profile (the body is whole)."""
        lo, hi, _, _ = self.roll_range(gear.base_radius, pitch_roll)
        return FeGeometry(lost_rolls=(lo, hi))


@dataclass(frozen=True)
class ToothBreakage(ToothFault):
    """A tooth broken off at the root over all or part of the face width.

    The covered slices carry no load at all (seed 002/003: "the fractured teeth did not
    make contact"; seed 004 broken tooth).  For a helical pair the neighbouring teeth
    stay in contact on other slices, so the total never drops to zero (seed 002).

    Parameters
    ----------
    gear, tooth
        As for :class:`RootCrack`.
    face_start, face_end : float
        Part of the face width that is broken off, m (``face_end=None``: to the far end).
    """

    gear: str
    tooth: int
    face_start: float = 0.0
    face_end: float | None = None

    kind: ClassVar[str] = "breakage"
    FIELDS: ClassVar[tuple] = (GEAR, TOOTH, FACE_START, FACE_END)

    def __post_init__(self):
        check_fields(self, self.FIELDS)
        _check_face(self)

    def effect(self, contact) -> None:
        """The covered share of each slice carries nothing."""
        cover, covered = self.covered_slices(contact.layout, contact.face_width)
        contact.scale_width(covered, 1.0 - cover[covered])

    def fe_geometry(self, gear, pitch_roll: float) -> FeGeometry:
        """The tooth removed down to the root circle; it has no contact."""
        return FeGeometry(removed=True, lost_rolls=(-math.inf, math.inf))


@dataclass(frozen=True)
class Chipping(ToothFault):
    """Part of the tooth tip chipped off (seed 004 sec. 3.3.1: one third of the tooth).

    Over the covered face width the tooth ends ``height`` below its tip circle: contact
    above that radius is lost (the pair carries nothing there), contact below it sees the
    healthy tooth, since material above the load point carries no bending moment.

    Parameters
    ----------
    gear, tooth
        As for :class:`RootCrack`.
    height : float
        Radial depth of the chip measured from the tip circle, m.
    face_start, face_end : float
        Part of the face width that is chipped, m (``face_end=None``: to the far end).
    """

    gear: str
    tooth: int
    height: float
    face_start: float = 0.0
    face_end: float | None = None

    kind: ClassVar[str] = "chipping"
    FIELDS: ClassVar[tuple] = (
        GEAR, TOOTH,
        Field("height", "m", "radial depth of the chip below the tip circle", file_unit="mm",
              min=0.0, min_open=True, example=1e-3, fraction_key="height_fraction"),
        FACE_START, FACE_END,
    )

    def __post_init__(self):
        check_fields(self, self.FIELDS)
        _check_face(self)

    def check_on(self, model) -> None:
        super().check_on(model)
        g = model.gear(model.gear_index(self))
        whole_depth = (g.tip_radius - g.root_radius) * model.smallest_scale
        require(self.height < whole_depth, "height", self.height,
                f"must be below the whole tooth depth {mm(whole_depth)} "
                "(a tooth chipped to the root is a breakage)")

    def effect(self, contact) -> None:
        """Over the covered share of each slice, contact above the chip's radius is lost."""
        cover, covered = self.covered_slices(contact.layout, contact.face_width)
        g = contact.gear
        r_chip = g.tip_radius - self.height / contact.layout.scale[covered]
        s_chip = np.sqrt(np.maximum(r_chip ** 2 - g.base_radius ** 2, 0.0))
        above = contact.roll_share(covered, s_chip[None, None, :], np.inf)
        contact.scale_width(covered, 1.0 - cover[covered] * above)

    def fe_geometry(self, gear, pitch_roll: float) -> FeGeometry:
        """The tooth cut at ``height`` below its tip circle; no contact above that radius."""
        top = gear.tip_radius - self.height
        roll = math.sqrt(max(top * top - gear.base_radius ** 2, 0.0))
        return FeGeometry(top_radius=top, lost_rolls=(roll, math.inf))
