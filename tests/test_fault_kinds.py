"""A fault kind is one class: defined at run time, it reaches every layer, and it must have an effect.

The kind defined here, "pitting", is written as a new kind in ``gearcore/stiffness/faults.py``
would be (docs/architecture.md, "Where changes go"): pits leave a share of the contact
length of its tooth, so the Hertz stiffness of that tooth's contacts falls in proportion
over the face it covers (seed 000's contact-loss model of a spall, spread over the flank).
Nothing else is changed, yet the TOML reader, its messages, the GearMesh FMU's fault slots,
the FMU parameters the SSP export writes and docs/parameters.md know the kind, and the
stiffness changes as its effect says (checked against a closed form, not the code's path).
"""

from __future__ import annotations

import dataclasses
import importlib
import math
import sys
from pathlib import Path

import numpy as np
import pytest

from gearcore.stiffness.model_fields import fault_kind_field

from gearcore.app import parameter_docs
from gearcore.dynamics.components import GearStage
from gearcore.base.errors import ParameterError
from gearcore.base.fields import Field, check_fields
from gearcore.fmi.interface import stage_parameters
from gearcore.stiffness.spec import parse_spec
from gearcore.stiffness import MeshStiffnessModel
from gearcore.stiffness.faults import (FACE_END, FACE_START, FAULT_TYPES, GEAR, TOOTH, ToothFault,
                                       fault_fields)

SLAVES = Path(__file__).resolve().parents[1] / "gearcore" / "fmi" / "slaves"
MM = 1e-3
E, NU = 206.8e9, 0.3            # seed 004 Table 2 steel
B = 15 * MM                     # seed 004 stage 2 face width
Z1 = 36                         # its pinion teeth
HERTZ = 4 * (1 - NU ** 2) / math.pi   # E L / k_h of a line contact (seed 000: k_h = pi E L / (4 (1 - nu^2)))

# seed 004 Table 2, second stage (examples/seed004_stage2_chipped.toml)
PAIR = {"kind": "spur", "teeth": [36, 90], "module_mm": 1.5, "pressure_angle_deg": 20.0,
        "face_width_mm": 15.0, "bore_radius_mm": [10.0, 15.0]}
MATERIAL = {"youngs_modulus_GPa": 206.8, "poisson_ratio": 0.3}

CONTACT_SHARE = Field("contact_share", "1", "share of the contact length the pits leave",
                      min=0.0, max=1.0, min_open=True, example=0.5)


@pytest.fixture
def pitting():
    """The kind "pitting", registered for one test (as defining it in faults.py would) and removed after."""
    assert "pitting" not in FAULT_TYPES

    @dataclasses.dataclass(frozen=True)
    class Pitting(ToothFault):
        """Pitted flank: the pits leave ``contact_share`` of the contact length of the tooth.

        Over the covered face width the Hertz stiffness of the tooth's contacts falls to
        that share; bending, shear, compression and foundation stay those of the healthy tooth.
        """

        gear: str
        tooth: int
        contact_share: float
        face_start: float = 0.0
        face_end: float | None = None

        kind = "pitting"
        FIELDS = (GEAR, TOOTH, CONTACT_SHARE, FACE_START, FACE_END)

        def __post_init__(self):
            check_fields(self, self.FIELDS)

        def effect(self, contact):
            cover, covered = self.covered_slices(contact.layout, contact.face_width)
            contact.scale_hertz(covered, 1.0 - cover[covered] * (1.0 - self.contact_share))

    try:
        yield Pitting
    finally:
        FAULT_TYPES.pop("pitting", None)


def _healthy():
    return parse_spec({"pair": PAIR, "material": MATERIAL})


def _spec(fault: dict, slices=None):
    data = {"pair": PAIR, "material": MATERIAL, "fault": [fault]}
    if slices is not None:
        data["stiffness"] = {"slices": slices}
    return parse_spec(data)


def test_the_toml_reader_takes_the_new_kind(pitting):
    spec = _spec({"kind": "pitting", "gear": "pinion", "tooth": 3, "contact_share": 0.4,
                  "face_end_mm": 7.5})
    assert spec.faults == (pitting("pinion", 3, 0.4, 0.0, 7.5 * MM),)


@pytest.mark.parametrize("fault, key, says", [
    ({"kind": "pitting", "contact_share": 1.5}, "fault[0].contact_share", "(0, 1]"),
    ({"kind": "pitting", "contact_share": 0.5, "depth_mm": 1.0}, "fault[0].depth_mm", "contact_share"),
    ({"kind": "pitting", "contact_share": 0.5, "face_end_mm": 20.0}, "fault[0].face_end_mm", "face width 15 mm"),
    ({"kind": "pits"}, "fault[0].kind", "'pitting'"),
])
def test_the_readers_messages_know_the_new_kind(pitting, fault, key, says):
    """One line naming the file key, the value and what is allowed, from the declaration."""
    with pytest.raises(ParameterError) as err:
        _spec(fault)
    assert err.value.name == key and says in err.value.allowed


