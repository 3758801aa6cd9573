"""Build the native CrossGearTrain.fmu: the C core (fmu_src/native/c) and the drivetrain
components' FMI glue (fmu_src/components/c/cosimulation.c) compiled with gcc into one shared
library, no Python inside.

export_native(model_toml, out_dir) writes out_dir/CrossGearTrain.fmu with

    modelDescription.xml             the pythonfmu build's (exporter.model_description from the
                                     same table and start values: names, value references,
                                     units, ranges, structure), apart from what must differ:
                                     guid, generationTool, the description's "pythonfmu",
                                     needsExecutionTool="false", and SourceFiles
    binaries/linux64/CrossGearTrain.so
    sources/                         every C file and the two generated headers
                                     (core_tables.h, component_build.h): a source FMU that
                                     builds again as it is, on another platform too

The start values are the model file's (load_model), written into modelDescription.xml and into
component_build.h (the binary's own start values), as for the pythonfmu build.
"""
from __future__ import annotations

import shutil
import tempfile
import types
import uuid
import xml.etree.ElementTree as ET
from pathlib import Path

from fmu_src import exporter as pythonfmu_exporter
from fmu_src.components import compiled_exporter as compiled
from fmu_src.components.c_header import HEADER
from fmu_src.crossgear_core import variables as V
from fmu_src.exporter import ExportError, make_output_dir
from fmu_src.model_file import load_model
from fmu_src.native import build, fmu_header

MODEL_NAME = fmu_header.MODEL_NAME
FMU_NAME = f"{MODEL_NAME}.fmu"
GLUE = (compiled.C_DIR / "cosimulation.c", compiled.C_DIR / "model.h")
# the core's flags beyond the components' (build.CFLAGS): gcc would merge a cos and a sin of
# one argument into sincos, which the numba core does not; -O3 -flto inline across the core's
# files as numba inlines its kernels (the default sweep through the FMU: 0.41 s at -O2, 0.28 s
# so, the bare numba core's time; benchmarks/speed.py), with the same bits (no contraction,
# no reassociation: -ffp-contract=off and no -ffast-math hold at any -O)
CORE_FLAGS = ("-fno-builtin-sin", "-fno-builtin-cos", "-fno-fast-math", "-O3", "-flto")
DESCRIPTION = pythonfmu_exporter.DESCRIPTION.replace(", pythonfmu)", ", native C)")


def stage_sources(folder: Path, values: dict, guid: str, uid: str) -> list[str]:
    """The FMU's sources/ in `folder`: the core, gear.c, the glue and the two generated
    headers; the names of the C files to compile."""
    build.stage_sources(folder)
    for path in GLUE:
        shutil.copyfile(path, folder / path.name)
    (folder / HEADER).write_text(fmu_header.header(values, guid, uid), encoding="utf-8")
    return sorted(p.name for p in folder.glob("*.c"))


def export_native(model_toml: str | Path, out_dir: str | Path) -> Path:
    """Build out_dir/CrossGearTrain.fmu, native, with the start values of `model_toml`; return
    its path. Raises ModelFileError for a bad model file and ExportError for a failed build
    (gcc's message included)."""
    values = load_model(Path(model_toml))
    compiled._check_platform()
    out_dir = Path(out_dir)
    uid, guid = uuid.uuid4().hex[:12], "{" + str(uuid.uuid4()) + "}"
    make_output_dir(out_dir)
    with tempfile.TemporaryDirectory(prefix="crossgear-native-") as tmp:
        sources = Path(tmp) / "sources"
        sources.mkdir()
        c_files = stage_sources(sources, values, guid, uid)
        binary = Path(tmp) / f"{MODEL_NAME}.so"
        compiled.compile_binary(sources, binary, c_files, CORE_FLAGS)
        xml = model_description(values, guid, c_files)
        target = out_dir / FMU_NAME
        compiled._write_fmu(target, MODEL_NAME, xml, binary, sources)
    return target


def model_description(values: dict, guid: str, c_files) -> bytes:
    """The pythonfmu build's modelDescription.xml for the native binary."""
    gear = types.SimpleNamespace(NAME=MODEL_NAME, DESCRIPTION=pythonfmu_exporter.DESCRIPTION,
                                 VARIABLES=V.VARIABLES)
    skeleton = compiled.skeleton(gear, guid, tool="CrossGearTrain native build")
    root = ET.fromstring(pythonfmu_exporter.model_description(skeleton, values))
    root.set("description", DESCRIPTION)
    if DESCRIPTION == pythonfmu_exporter.DESCRIPTION:
        raise ExportError("exporter.DESCRIPTION no longer ends in ', pythonfmu)': say here "
                          "what the native FMU's description is")
    files = ET.SubElement(root.find("CoSimulation"), "SourceFiles")
    for file in c_files:
        ET.SubElement(files, "File", name=file)
    ET.indent(root, space="  ")
    return ET.tostring(root, encoding="UTF-8", xml_declaration=True) + b"\n"
