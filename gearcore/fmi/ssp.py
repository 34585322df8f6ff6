"""Export a system scenario as an SSP 1.0 archive (System Structure and Parameterization).

The ``.ssp`` holds ``SystemStructure.ssd`` (the components with their FMUs, every
connector, the connections and inline parameter sets with the scenario's parameters and the
operating-point start values) and the FMUs under ``resources/``.  Other SSP tools (OSP's
libcosim, SSP-capable masters) can load it as it is.
"""

from __future__ import annotations

import zipfile
from pathlib import Path
from xml.dom.minidom import parseString
from xml.etree.ElementTree import Element, SubElement, tostring

from ..dynamics.reference import ReferenceModel
from ..dynamics.system import System
from .build import build_all
from .interface import COUPLINGS, KIND_OF, component_parameters, fmu_connections, initial_inputs, sensor_start

SSD = "http://ssp-standard.org/SSP1/SystemStructureDescription"
SSC = "http://ssp-standard.org/SSP1/SystemStructureCommon"
SSV = "http://ssp-standard.org/SSP1/SystemStructureParameterValues"
#: OMSimulator's vendor annotation schema (its own SSD export writes this namespace)
OMS = "https://raw.githubusercontent.com/OpenModelica/OMSimulator/master/schema/oms.xsd"
_FIXED_DATE = (1980, 1, 1, 0, 0, 0)


def typed_value(value) -> tuple:
    """(FMI type name, text) of a start value, as SSP and OSP files write it (Reals exactly)."""
    if isinstance(value, str):
        return "String", value
    if isinstance(value, bool):
        return "Boolean", str(value).lower()
    if isinstance(value, int):
        return "Integer", str(value)
    return "Real", repr(float(value))


def _value_element(parent, value):
    kind, text = typed_value(value)
    SubElement(parent, f"{{{SSV}}}{kind}", value=text)


#: Name of every component's parameter set: ecos applies the set of this name to each
#: component (libcosim applies every inline set it finds).
PARAMETER_SET = "initial"


