"""Compile the C core (fmu_src/native/c) with gcc: core_tables.h generated from the Python core
first (headers.py), the flags that keep the arithmetic the Python core's.

    library = build_core("out/native")       # out/native/libcrossgear_core.so

-ffp-contract=off: no a*b + c fused into one rounding (numba does not fuse either, checked in
its assembly); -fno-fast-math (the default, said): IEEE semantics, no reassociation;
-fno-builtin for the libm calls: gcc would merge a cos and a sin of one argument into
sincos, which numba does not.
"""
from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

from fmu_src.native import headers

SOURCES = Path(__file__).resolve().parent / "c"
CFLAGS = ("-O2", "-std=c11", "-fPIC", "-ffp-contract=off", "-fno-fast-math",
          "-fno-builtin-sin", "-fno-builtin-cos", "-Wall", "-Wextra", "-Werror")


class BuildError(RuntimeError):
    """gcc is missing or refused the sources; the message says which."""


def compiler() -> str:
    gcc = shutil.which("gcc")
    if gcc is None:
        raise BuildError("gcc is not installed (Debian: apt-get install gcc libc6-dev)")
    return gcc


def stage_sources(folder: str | Path) -> list[Path]:
    """The C sources and the generated core_tables.h copied into `folder`."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    copied = []
    for path in sorted(SOURCES.glob("*.[ch]")):
        target = folder / path.name
        shutil.copyfile(path, target)
        copied.append(target)
    copied.append(headers.write(folder))
    return copied


# the FMU's model over the FMI glue (fmu_src/components/c/model.h), not part of the core
FMU_MODEL = "gear.c"


def build_core(folder: str | Path, name: str = "libcrossgear_core.so") -> Path:
    """The core as a shared library in `folder` (sources staged there too): the stepping
    core and its start (constants, equilibria), without the FMU's model file."""
    folder = Path(folder)
    sources = [p for p in stage_sources(folder) if p.suffix == ".c" and p.name != FMU_MODEL]
    target = folder / name
    proc = subprocess.run([compiler(), *CFLAGS, "-shared", "-o", str(target),
                           *map(str, sources), f"-I{folder}", "-lm"],
                          capture_output=True, text=True)
    if proc.returncode != 0:
        raise BuildError(f"gcc failed on the core: {proc.stderr[-3000:]}")
    return target
