"""Build CrossGearTrain.fmu from a model file: pythonfmu build, then a complete modelDescription.

export(model_toml, out_dir) stages a build directory

    crossgeartrain_<uid>.py      the slave (slave_template.py), a module name unique to this build
    crossgear_core/              the numerical core (no __pycache__)
    core_loader.py               loads the core from the content-addressed cache
    crossgear_build.json         uid, model file, parameter and input start values, core hash
    requirements.txt             numba and numpy (installed versions as lower bounds) + extras
    crossgeartrain_<uid>_glue.py the FMI glue both pythonfmu slaves share (pythonfmu_glue.py)
    pythonfmu_fixes.py           the ways around pythonfmu 0.7's exit and thread faults

runs ``python -m pythonfmu build`` in a subprocess (building and simulating in one process would
run the already-imported original script, so this process never imports the slave), then
rewrites modelDescription.xml inside the zip from the variable table: UnitDefinitions, units and
display units, descriptions, min/max, start values of the model file, ModelStructure with
Outputs (direct feedthrough from depends_on) and InitialUnknowns, DefaultExperiment and the
co-simulation capabilities. pythonfmu's guid, modelIdentifier and value references are kept.
"""
from __future__ import annotations

import importlib.metadata
import json
import os
import shutil
import subprocess
import sys
import tempfile
import uuid
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import Iterable

from fmu_src import core_loader, fmu_zip
from fmu_src.crossgear_core import variables as V
from fmu_src.model_file import load_model

HERE = Path(__file__).resolve().parent
CORE_DIR = HERE / "crossgear_core"
SLAVE_TEMPLATE = HERE / "slave_template.py"
LOADER = HERE / "core_loader.py"
PYTHONFMU_FIXES = HERE / "pythonfmu_fixes.py"  # shipped: pythonfmu 0.7's exit and thread faults
PYTHONFMU_GLUE = HERE / "pythonfmu_glue.py"    # shipped: the FMI glue both slaves share


def glue_name(script_module: str) -> str:
    """The glue's file in resources/: named after the slave's module, so unique to the build
    (the slave imports it by that name: pythonfmu puts resources/ on sys.path)."""
    return f"{script_module}_glue.py"

MODEL_NAME = "CrossGearTrain"
FMU_NAME = f"{MODEL_NAME}.fmu"
DESCRIPTION = ("Nonlinear dynamic model of a cross-connected double helical gear train: six "
               "gear halves, four meshes with time-varying stiffness and backlash, three "
               "torsional couplings (FMI 2.0 co-simulation, pythonfmu)")
DEFAULT_EXPERIMENT = {"startTime": "0", "stopTime": "0.1", "stepSize": "0.001"}  # 55 periods
CAPABILITIES = ("canHandleVariableCommunicationStepSize", "canGetAndSetFMUstate",
                "canSerializeFMUstate")
REQUIRED_DISTRIBUTIONS = ("numba", "numpy")
BUILD_TIMEOUT = 600.0

# FMI 2.0 schema: the order of fmiModelDescription's children
_ORDER = ("ModelExchange", "CoSimulation", "UnitDefinitions", "TypeDefinitions", "LogCategories",
          "DefaultExperiment", "VendorAnnotations", "ModelVariables", "ModelStructure")


class ExportError(RuntimeError):
    """The FMU could not be built; the message names the file and the problem."""


def make_output_dir(out_dir: Path) -> None:
    """The folder an FMU is written to, created; ExportError naming it if it cannot be."""
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ExportError(f"{out_dir}: cannot create the output directory: {exc}") from None


def export(model_toml: str | Path, out_dir: str | Path,
           extra_requirements: Iterable[str] = ()) -> Path:
    """Build out_dir/CrossGearTrain.fmu with the start values of `model_toml`; return its path.

    `extra_requirements` are added to the FMU's requirements.txt (``name`` or ``name>=x.y``);
    the FMU refuses to instantiate while one is not installed. Raises ModelFileError for a bad
    model file and ExportError for a failed build.
    """
    model_toml = Path(model_toml)
    out_dir = Path(out_dir)
    values = load_model(model_toml)
    extras = [str(r).strip() for r in extra_requirements]
    for req in extras:
        if not req or any(c.isspace() for c in req) or req.startswith("-"):
            raise ExportError(f"extra requirement {req!r}: expected a distribution name, "
                              "optionally with >=version")
    uid = uuid.uuid4().hex[:12]
    module = f"crossgeartrain_{uid}"
    make_output_dir(out_dir)
    with tempfile.TemporaryDirectory(prefix="crossgear-build-") as tmp:
        stage = Path(tmp) / "stage"
        stage.mkdir()
        script = stage / f"{module}.py"
        shutil.copy2(SLAVE_TEMPLATE, script)
        project = _stage_project(stage, model_toml, values, uid, extras, module)
        built = _pythonfmu_build(script, Path(tmp) / "dist", project)
        target = out_dir / FMU_NAME
        _rewrite(built, target, values)
    return target