def _fresh_gearmesh_slave(monkeypatch):
    """The GearMesh slave module imported anew, its variable table made anew: an FMU process
    imports it, and makes the table once (gearcore.fmi.framework.variables.shared), after the kinds are defined."""
    monkeypatch.syspath_prepend(str(SLAVES))
    tables = importlib.import_module("gearcore.fmi.framework.variables")._SHARED
    saved = sys.modules.pop("GearcoreGearMesh", None), tables.pop("GearMesh", None)
    try:
        return importlib.import_module("GearcoreGearMesh")
    finally:  # leave the other tests the module and the table they made
        sys.modules.pop("GearcoreGearMesh", None)
        tables.pop("GearMesh", None)
        for store, key, value in ((sys.modules, "GearcoreGearMesh", saved[0]), (tables, "GearMesh", saved[1])):
            if value is not None:
                store[key] = value


def test_the_fmu_fault_slots_and_the_ssp_parameters_carry_the_new_kind(pitting, monkeypatch):
    mesh = _fresh_gearmesh_slave(monkeypatch)
    variables = {v.name: v for v in mesh.GearcoreGearMesh.VARIABLES}
    for i in range(mesh.FAULT_SLOTS):
        kind = variables[f"fault[{i}].kind"]
        # an Integer choice: the new kind appends an item after the built-in ones
        n = len(fault_kind_field().choices)
        assert f"{n} pitting" in kind.description and kind.max == n
        share = variables[f"fault[{i}].contact_share"]
        assert (share.unit, share.min, share.max) == ("1", CONTACT_SHARE.fmu_min, 1.0)
        assert "[pitting]" in share.description

    fault = pitting("gear", 5, 0.25, 2 * MM, 9 * MM)
    spec = _healthy()
    stage = GearStage(MeshStiffnessModel(spec.pair, spec.material, [fault]), 0.294, 1.79, 1.21e-4, 3.89e-3)
    params = stage_parameters(stage)  # what the SSP export writes for the GearMesh FMU
    kinds = fault_kind_field()
    assert kinds.from_fmu(params["fault[0].kind"]) == "pitting" and params["fault[0].contact_share"] == 0.25
    assert all(kinds.from_fmu(params[f"fault[{i}].kind"]) == "none" for i in range(1, mesh.FAULT_SLOTS))

    slave = mesh.GearcoreGearMesh(instance_name="pitting")
    slave.values.update({k: v for k, v in params.items() if k.startswith("fault[")})
    assert slave._faults() == [fault]  # the FMU reads the slot back into the same fault


def test_the_parameter_docs_list_the_new_kind(pitting):
    text = parameter_docs.render()
    section = text.split('### `kind = "pitting"`: Pitting\n', 1)[1].split("\n### ", 1)[0]
    assert "Pitted flank: the pits leave ``contact_share``" in section
    assert "| `contact_share` | `fault[i].contact_share` | 1 | required | a number in (0, 1] |" in section
    assert "| `face_end_mm` | `fault[i].face_end` |" in section


def _pairs(spec):
    """Pair stiffness and pair numbers of the spec's curve, one pinion revolution."""
    ms = spec.model().compute(points_per_mesh=50)
    return ms.pair_stiffness, ms.pair_index


def test_the_new_kind_changes_the_stiffness_as_its_effect_says(pitting):
    """Whole face, one slice: 1/k = 1/k_healthy + (1/share - 1) h / (E b) on the pairs with tooth 0.

    The pair's compliance is the series sum h / (E b) + (structural and foundation terms)
    (seed 000, seed 004 eq. 8); pitting divides only the Hertz term by the share.
    """
    share = 0.4
    k, n = _pairs(_spec({"kind": "pitting", "gear": "pinion", "tooth": 0, "contact_share": share}))
    k_h, n_h = _pairs(_spec({"kind": "pitting", "gear": "pinion", "tooth": 0, "contact_share": 1.0}))
    assert np.array_equal(n, n_h)
    mine = (np.mod(n, Z1) == 0) & (k_h > 0)  # pairs of pinion tooth 0 in contact
    assert mine.any()
    expected = 1.0 / (1.0 / k_h[mine] + (1.0 / share - 1.0) * HERTZ / (E * B))
    # rounding only: the model sums the same three compliances in another order
    np.testing.assert_allclose(k[mine], expected, rtol=1e-12)
    assert np.array_equal(k[~mine], k_h[~mine])  # no other pair changes


