"""Shared fixtures: the baseline FMU is built once per test session.

The core's compiled cache lives in $CROSSGEAR_CACHE_DIR (default ~/.cache/crossgeartrain):
a first session compiles the numba kernels (tens of seconds), later sessions reuse them.
"""
from __future__ import annotations

import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

BASELINE = ROOT / "models" / "baseline.toml"


@pytest.fixture(scope="session")
def fmu_path(tmp_path_factory) -> Path:
    """models/baseline.toml exported once into a session temp folder."""
    from fmu_src.exporter import export
    return export(BASELINE, tmp_path_factory.mktemp("fmu"))
