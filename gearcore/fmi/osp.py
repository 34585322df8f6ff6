"""Export a system scenario as an OSP system structure (``OspSystemStructure.xml``).

libcosim (Open Simulation Platform) loads this format natively
(``CosimExecution.from_osp_config_file``): one ``<Simulator>`` per component with its FMU and
initial values (the scenario's parameters, the operating-point start state and every
connected input's value at t = 0), the variable connections of the compliance coupling
(:func:`gearcore.fmi.interface.fmu_connections`) and the fixed-step algorithm at the base step.
The folder written holds the XML file and the FMUs it names.
"""

from __future__ import annotations

import os
import shutil
from pathlib import Path
from xml.dom.minidom import parseString
from xml.etree.ElementTree import Element, SubElement, tostring

from ..dynamics.reference import ReferenceModel
from ..dynamics.system import System
from ..base.errors import ParameterError
from .build import build_all
from .interface import COUPLINGS, KIND_OF, component_parameters, fmu_connections, initial_inputs, sensor_start
from .ssp import typed_value

OSP = "http://opensimulationplatform.com/MSMI/OSPSystemStructure"


def _initial_value(parent, name: str, value) -> None:
    iv = SubElement(parent, f"{{{OSP}}}InitialValue", variable=name)
    kind, text = typed_value(value)
    SubElement(iv, f"{{{OSP}}}{kind}", value=text)


def osp_system_structure(system: System, step: float = 1.0 / 25600, coupling: str = "compliance",
                         sample_rate: float = 25600.0, reference: ReferenceModel | None = None) -> bytes:
    """OspSystemStructure.xml of ``system`` (UTF-8), FMUs referenced as ``Gearcore<Kind>.fmu``
    beside it; the bodies' sensor filters set for ``sample_rate``."""
    if coupling not in COUPLINGS:
        raise ParameterError("--coupling", coupling, f"must be one of {', '.join(COUPLINGS)}")
    reference = ReferenceModel(system) if reference is None else reference
    inputs = initial_inputs(reference, coupling)
    root = Element(f"{{{OSP}}}OspSystemStructure", version="0.1")
    SubElement(root, f"{{{OSP}}}StartTime").text = "0.0"
    SubElement(root, f"{{{OSP}}}BaseStepSize").text = repr(float(step))
    SubElement(root, f"{{{OSP}}}Algorithm").text = "fixedStep"
    sims = SubElement(root, f"{{{OSP}}}Simulators")
    # GearMesh first: the first FMU a host instantiates compiles or loads the numba kernel
    order = sorted(system.components, key=lambda n: (KIND_OF[type(system.components[n])] != "GearMesh",
                                                     list(system.components).index(n)))
    for name in order:
        comp = system.components[name]
        kind = KIND_OF[type(comp)]
        el = SubElement(sims, f"{{{OSP}}}Simulator", name=name, source=f"Gearcore{kind}.fmu")
        values = {**component_parameters(reference, name, comp), **inputs.get(name, {}),
                  **sensor_start(kind, sample_rate)}
        ivs = SubElement(el, f"{{{OSP}}}InitialValues")
        for key, value in values.items():
            _initial_value(ivs, key, value)
    cons = SubElement(root, f"{{{OSP}}}Connections")
    for src, sv, dst, dv, _ in fmu_connections(system, coupling):
        vc = SubElement(cons, f"{{{OSP}}}VariableConnection")
        SubElement(vc, f"{{{OSP}}}Variable", simulator=src, name=sv)
        SubElement(vc, f"{{{OSP}}}Variable", simulator=dst, name=dv)
    from xml.etree.ElementTree import register_namespace
    register_namespace("", OSP)
    return parseString(tostring(root, "UTF-8")).toprettyxml(encoding="UTF-8")


def export_osp(system: System, out_dir, fmu_dir, step: float = 1.0 / 25600, coupling: str = "compliance",
               sample_rate: float = 25600.0) -> Path:
    """Write ``OspSystemStructure.xml`` and the FMUs it needs into ``out_dir``; returns the XML path."""
    build_all(fmu_dir)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    xml = osp_system_structure(system, step, coupling, sample_rate)
    from ..base.outputs import atomic_path

    for kind in sorted({KIND_OF[type(c)] for c in system.components.values()}):
        src, dst = Path(fmu_dir) / f"Gearcore{kind}.fmu", out / f"Gearcore{kind}.fmu"
        if dst.exists() and os.path.samefile(src, dst):  # --out is the FMU folder itself
            continue
        with atomic_path(dst) as tmp:
            shutil.copyfile(src, tmp)
    target = out / "OspSystemStructure.xml"
    with atomic_path(target) as tmp:
        tmp.write_bytes(xml)
    return target
