"""FMI 2.0 conformance of the five gearcore FMUs and reproducibility of their build.

Sources: FMI 2.0.4 standard (modelDescription.xml schema: UnitDefinitions/BaseUnit,
ModelStructure/InitialUnknowns, DefaultExperiment, documentation/ and
externalDependencies); FMPy's validator (fmpy.validation.validate_fmu).
"""

from __future__ import annotations

import re
import sys
import zipfile

import pytest
from fmpy import read_model_description
from fmpy.validation import validate_fmu

from gearcore.fmi.build import KINDS, build_fmu

# SI base-unit exponents of the unit symbols the FMUs use (BIPM SI brochure: N = kg m s^-2,
# Pa = N m^-2, J = N m; rad kept as its own base unit, as FMI 2.0 BaseUnit allows).
_SYMBOLS = {"kg": {"kg": 1}, "m": {"m": 1}, "s": {"s": 1}, "rad": {"rad": 1},
            "N": {"kg": 1, "m": 1, "s": -2}, "Pa": {"kg": 1, "m": -1, "s": -2},
            "J": {"kg": 1, "m": 2, "s": -2}, "Hz": {"s": -1}}
_BASE = ("kg", "m", "s", "A", "K", "mol", "cd", "rad")


def exponents(unit: str) -> dict:
    """Base-unit exponents of a unit string like 'N.m.s/rad' or 'm/s2' ('1': none)."""
    if unit == "1":
        return {}
    out: dict = {}
    for sign, part in zip((1, -1, -1, -1), unit.split("/")):
        for token in part.split("."):
            sym, power = re.fullmatch(r"([A-Za-z]+)(\d*)", token).groups()
            for base, e in _SYMBOLS[sym].items():
                out[base] = out.get(base, 0) + sign * e * int(power or 1)
    return {k: v for k, v in out.items() if v}


@pytest.mark.parametrize("kind", KINDS)
def test_the_only_binary_is_the_guarded_linux64_one(fmu_paths, kind):
    """No binary that nothing here runs: pythonfmu's win64 DLL (without the guard shim) is not
    shipped; the one binary is the guard shim, and the dependency file says so."""
    with zipfile.ZipFile(fmu_paths[kind]) as zf:
        names = zf.namelist()
        deps = zf.read("documentation/externalDependencies.txt").decode()
    binaries = [n for n in names if n.startswith("binaries/")]
    assert binaries == [f"binaries/linux64/Gearcore{kind}.so"]
    assert not [n for n in names if n.lower().endswith((".dll", ".dylib"))]
    assert "64-bit Linux (x86_64) only" in deps and "no Windows" in deps


@pytest.mark.parametrize("kind", KINDS)
def test_choices_are_integers_and_strings_only_file_names(fmu_paths, kind):
    """Every model-selecting parameter is an Integer of a declared type listing its values
    (every host applies Integers; OMSimulator drops Strings, libcosim 0.11 ignores
    Enumerations); the only String parameter left is the GearMesh's table file name."""
    md = read_model_description(str(fmu_paths[kind]))
    strings = [v.name for v in md.modelVariables if v.type == "String"]
    assert strings == (["table.file"] if kind == "GearMesh" else [])
    assert not [v.name for v in md.modelVariables if v.type == "Enumeration"]
    typed = [v for v in md.modelVariables if v.declaredType is not None]
    expected = {"GearMesh": {"kind", "dof", "table.source", "table.span", "stiffness.method",
                             "stiffness.foundation", "fem.load", "fem.plane",
                             *{f"fault[{i}].{f}" for i in range(8) for f in ("kind", "gear", "depth_profile")}},
                "Motor": {"law"}, "Load": {"law"}}.get(kind, set())
    assert {v.name for v in typed} == expected
    for v in typed:
        # the numbers 1..n, named in the description as "(1 spur, 2 helical, 3 bevel)"
        listed = v.description.rsplit("(", 1)[1].rstrip(")").split(", ")
        assert [p.split(" ", 1)[0] for p in listed] == [str(k) for k in range(1, len(listed) + 1)], v.name
        assert (v.type, v.min, v.max) == ("Integer", "1", str(len(listed))), v.name
        assert 1 <= int(v.start) <= len(listed), v.name


@pytest.mark.parametrize("kind", KINDS)
def test_fmpy_validate_fmu_finds_no_problem(fmu_paths, kind):
    assert validate_fmu(str(fmu_paths[kind])) == []


