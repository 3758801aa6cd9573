"""Building the FMUs: the one place the harness uses the project's exporters.

    path = build_fmu("models/baseline.toml", "out")     # out/CrossGearTrain.fmu, native C
    path = build_fmu("models/baseline.toml", "out", backend="pythonfmu")
    path = build_component("fan", "out", {"J": 0.05})   # out/FanLoad.fmu, compiled C
    path = build_component("fan", "out", implementation="python")   # the pythonfmu build

Everything else in the harness knows the FMU only through FMI (harness/fmi.py); the exporter
(fmu_src/exporter.py) and the components' exporters (fmu_src/components/exporter.py for
pythonfmu, compiled_exporter.py for C) are build tooling, as `crossgear export` is.

A component is built compiled unless asked otherwise: the same modelDescription and the same
numbers to rounding as the pythonfmu build (tests/fmu_src/components/test_components_compiled.py;
bit for bit on this machine), a call costs what the master's own call costs (a doStep 1.2 µs as
a bare ctypes call from Python, against 5.7 µs through pythonfmu), and no Python runs inside it,
so libcosim's worker threads never wait for the GIL on its account; the drivetrain runs 2.3
times faster under each master (benchmarks/cosim_masters.py). The pythonfmu build stays the
reference the compiled one is checked against, and the one for a machine without gcc.
"""
from __future__ import annotations

import shutil
import sys
from pathlib import Path
from typing import Any, Iterable, Mapping, Optional

from fmu_src.components.compiled_exporter import export_compiled_component
from fmu_src.components.exporter import export_component
from fmu_src.exporter import export
from fmu_src.native.exporter import export_native

from harness.protocol import DEFAULT_MODEL

IMPLEMENTATIONS = ("compiled", "python")     # of a component FMU: C, or pythonfmu
DEFAULT_IMPLEMENTATION = "compiled"
BACKENDS = ("native", "pythonfmu")           # of CrossGearTrain.fmu: C, or pythonfmu
DEFAULT_BACKEND = "native"


def build_fmu(model: str | Path = DEFAULT_MODEL, out_dir: str | Path = "out",
              extra_requirements: Iterable[str] = (), backend: Optional[str] = None,
              this_machine: bool = False) -> Path:
    """DIR/CrossGearTrain.fmu built from a model file (default models/baseline.toml).

    `backend`: "native" (the C core and FMI glue compiled with gcc: no Python inside) or
    "pythonfmu" (the Python core in a pythonfmu slave: needs Python with numba on the
    target); None is native, or pythonfmu with one line on stderr saying why when gcc is
    missing. The two give the same modelDescription and the same numbers bit for bit
    (tests/fmu_src/native/test_native_fmu.py). `extra_requirements` go into the pythonfmu
    FMU's requirements.txt; the native FMU has none. `this_machine`: an FMU a run here
    builds for itself, so the native one without the Windows DLL."""
    extra = list(extra_requirements)
    if backend is None:
        backend = DEFAULT_BACKEND
        if shutil.which("gcc") is None:
            backend = "pythonfmu"
            print("crossgear: gcc not found, so CrossGearTrain.fmu is the pythonfmu build "
                  "(it needs Python with numba where it runs); apt-get install gcc for the "
                  "native one", file=sys.stderr, flush=True)
    if backend == "native":
        if extra:
            raise ValueError(f"extra requirements {extra}: only the pythonfmu FMU has a "
                             "requirements.txt (backend 'pythonfmu'); the native FMU needs "
                             "nothing")
        return Path(export_native(model, out_dir, win64=not this_machine))
    if backend == "pythonfmu":
        return Path(export(model, out_dir, extra_requirements=extra))
    raise ValueError(f"backend {backend!r}: choose one of {', '.join(BACKENDS)}")


def build_component(name: str, out_dir: str | Path = "out",
                    parameters: Optional[Mapping[str, Any]] = None,
                    implementation: str = DEFAULT_IMPLEMENTATION) -> Path:
    """DIR/<ModelName>.fmu of a drivetrain component: "governor" (PIGovernor.fmu), "fan"
    (FanLoad.fmu) or "clock" (WindowClock.fmu), with `parameters` ({name: value}, any parameter
    or input) replacing start values; a refused value raises ParameterError (a ValueError)
    naming the variable and its allowed range. `implementation`: "compiled" (C, gcc) or
    "python" (pythonfmu)."""
    if implementation == "compiled":
        return Path(export_compiled_component(name, out_dir, parameters))
    if implementation == "python":
        return Path(export_component(name, out_dir, parameters))
    raise ValueError(f"implementation {implementation!r}: choose one of "
                     f"{', '.join(IMPLEMENTATIONS)}")
