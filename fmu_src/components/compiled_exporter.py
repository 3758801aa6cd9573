"""Build a compiled component FMU (PIGovernor, FanLoad, WindowClock): C physics and one shared
FMI glue (fmu_src/components/c/), compiled with gcc, in the manner of modelica/Reference-FMUs.

export_compiled_component(name, out_dir, parameters) writes out_dir/<ModelName>.fmu with

    modelDescription.xml          the pythonfmu build's (exporter.model_description from the
                                  same table and start values), apart from what must differ:
                                  guid, generationTool, the description's "pythonfmu",
                                  needsExecutionTool="false", and SourceFiles
    binaries/linux64/<Model>.so   gcc -O2 -fPIC -shared, FMI headers from fmpy's c-code/
    sources/                      cosimulation.c (with the glue_*.h parts it includes),
                                  model.h, <name>.c and the generated component_build.h: a
                                  source FMU that builds again as is

The start values are start_values(name, parameters), as for the pythonfmu build: the same
checks, the same input-follows-parameter rule, written both into modelDescription.xml and
into component_build.h (the binary's own start values).

gcc flags that keep the C numbers the Python ones: -ffp-contract=off (no fused multiply-add,
which rounds once where Python rounds twice) and -fno-builtin-pow (gcc would turn pow(c, 2.0)
into c*c; Python's ** calls libm's pow). -fvisibility=hidden: only the fmi2 functions are
exported, so the three libraries in one process never bind to each other's model_* functions.
"""
from __future__ import annotations

import platform
import shutil
import subprocess
import sys
import tempfile
import uuid
import xml.etree.ElementTree as ET
from datetime import datetime, timezone
from pathlib import Path
from typing import Any, Mapping, Optional, Sequence

from fmu_src import fmu_zip
from fmu_src.components import c_header
from fmu_src.components import table as T
from fmu_src.components.exporter import component, model_description, start_values
from fmu_src.exporter import BUILD_TIMEOUT, ExportError, make_output_dir

HERE = Path(__file__).resolve().parent
C_DIR = HERE / "c"
# the FMI glue: cosimulation.c and the parts it #includes (one translation unit), model.h;
# plus <name>.c and the generated header
GLUE_PARTS = ("glue_messages.h", "glue_arguments.h", "glue_values.h", "glue_snapshots.h",
              "glue_life_cycle.h", "glue_get_set.h", "glue_stepping.h", "glue_fmu_state.h")
GLUE = ("cosimulation.c", *GLUE_PARTS, "model.h")
PLATFORM = "linux64"
GCC = "gcc"
CFLAGS = ("-std=c11", "-O2", "-fPIC", "-shared", "-ffp-contract=off", "-fno-builtin-pow",
          "-fvisibility=hidden", "-Wall", "-Wextra")
LDFLAGS = ("-Wl,--no-undefined", "-lm")
LOG_CATEGORIES = (("logStatusWarning", "Log messages with fmi2Warning status."),
                  ("logStatusDiscard", "Log messages with fmi2Discard status."),
                  ("logStatusError", "Log messages with fmi2Error status."),
                  ("logStatusFatal", "Log messages with fmi2Fatal status."),
                  ("logAll", "Log all messages."))


def source_files(name: str) -> tuple[str, ...]:
    """The C files of component `name` as shipped under sources/ (the header generated)."""
    return (*GLUE, f"{name}.c", c_header.HEADER)


def fmi_headers() -> Path:
    """fmpy's folder of the FMI 2.0 headers (fmi2Functions.h and the two it includes)."""
    import fmpy
    folder = Path(fmpy.__file__).resolve().parent / "c-code"
    if not (folder / "fmi2Functions.h").is_file():
        raise ExportError(f"{folder}: no fmi2Functions.h (fmpy's FMI headers) to compile with")
    return folder


