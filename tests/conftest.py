"""Shared fixtures: the baseline FMU is built once per test session.

The core's compiled cache lives in $CROSSGEAR_CACHE_DIR (default ~/.cache/crossgeartrain):
a first session compiles the numba kernels (tens of seconds), later sessions reuse them.
"""
from __future__ import annotations

import os
import sys
from pathlib import Path

import pytest

from tests.paths import ROOT     # the root is on sys.path: pyproject.toml's pytest pythonpath

BASELINE = ROOT / "models" / "baseline.toml"


@pytest.fixture(scope="session")
def fmu_path(tmp_path_factory) -> Path:
    """models/baseline.toml exported once into a session temp folder."""
    from fmu_src.exporter import export
    return export(BASELINE, tmp_path_factory.mktemp("fmu"))


@pytest.fixture(scope="session")
def native_fmu_path(tmp_path_factory) -> Path:
    """models/baseline.toml exported once as the native FMU (fmu_src/native)."""
    from fmu_src.native.exporter import export_native
    return export_native(BASELINE, tmp_path_factory.mktemp("native-fmu"))


# ---- the expensive runs, once a session, for every test that reads them ----------------------

@pytest.fixture(scope="session")
def quick_reproduction(native_fmu_path, tmp_path_factory):
    """(exit code, DIR) of `crossgear reproduce --quick --workers 2 --fmu FMU -o DIR` on the
    native FMU (the default build; the pythonfmu one gives the same bits): the report's
    tests, its rendering and the outputs' fingerprint all read this one run."""
    from harness import cli
    out = tmp_path_factory.mktemp("reproduce-quick")
    code = cli.main(["reproduce", "--quick", "--workers", "2", "--fmu", str(native_fmu_path),
                     "--no-progress", "-o", str(out)])
    return code, out


@pytest.fixture(scope="session")
def quick_verification(quick_reproduction):
    """(exit code, DIR) of the native FMU's quick verification: DIR/verify of the session's
    `reproduce --quick` (its verify stage is `crossgear verify --quick` case by case on the
    same FMU with the same protocol; the two write the same verify.json bit for bit, both
    equal to the reference's in tests/data/outputs_before_engine.json), with reproduce's exit
    code. The `verify` command itself runs whole through the pythonfmu FMU in
    test_outputs_unchanged and with --only in tests/harness/verification/test_verify.py."""
    code, out = quick_reproduction
    return code, out / "verify"


def short_full_sweep():
    """The full verification's whole default sweep (20 min) as a 3-point sweep in contact
    (settle 20, record 10; the chaotic point 1650 Hz over 20 periods in blocks of 10); the
    other cases of the level only the quick level lacks run as they are, but the swept
    transmission error (short_ste_sweep)."""
    from harness.verification import run as verification
    return verification.FullSweep((1640.0, 1650.0, 1660.0), 20, 10, 1650.0, 20, 10, workers=1)


def short_ste_sweep():
    """The full verification's swept transmission-error case as two points (1000 Hz
    separating, 1100 Hz), settle 20, record 10."""
    from harness.verification import run as verification
    return verification.SteSweep((1000.0, 1100.0), 20, 10)


def full_only_plan():
    """verification.plan with the full level's cases that the quick level has too left out:
    the session's `reproduce --quick` runs them on the same FMU with the same protocol
    (quick_reproduction), so the full run checks what only the full level has."""
    from harness.verification import run as verification
    plan = verification.plan
    quick = {name for name, _ in plan("quick")}

    def full_only(level):
        cases = plan(level)
        return cases if level != "full" else [c for c in cases if c[0] not in quick]
    return full_only


@pytest.fixture(scope="session")
def short_full_verification(native_fmu_path, tmp_path_factory):
    """(run record, lines, DIR) of `reproduce --verify full --stage verify` (the study
    protocol) with the shortened full sweep and without the cases the quick level has
    (full_only_plan): the level's run that the reproduction test reads and the interrupted
    run's resume is compared with."""
    from harness import reproduction as rp
    from harness.verification import run as verification
    out = tmp_path_factory.mktemp("verify-full")
    lines: list = []
    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(verification, "FULL_SWEEP", short_full_sweep())
        patch.setattr(verification, "STE_SWEEP", short_ste_sweep())
        patch.setattr(verification, "plan", full_only_plan())
        record = rp.reproduce(out, quick=True, workers=1, fmu_path=native_fmu_path, bars=False,
                              verify_level="full", stages={"verify"}, progress=lines.append)
    return record, lines, out


# pythonfmu 0.7.0 leaves the host's heap damaged once its FMU instances have run the compiled
# core (see fmu_src/slave_template.py, _ALIVE): the slaves are kept alive, and the double
# release of pythonfmu's PyState at exit is undone by fmu_src/pythonfmu_fixes.py (0 aborts in
# 50 processes, benchmarks/exit_abort.py). The test process runs hundreds of pythonfmu
# instances beside the native ones, so it still ends with os._exit and pytest's own exit
# status once pytest has reported: no teardown of a damaged heap can turn a passed run into a
# crash (docs/fmi.md: "Known problem: pythonfmu 0.7 teardown"). CROSSGEAR_NORMAL_EXIT=1 lets the
# process exit normally (to study the fault).
def pytest_sessionfinish(session, exitstatus):
    session.config._crossgear_exitstatus = int(exitstatus)


def pytest_unconfigure(config):
    status = getattr(config, "_crossgear_exitstatus", None)
    if status is not None and not os.environ.get("CROSSGEAR_NORMAL_EXIT"):
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(status)
