"""Build the native CrossGearTrain.fmu: the C core (fmu_src/native/c) and the drivetrain
components' FMI glue (fmu_src/components/c/cosimulation.c) compiled with gcc into one shared
library, no Python inside; with mingw-w64 installed, also into a Windows DLL.

export_native(model_toml, out_dir) writes out_dir/CrossGearTrain.fmu with

    modelDescription.xml             the pythonfmu build's (exporter.model_description from the
                                     same table and start values: names, value references,
                                     units, ranges, structure), apart from what must differ:
                                     guid, generationTool, the description's "pythonfmu",
                                     needsExecutionTool="false", and SourceFiles
    binaries/linux64/CrossGearTrain.so
    binaries/win64/CrossGearTrain.dll
                                     where x86_64-w64-mingw32-gcc is on PATH (MINGW; Debian:
                                     gcc-mingw-w64-x86-64, .ci/run installs it), else the FMU
                                     is linux64's alone: the same sources and numeric flags,
                                     linked -static, so it imports KERNEL32.dll and msvcrt.dll
                                     only, and exports the fmi2 functions (FMI2_Export). Its
                                     numbers are linux64's to the integrator's tolerance, not
                                     bit for bit: mingw-w64's sin, cos and pow are its own
                                     x87 code, not glibc's (core.h pins pow's x87 precision so
                                     that no thread steps differently;
                                     tests/fmu_src/native/test_native_win64.py runs it
                                     under wine against the linux64 build)
    sources/                         every C file (the glue's glue_*.h parts too) and the
                                     two generated headers (core_tables.h, component_build.h):
                                     a source FMU that builds again as it is, on another
                                     platform too

The start values are the model file's (load_model), written into modelDescription.xml and into
component_build.h (the binary's own start values), as for the pythonfmu build.
"""
from __future__ import annotations

import shutil
import tempfile
import types
import uuid
import xml.etree.ElementTree as ET
from concurrent.futures import ThreadPoolExecutor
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
GLUE = tuple(compiled.C_DIR / name for name in compiled.GLUE)   # cosimulation.c and its parts
# the core's flags beyond the components' (build.CFLAGS): gcc would merge a cos and a sin of
# one argument into sincos, which the numba core does not; -O3 -flto inline across the core's
# files as numba inlines its kernels (the default sweep through the FMU: 0.41 s at -O2, 0.28 s
# so, the bare numba core's time; benchmarks/speed.py), with the same bits (no contraction,
# no reassociation: -ffp-contract=off and no -ffast-math hold at any -O)
CORE_FLAGS = ("-fno-builtin-sin", "-fno-builtin-cos", "-fno-fast-math", "-O3", "-flto")
DESCRIPTION = pythonfmu_exporter.DESCRIPTION.replace(", pythonfmu)", ", native C)")
WIN64 = "win64"
MINGW = "x86_64-w64-mingw32-gcc"
# the Windows build's flags: the linux ones but -fPIC (PE code needs none) and
# -fvisibility=hidden (a DLL exports only what is __declspec(dllexport): FMI2_Export, the fmi2
# functions); -static links libgcc and mingw's runtime in, so the DLL needs no DLL that
# Windows does not ship (libgcc_s_seh-1.dll, libwinpthread-1.dll). CORE_FLAGS as they are:
# mingw-w64's gcc (12) links -flto as gcc does
WIN64_FLAGS = tuple(f for f in compiled.CFLAGS if f not in ("-fPIC", "-fvisibility=hidden"))
WIN64_LDFLAGS = (*compiled.LDFLAGS, "-static")


def stage_sources(folder: Path, values: dict, guid: str, uid: str) -> list[str]:
    """The FMU's sources/ in `folder`: the core, gear.c, the glue and the two generated
    headers; the names of the C files to compile."""
    build.stage_sources(folder)
    for path in GLUE:
        shutil.copyfile(path, folder / path.name)
    (folder / HEADER).write_text(fmu_header.header(values, guid, uid), encoding="utf-8")
    return sorted(p.name for p in folder.glob("*.c"))


def export_native(model_toml: str | Path, out_dir: str | Path, win64: bool = True) -> Path:
    """Build out_dir/CrossGearTrain.fmu, native, with the start values of `model_toml`; return
    its path. `win64`: also the Windows DLL where mingw-w64 is installed; False for an FMU
    that only runs on this machine (a command's own build: the DLL would double the build's
    compiler time for nothing). Raises ModelFileError for a bad model file and ExportError
    for a failed build (the compiler's message included)."""
    values = load_model(Path(model_toml))
    compiled.check_platform()
    out_dir = Path(out_dir)
    uid, guid = uuid.uuid4().hex[:12], "{" + str(uuid.uuid4()) + "}"
    make_output_dir(out_dir)
    with tempfile.TemporaryDirectory(prefix="crossgear-native-") as tmp:
        sources = Path(tmp) / "sources"
        sources.mkdir()
        c_files = stage_sources(sources, values, guid, uid)
        binaries = compile_binaries(sources, Path(tmp), c_files, win64)
        xml = model_description(values, guid, c_files)
        target = out_dir / FMU_NAME
        compiled.write_fmu(target, MODEL_NAME, xml, binaries, sources)
    return target


def compile_binaries(sources: Path, folder: Path, c_files, win64: bool = True
                     ) -> list[tuple[str, Path]]:
    """(platform, binary) in `folder` for linux64 and, if `win64` and mingw-w64 is installed,
    win64:
    the two compilers run side by side (one after the other, the DLL would double the
    export's time). ExportError with the compiler's message, linux64's first, if one fails."""
    builds = [(compiled.PLATFORM, folder / f"{MODEL_NAME}.so", {})]
    if win64 and shutil.which(MINGW):
        builds.append((WIN64, folder / f"{MODEL_NAME}.dll",
                       {"compiler": MINGW, "flags": WIN64_FLAGS, "ldflags": WIN64_LDFLAGS}))
    with ThreadPoolExecutor(len(builds)) as pool:
        runs = [pool.submit(compiled.compile_binary, sources, binary, c_files, CORE_FLAGS, **how)
                for _, binary, how in builds]
        for run in runs:
            run.result()
    return [(platform, binary) for platform, binary, _ in builds]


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
