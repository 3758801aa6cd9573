"""`crossgear verify --quick`: passes on the baseline FMU, and fails (exit 1) when a tolerance
is made impossible or an FMU parameter is perturbed (the reference keeps the declared value)."""
from __future__ import annotations

import argparse
import contextlib
import json

import pytest

from harness import fmi
from harness.verification import cases, run as verification, tolerances
from harness.cli import verify as verify_cli


def _main(argv):
    parser = argparse.ArgumentParser()
    verify_cli.configure(parser)
    return verify_cli.run(parser.parse_args(argv))


@pytest.fixture(scope="module")
def quick(quick_verification):
    """The session's `crossgear verify --quick` (conftest.quick_verification)."""
    return quick_verification


@pytest.mark.xdist_group("quick_reproduction")
def test_quick_passes_and_writes_reports(quick, capsys):
    code, out = quick
    assert code == 0
    data = json.loads((out / "verify.json").read_text())
    assert data["passed"] is True and data["level"] == "quick"
    cases = {c["case"].split(" ")[0] for c in data["checks"]}
    assert {"static", "modes:", "transient", "transient_tight", "periodic", "sweep"} <= cases
    assert all(c["verdict"] == "PASS" for c in data["checks"])
    md = (out / "verify.md").read_text()
    assert "| case | quantity | difference | tolerance |" in md and "## Tolerances" in md
    for key in tolerances.TOLERANCES:
        assert f"**{key}**" in md


def test_static_forces_are_the_spec_values(fmu_path):
    with fmi.instance(fmu_path, {"mesh_phase_source": 0, "kappa[1]": 0.0}, echo=None) as inst:
        f = fmi.get_values(inst, ["F_mesh[1]", "F_mesh[2]"])
    assert f["F_mesh[1]"] == pytest.approx(183.33, abs=0.01)
    assert f["F_mesh[2]"] == pytest.approx(334.30, abs=0.01)


def test_impossible_tolerance_fails(fmu_path, tmp_path):
    # the three cases it reads (--only; the level's other cases are the quick run's)
    assert _main(["--fmu", str(fmu_path), "-o", str(tmp_path),
                  "--tol", "static_forces=1e-20", "--tol", "transient=1e-3",
                  "--only", "static forces", "--only", "transient 550 Hz",
                  "--only", "periodic 550 Hz"]) == 1
    data = json.loads((tmp_path / "verify.json").read_text())
    failed = {c["case"] for c in data["checks"] if c["verdict"] == "FAIL"}
    assert "static forces" in failed and "transient 550 Hz" in failed
    assert "periodic 550 Hz" not in failed


def test_perturbed_fmu_parameter_fails(fmu_path, tmp_path):
    # 1 % more mesh damping in the FMU only: the transients and the RMS must notice
    assert _main(["--fmu", str(fmu_path), "-o", str(tmp_path), "--set", "zeta_mesh=0.0202",
                  *[a for case in ("static forces", "transient 550 Hz", "transient 1650 Hz",
                                   "periodic 1000 Hz") for a in ("--only", case)]]) == 1
    data = json.loads((tmp_path / "verify.json").read_text())
    failed = {c["case"] for c in data["checks"] if c["verdict"] == "FAIL"}
    assert {"transient 550 Hz", "transient 1650 Hz", "periodic 1000 Hz"} <= failed
    assert "static forces" not in failed       # damping does not enter the statics


def test_unknown_tolerance_key_is_a_usage_error(fmu_path, tmp_path):
    from harness.cli.common import UsageError
    with pytest.raises(UsageError, match="--tol"):
        _main(["--fmu", str(fmu_path), "-o", str(tmp_path), "--tol", "nope=1"])


def test_loss_of_periodicity():
    f = [100.0, 110.0, 120.0, 130.0, 140.0]
    assert cases.loss_of_periodicity(f, [1, 1, 1, 1, 1]) is None
    assert cases.loss_of_periodicity(f, [1, 1, 2, 0, 1]) == 120.0
    assert cases.loss_of_periodicity(f, [0, 0, 1, 1, 0]) == 140.0   # a branch must first be held


@pytest.mark.xdist_group("quick_reproduction")
def test_quick_applies_the_protocol_to_both_solvers(quick):
    # the study protocol's imperfection reaches FMU and reference alike (docs/model.md §6 protocol)
    code, out = quick
    data = json.loads((out / "verify.json").read_text())
    assert data["cases"]["_model_values"]["phi0[3]"] == pytest.approx(1e-9)
    assert data["cases"]["_model_values"]["mesh_phase_source"] == 0


def test_case_values_reach_both_solvers(fmu_path, tmp_path):
    # a study case changes the model for both: the static forces still agree (a case given to
    # one solver only would fail, as test_perturbed_fmu_parameter_fails shows for --set)
    # (the one case it reads, on its own: run_case is how reproduce runs a level's cases)
    checks, _, _ = verification.run_case(fmu_path, "quick", "static forces",
                                         model_values={"tau_in": 400.0, "tau_load1": 200.0,
                                                       "tau_load2": 200.0})
    static = [c for c in checks if c.case == "static forces"]
    assert len(static) == 4 and all(c.passed for c in static)
    assert "732" in static[1].note or "1337" in static[1].note   # ~4 x the baseline 334.3 N


@pytest.mark.parametrize("case", ["backlash", "backlash:9", "nope:1", "backlash:x"])
def test_bad_case_is_a_usage_error_naming_the_cases(fmu_path, tmp_path, case):
    from harness.cli.common import UsageError
    with pytest.raises(UsageError, match="backlash:1..3"):
        _main(["--fmu", str(fmu_path), "-o", str(tmp_path), "--case", case])


def test_only_a_case_that_is_no_case_is_a_usage_error(fmu_path, tmp_path):
    from harness.cli.common import UsageError
    with pytest.raises(UsageError, match="'periodic 551 Hz': not a case of the quick level"):
        _main(["--fmu", str(fmu_path), "-o", str(tmp_path), "--only", "periodic 551 Hz"])


def test_only_runs_the_named_cases(fmu_path, tmp_path):
    assert _main(["--fmu", str(fmu_path), "-o", str(tmp_path), "--only", "static forces",
                  "--only", "ste_linear 1000 Hz"]) == 0
    data = json.loads((tmp_path / "verify.json").read_text())
    assert {c["case"] for c in data["checks"]} == {"static forces", "ste_linear 1000 Hz"}


def test_the_modal_check_gives_the_fmu_no_cause_to_warn(native_fmu_path, monkeypatch):
    """The modal check's torque pulse is an input at initialization, not a change before the
    first doStep, so the FMU logs no warning of a start out of equilibrium (every message of
    the case's instances is read; a warning is status fmi2Warning = 1 or worse)."""
    opened = []
    real = cases.fmi.instance

    @contextlib.contextmanager
    def recording(*args, **kwargs):
        with real(*args, **kwargs) as inst:
            opened.append(inst)
            yield inst

    monkeypatch.setattr(cases.fmi, "instance", recording)
    with fmi.extracted(native_fmu_path) as folder:
        pb = verification.make_problem(folder, fmi.model_description(folder))
        checks = cases.case_modes(pb, duration=0.05)
    assert opened and checks
    warnings = [text for inst in opened for status, text in inst.messages if status >= 1]
    assert not warnings, warnings