@pytest.mark.parametrize("kind", KINDS)
def test_model_description_is_complete(fmu_paths, kind):
    md = read_model_description(str(fmu_paths[kind]))
    # every variable documented
    missing = [v.name for v in md.modelVariables if not (v.description or "").strip()]
    assert missing == []
    # every Real has a unit declared in UnitDefinitions, with base-unit exponents that
    # match its symbol (dimensionless declared explicitly as "1" with an empty BaseUnit)
    units = {u.name: u for u in md.unitDefinitions}
    reals = [v for v in md.modelVariables if v.type == "Real"]
    assert all(v.unit for v in reals), [v.name for v in reals if not v.unit]
    for v in reals:
        assert v.unit in units, (v.name, v.unit)
    for name, u in units.items():
        assert u.baseUnit is not None, name
        got = {b: getattr(u.baseUnit, b) for b in _BASE if getattr(u.baseUnit, b, 0)}
        assert got == exponents(name), name
    if any(v.unit == "1" for v in reals):
        assert "1" in units
    # InitialUnknowns list every output (FMI 2.0 sec. 2.2.8: outputs are initial unknowns)
    outputs = {v.name for v in md.modelVariables if v.causality == "output"}
    assert outputs
    assert {u.variable.name for u in md.outputs} == outputs
    assert {u.variable.name for u in md.initialUnknowns} >= outputs
    # a default experiment for tools that run the FMU on its own
    assert md.defaultExperiment is not None
    assert md.defaultExperiment.stepSize is not None and float(md.defaultExperiment.stepSize) > 0


@pytest.mark.parametrize("kind", KINDS)
def test_state_capability_is_declared(fmu_paths, kind):
    # the slaves implement fmi2Get/SetFMUstate (gearcore/fmi/framework/slave.py; exercised in
    # test_fmu_lifecycle): a conforming master (libcosim) only uses them when declared
    assert read_model_description(str(fmu_paths[kind])).coSimulation.canGetAndSetFMUstate


@pytest.mark.parametrize("kind", KINDS)
def test_documentation_and_external_dependencies(fmu_paths, kind):
    with zipfile.ZipFile(fmu_paths[kind]) as zf:
        names = set(zf.namelist())
        assert "documentation/index.html" in names
        assert "documentation/externalDependencies.txt" in names
        deps = zf.read("documentation/externalDependencies.txt").decode()
        page = zf.read("documentation/index.html").decode()
    for package in ("numpy", "scipy", "numba"):
        assert package in deps
    # the Python that built the FMU is the one it starts in a host without Python
    assert f"Python {sys.version_info[0]}.{sys.version_info[1]} (the version that built the FMU)" in deps
    assert "GEARCOSIM_PYTHON_LIBRARY" in deps and "glibc" in deps and "libstdc++" in deps
    assert "GEARCOSIM_PYTHON_LIBRARY" in page and "resources/python.txt" in page
    md = read_model_description(str(fmu_paths[kind]))
    for v in md.modelVariables:  # the page documents every variable
        assert f"<code>{v.name}</code>" in page, v.name


def test_build_is_reproducible_and_skips_when_up_to_date(tmp_path):
    for kind in KINDS:
        first, built1 = build_fmu(kind, tmp_path / "a", force=True)
        second, built2 = build_fmu(kind, tmp_path / "b", force=True)
        assert built1 and built2
        assert first.read_bytes() == second.read_bytes(), kind
        again, built3 = build_fmu(kind, tmp_path / "a")
        assert again == first and built3 is False, kind
        assert again.read_bytes() == second.read_bytes()


@pytest.mark.parametrize("kind", KINDS)
def test_start_values_lie_within_the_declared_ranges(fmu_paths, kind):
    md = read_model_description(str(fmu_paths[kind]))
    for v in md.modelVariables:
        if v.start is None or v.type not in ("Real", "Integer"):
            continue
        x = float(v.start)
        assert v.min is None or x >= float(v.min), (v.name, x, v.min)
        assert v.max is None or x <= float(v.max), (v.name, x, v.max)


def test_fmus_bundle_one_gearcore_without_the_application_layer(fmu_paths):
    """Every FMU of a build carries the same gearcore modules (the union of what the slaves
    import), so FMUs loaded into one process in any order find every module they need; and
    none carries the CLI, plotting, report, master or builder."""
    bundles = {}
    for kind in KINDS:
        with zipfile.ZipFile(fmu_paths[kind]) as zf:
            bundles[kind] = {n for n in zf.namelist() if n.startswith("resources/gearcore/")}
    first = bundles[KINDS[0]]
    assert all(b == first for b in bundles.values())
    for module in ("app/cli.py", "app/plotting.py", "app/report.py", "fmi/master.py", "fmi/build.py", "fmi/ssp.py"):
        assert f"resources/gearcore/{module}" not in first
    for module in ("stiffness/model_fields.py", "dynamics/coupled.py", "base/fields.py", "fmi/interface.py"):
        assert f"resources/gearcore/{module}" in first