# ---- staging ----------------------------------------------------------------------------

def _stage_project(stage: Path, model_toml: Path, values: dict, uid: str,
                   extras: list[str], module: str) -> list[Path]:
    core = stage / "crossgear_core"
    shutil.copytree(CORE_DIR, core, ignore=shutil.ignore_patterns("__pycache__", "*.pyc"))
    shutil.copy2(LOADER, stage / "core_loader.py")
    shutil.copy2(PYTHONFMU_FIXES, stage / PYTHONFMU_FIXES.name)
    glue = stage / glue_name(module)
    shutil.copy2(PYTHONFMU_GLUE, glue)
    build = {
        "uid": uid,
        "model_file": str(model_toml.resolve()),
        "core_hash": core_loader.content_hash(core),
        "parameters": {v.name: values[v.name] for v in V.of(V.PARAMETER)},
        "inputs": {v.name: values[v.name] for v in V.of(V.INPUT)},
    }
    (stage / "crossgear_build.json").write_text(json.dumps(build, indent=1) + "\n",
                                                encoding="utf-8")
    lines = [f"{dist}>={importlib.metadata.version(dist)}" for dist in REQUIRED_DISTRIBUTIONS]
    (stage / "requirements.txt").write_text("\n".join(lines + extras) + "\n", encoding="utf-8")
    return [core, stage / "core_loader.py", stage / "crossgear_build.json",
            stage / "requirements.txt", stage / PYTHONFMU_FIXES.name, glue]


def _pythonfmu_build(script: Path, dest: Path, project: list[Path]) -> Path:
    """Run pythonfmu's builder in a fresh interpreter; return the built FMU."""
    command = [sys.executable, "-m", "pythonfmu", "build", "-f", str(script), "-d", str(dest),
               "--handle-state", "--serialize-state", *map(str, project)]
    env = dict(os.environ, CROSSGEAR_FMU_BUILD="1", PYTHONDONTWRITEBYTECODE="1")
    try:
        done = subprocess.run(command, cwd=script.parent, env=env, capture_output=True,
                              text=True, timeout=BUILD_TIMEOUT)
    except subprocess.TimeoutExpired:
        raise ExportError(f"{script.name}: pythonfmu build did not finish within "
                          f"{BUILD_TIMEOUT:g} s") from None
    built = dest / FMU_NAME
    if done.returncode != 0 or not built.is_file():
        tail = "\n".join((done.stderr or done.stdout).strip().splitlines()[-15:])
        raise ExportError(f"{script.name}: pythonfmu build failed (exit {done.returncode}):\n"
                          f"{tail}")
    return built


# ---- modelDescription.xml ---------------------------------------------------------------

def _number(value) -> str:
    return repr(float(value))


def _start(var: V.Variable, value) -> str:
    if var.type == "Boolean":
        return "true" if value else "false"
    if var.type == "Integer":
        return str(int(value))
    return _number(value)


def _bound(var: V.Variable, value) -> str:
    return str(int(value)) if var.type == "Integer" else _number(value)


def model_description(xml: bytes, values: dict, source: str = "modelDescription.xml") -> bytes:
    """pythonfmu's modelDescription completed from the variable table and the start values."""
    try:
        root = ET.fromstring(xml)
    except ET.ParseError as exc:
        raise ExportError(f"{source}: not valid XML: {exc}") from None
    scalars = root.findall("./ModelVariables/ScalarVariable")
    names = [sv.get("name") for sv in scalars]
    expected = [v.name for v in V.VARIABLES]
    if names != expected:
        diff = next((i for i, (a, b) in enumerate(zip(names, expected)) if a != b),
                    min(len(names), len(expected)))
        raise ExportError(f"{source}: the slave's variables differ from the variable table at "
                          f"position {diff + 1} ({len(names)} variables, table has "
                          f"{len(expected)})")

    root.set("modelName", MODEL_NAME)
    root.set("description", DESCRIPTION)
    cosim = root.find("CoSimulation")
    if cosim is None:
        raise ExportError(f"{source}: no CoSimulation element")
    for capability in CAPABILITIES:
        cosim.set(capability, "true")

    put_in_order(root, unit_definitions(V.UNITS))
    put_in_order(root, ET.Element("DefaultExperiment", DEFAULT_EXPERIMENT))

    index = {v.name: i + 1 for i, v in enumerate(V.VARIABLES)}   # 1-based, FMI ModelStructure
    for sv, var in zip(scalars, V.VARIABLES):
        complete_variable(sv, var, values, source)
    put_in_order(root, _model_structure(index))
    ET.indent(root, space="  ")
    return ET.tostring(root, encoding="UTF-8", xml_declaration=True) + b"\n"


