"""Building the FMUs: the one place the harness uses the project's exporters.

    path = build_fmu("models/baseline.toml", "out")     # out/CrossGearTrain.fmu
    path = build_component("fan", "out", {"J": 0.05})   # out/FanLoad.fmu, compiled C
    path = build_component("fan", "out", implementation="python")   # the pythonfmu build

Everything else in the harness knows the FMU only through FMI (harness/fmi.py); the exporter
(fmu_src/exporter.py) and the components' exporters (fmu_src/components/exporter.py for
pythonfmu, compiled_exporter.py for C) are build tooling, as `crossgear export` is.

A component is built compiled unless asked otherwise: the same modelDescription and the same
numbers to rounding as the pythonfmu build (tests/test_components_compiled.py; bit for bit on
this machine), a call costs what the master's own call costs (a doStep 1.2 µs as a bare
ctypes call from Python, against 5.7 µs through pythonfmu), and no Python runs inside it, so
libcosim's worker threads never wait for the GIL on its account; the drivetrain runs 2.3 times
faster under each master (benchmarks/cosim_masters.py). The pythonfmu build stays the
reference the compiled one is checked against, and the one for a machine without gcc.
"""
from __future__ import annotations

from pathlib import Path
from typing import Any, Iterable, Mapping, Optional

from fmu_src.components.compiled_exporter import export_compiled_component
from fmu_src.components.exporter import export_component
from fmu_src.exporter import export

from harness.protocol import DEFAULT_MODEL

IMPLEMENTATIONS = ("compiled", "python")     # of a component FMU: C, or pythonfmu
DEFAULT_IMPLEMENTATION = "compiled"


def build_fmu(model: str | Path = DEFAULT_MODEL, out_dir: str | Path = "out",
              extra_requirements: Iterable[str] = ()) -> Path:
    """DIR/CrossGearTrain.fmu built from a model file (default models/baseline.toml)."""
    return Path(export(model, out_dir, extra_requirements=list(extra_requirements)))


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