def gcc_command(sources: Path, binary: Path, c_files: Sequence[str],
                extra: Sequence[str] = (), compiler: str = GCC,
                flags: Sequence[str] = CFLAGS, ldflags: Sequence[str] = LDFLAGS) -> list[str]:
    return [compiler, *flags, *extra, f"-I{sources}", f"-I{fmi_headers()}", "-o", str(binary),
            *(str(sources / f) for f in c_files), *ldflags]


def compile_binary(sources: Path, binary: Path, c_files: Sequence[str],
                   extra: Sequence[str] = (), compiler: str = GCC,
                   flags: Sequence[str] = CFLAGS, ldflags: Sequence[str] = LDFLAGS) -> str:
    """Compile `c_files` of `sources` into the shared library `binary` (gcc for linux64 by
    default; another platform's compiler and flags when given); the compiler's warnings (empty
    when clean). ExportError with its message when it fails or is missing."""
    command = gcc_command(sources, binary, c_files, extra, compiler, flags, ldflags)
    try:
        done = subprocess.run(command, capture_output=True, text=True, timeout=BUILD_TIMEOUT)
    except FileNotFoundError:
        if compiler != GCC:
            raise ExportError(f"{binary.name}: {compiler} not found") from None
        raise ExportError(f"{GCC} not found: the compiled component FMUs need gcc and the C "
                          "library headers (Debian: apt-get install gcc libc6-dev; .ci/run "
                          "installs them), or take the pythonfmu builds "
                          "(implementation=\"python\"; crossgear cosim --components python)") \
            from None
    except subprocess.TimeoutExpired:
        raise ExportError(f"{binary.name}: {compiler} did not finish within "
                          f"{BUILD_TIMEOUT:g} s") from None
    if done.returncode != 0 or not binary.is_file():
        raise ExportError(f"{binary.name}: {compiler} failed (exit {done.returncode}): "
                          f"{' '.join(command)}\n{done.stderr.strip()}")
    return done.stderr.strip()


def export_compiled_component(name: str, out_dir: str | Path,
                              parameters: Optional[Mapping[str, Any]] = None) -> Path:
    """Build out_dir/<ModelName>.fmu of component `name` ("governor", "fan", "clock") as a
    compiled FMU with the table's start values, `parameters` replacing some (see
    exporter.start_values); return its path. Raises ParameterError for a refused value and
    ExportError for a failed build (gcc's message included)."""
    module = component(name)
    params, inputs = start_values(name, parameters)
    values = {**params, **inputs}
    check_platform()
    out_dir = Path(out_dir)
    uid, guid = uuid.uuid4().hex[:12], "{" + str(uuid.uuid4()) + "}"
    make_output_dir(out_dir)
    with tempfile.TemporaryDirectory(prefix="component-compile-") as tmp:
        sources = Path(tmp) / "sources"
        sources.mkdir()
        for file in source_files(name)[:-1]:
            shutil.copy2(C_DIR / file, sources / file)
        (sources / c_header.HEADER).write_text(c_header.header(name, module, values, guid, uid),
                                               encoding="utf-8")
        binary = Path(tmp) / f"{module.NAME}.so"
        c_files = [f for f in source_files(name) if f.endswith(".c")]
        compile_binary(sources, binary, c_files)
        xml = compiled_model_description(module, values, guid, c_files)
        target = out_dir / f"{module.NAME}.fmu"
        write_fmu(target, module.NAME, xml, [(PLATFORM, binary)], sources)
    return target


def check_platform() -> None:
    if not (sys.platform.startswith("linux") and platform.machine() in ("x86_64", "AMD64")):
        raise ExportError(f"the compiled component FMUs are built for {PLATFORM} only (this is "
                          f"{sys.platform} {platform.machine()}); build them with "
                          "implementation=\"python\"")


# ---- modelDescription.xml ---------------------------------------------------------------

