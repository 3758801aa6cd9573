"""verify --full's shadow checks: the reference started from the FMU's state follows the FMU's
trajectory (so a shadow run compares the same motion), and the verdict logic that turns an
own-run difference into COEXIST only when the shadow check holds."""
from __future__ import annotations

import json
import math

import numpy as np
import pytest

from harness.protocol import U_NAMES, protocol_set
from harness import engine, fmi
from harness import reference as ref
from harness.verification import fmu_runs, full as vf, tolerances
from harness.verification.problem import make_problem, problem_spec

PROTOCOL = {"mesh_phase_source": 0, "phi0[3]": 1e-9}


def _shadow_difference(fmu_path, f: float, fmu_values=None, phase: float = 0.0,
                       settle: int = 30, periods: int = 10) -> tuple[float, float]:
    """(max |u_FMU - delta_ref| over `periods` mesh periods after `settle`, the transient
    tolerance 100 (atol + rtol max|delta|)): the reference starts from full.reference_start."""
    with fmi.extracted(fmu_path) as folder:
        md = fmi.model_description(folder)
        pb = make_problem(folder, md, PROTOCOL, fmu_values)
        with fmi.instance(folder, pb.start({"f_mesh": f}), model_description_=md,
                          echo=None) as inst:
            fmi.do_step(inst, settle / f)
            s0 = vf.reference_start(engine.end_state(inst))
            got = []
            for _ in range(periods):
                fmi.do_step(inst, 1.0 / f)
                got.append(list(fmi.get_values(inst, U_NAMES).values()))
    s0 = ref.State(s0.t, phase, s0.delta, s0.delta_rate, None)
    t = s0.t + np.arange(1, periods + 1) / f
    run = ref.simulate(pb.params, pb.inputs, f, t[-1], state0=s0, t_eval=t)
    got = np.asarray(got)
    tol = tolerances.TOLERANCES["transient"].value * (pb.atol + pb.rtol * np.abs(got).max())
    return float(np.abs(got - run.delta).max()), tol


@pytest.mark.parametrize("f", [550.0, 1650.0])
def test_reference_from_the_fmus_state_follows_the_fmu(fmu_path, f):
    diff, tol = _shadow_difference(fmu_path, f)
    assert diff < tol


def test_a_wrong_mesh_phase_or_a_perturbed_fmu_breaks_the_shadow(fmu_path):
    # the checks above can fail: a quarter period of mesh phase, or 1 % more stiffness in the
    # FMU alone, moves the trajectories apart by far more than the tolerance
    diff, tol = _shadow_difference(fmu_path, 550.0, phase=math.pi / 2)
    assert diff > 10 * tol
    diff, tol = _shadow_difference(fmu_path, 550.0, fmu_values={"k_mean[1]": 1.01 * 5e8})
    assert diff > 10 * tol


def _check(passed: bool) -> tolerances.Check:
    return tolerances.Check("c", "q", 0.5 if passed else 2.0, 1.0, "rel", passed, "n")


def test_coexisting_marks_only_a_failed_check():
    ok = tolerances.coexisting(_check(True), "why")
    assert ok.verdict == "PASS" and not ok.coexisting
    other = tolerances.coexisting(_check(False), "why")
    assert other.verdict == "COEXIST" and other.passed and other.note == "n; why"
    report = tolerances.Report("full", "x", [ok, other])
    assert report.passed
    assert not tolerances.Report("full", "x", [ok, _check(False)]).passed


def test_outside_counts_grid_steps_beyond_the_fmus_exits():
    assert vf._outside([1360.0, 1370.0], [1360.0], 10.0) == 0.0
    assert vf._outside([1360.0, 1370.0], [1390.0], 10.0) == 2.0
    assert vf._outside([1360.0, None], [1340.0], 10.0) == 2.0
    assert vf._outside([1360.0], [None], 10.0) == math.inf
    assert vf._outside([None], [1360.0], 10.0) == math.inf


