"""A System as an SSP 1.0 package, and back.

    path = write_ssp(system, fmus, "out/drivetrain.ssp")
    read_ssp(path) == check_system(system, read_model_descriptions(fmus))

The package is a zip of SystemStructure.ssd and resources/<FMU>.fmu (one file per distinct
FMU: the two fans share FanLoad.fmu). The SSD has, per component, its connectors (kind, type,
unit: the parameters it sets, its connected and fixed inputs, its connected outputs), one
ParameterBinding with an inline parameter set named after the scenario (the parameters and the
fixed inputs' values: libcosim applies a component's first set, ecos only the set it is told,
`EcosSimulation(step, ssp_path=...).init(parameter_set=system.scenario)`), the connections,
the units (ssc:Units, from the FMUs' UnitDefinitions) and a DefaultExperiment (0 to the
scenario's duration) whose OSP annotation gives the step to libcosim. What SSP has no element
for (the statistics window, the scenario, each component's kind and model file) is kept in
annotations of type org.crossgeartrain.cosim, so read_ssp gives back the same System.

The XML is written with lxml and validated against the SSP 1.0 schema (the normative XSDs that
fmpy ships in fmpy/ssp/schema); pyssp-standard 0.9.1 was measured to write DefaultExperiment
before Units (invalid against its own bundled 1.0 schema) and to fail on a Real parameter
without a unit, so it is used only to read our files back in the tests. The prefixes ssd, ssc
and ssv are the conventional ones: ecos (ecospy) matches elements by prefixed name.
"""
from __future__ import annotations

import functools
import zipfile
from pathlib import Path
from typing import Mapping, Optional

from lxml import etree

from fmu_src.crossgear_core import variables

from harness.cosim.checks import check_system
from harness.cosim.system import (
    Component, Connection, FixedInput, Parameter, System,
    fmu_file_names, format_value, parse_value, read_model_descriptions,
)

SSD_FILE = "SystemStructure.ssd"
RESOURCES = "resources"
FMU_TYPE = "application/x-fmu-sharedlibrary"
NS = {
    "ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
    "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
    "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues",
}
OSP_NS = "http://opensimulationplatform.com/SSP/OSPAnnotations"
OSP_ANNOTATION = "com.opensimulationplatform"
CG_NS = "urn:crossgeartrain:cosim:1"
CG_ANNOTATION = "org.crossgeartrain.cosim"
BASE_UNITS = ("kg", "m", "s", "A", "K", "mol", "cd", "rad")


class SspError(ValueError):
    """An SSD that is not valid SSP 1.0, or not one written by write_ssp."""


def _q(prefix: str, tag: str) -> str:
    return f"{{{NS[prefix]}}}{tag}"


# ---- writing ----------------------------------------------------------------------------------

def write_ssp(system: System, fmus: Mapping[str, str | Path], path: str | Path) -> Path:
    """PATH (an .ssp zip) for `system` with its FMUs, checked against them first."""
    descriptions = read_model_descriptions(fmus)
    system = check_system(system, descriptions)
    files = fmu_file_names(fmus)
    xml = etree.tostring(_ssd(system, files, descriptions), pretty_print=True,
                         xml_declaration=True, encoding="UTF-8")
    validate_ssd(xml)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.tmp")
    try:
        with zipfile.ZipFile(tmp, "w", compression=zipfile.ZIP_DEFLATED) as z:
            z.writestr(SSD_FILE, xml)
            written = set()
            for component, name in files.items():
                if name not in written:
                    z.write(fmus[component], f"{RESOURCES}/{name}")
                    written.add(name)
        tmp.replace(path)
    finally:
        tmp.unlink(missing_ok=True)
    return path


def _ssd(system: System, files: Mapping[str, str], descriptions) -> etree._Element:
    # every namespace declared here: libcosim's parser (boost property_tree) iterates the
    # children of osp:Algorithm and takes an xmlns attribute there for an unknown algorithm
    root = etree.Element(_q("ssd", "SystemStructureDescription"),
                         nsmap={**NS, "osp": OSP_NS, "cg": CG_NS}, version="1.0",
                         name=system.name, generationTool="crossgeartrain harness.cosim")
    sys_el = etree.SubElement(root, _q("ssd", "System"), name=system.name)
    if system.description:
        sys_el.set("description", system.description)
    elements = etree.SubElement(sys_el, _q("ssd", "Elements"))
    for c in system.components:
        elements.append(_component(system, c, files[c.name]))
    if system.connections:
        connections = etree.SubElement(sys_el, _q("ssd", "Connections"))
        for conn in system.connections:
            etree.SubElement(connections, _q("ssd", "Connection"),
                             startElement=conn.source_component,
                             startConnector=conn.source_variable,
                             endElement=conn.target_component,
                             endConnector=conn.target_variable)
    _annotation(sys_el, CG_ANNOTATION, f"{{{CG_NS}}}System", {
        "step": repr(system.step), "window": repr(system.window),
        "scenario": system.scenario, "scenarios": " ".join(system.scenarios)})
    units = _units_used(system)
    if units:
        units_el = etree.SubElement(root, _q("ssd", "Units"))
        definitions = _unit_definitions(descriptions)
        for unit in units:
            if unit not in definitions:
                raise SspError(f"unit {unit!r}: no FMU defines it (UnitDefinitions) and "
                               "CrossGearTrain's variable table has no such unit")
            u = etree.SubElement(units_el, _q("ssc", "Unit"), name=unit)
            etree.SubElement(u, _q("ssc", "BaseUnit"), definitions[unit])
    experiment = etree.SubElement(root, _q("ssd", "DefaultExperiment"), startTime="0.0",
                                  stopTime=repr(system.duration))
    algorithm = etree.Element(f"{{{OSP_NS}}}Algorithm")
    etree.SubElement(algorithm, f"{{{OSP_NS}}}FixedStepAlgorithm",
                     baseStepSize=repr(system.step))
    annotations = etree.SubElement(experiment, _q("ssd", "Annotations"))
    etree.SubElement(annotations, _q("ssc", "Annotation"), type=OSP_ANNOTATION).append(algorithm)
    return root


