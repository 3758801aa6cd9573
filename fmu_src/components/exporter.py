"""Build a component FMU (PIGovernor, FanLoad, WindowClock): pythonfmu build, then a complete
modelDescription.xml, as fmu_src/exporter.py does for CrossGearTrain.

export_component(name, out_dir, parameters) stages a build directory

    <model>_<uid>.py          the generic slave (slave_template.py), a module name unique to
                              this build
    components/               __init__.py, table.py and the component's physics module
    component_build.json      uid, component, model name, parameter and input start values
    <model>_<uid>_glue.py     the FMI glue both pythonfmu slaves share (pythonfmu_glue.py)

runs ``python -m pythonfmu build`` in a subprocess (building and simulating in one process would
run the already-imported original script, so this process never imports the slave), then
rewrites modelDescription.xml inside the zip from the component's variable table:
UnitDefinitions (the units the table uses), units and display units (rpm for rad/s),
descriptions, min/max, start values of the build, ModelStructure with Outputs (direct
feedthrough from depends_on) and InitialUnknowns, DefaultExperiment and the co-simulation
capabilities. pythonfmu's guid, modelIdentifier and value references are kept.

The components need nothing beyond the standard library, so the FMUs carry no
requirements.txt. The XML helpers shared with CrossGearTrain's exporter are imported from it
unchanged; what CrossGearTrain's exporter fixes to its own table (the file name, the units, the
variable list) is written here again, generic over a component's table.
"""
from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import tempfile
import uuid
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import Any, Mapping, Optional

from fmu_src import components, fmu_zip
from fmu_src.components import table as T
from fmu_src.exporter import BUILD_TIMEOUT, ExportError, complete_variable, put_in_order
from fmu_src.exporter import glue_name, make_output_dir
from fmu_src.exporter import unit_definitions as shared_unit_definitions

HERE = Path(__file__).resolve().parent
SLAVE_TEMPLATE = HERE / "slave_template.py"
PYTHONFMU_FIXES = HERE.parent / "pythonfmu_fixes.py"  # shipped: pythonfmu 0.7's exit and thread faults
PYTHONFMU_GLUE = HERE.parent / "pythonfmu_glue.py"    # shipped: the FMI glue both slaves share
BUILD_FILE = "component_build.json"
PACKAGE_DIR = "components"
SHIPPED = ("__init__.py", "table.py")     # plus the component's own module
CAPABILITIES = ("canHandleVariableCommunicationStepSize", "canGetAndSetFMUstate",
                "canSerializeFMUstate")


class ParameterError(ValueError):
    """A start value refused: the message names the component, the variable and its range."""


def component(name: str):
    """The physics module of a component; ParameterError listing the components if unknown."""
    try:
        return components.load(name)
    except ValueError as exc:
        raise ParameterError(str(exc)) from None


def start_values(name: str, parameters: Optional[Mapping[str, Any]] = None
                 ) -> tuple[dict, dict]:
    """(parameters, inputs) of a build: the table's start values, with `parameters` (any
    parameter or input by name) replacing them, each checked against its type and range, and
    the rules between parameters checked. An input whose table names a parameter in
    start_from (governor's w_meas: w_sched[1]; fan's w: w_start) starts at that parameter's
    value unless it is given itself. Raises ParameterError naming the variable and its range."""
    module = component(name)
    table = T.by_name(module.VARIABLES)
    params = T.start_values(module.VARIABLES, T.PARAMETER)
    inputs = T.start_values(module.VARIABLES, T.INPUT)
    given = dict(parameters or {})
    for key, value in given.items():
        var = table.get(key)
        if var is None:
            names = ", ".join(v.name for v in module.VARIABLES if v.causality != T.OUTPUT)
            raise ParameterError(f"{module.NAME} has no parameter or input named {key!r} "
                                 f"(it has {names})")
        if var.causality == T.OUTPUT:
            raise ParameterError(f"{module.NAME}: {key} is an output: only parameters and "
                                 "inputs have start values")
        try:
            value = var.convert(value)
        except T.ModelError as exc:
            raise ParameterError(f"{module.NAME}: {exc}") from None
        (params if var.causality == T.PARAMETER else inputs)[key] = value
    for var in T.of(module.VARIABLES, T.INPUT):
        if var.start_from is not None and var.name not in given:
            inputs[var.name] = params[var.start_from]
            try:
                var.check(inputs[var.name])
            except T.ModelError as exc:
                raise ParameterError(f"{module.NAME}: {exc} (the start value of {var.name} "
                                     f"is {var.start_from})") from None
    try:
        module.check_parameters(params)
        trial = module.MODEL()               # the start must be one the FMU can initialize
        trial.initialize(params, inputs, 0.0)
        trial.outputs()
    except T.ModelError as exc:
        raise ParameterError(f"{module.NAME}: {exc}") from None
    return params, inputs


