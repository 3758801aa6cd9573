"""Shared fixtures: the baseline FMU is built once per test session.

The core's compiled cache lives in $CROSSGEAR_CACHE_DIR (default ~/.cache/crossgeartrain):
a first session compiles the numba kernels (tens of seconds), later sessions reuse them.
"""
from __future__ import annotations

import os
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


# pythonfmu 0.7.0 leaves the host's heap damaged once FMU instances have run the compiled core
# (see fmu_src/slave_template.py, _ALIVE). Keeping every slave alive removed the crash at
# fmi2FreeInstance, but about one test process in ten still aborts at exit, inside
# libgfortran's close_units during _dl_fini ("corrupted double-linked list"), after every
# test has passed and pytest has reported. The test process therefore ends with os._exit and
# pytest's own exit status once pytest is done (README: "Known problem: pythonfmu 0.7 teardown").
# CROSSGEAR_NORMAL_EXIT=1 lets the process exit normally (to study the fault).
def pytest_sessionfinish(session, exitstatus):
    session.config._crossgear_exitstatus = int(exitstatus)


def pytest_unconfigure(config):
    status = getattr(config, "_crossgear_exitstatus", None)
    if status is not None and not os.environ.get("CROSSGEAR_NORMAL_EXIT"):
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(status)