def complete_variable(sv: ET.Element, var, values: dict, source: str,
                      bounded: tuple = (V.PARAMETER, V.INPUT)) -> None:
    """A ScalarVariable of pythonfmu's modelDescription completed from its table entry (a
    variables.Variable, or a component's table.Variable: the same fields): causality and
    variability checked, description, unit of a Real, min/max where its causality is in
    `bounded` (not for a Boolean), the start value of a parameter or input."""
    for attr, want in (("causality", var.causality), ("variability", var.variability)):
        if sv.get(attr) != want:
            raise ExportError(f"{source}: {var.name}: {attr} is {sv.get(attr)!r}, the variable "
                              f"table says {want!r}")
    sv.set("description", var.description)
    typed = sv.find(var.type)
    if typed is None:
        raise ExportError(f"{source}: {var.name}: expected a {var.type} variable")
    attrib = {}
    if var.type == "Real" and var.unit is not None:
        attrib["unit"] = var.unit
        if var.display_unit is not None:
            attrib["displayUnit"] = var.display_unit
    if var.causality in bounded and var.type != "Boolean":
        if var.min is not None:
            attrib["min"] = _bound(var, var.min)
        if var.max is not None:
            attrib["max"] = _bound(var, var.max)
    if var.causality in (V.PARAMETER, V.INPUT):
        attrib["start"] = _start(var, values[var.name])
    typed.attrib.clear()
    typed.attrib.update(attrib)


def unit_definitions(units: dict, used=None) -> ET.Element:
    """UnitDefinitions of a units table ({name: (base exponents, {display: factor})}), in
    its order; only the names in `used` if given."""
    out = ET.Element("UnitDefinitions")
    for name, (exponents, displays) in units.items():
        if used is not None and name not in used:
            continue
        unit = ET.SubElement(out, "Unit", name=name)
        ET.SubElement(unit, "BaseUnit", {k: str(e) for k, e in exponents.items()})
        for display, factor in displays.items():
            ET.SubElement(unit, "DisplayUnit", name=display, factor=_number(factor))
    return out


def _model_structure(index: dict) -> ET.Element:
    structure = ET.Element("ModelStructure")
    outputs = ET.SubElement(structure, "Outputs")
    initial = ET.SubElement(structure, "InitialUnknowns")
    for var in V.of(V.OUTPUT):
        deps = " ".join(str(index[name]) for name in var.depends_on)
        kinds = " ".join("dependent" for _ in var.depends_on)
        ET.SubElement(outputs, "Unknown", index=str(index[var.name]), dependencies=deps,
                      dependenciesKind=kinds)
        ET.SubElement(initial, "Unknown", index=str(index[var.name]))
    return structure


def put_in_order(root: ET.Element, element: ET.Element) -> None:
    """Put `element` in place of root's child of the same tag, in schema order."""
    old = root.find(element.tag)
    if old is not None:
        root.remove(old)
    rank = _ORDER.index(element.tag)
    position = 0
    for i, child in enumerate(list(root)):
        if child.tag in _ORDER and _ORDER.index(child.tag) < rank:
            position = i + 1
    root.insert(position, element)


def _rewrite(built: Path, target: Path, values: dict) -> None:
    """`target`: the pythonfmu build with the modelDescription.xml of `values`."""
    try:
        fmu_zip.with_model_description(
            built, target,
            lambda xml: model_description(xml, values, f"{built.name}:modelDescription.xml"))
    except KeyError:
        raise ExportError(f"{built}: no modelDescription.xml in the built FMU") from None
    except fmu_zip.FmuZipError as exc:
        raise ExportError(str(exc)) from None