def _connectors(system: System, c: Component) -> list[tuple[str, str, str, Optional[str]]]:
    """(name, kind, type, unit) of a component's connectors: its parameters, its connected and
    fixed inputs, its connected outputs, each once, in the system's order."""
    out: dict[str, tuple] = {}
    for p in c.parameters:
        out.setdefault(p.name, (p.name, p.causality, p.type, p.unit))
    for conn in system.connections:
        if conn.target_component == c.name:
            out.setdefault(conn.target_variable, (conn.target_variable, "input", conn.type,
                                                  conn.unit))
    for f in system.fixed_inputs:
        if f.component == c.name:
            out.setdefault(f.variable, (f.variable, "input", f.type, f.unit))
    for conn in system.connections:
        if conn.source_component == c.name:
            out.setdefault(conn.source_variable, (conn.source_variable, "output", conn.type,
                                                  conn.unit))
    return list(out.values())


def _component(system: System, c: Component, file_name: str) -> etree._Element:
    el = etree.Element(_q("ssd", "Component"), name=c.name, type=FMU_TYPE,
                       source=f"{RESOURCES}/{file_name}")
    connectors = etree.SubElement(el, _q("ssd", "Connectors"))
    for name, kind, type_, unit in _connectors(system, c):
        connector = etree.SubElement(connectors, _q("ssd", "Connector"), name=name, kind=kind)
        typed = etree.SubElement(connector, _q("ssc", type_))
        if unit is not None:
            typed.set("unit", unit)
    values = [(p.name, p.type, p.value, p.unit) for p in c.parameters] + [
        (f.variable, f.type, f.value, f.unit) for f in system.fixed_inputs
        if f.component == c.name]
    if values:
        bindings = etree.SubElement(el, _q("ssd", "ParameterBindings"))
        binding = etree.SubElement(bindings, _q("ssd", "ParameterBinding"))
        holder = etree.SubElement(binding, _q("ssd", "ParameterValues"))
        pset = etree.SubElement(holder, _q("ssv", "ParameterSet"), version="1.0",
                                name=system.scenario)
        parameters = etree.SubElement(pset, _q("ssv", "Parameters"))
        for name, type_, value, unit in values:
            p_el = etree.SubElement(parameters, _q("ssv", "Parameter"), name=name)
            v_el = etree.SubElement(p_el, _q("ssv", type_), value=format_value(type_, value))
            if unit is not None:
                v_el.set("unit", unit)
    attributes = {"kind": c.kind}
    if c.fmu_spec is not None:
        attributes["model"] = c.fmu_spec
    _annotation(el, CG_ANNOTATION, f"{{{CG_NS}}}Component", attributes)
    return el


def _annotation(parent, type_: str, tag: str, attributes: Mapping[str, str]) -> None:
    annotations = etree.SubElement(parent, _q("ssd", "Annotations"))
    annotation = etree.SubElement(annotations, _q("ssc", "Annotation"), type=type_)
    etree.SubElement(annotation, tag, attributes)


def _units_used(system: System) -> list[str]:
    units = [conn.unit for conn in system.connections]
    units += [f.unit for f in system.fixed_inputs]
    units += [p.unit for c in system.components for p in c.parameters]
    return sorted({u for u in units if u is not None})


def _unit_definitions(descriptions) -> dict[str, dict[str, str]]:
    """unit -> ssc:BaseUnit attributes, from the FMUs' UnitDefinitions (then CrossGearTrain's
    variable table); zero exponents, factor 1 and offset 0 left to the schema's defaults."""
    out: dict[str, dict[str, str]] = {}
    for name, (exponents, _) in variables.UNITS.items():
        out[name] = {k: str(v) for k, v in exponents.items() if v}
    for md in descriptions.values():
        for unit in md.unitDefinitions or ():
            base = unit.baseUnit
            if base is None:
                continue
            attrs = {k: str(getattr(base, k)) for k in BASE_UNITS if getattr(base, k)}
            if base.factor != 1.0:
                attrs["factor"] = repr(float(base.factor))
            if base.offset != 0.0:
                attrs["offset"] = repr(float(base.offset))
            out[unit.name] = attrs
    return out