def test_the_new_kind_acts_on_the_face_it_covers(pitting):
    """Pits over the first half of the face, two slices: the covered slice's Hertz term is
    divided by the share, the other slice is healthy.  A spur pair's slices are equal, each
    of stiffness E (b/2) / (h + C) with h + C = E b / k_healthy."""
    share = 0.5
    fault = {"kind": "pitting", "gear": "pinion", "tooth": 0, "contact_share": share, "face_end_mm": 7.5}
    k, n = _pairs(_spec(fault, slices=2))
    k_h, _ = _pairs(_spec({**fault, "contact_share": 1.0}, slices=2))
    mine = (np.mod(n, Z1) == 0) & (k_h > 0)
    compliance = E * B / k_h[mine]          # h + C of the healthy pair, normalised
    expected = E * (B / 2) * (1.0 / (compliance + (1.0 / share - 1.0) * HERTZ) + 1.0 / compliance)
    np.testing.assert_allclose(k[mine], expected, rtol=1e-12)  # rounding only, as above
    assert np.array_equal(k[~mine], k_h[~mine])


def test_a_kind_without_an_effect_cannot_be_defined_or_constructed():
    kinds = dict(FAULT_TYPES)
    with pytest.raises(TypeError, match="'hollow' .* has no effect on the stiffness: define effect"):
        @dataclasses.dataclass(frozen=True)
        class Hollow(ToothFault):
            gear: str
            tooth: int
            kind = "hollow"
            FIELDS = (GEAR, TOOTH)
    assert FAULT_TYPES == kinds

    class Base(ToothFault):  # a shared base without a kind is not registered ...
        FIELDS = (GEAR, TOOTH)
    assert FAULT_TYPES == kinds
    with pytest.raises(TypeError, match="abstract method"):  # ... and cannot be made either
        Base()


@pytest.mark.parametrize("name, body, says", [
    ("Table", {"kind": "table"}, "not 'none' or 'table'"),
    ("Crack2", {"kind": "crack"}, "already RootCrack"),
    ("Toothless", {"kind": "toothless", "FIELDS": (GEAR,)}, "must declare gear and tooth"),
    ("Clash", {"kind": "clash", "FIELDS": (GEAR, TOOTH, Field("depth", "m", "another depth"))},
     "declared twice differently"),
])
def test_a_kind_the_other_layers_could_not_use_is_refused(name, body, says):
    kinds = dict(FAULT_TYPES)
    namespace = {"FIELDS": (GEAR, TOOTH), "effect": lambda self, contact: None, **body}
    with pytest.raises(TypeError, match=says):
        type(name, (ToothFault,), namespace)
    assert FAULT_TYPES == kinds and fault_fields()


def _example(cls):
    return cls(**{f.name: (f.example if f.required else f.default) for f in cls.FIELDS})


@pytest.mark.parametrize("kind", list(FAULT_TYPES))
def test_every_kind_changes_the_stiffness_of_its_tooth(kind):
    """A kind whose effect does nothing would pass as healthy: each kind, at its FMU example
    values, lowers the stiffness of its tooth's pairs and leaves the others as they are."""
    spec = _healthy()
    fault = _example(FAULT_TYPES[kind])
    ms = MeshStiffnessModel(spec.pair, spec.material, [fault], slices=20).compute(points_per_mesh=50)
    healthy = MeshStiffnessModel(spec.pair, spec.material, [], slices=20).compute(points_per_mesh=50)
    mine = np.mod(ms.pair_index, ms.teeth[0 if fault.gear == "pinion" else 1]) == fault.tooth
    assert np.all(ms.pair_stiffness[mine] <= healthy.pair_stiffness[mine])
    assert np.any(ms.pair_stiffness[mine] < healthy.pair_stiffness[mine] * (1 - 1e-3))
    assert np.array_equal(ms.pair_stiffness[~mine], healthy.pair_stiffness[~mine])


def test_a_kind_without_face_fields_covers_the_whole_face():
    @dataclasses.dataclass(frozen=True)
    class Everywhere(ToothFault):
        gear: str
        tooth: int
        kind = "everywhere"
        FIELDS = (GEAR, TOOTH)

        def effect(self, contact):
            raise AssertionError("not evaluated here")

    try:
        fault = Everywhere("pinion", 0)
        assert fault.face_range(B) == (0.0, B) and not fault.varies_along_face(B)
    finally:
        FAULT_TYPES.pop("everywhere", None)


def test_the_finite_elements_refuse_a_kind_without_a_finite_element_form(pitting):
    """The new kind has no ``fe_geometry``: the FEM refuses it in one line naming the kind,
    where the potential-energy model takes it."""
    from gearcore.base.errors import ParameterError
    from gearcore.stiffness.fem import FemStiffnessModel

    spec = _healthy()
    fault = pitting("pinion", 0, 0.5)
    MeshStiffnessModel(spec.pair, spec.material, [fault])
    with pytest.raises(ParameterError) as err:
        FemStiffnessModel(spec.pair, spec.material, [fault], cache_dir=False)
    assert err.value.name == "fault[0].kind"
    assert "cannot represent fault kind 'pitting'" in str(err.value)
