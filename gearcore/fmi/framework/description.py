"""What pythonfmu 0.7 leaves out of modelDescription.xml, added from the declared variables.

UnitDefinitions with base-unit exponents, each Real's unit, min and max, the choices'
TypeDefinitions, start values written exactly, the bodies' empty output dependencies and
InitialUnknowns (docs/architecture.md, "pythonfmu workarounds").
"""

from __future__ import annotations

from xml.etree.ElementTree import Element, SubElement

from ...base.fields import enum_items
from .variables import UNITS


def complete(root: Element, variables, feedthrough: bool) -> Element:
    """Complete pythonfmu's model description ``root`` (in place) for ``variables``.

    Parameters
    ----------
    root : xml.etree.ElementTree.Element
        The ``fmiModelDescription`` element pythonfmu's ``Fmi2Slave.to_xml`` made.
    variables : sequence of gearcore.fmi.framework.variables.Var
        Every variable of the kind, in pythonfmu's order.
    feedthrough : bool
        True for a compliance, whose outputs follow its inputs at once; a body's outputs are
        states of its step and depend on no input directly.
    """
    used = sorted({v.unit for v in variables if v.type == "Real"})
    units = Element("UnitDefinitions")
    for u in used:
        el = SubElement(units, "Unit", name=u)
        SubElement(el, "BaseUnit", {k: str(e) for k, e in UNITS[u].items()})
    children = list(root)
    pos = next(i for i, c in enumerate(children) if c.tag == "CoSimulation") + 1
    root.insert(pos, units)
    # A choice is an Integer of a declared type listing its values, not an FMI Enumeration:
    # libcosim 0.11 ignores Enumeration variables (its SSP parameters never reach them)
    enums = {}
    for v in variables:
        if v.items and enums.setdefault(v.enum, v.items) != v.items:
            raise ValueError(f"{v.name}: type {v.enum} declared with other values {enums[v.enum]}")
    if enums:  # FMI 2.0: TypeDefinitions follows UnitDefinitions
        types = Element("TypeDefinitions")
        for name, items in sorted(enums.items()):
            simple = SubElement(types, "SimpleType", name=name, description=enum_items(items))
            SubElement(simple, "Integer", min="1", max=str(len(items)))
        root.insert(pos + 1, types)
    by_name = {v.name: v for v in variables}
    for sv in root.find("ModelVariables"):
        var = by_name[sv.get("name")]
        typed = sv[0]
        if var.items:
            typed.set("declaredType", var.enum)
        if var.type == "Real":
            typed.set("unit", var.unit)
            if typed.get("start") is not None:
                # pythonfmu writes 16 significant digits, which can round a start value
                # past its declared bound (90 deg as 1.570796326794897 > 1.5707963267948966)
                typed.set("start", repr(float(var.start)))
        if var.min is not None:
            typed.set("min", repr(float(var.min)) if var.type == "Real" else str(int(var.min)))
        if var.max is not None:
            typed.set("max", repr(float(var.max)) if var.type == "Real" else str(int(var.max)))
    structure = root.find("ModelStructure")
    outputs = structure.find("Outputs")
    if outputs is not None:
        if not feedthrough:
            # bodies: outputs are states of the step, not direct functions of inputs
            for unknown in outputs:
                unknown.set("dependencies", "")
        initial = SubElement(structure, "InitialUnknowns")
        for unknown in outputs:
            SubElement(initial, "Unknown", index=unknown.get("index"))
    return root