def system_structure(system: System, fmu_dir, duration: float = 1.0, coupling: str = "compliance",
                     reference: ReferenceModel | None = None, sample_rate: float = 25600.0) -> bytes:
    """SystemStructure.ssd of ``system`` (UTF-8 XML).

    The parameter sets carry the scenario's parameters, the operating-point start state and
    every connected input's value at t = 0 (computed from the reference engine's operating
    point, no FMU is instantiated).  ``coupling`` as :func:`gearcore.fmi.interface.fmu_connections`.
    Components are listed GearMesh first, so the first FMU a host instantiates compiles or
    loads the shared numba kernel.  The bodies' sensor filters are set for ``sample_rate``.
    """
    import fmpy

    reference = ReferenceModel(system) if reference is None else reference
    inputs = initial_inputs(reference, coupling)
    root = Element(f"{{{SSD}}}SystemStructureDescription", {"version": "1.0", "name": system.name,
                                                             "generationTool": "gearcosim"})
    sysel = SubElement(root, f"{{{SSD}}}System", name=system.name, description=system.description)
    elements = SubElement(sysel, f"{{{SSD}}}Elements")
    descriptions = {}
    order = sorted(system.components, key=lambda n: (KIND_OF[type(system.components[n])] != "GearMesh",
                                                       list(system.components).index(n)))
    for name in order:
        comp = system.components[name]
        kind = KIND_OF[type(comp)]
        if kind not in descriptions:
            descriptions[kind] = fmpy.read_model_description(str(Path(fmu_dir) / f"Gearcore{kind}.fmu"))
        md = descriptions[kind]
        el = SubElement(elements, f"{{{SSD}}}Component", name=name, type="application/x-fmu-sharedlibrary",
                        source=f"resources/Gearcore{kind}.fmu")
        given = {**component_parameters(reference, name, comp), **inputs.get(name, {}),
                 **sensor_start(kind, sample_rate)}
        # A String parameter (a file name) is written only when it is not the FMU's start
        # value: OMSimulator 3.0 refuses every String connector and value with an error (it
        # applies the other parameters), so an unused file name would only add errors; a
        # used one it drops, and the FMU refuses to initialise without it (table.source)
        start = {v.name: v.start for v in md.modelVariables if v.type == "String"}
        given = {k: x for k, x in given.items() if not (k in start and x == (start[k] or ""))}
        cons = SubElement(el, f"{{{SSD}}}Connectors")
        for v in md.modelVariables:
            if v.type == "String" and v.name not in given:
                continue
            if v.causality in ("input", "output", "parameter"):
                c = SubElement(cons, f"{{{SSD}}}Connector", name=v.name, kind=v.causality)
                typ = {"Real": "Real", "Integer": "Integer", "Boolean": "Boolean", "String": "String"}[v.type]
                # units stay in each FMU's modelDescription (SSP would need ssd:Units for them)
                SubElement(c, f"{{{SSC}}}{typ}")
        bindings = SubElement(el, f"{{{SSD}}}ParameterBindings")
        binding = SubElement(bindings, f"{{{SSD}}}ParameterBinding")
        values = SubElement(binding, f"{{{SSD}}}ParameterValues")
        pset = SubElement(values, f"{{{SSV}}}ParameterSet", version="1.0", name=PARAMETER_SET)
        params = SubElement(pset, f"{{{SSV}}}Parameters")
        for key, value in given.items():
            _value_element(SubElement(params, f"{{{SSV}}}Parameter", name=key), value)
    connections = SubElement(sysel, f"{{{SSD}}}Connections")
    for src, sv, dst, dv, _ in fmu_connections(system, coupling):
        SubElement(connections, f"{{{SSD}}}Connection", startElement=src, startConnector=sv,
                   endElement=dst, endConnector=dv)
    # OMSimulator reads the system's type from its vendor annotation and refuses a system
    # without one ("[NewSystem] internal error"); a weakly coupled system with its fixed-step
    # master at the sampling step.  Other hosts skip annotations of types they do not know.
    note = SubElement(SubElement(sysel, f"{{{SSD}}}Annotations"), f"{{{SSC}}}Annotation", type="org.openmodelica")
    info = SubElement(SubElement(note, f"{{{OMS}}}Annotations"), f"{{{OMS}}}SimulationInformation")
    SubElement(info, f"{{{OMS}}}FixedStepMaster", description="oms-ma", stepSize=repr(1.0 / sample_rate),
               absoluteTolerance="0.0001", relativeTolerance="0.0001")
    SubElement(root, f"{{{SSD}}}DefaultExperiment", startTime="0.0", stopTime=repr(float(duration)))
    from xml.etree.ElementTree import register_namespace
    register_namespace("ssd", SSD)
    register_namespace("ssc", SSC)
    register_namespace("ssv", SSV)
    register_namespace("oms", OMS)
    return parseString(tostring(root, "UTF-8")).toprettyxml(encoding="UTF-8")


def export_ssp(system: System, out_path, fmu_dir, duration: float = 1.0, coupling: str = "compliance",
               reference: ReferenceModel | None = None, sample_rate: float = 25600.0) -> Path:
    """Write ``system`` as an SSP archive with its FMUs (built into ``fmu_dir`` if stale)."""
    from ..base.errors import ParameterError

    if coupling not in COUPLINGS:
        raise ParameterError("--coupling", coupling, f"must be one of {', '.join(COUPLINGS)}")
    build_all(fmu_dir)
    out = Path(out_path)
    ssd = system_structure(system, fmu_dir, duration, coupling, reference, sample_rate)
    kinds = sorted({KIND_OF[type(c)] for c in system.components.values()})
    from ..base.outputs import atomic_path

    # through a temporary file: a full disk leaves the previous archive, not half of one
    with atomic_path(out) as tmp, zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as zf:
        info = zipfile.ZipInfo("SystemStructure.ssd", date_time=_FIXED_DATE)
        info.compress_type = zipfile.ZIP_DEFLATED
        zf.writestr(info, ssd)
        for kind in kinds:
            fmu = Path(fmu_dir) / f"Gearcore{kind}.fmu"
            info = zipfile.ZipInfo(f"resources/{fmu.name}", date_time=_FIXED_DATE)
            info.compress_type = zipfile.ZIP_STORED
            zf.writestr(info, fmu.read_bytes())
    return out