def export_component(name: str, out_dir: str | Path,
                     parameters: Optional[Mapping[str, Any]] = None) -> Path:
    """Build out_dir/<ModelName>.fmu of component `name` ("governor", "fan", "clock") with the
    table's start values, `parameters` replacing some (see start_values); return its path.
    Raises ParameterError for a refused value and ExportError for a failed build."""
    module = component(name)
    params, inputs = start_values(name, parameters)
    out_dir = Path(out_dir)
    uid = uuid.uuid4().hex[:12]
    script_module = f"{module.NAME.lower()}_{uid}"
    make_output_dir(out_dir)
    with tempfile.TemporaryDirectory(prefix="component-build-") as tmp:
        stage = Path(tmp) / "stage"
        stage.mkdir()
        script = stage / f"{script_module}.py"
        shutil.copy2(SLAVE_TEMPLATE, script)
        package = stage / PACKAGE_DIR
        package.mkdir()
        for file in SHIPPED + (f"{name}.py",):
            shutil.copy2(HERE / file, package / file)
        build = {"uid": uid, "component": name, "model_name": module.NAME,
                 "parameters": params, "inputs": inputs}
        (stage / BUILD_FILE).write_text(_json(build), encoding="utf-8")
        shutil.copy2(PYTHONFMU_FIXES, stage / PYTHONFMU_FIXES.name)
        glue = stage / glue_name(script_module)
        shutil.copy2(PYTHONFMU_GLUE, glue)
        built = _pythonfmu_build(script, Path(tmp) / "dist",
                                 [package, stage / BUILD_FILE, stage / PYTHONFMU_FIXES.name,
                                  glue],
                                 module.NAME)
        target = out_dir / f"{module.NAME}.fmu"
        _rewrite(built, target, module, {**params, **inputs})
    return target


def _json(data) -> str:
    return json.dumps(data, indent=1) + "\n"


def _pythonfmu_build(script: Path, dest: Path, project: list[Path], model_name: str) -> Path:
    """Run pythonfmu's builder in a fresh interpreter; return the built FMU."""
    command = [sys.executable, "-m", "pythonfmu", "build", "-f", str(script), "-d", str(dest),
               "--handle-state", "--serialize-state", *map(str, project)]
    env = dict(os.environ, PYTHONDONTWRITEBYTECODE="1")
    try:
        done = subprocess.run(command, cwd=script.parent, env=env, capture_output=True,
                              text=True, timeout=BUILD_TIMEOUT)
    except subprocess.TimeoutExpired:
        raise ExportError(f"{script.name}: pythonfmu build did not finish within "
                          f"{BUILD_TIMEOUT:g} s") from None
    built = dest / f"{model_name}.fmu"
    if done.returncode != 0 or not built.is_file():
        tail = "\n".join((done.stderr or done.stdout).strip().splitlines()[-15:])
        raise ExportError(f"{script.name}: pythonfmu build failed (exit {done.returncode}):\n"
                          f"{tail}")
    return built


# ---- modelDescription.xml ---------------------------------------------------------------

def model_description(xml: bytes, module, values: dict,
                      source: str = "modelDescription.xml") -> bytes:
    """pythonfmu's modelDescription completed from the component's table and start values."""
    try:
        root = ET.fromstring(xml)
    except ET.ParseError as exc:
        raise ExportError(f"{source}: not valid XML: {exc}") from None
    table = module.VARIABLES
    scalars = root.findall("./ModelVariables/ScalarVariable")
    names = [sv.get("name") for sv in scalars]
    if names != [v.name for v in table]:
        raise ExportError(f"{source}: the slave's variables {names} differ from the table of "
                          f"{module.NAME}")
    root.set("modelName", module.NAME)
    root.set("description", module.DESCRIPTION)
    cosim = root.find("CoSimulation")
    if cosim is None:
        raise ExportError(f"{source}: no CoSimulation element")
    if cosim.get("modelIdentifier") != module.NAME:
        raise ExportError(f"{source}: modelIdentifier {cosim.get('modelIdentifier')!r}, "
                          f"expected {module.NAME!r}")
    for capability in CAPABILITIES:
        cosim.set(capability, "true")
    put_in_order(root, unit_definitions(table))
    put_in_order(root, ET.Element("DefaultExperiment", module.DEFAULT_EXPERIMENT))
    for sv, var in zip(scalars, table):
        complete_variable(sv, var, values, source, BOUNDED)
    put_in_order(root, model_structure(table))
    ET.indent(root, space="  ")
    return ET.tostring(root, encoding="UTF-8", xml_declaration=True) + b"\n"


# The components bound their outputs too, where the table states a bound (the gear's table
# gives none for outputs: it is the inputs and parameters that are checked).
BOUNDED = (T.PARAMETER, T.INPUT, T.OUTPUT)


def unit_definitions(table) -> ET.Element:
    """UnitDefinitions of the units `table` uses, in the order of table.UNITS."""
    return shared_unit_definitions(T.UNITS, {v.unit for v in table if v.unit is not None})


def model_structure(table) -> ET.Element:
    """Outputs with their direct feedthrough (depends_on), and every output an initial unknown
    (no dependencies attribute: it may depend on every parameter and input)."""
    index = {v.name: i + 1 for i, v in enumerate(table)}     # 1-based, FMI ModelStructure
    structure = ET.Element("ModelStructure")
    outputs = ET.SubElement(structure, "Outputs")
    initial = ET.SubElement(structure, "InitialUnknowns")
    for var in T.of(table, T.OUTPUT):
        deps = " ".join(str(index[name]) for name in var.depends_on)
        kinds = " ".join("dependent" for _ in var.depends_on)
        ET.SubElement(outputs, "Unknown", index=str(index[var.name]), dependencies=deps,
                      dependenciesKind=kinds)
        ET.SubElement(initial, "Unknown", index=str(index[var.name]))
    return structure


def _rewrite(built: Path, target: Path, module, values: dict) -> None:
    """`target`: the pythonfmu build with the modelDescription.xml of `values`."""
    try:
        fmu_zip.with_model_description(
            built, target, lambda xml: model_description(
                xml, module, values, f"{built.name}:modelDescription.xml"))
    except KeyError:
        raise ExportError(f"{built}: no modelDescription.xml in the built FMU") from None
    except fmu_zip.FmuZipError as exc:
        raise ExportError(str(exc)) from None