def _backward(freqs, fmu_sep, ref_sep):
    """A backward sweep record: separated (sep_frac > 0) where flagged, no period anywhere."""
    def stats(sep):
        return {**{f"sep_frac[{i}]": 0.0 for i in range(1, 5)}, "sep_frac[1]": 0.1 * sep,
                "period": 0}

    class Point:
        def __init__(self, sep, k):
            self.stats = type("S", (), {"as_fmu_names": lambda _self: stats(sep)})()
            self.poincare = np.zeros((0, 7))
            self.final = ("ref", k)
    return {"freqs": freqs, "rows": [stats(s) for s in fmu_sep],
            "points": [Point(s, k) for k, s in enumerate(ref_sep)],
            "fmu_states": [("fmu", k) for k in range(len(freqs))],
            "fmu_ends": [("fmu_end", k) for k in range(len(freqs))]}


@pytest.mark.parametrize("shadow_exit, verdicts", [
    (1360.0, ["PASS", "COEXIST"]),      # the reference follows the FMU from its state
    (1550.0, ["FAIL", "FAIL"]),         # it does not: both count as failures
])
def test_exit_spread_verdicts(monkeypatch, shadow_exit, verdicts):
    # FMU separated down to 1370 Hz, the reference only down to 1560 Hz (k_twist 5e7)
    freqs = [float(f) for f in range(1700, 1300, -10)]
    backward = _backward(freqs, [f >= 1370 for f in freqs], [f >= 1560 for f in freqs])
    monkeypatch.setattr(fmu_runs, "continued_exit", lambda pb, fs, saved, k, s, r, sep: 1360.0)

    def continue_ref(pb, fs, state, k, s, r):
        return shadow_exit if state[0] == "fmu_end" else 1550.0
    monkeypatch.setattr(vf, "_continue_ref", continue_ref)
    pb = type("P", (), {"tol": dict(tolerances.TOLERANCES)})()
    checks, info = vf.case_exit_spread(pb, backward, 10, 10)
    assert [c.verdict for c in checks] == verdicts
    assert info["ref_exit_from_fmu_state"] == shadow_exit
    assert info["fmu_exits"] == [1360.0] * vf.N_FMU_RUNS


@pytest.fixture(scope="module")
def short_backward(fmu_path):
    """A two-point backward sweep (1660, 1650 Hz, in contact) of FMU and reference, states
    kept, as verify --full records it; 30 settle + 10 recorded periods per point."""
    with fmi.extracted(fmu_path) as folder:
        pb = make_problem(folder, fmi.model_description(folder), PROTOCOL)
        yield pb, vf.sweep_direction(problem_spec(pb), "backward", [1650.0, 1660.0], 30, 10)


def test_sweeps_on_a_dask_scheduler_equal_the_local_ones(fmu_path):
    from dask.distributed import LocalCluster
    freqs = [1650.0, 1660.0]
    with fmi.extracted(fmu_path) as folder:
        pb = make_problem(folder, fmi.model_description(folder), PROTOCOL)
        here = vf.run_directions(pb, freqs, 30, 10, workers=1)
        pb.fmu_file = fmu_path
        with LocalCluster(n_workers=2, threads_per_worker=1, dashboard_address=None) as c:
            pb.scheduler = c.scheduler_address
            there = vf.run_directions(pb, freqs, 30, 10)
    for d in ("forward", "backward"):
        assert [s.data for s in there[d]["fmu_states"]] == \
            [s.data for s in here[d]["fmu_states"]]
        for a, b in zip(there[d]["rows"], here[d]["rows"]):
            assert a["rms_u[1]"] == b["rms_u[1]"] and np.array_equal(a["poincare"],
                                                                     b["poincare"])
        assert [p.stats.rms_u[0] for p in there[d]["points"]] == \
            [p.stats.rms_u[0] for p in here[d]["points"]]