def description(module) -> str:
    """The component's DESCRIPTION, which names its pythonfmu build, for the compiled one."""
    text = module.DESCRIPTION.replace(", pythonfmu)", ", compiled C)")
    if text == module.DESCRIPTION:
        raise ExportError(f"{module.NAME}: DESCRIPTION no longer ends in ', pythonfmu)': say "
                          "here what the compiled FMU's description is")
    return text


def skeleton(module, guid: str, tool: str = "CrossGearTrain compiled components") -> bytes:
    """The modelDescription.xml pythonfmu 0.7 writes for the component slave (the same
    attributes, variables, value references and initial attributes), for
    exporter.model_description to complete; what must differ already differs."""
    root = ET.Element("fmiModelDescription", {
        "fmiVersion": "2.0", "modelName": module.NAME, "guid": guid,
        "generationTool": f"{tool} ({_gcc_version()})",
        "generationDateAndTime": datetime.now(timezone.utc).isoformat(timespec="seconds"),
        "variableNamingConvention": "structured", "description": module.DESCRIPTION})
    ET.SubElement(root, "CoSimulation", {
        "needsExecutionTool": "false", "canHandleVariableCommunicationStepSize": "true",
        "canInterpolateInputs": "false", "canBeInstantiatedOnlyOncePerProcess": "false",
        "canGetAndSetFMUstate": "true", "canSerializeFMUstate": "true",
        "modelIdentifier": module.NAME, "canNotUseMemoryManagementFunctions": "true"})
    categories = ET.SubElement(root, "LogCategories")
    for name, text in LOG_CATEGORIES:
        ET.SubElement(categories, "Category", name=name, description=text)
    variables = ET.SubElement(root, "ModelVariables")
    for vr, var in enumerate(module.VARIABLES):
        attrib = {"name": var.name, "valueReference": str(vr), "description": var.description,
                  "causality": var.causality, "variability": var.variability}
        if var.causality == T.PARAMETER:
            attrib["initial"] = "exact"
        elif var.causality == T.OUTPUT:
            attrib["initial"] = "calculated"
        ET.SubElement(ET.SubElement(variables, "ScalarVariable", attrib), var.type)
    ET.SubElement(root, "ModelStructure")
    return ET.tostring(root, encoding="UTF-8", xml_declaration=True)


def compiled_model_description(module, values: dict, guid: str,
                               c_files: Sequence[str]) -> bytes:
    xml = model_description(skeleton(module, guid), module, values)
    root = ET.fromstring(xml)
    root.set("description", description(module))
    files = ET.SubElement(root.find("CoSimulation"), "SourceFiles")
    for file in c_files:
        ET.SubElement(files, "File", name=file)
    ET.indent(root, space="  ")
    return ET.tostring(root, encoding="UTF-8", xml_declaration=True) + b"\n"


def _gcc_version() -> str:
    try:
        done = subprocess.run([GCC, "-dumpfullversion"], capture_output=True, text=True,
                              timeout=30)
        return f"gcc {done.stdout.strip()}" if done.returncode == 0 else "gcc"
    except (OSError, subprocess.TimeoutExpired):
        return "gcc"


# ---- the zip ----------------------------------------------------------------------------

def write_fmu(target: Path, model_name: str, xml: bytes,
              binaries: Sequence[tuple[str, Path]], sources: Path) -> None:
    """The FMU `target` (fmu_zip.write_fmu). `binaries`: (platform, file) pairs, each stored
    as binaries/<platform>/<model_name><its suffix>; every file of `sources` under sources/."""
    entries = [("modelDescription.xml", xml),
               *((f"binaries/{platform_name}/{model_name}{binary.suffix}", binary)
                 for platform_name, binary in binaries),
               *((f"sources/{file.name}", file) for file in sorted(sources.iterdir()))]
    try:
        fmu_zip.write_fmu(target, entries)
    except fmu_zip.FmuZipError as exc:
        raise ExportError(str(exc)) from None