# ---- validating -------------------------------------------------------------------------------

@functools.lru_cache(maxsize=1)
def _schema() -> etree.XMLSchema:
    import fmpy
    xsd = Path(fmpy.__file__).parent / "ssp" / "schema" / "SystemStructureDescription.xsd"
    return etree.XMLSchema(etree.parse(str(xsd)))


def validate_ssd(xml: bytes | etree._Element) -> None:
    """Raise SspError listing the schema errors if `xml` is not a valid SSP 1.0 SSD."""
    root = etree.fromstring(xml) if isinstance(xml, bytes) else xml
    schema = _schema()
    if not schema.validate(root):
        errors = "; ".join(f"line {e.line}: {e.message}" for e in schema.error_log)
        raise SspError(f"{SSD_FILE}: not valid SSP 1.0: {errors}")


# ---- reading ----------------------------------------------------------------------------------

def read_ssp(path: str | Path) -> System:
    """The System of an .ssp written by write_ssp (validated against the SSP 1.0 schema)."""
    path = Path(path)
    try:
        with zipfile.ZipFile(path) as z:
            xml = z.read(SSD_FILE)
    except (OSError, zipfile.BadZipFile, KeyError) as exc:
        raise SspError(f"{path}: cannot read {SSD_FILE}: {exc}") from None
    root = etree.fromstring(xml)
    validate_ssd(root)
    sys_el = root.find("ssd:System", NS)
    info = _cg(sys_el, "System", f"{path}: system")
    components, fixed = [], []
    kinds: dict[tuple[str, str], tuple[str, str, Optional[str]]] = {}
    connected = {(c.get("endElement"), c.get("endConnector"))
                 for c in sys_el.findall("ssd:Connections/ssd:Connection", NS)}
    for el in sys_el.findall("ssd:Elements/ssd:Component", NS):
        name = el.get("name")
        for conn in el.findall("ssd:Connectors/ssd:Connector", NS):
            typed = next(iter(conn))
            kinds[name, conn.get("name")] = (conn.get("kind"), etree.QName(typed).localname,
                                              typed.get("unit"))
        parameters = []
        for p_el in el.findall("ssd:ParameterBindings/ssd:ParameterBinding/ssd:ParameterValues/"
                               "ssv:ParameterSet/ssv:Parameters/ssv:Parameter", NS):
            typed = next(iter(p_el))
            type_ = etree.QName(typed).localname
            p_name = p_el.get("name")
            value = parse_value(type_, typed.get("value"))
            kind = kinds.get((name, p_name), (None,))[0]
            if kind == "parameter":
                parameters.append(Parameter(p_name, type_, value, typed.get("unit")))
            elif kind == "input" and (name, p_name) in connected:
                # the start value of a connected input
                parameters.append(Parameter(p_name, type_, value, typed.get("unit"), "input"))
            elif kind == "input":
                fixed.append(FixedInput(name, p_name, type_, value, typed.get("unit")))
            else:
                raise SspError(f"{path}: component {name}: a value for {p_name}, which is "
                               "neither a parameter nor an input connector")
        spec = _cg(el, "Component", f"{path}: component {name}")
        components.append(Component(name, spec["kind"], spec.get("model"), tuple(parameters)))
    connections = []
    for c_el in sys_el.findall("ssd:Connections/ssd:Connection", NS):
        start = (c_el.get("startElement"), c_el.get("startConnector"))
        end = (c_el.get("endElement"), c_el.get("endConnector"))
        if start not in kinds or end not in kinds:
            raise SspError(f"{path}: connection {'.'.join(start)} -> {'.'.join(end)}: a "
                           "connector that is not declared")
        _, type_, unit = kinds[start]
        connections.append(Connection(*start, *end, unit=unit, type=type_))
    experiment = root.find("ssd:DefaultExperiment", NS)
    return System(name=sys_el.get("name"), description=sys_el.get("description", ""),
                  components=tuple(components), connections=tuple(connections),
                  fixed_inputs=tuple(fixed), step=float(info["step"]),
                  window=float(info["window"]), scenario=info["scenario"],
                  duration=float(experiment.get("stopTime")),
                  scenarios=tuple(info["scenarios"].split()))


def _cg(parent, tag: str, where: str) -> dict:
    for annotation in parent.findall("ssd:Annotations/ssc:Annotation", NS):
        if annotation.get("type") == CG_ANNOTATION:
            el = annotation.find(f"{{{CG_NS}}}{tag}")
            if el is not None:
                return dict(el.attrib)
    raise SspError(f"{where}: no {CG_ANNOTATION} annotation (not written by "
                   "harness.cosim.write_ssp)")
