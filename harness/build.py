"""Building the FMU: the one place the harness uses the project's exporter.

    path = build_fmu("models/baseline.toml", "out")     # out/CrossGearTrain.fmu

Everything else in the harness knows the FMU only through FMI (harness/fmi.py); the exporter
(fmu_src/exporter.py) is build tooling, as `crossgear export` is.
"""
from __future__ import annotations

from pathlib import Path
from typing import Iterable

from fmu_src.exporter import export

from harness.protocol import DEFAULT_MODEL


def build_fmu(model: str | Path = DEFAULT_MODEL, out_dir: str | Path = "out",
              extra_requirements: Iterable[str] = ()) -> Path:
    """DIR/CrossGearTrain.fmu built from a model file (default models/baseline.toml)."""
    return Path(export(model, out_dir, extra_requirements=list(extra_requirements)))