def test_chaotic_case_compares_shadow_and_own_runs(short_backward):
    pb, backward = short_backward
    assert backward["freqs"] == [1660.0, 1650.0] and len(backward["fmu_ends"]) == 2
    checks, info = vf.case_chaotic(pb, backward, 1650.0, 40, block=10)
    shadow = [c for c in checks if "from the FMU's state" in c.case]
    assert len(shadow) == len(checks) // 2 == 21
    assert len(info["fmu_runs"]) == vf.N_CHAOTIC_RUNS
    # a periodic point in contact: both runs are the FMU's motion, far inside the tolerances
    assert all(c.verdict == "PASS" and c.measured < 1e-3 * c.tolerance for c in checks)
    assert info["reference_from_fmu_state"]["rms_u[1]"] == pytest.approx(
        info["fmu"]["rms_u[1]"], rel=1e-6)


@pytest.mark.parametrize("shadow_holds", [True, False])
def test_chaotic_own_difference_is_coexist_only_if_the_shadow_holds(short_backward,
                                                                    monkeypatch, shadow_holds):
    pb, backward = short_backward
    real = vf._ref_blocks

    def ref_blocks(pb_, f, window, block, state0):
        blocks = [dict(b) for b in real(pb_, f, window, block, state0)]
        own = state0 is backward["points"][-1].final
        if own or not shadow_holds:            # another attractor: Kd 20 % higher
            for b in blocks:
                b.update({f"Kd[{i}]": 1.2 * b[f"Kd[{i}]"] for i in range(1, 5)})
        return blocks
    monkeypatch.setattr(vf, "_ref_blocks", ref_blocks)
    checks, _ = vf.case_chaotic(pb, backward, 1650.0, 40, block=10)
    kd = {c.case.endswith("state"): c.verdict for c in checks
          if c.quantity.startswith("Kd[1]")}
    assert kd == ({True: "PASS", False: "COEXIST"} if shadow_holds
                  else {True: "FAIL", False: "FAIL"})


def test_forward_chaotic_point_is_the_middle_of_the_first_chaotic_stretch():
    freqs = [1630.0 + 10 * k for k in range(8)]
    run = {"freqs": freqs, "rows": [{"period": p} for p in (0, 1, 1, 0, 0, 0, 1, 0)]}
    assert vf.forward_chaotic_point(run, 1650.0) == 1670.0     # of 1660..1680
    run["rows"][2]["period"] = 0
    assert vf.forward_chaotic_point(run, 1650.0) == 1670.0     # of 1650..1680
    run["rows"] = [{"period": p} for p in (0, 1, 1, 2, 1, 1, 1, 1)]   # chaos only below
    assert vf.forward_chaotic_point(run, 1650.0) is None


def test_chaotic_checks_measure_the_reference_outside_the_fmus_spread():
    pb = type("P", (), {"tol": dict(tolerances.TOLERANCES)})()
    def stats(x):
        return {name: x for name, _ in vf.CHAOTIC_QUANTITIES}
    runs = [stats(1.00), stats(1.04), stats(0.98)]
    inside = vf._chaotic_checks(pb, "c", runs, stats(1.03), "")
    assert all(c.passed and c.measured == 0.0 for c in inside)
    above = {c.quantity: c for c in vf._chaotic_checks(pb, "c", runs, stats(1.10), "")}
    assert above["rms_u[1]"].measured == pytest.approx(0.06 / 1.10)     # rel: 2 % -> fails
    assert not above["rms_u[1]"].passed
    assert above["mode_frac[0]"].measured == pytest.approx(0.06)         # abs: 0.02 -> fails
    kd = above["Kd[1] (mean of 100-period values)"]
    assert kd.measured == pytest.approx(0.06 / 1.10) and not kd.passed   # 5 % -> fails
    assert "Kd[1] (window maximum)" in above
    near = {c.quantity: c for c in vf._chaotic_checks(pb, "c", runs, stats(1.07), "")}
    assert near["Kd[2] (window maximum)"].passed and not near["rms_u[2]"].passed


def test_full_sweep_case_runs_end_to_end_on_a_short_grid(short_backward):
    # in contact at 1640..1660 Hz: no exit, no forward chaotic point, everything passes
    pb, _ = short_backward
    checks, info = vf.case_full_sweep(pb, [1640.0, 1650.0, 1660.0], 20, 10, 1650.0, 20,
                                      workers=1, block=10)
    assert checks and all(c.verdict == "PASS" for c in checks)
    assert info["forward_chaotic_point"] is None and "chaotic_forward" not in info
    assert {c.case for c in checks} >= {"sweep forward", "sweep backward",
                                        "chaotic 1650 Hz (backward)",
                                        "exit frequency (backward)"}


