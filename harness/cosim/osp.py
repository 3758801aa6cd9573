"""A System as an OSP system structure (OSP-IS: OspSystemStructure.xml), for libcosim.

    folder = write_osp(system, fmus, "out/osp").parent      # the file and its FMUs
    CosimExecution.from_osp_config_file(str(folder))         # libcosimpy

The folder holds OspSystemStructure.xml and the FMUs it names (one file per distinct FMU, as
in the SSP). Each Simulator gets the component's parameters and fixed inputs as InitialValues;
each connection is a VariableConnection, source first; BaseStepSize is the system's step,
StartTime 0 and EndTime the scenario's duration. libcosim validates the file against the
OSP-IS schema it embeds when it loads it. The statistics window has no OSP element: it reaches
the masters as the clock's `window` parameter.
"""
from __future__ import annotations

import shutil
from pathlib import Path
from typing import Mapping

from lxml import etree

from harness.cosim.checks import check_system
from harness.cosim.system import (
    System, fmu_file_names, format_value, read_model_descriptions,
)

OSP_FILE = "OspSystemStructure.xml"
OSP_NS = "http://opensimulationplatform.com/MSMI/OSPSystemStructure"
OSP_VERSION = "0.1"


def _q(tag: str) -> str:
    return f"{{{OSP_NS}}}{tag}"


def write_osp(system: System, fmus: Mapping[str, str | Path], folder: str | Path) -> Path:
    """FOLDER/OspSystemStructure.xml for `system`, its FMUs copied beside it, checked against
    them first."""
    system = check_system(system, read_model_descriptions(fmus))
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    files = fmu_file_names(fmus)
    for component, name in files.items():
        shutil.copyfile(fmus[component], folder / name)
    root = etree.Element(_q("OspSystemStructure"), nsmap={None: OSP_NS}, version=OSP_VERSION)
    root.append(etree.Comment(
        f" {system.name}, scenario {system.scenario}: {system.description or ''} "
        f"(statistics window {system.window!r} s: the clock's window) "))
    etree.SubElement(root, _q("StartTime")).text = "0.0"
    etree.SubElement(root, _q("EndTime")).text = repr(system.duration)
    etree.SubElement(root, _q("BaseStepSize")).text = repr(system.step)
    etree.SubElement(root, _q("Algorithm")).text = "fixedStep"
    simulators = etree.SubElement(root, _q("Simulators"))
    for c in system.components:
        sim = etree.SubElement(simulators, _q("Simulator"), name=c.name, source=files[c.name])
        values = [(p.name, p.type, p.value) for p in c.parameters] + [
            (f.variable, f.type, f.value) for f in system.fixed_inputs if f.component == c.name]
        if values:
            initial = etree.SubElement(sim, _q("InitialValues"))
            for name, type_, value in values:
                iv = etree.SubElement(initial, _q("InitialValue"), variable=name)
                etree.SubElement(iv, _q(type_), value=format_value(type_, value))
    if system.connections:
        connections = etree.SubElement(root, _q("Connections"))
        for conn in system.connections:
            vc = etree.SubElement(connections, _q("VariableConnection"))
            etree.SubElement(vc, _q("Variable"), simulator=conn.source_component,
                             name=conn.source_variable)
            etree.SubElement(vc, _q("Variable"), simulator=conn.target_component,
                             name=conn.target_variable)
    path = folder / OSP_FILE
    path.write_bytes(etree.tostring(root, pretty_print=True, xml_declaration=True,
                                    encoding="UTF-8"))
    return path