def test_window_stats_combine_equal_blocks():
    def block(rms, sep, kd):
        return {**{f"rms_u[{i}]": rms for i in range(1, 8)},
                **{f"mode_frac[{m}]": sep / 2 for m in range(6)},
                **{f"sep_frac[{i}]": sep for i in range(1, 5)},
                **{f"Kd[{i}]": kd for i in range(1, 5)}}
    w = vf.window_stats([block(3.0, 0.2, 2.0), block(4.0, 0.4, 5.0)])
    assert w["rms_u[1]"] == pytest.approx(math.sqrt(12.5))     # RMS includes the mean
    assert w["sep_frac[2]"] == pytest.approx(0.3) and w["mode_frac[0]"] == pytest.approx(0.15)
    assert w["Kd[3]"] == pytest.approx(3.5) and w["Kd_window[3]"] == 5.0


def test_chaotic_window_must_be_whole_blocks(short_backward):
    pb, backward = short_backward
    with pytest.raises(ValueError, match="multiple of the block"):
        vf.case_chaotic(pb, backward, 1650.0, 45, block=10)


def test_chaotic_case_is_the_same_with_its_reference_runs_in_two_processes(short_backward):
    pb, backward = short_backward
    one = vf.case_chaotic(pb, backward, 1650.0, 20, block=10, workers=1)
    two = vf.case_chaotic(pb, backward, 1650.0, 20, block=10, workers=2)
    assert one[1] == two[1]                           # bit for bit: the same computation
    assert [c.measured for c in one[0]] == [c.measured for c in two[0]]


@pytest.mark.xdist_group("short_full_verification")
@pytest.mark.slow
def test_an_interrupted_full_verification_resumes_to_the_same_checks(fmu_path, tmp_path,
                                                                     monkeypatch,
                                                                     short_full_verification):
    # Ctrl-C in the chaotic case: the two sweeps are kept; the same run again reads them back
    # (no sweep runs) and its checks equal those of an uninterrupted run (the session's
    # shortened full verification, conftest.short_full_verification, of the study protocol).
    # Only the case that keeps parts runs (`only`): the level's other cases are computed by
    # that session run, and nothing of them is resumed.
    from harness.verification import run as verification
    from tests.conftest import short_full_sweep, short_ste_sweep
    _, _, out = short_full_verification
    case = "sweep default, chaotic points, exit spread"
    whole = json.loads((out / "verify" / "verify.json").read_text())["checks"]
    monkeypatch.setattr(verification, "FULL_SWEEP", short_full_sweep())
    monkeypatch.setattr(verification, "STE_SWEEP", short_ste_sweep())
    original = vf.case_chaotic

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt
    resume = tmp_path / ".resume"
    monkeypatch.setattr(vf, "case_chaotic", interrupted)
    with pytest.raises(KeyboardInterrupt):
        verification.run_verify(fmu_path, "full", model_values=protocol_set(),
                                resume_dir=resume, only=[case])
    assert sorted(p.name for p in resume.glob("*.pickle")) == ["sweep_backward.pickle",
                                                              "sweep_forward.pickle"]
    monkeypatch.setattr(vf, "case_chaotic", original)
    swept = []
    monkeypatch.setattr(vf, "sweep_direction", lambda *a, **k: swept.append(a) or None)
    again = verification.run_verify(fmu_path, "full", model_values=protocol_set(),
                                    resume_dir=resume, only=[case])
    assert swept == [] and not resume.exists()
    names = {c.case for c in again.checks}          # the full sweep case's checks
    assert len(again.checks) > 5 and any("chaotic" in n for n in names), names
    assert [(c.case, c.quantity, c.measured, c.passed) for c in again.checks] == \
        [(c["case"], c["quantity"], c["measured"], c["passed"]) for c in whole
         if c["case"] in names]
