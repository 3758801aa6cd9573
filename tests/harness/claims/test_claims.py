"""harness/claims/ on synthetic results: every rule is driven both ways (a claim that should
hold does, one that should not does not), the combination of verdicts, missing stages, and
the files (load_results, write_claims). No FMU: the results are built here.

The builders (study, powerflow_result, nonlinear_result, bifurcation_result, results) are
reused by test_report.py; the power flow, state points and bifurcation diagram are their
experiments' typed results, as claims.load_results returns them.
"""
from __future__ import annotations

import json
import math
from dataclasses import replace

import pytest

from harness.analysis import curves as analysis
from harness import claims as cl
from harness.experiments import sweep as sw
from harness.experiments.bifurcation import BifurcationBranch, BifurcationResult
from harness.experiments.powerflow import PowerflowPoint, PowerflowResult
from harness.experiments.state_point import NonlinearResult, StatePoint
from harness.output import nonlinear_files, powerflow_files
from harness.output.sweep_csv import write_csv

B_C = sw.B_C
FREQS = [float(f) for f in range(1000, 3001, 100)]     # 100 Hz grid
DF = 100.0


# ---- builders -------------------------------------------------------------------------------

def rows_for(sep_fw=(1800.0, 2500.0), sep_bw=(1500.0, 2500.0), mesh_std=0.01, twist_std=0.002,
             rms=1.0, period_sep=0, back=0.0, kd=1.0, freqs=FREQS,
             mesh_std_inside=None) -> list[dict]:
    """Sweep rows of both directions: a separated band per direction (None = none), constant
    std of x1..x4 and x5..x7 (in b_c units; `mesh_std_inside` inside the band), RMS of x
    `rms` (1% lower where separated), period 1 outside the band and `period_sep` (a number or
    a function of f) inside."""
    rows = []
    for d, band in (("forward", sep_fw), ("backward", sep_bw)):
        for f in sw.ordered(freqs, d):
            sep = band is not None and band[0] <= f <= band[1]
            row = {c: 0.0 for c in sw.COLUMNS}
            row.update(direction=d, f_mesh=f, Omega=2 * math.pi * f / 1.05e4)
            for i in range(1, 8):
                std = mesh_std if i <= 4 else twist_std
                if sep and i <= 4 and mesh_std_inside is not None:
                    std = mesh_std_inside
                row[f"std_u{i}"] = std * B_C
                row[f"x_rms{i}"] = rms * (0.99 if sep else 1.0) if i <= 4 else twist_std
                row[f"rms_u{i}"] = row[f"x_rms{i}"] * B_C
            for i in range(1, 5):
                row[f"sep{i}"] = 0.3 if sep else 0.0
                row[f"impacts{i}"] = 10 if sep else 0
                row[f"Kd{i}"] = kd * (3.0 if sep else 1.0)
                row[f"back{i}"] = back if sep else 0.0
            row["period"] = (period_sep(f) if callable(period_sep) else period_sep) if sep else 1
            row["mode5"] = 0.5 if sep else 1.0
            rows.append(row)
    return rows


def study(name: str, values, case_rows, label: str = "value") -> dict:
    """A study as claims.load_results returns it, its summary computed by harness.analysis."""
    cases = []
    for n, (value, rows) in enumerate(zip(values, case_rows)):
        fw, bw = analysis.split_directions(rows)
        cases.append({"case": n + 1, "value": value, "csv": f"case{n + 1}.csv",
                      "start_values": {}, "errors": {}, "seconds": {},
                      "curves": analysis.curve_summary(fw, bw)})
    summary = {"schema": 1, "study": name, "label": label, "values": list(values),
               "grid": {"f_min": FREQS[0], "f_max": FREQS[-1], "df": DF, "settle": 200,
                        "record": 100, "b_c": B_C},
               "cases": cases}
    return {"summary": summary, "cases": [{"value": v, "rows": r}
                                          for v, r in zip(values, case_rows)], "folder": ""}


def pf_point(f, branch, kd=(0.74, 1.32, 0.74, 1.32), sep=0.0, modes=(0, 0, 0, 0, 0, 1.0),
             p_mesh=(1114.0, 2028.0, 1114.0, 2028.0), p_mesh_std=(27.0, 23.0, 27.0, 23.0),
             p_out=(3141.6, 3141.6), port_std=0.3) -> PowerflowPoint:
    stats = lambda m, s: {"mean": m, "std": s, "min": m - 2 * s, "max": m + 2 * s}  # noqa: E731
    per_mesh = lambda m, s: {"mean": list(m), "std": list(s),  # noqa: E731
                             "min": [a - 2 * b for a, b in zip(m, s)],
                             "max": [a + 2 * b for a, b in zip(m, s)]}
    return PowerflowPoint(
        f_mesh=f, branch=branch, Kd=list(kd), F_max=[k * 200 for k in kd],
        mode_frac=list(modes), dominant_mode=5, mode_frac_sampled=list(modes),
        sep_frac=[sep] * 4, back_frac=[0.0] * 4, impacts=[10 if sep else 0] * 4,
        F_mesh=per_mesh([k * 150 for k in kd], [5.0] * 4),
        P={"in": stats(sum(p_out), port_std), "out1": stats(p_out[0], port_std),
           "out2": stats(p_out[1], port_std), "mesh": per_mesh(p_mesh, p_mesh_std)},
        P_mean={"in": sum(p_out), "out1": p_out[0], "out2": p_out[1]},
        power_balance={"out1_over_out2": p_out[0] / p_out[1]},
        window={"periods": 100, "samples_per_period": 20}, approach={}, figures={})


def powerflow_result(kd_1650_bwd=(3.3, 2.7, 3.4, 2.7), modes_1650_bwd=(0, .01, .02, .08, .5, .39),
                     p_std_1650=(1200.0, 1500.0, 1200.0, 1500.0)) -> PowerflowResult:
    """550 Hz periodic on both branches; 1650 Hz in contact forward, separating backward."""
    return PowerflowResult((
        pf_point(550.0, "forward"), pf_point(550.0, "backward"),
        pf_point(1650.0, "forward", kd=(1.03, 1.72, 1.03, 1.72),
                 p_mesh_std=(450.0, 600.0, 450.0, 600.0)),
        pf_point(1650.0, "backward", kd=kd_1650_bwd, sep=0.35, modes=modes_1650_bwd,
                 p_mesh_std=p_std_1650, port_std=1.7)))


def state_point(f, branch, kind, period, lyap) -> StatePoint:
    """A state point with the numbers the claims read (the records beside them empty)."""
    return StatePoint(f_mesh=f, branch=branch, kind=kind, period=period,
                      lyapunov_per_s=lyap, lyapunov_per_period=lyap / f, lyapunov_spread=10.0,
                      poincare_spread=0.0 if period else 0.3, spectrum_peaks_hz=[f],
                      classification={}, lyapunov={}, spectrum={}, x={}, contact_share={},
                      settled_periods={}, window={}, seconds={}, linear_modes={},
                      backlash_x=[])


def nonlinear_result(kind_1650_bwd="chaotic", kind_550="periodic") -> NonlinearResult:
    return NonlinearResult((
        state_point(550.0, "forward", kind_550, 1 if kind_550 == "periodic" else 0, -98.0),
        state_point(1650.0, "forward", "periodic", 1, -98.0),
        state_point(1650.0, "backward", kind_1650_bwd,
                    1 if kind_1650_bwd == "periodic" else 0, 190.0)))


def bifurcation_result(forward: dict, backward: dict, grid=None) -> BifurcationResult:
    """Branches from {"f_mesh", "x1", "period"} (their Poincaré spreads from x1)."""
    return BifurcationResult(grid or {}, tuple(
        BifurcationBranch(direction=d, poincare_spread=[max(x) - min(x) for x in part["x1"]],
                          **part) for d, part in (("forward", forward), ("backward", backward))))


def paper_like_studies() -> dict:
    """Studies that bear the paper out (the rules should find it so)."""
    return {
        "backlash": study("backlash", [0.04, 0.08, 0.12], [
            rows_for(sep_fw=(2200.0, 2400.0), sep_bw=(2100.0, 2400.0), mesh_std=0.010,
                     rms=0.8, period_sep=1),
            rows_for(sep_fw=(1900.0, 2500.0), sep_bw=(1700.0, 2500.0), mesh_std=0.012,
                     rms=1.6, period_sep=lambda f: 2 if f < 2200 else 0, kd=1.2),
            rows_for(sep_fw=(1600.0, 2700.0), sep_bw=(1300.0, 2800.0), mesh_std=0.015,
                     rms=2.4, period_sep=0, back=0.01, kd=1.5)]),
        "kappa": study("kappa", [0.1, 0.2, 0.3], [
            rows_for(sep_fw=(2000.0, 2400.0), sep_bw=(1900.0, 2400.0), mesh_std=0.005,
                     mesh_std_inside=0.02),
            rows_for(sep_fw=(1800.0, 2500.0), sep_bw=(1500.0, 2500.0), mesh_std=0.010,
                     mesh_std_inside=0.03),
            rows_for(sep_fw=(1200.0, 2600.0), sep_bw=(1100.0, 2600.0), mesh_std=0.015,
                     mesh_std_inside=0.05)]),
        "twist": study("twist", [5e7, 1e8, 2e8], [
            rows_for(twist_std=0.006, mesh_std=0.0100),
            rows_for(twist_std=0.003, mesh_std=0.0101),
            rows_for(twist_std=0.0015, mesh_std=0.0102)]),
        "helix": study("helix", [10.0, 15.0, 20.0, 25.0], [
            rows_for(mesh_std=0.008, twist_std=0.004), rows_for(mesh_std=0.010, twist_std=0.003),
            rows_for(mesh_std=0.012, twist_std=0.002),
            rows_for(mesh_std=0.015, twist_std=0.001)]),
        "torque": study("torque", [50.0, 100.0, 200.0, 400.0], [
            rows_for(sep_fw=(1500.0, 2500.0), sep_bw=(1300.0, 2500.0), mesh_std=0.005,
                     twist_std=0.001),
            rows_for(sep_fw=(1800.0, 2500.0), sep_bw=(1500.0, 2500.0), mesh_std=0.010,
                     twist_std=0.002),
            rows_for(sep_fw=(2000.0, 2600.0), sep_bw=(1700.0, 2600.0), mesh_std=0.020,
                     twist_std=0.004),
            rows_for(sep_fw=(2300.0, 2800.0), sep_bw=(2000.0, 2800.0), mesh_std=0.040,
                     twist_std=0.008, back=0.02)]),
    }


def results(studies=None, powerflow=None, nonlinear=None, bifurcation=None) -> dict:
    return {"studies": paper_like_studies() if studies is None else studies,
            "powerflow": powerflow_result() if powerflow is None else powerflow,
            "nonlinear": nonlinear_result() if nonlinear is None else nonlinear,
            "bifurcation": bifurcation, "verify": None, "reproduce": None}


def verdicts(res) -> dict:
    return {c.id: c.verdict for c in cl.evaluate(res)}


# ---- the rules, both ways ---------------------------------------------------------------------

def test_paper_like_results_bear_out_every_detailed_claim():
    v = verdicts(results())
    bad = {k: x for k, x in v.items()            # the twins: test below
           if x != cl.HOLDS and not k.endswith(cl.TWIN_SUFFIX) and k not in (
        "S3.2.in_jump_region",   # our synthetic 1650 Hz separates on one branch only
        "S3.2.unsteady_power",   # the synthetic port powers fluctuate by 5e-4 only
        "S2.1.chaos")}           # no bifurcation diagram given; covered below
    assert bad == {"C8": cl.PARTLY}, bad
    assert v["S3.2.in_jump_region"] == cl.PARTLY
    assert v["S3.2.unsteady_power"] == cl.FAILS


def test_the_twins_judge_the_error_studies_by_the_same_rules():
    """claims/ste.py: each load and backlash record again on torque_ste and backlash_ste.
    Paper-like results there bear them out as they do the plain ones; without them the twins
    are not measured (and say which study is missing)."""
    studies = paper_like_studies()
    same = {**studies, "torque_ste": studies["torque"], "backlash_ste": studies["backlash"]}
    v = verdicts(results(studies=same))
    for cid in cl.ste.TWINNED + cl.ste.DERIVED_TWINNED:
        assert v[cl.ste.twin_id(cid)] == v[cid], cid
    flat = study("backlash", [0.04, 0.08, 0.12],
                 [rows_for(rms=r, period_sep=1) for r in (0.8, 1.6, 2.4)])
    v = verdicts(results(studies={**same, "backlash_ste": flat}))
    assert v["T2.onset+ste"] == cl.FAILS and v["T2.onset"] == cl.HOLDS
    v = verdicts(results(studies=studies))
    assert {v[cl.ste.twin_id(c)] for c in cl.ste.TWINNED} == {cl.UNMEASURED}


def test_backlash_rules_fail_on_curves_that_do_not_depend_on_b():
    # our model's backlash study: the same dynamics for every b, only the RMS offset moves
    same = study("backlash", [0.04, 0.08, 0.12],
                 [rows_for(rms=r, period_sep=1) for r in (0.8, 1.6, 2.4)])
    v = verdicts(results(studies={**paper_like_studies(), "backlash": same}))
    assert v["T2.onset"] == cl.FAILS
    assert v["T2.width"] == cl.FAILS
    assert v["T2.amplitude"] == cl.PARTLY         # only the RMS including the mean rises
    assert v["T2.impacts"] == cl.FAILS
    assert v["T2.state"] == cl.FAILS              # every separated point period-1
    assert v["T2.double_sided"] == cl.FAILS
    assert v["T3.backlash"] == cl.FAILS and v["C2"] == cl.FAILS


def test_kappa_amplitude_partly_when_only_outside_rises():
    rows = [rows_for(mesh_std=m, mesh_std_inside=0.03) for m in (0.005, 0.01, 0.015)]
    v = verdicts(results(studies={**paper_like_studies(),
                                  "kappa": study("kappa", [0.1, 0.2, 0.3], rows)}))
    assert v["S2.2.amplitude"] == cl.PARTLY
    assert v["S2.2.onset"] == cl.FAILS            # same band for every κ
    rows = [rows_for(mesh_std=m, mesh_std_inside=m) for m in (0.015, 0.01, 0.005)]
    v = verdicts(results(studies={**paper_like_studies(),
                                  "kappa": study("kappa", [0.1, 0.2, 0.3], rows)}))
    assert v["S2.2.amplitude"] == cl.FAILS


def test_twist_rules_both_ways():
    # a 10% reduction of the twists is a trend (5% per step) but not "dramatic" (factor 2)
    weak = study("twist", [5e7, 1e8, 2e8],
                 [rows_for(twist_std=t) for t in (0.0030, 0.0028, 0.0027)])
    v = verdicts(results(studies={**paper_like_studies(), "twist": weak}))
    assert v["S2.3.torsional"] == cl.PARTLY
    # meshes change as much as the twists: not "minor"
    both = study("twist", [5e7, 1e8, 2e8],
                 [rows_for(twist_std=t, mesh_std=t * 3) for t in (0.006, 0.003, 0.0015)])
    v = verdicts(results(studies={**paper_like_studies(), "twist": both}))
    assert v["S2.3.torsional"] == cl.HOLDS
    assert v["S2.3.mesh_minor"] == cl.FAILS


def test_helix_rules_fail_when_twists_rise_with_beta():
    rising = study("helix", [10.0, 15.0, 20.0, 25.0],
                   [rows_for(mesh_std=0.010, twist_std=t) for t in (0.001, 0.002, 0.003, 0.004)])
    v = verdicts(results(studies={**paper_like_studies(), "helix": rising}))
    assert v["S2.4.twist_down"] == cl.FAILS
    assert v["S2.4.mesh_up"] == cl.FAILS          # flat mesh amplitude
    assert v["C5"] == cl.FAILS


def test_load_rules_fail_for_a_linear_scaling_without_back_flank_contact():
    # our model's load study: the same separated band for every load, amplitudes ∝ τ_in
    rows = [rows_for(mesh_std=0.01 * k, twist_std=0.002 * k) for k in (0.5, 1, 2, 4)]
    v = verdicts(results(studies={**paper_like_studies(),
                                  "torque": study("torque", [50.0, 100.0, 200.0, 400.0], rows)}))
    assert v["S2.5.suppress"] == cl.FAILS
    assert v["S2.5.double_sided"] == cl.FAILS
    assert v["S2.5.amplitude"] == cl.HOLDS
    assert v["S2.5.high_freq"] == cl.HOLDS
    assert v["C6"] == cl.PARTLY
    res = cl.evaluate(results(studies={**paper_like_studies(), "torque": study(
        "torque", [50.0, 100.0, 200.0, 400.0], rows)}))
    exponent = next(c for c in res if c.id == "S2.5.amplitude").measured["std_exponent_vs_load"]
    assert exponent == pytest.approx(1.0, abs=1e-3)


def test_periodic_regime_rules_fail_on_unbalanced_outputs():
    pf = powerflow_result()
    unbalanced = [replace(p, Kd=[1.3, 0.74, 0.8, 1.32],          # Kd1 != Kd3 and Kd2 < Kd1
                          P_mean={**p.P_mean, "out2": 0.9 * p.P_mean["out1"]},
                          P={**p.P, "mesh": {**p.P["mesh"],
                                             "mean": [1500.0, 1500.0, 1000.0, 2000.0]}})
                  for p in pf.points[:2]]
    pf = replace(pf, points=(*unbalanced, *pf.points[2:]))
    v = verdicts(results(powerflow=pf))
    for cid in ("S3.1.Kd_equal", "S3.1.Kd2_gt_Kd1", "S3.1.P_out_equal"):
        assert v[cid] == cl.FAILS, cid
    assert v["S3.1.path_power"] == cl.FAILS       # P1 = P2 and P1 != P3, P2 != P4
    assert v["C7"] == cl.PARTLY                   # S3.1.periodic still holds


def test_nonlinear_regime_rules_both_ways():
    v = verdicts(results())
    assert v["S3.2.Kd_rise"] == v["T4.modes"] == v["S3.2.chaotic"] == cl.HOLDS
    pf = powerflow_result(kd_1650_bwd=(1.0, 1.7, 1.0, 1.7), modes_1650_bwd=(0, 0, 0, 0, 0, 1.0),
                          p_std_1650=(100.0, 100.0, 100.0, 100.0))
    v = verdicts(results(powerflow=pf, nonlinear=nonlinear_result(kind_1650_bwd="periodic")))
    assert v["S3.2.Kd_rise"] == cl.FAILS          # ratios 1.35 and 1.29 < 2
    assert v["T4.modes"] == cl.FAILS
    assert v["S3.2.time_variant"] == cl.FAILS
    assert v["S3.2.chaotic"] == cl.FAILS
    assert v["C8"] == cl.FAILS
    v = verdicts(results(nonlinear=nonlinear_result(kind_1650_bwd="quasi-periodic")))
    assert v["S3.2.chaotic"] == cl.PARTLY


def test_only_the_separating_branch_is_judged_at_1650_hz():
    res = {c.id: c for c in cl.evaluate(results())}
    kd = res["S3.2.Kd_rise"]
    assert kd.note == "judged on: backward"
    assert min(kd.measured["forward"]["ratio_to_550"]) < cl.KD_FACTOR   # forward: in contact
    assert res["S3.2.in_jump_region"].measured["max_sep_frac"]["forward"] == 0.0


def test_chaos_from_the_bifurcation_diagram():
    # the claims read the experiment's own Poincaré period of each point (period 0: none)
    chaotic = [[0.9 + 0.01 * math.sin(7.3 * k * k) for k in range(12)]]
    fixed = [[0.95] * 12]
    bif = bifurcation_result(
        {"f_mesh": [1000.0, 2000.0], "x1": fixed + chaotic, "period": [1, 0]},
        {"f_mesh": [2000.0, 1000.0], "x1": chaotic + fixed, "period": [0, 1]})
    assert verdicts(results(bifurcation=bif))["S2.1.chaos"] == cl.HOLDS
    periodic_only = bifurcation_result(
        {"f_mesh": [1000.0, 2000.0], "x1": fixed * 2, "period": [1, 1]},
        {"f_mesh": [2000.0, 1000.0], "x1": fixed * 2, "period": [1, 1]})
    studies = paper_like_studies()
    for s in studies.values():   # no period column: only the bifurcation diagram counts
        for c in s["cases"]:
            for r in c["rows"]:
                r.pop("period")
    v = verdicts(results(studies=studies, bifurcation=periodic_only))
    assert v["S2.1.chaos"] == cl.FAILS
    assert v["T2.state"] == cl.UNMEASURED


# ---- helpers, combination, missing stages -----------------------------------------------------

def test_trend_and_freq_trend():
    assert cl.trend([1.2, 1.1], +1) == cl.HOLDS
    assert cl.trend([1.2, 1.01], +1) == cl.PARTLY      # second step within 5%
    assert cl.trend([1.2, 0.8], +1) == cl.FAILS        # a step against the trend
    assert cl.trend([0.8, 0.9], -1) == cl.HOLDS
    assert cl.trend([None], +1) == cl.UNMEASURED
    assert cl.freq_trend([1900.0, 1800.0, 1700.0], -1, 10.0) == cl.HOLDS
    assert cl.freq_trend([1900.0, 1900.0, 1700.0], -1, 10.0) == cl.PARTLY
    assert cl.freq_trend([1740.0, 1740.0, 1740.0], -1, 10.0) == cl.FAILS
    assert cl.freq_trend([1900.0, 1895.0], -1, 10.0) == cl.FAILS   # within half a grid step
    # a case that never separates has its onset above the sweep
    assert cl.freq_trend([None, 1800.0, 1700.0], -1, 10.0) == cl.HOLDS
    assert cl.freq_trend([1800.0, None], -1, 10.0) == cl.FAILS
    assert cl.freq_trend([None, None], -1, 10.0) == cl.FAILS


def test_combine():
    H, P, F, U = cl.HOLDS, cl.PARTLY, cl.FAILS, cl.UNMEASURED
    assert cl.combine([H, H]) == H
    assert cl.combine([H, F]) == P
    assert cl.combine([F, F]) == F
    assert cl.combine([F, U]) == F
    assert cl.combine([H, U]) == P
    assert cl.combine([U, U]) == U
    assert cl.combine([]) == U


def test_missing_stage_gives_not_measured_with_the_reason():
    res = results()
    res["powerflow"] = None
    claims = {c.id: c for c in cl.evaluate(res)}
    for cid in ("S3.1.Kd_equal", "S3.2.Kd_rise", "T4.modes"):
        assert claims[cid].verdict == cl.UNMEASURED
        assert "powerflow.json" in claims[cid].note
    assert claims["C7"].verdict == cl.PARTLY       # S3.1.periodic holds, the rest unmeasured
    assert claims["T2.onset"].verdict == cl.HOLDS  # the studies are unaffected
    res = results(studies={})
    assert all(c.verdict == cl.UNMEASURED for c in cl.evaluate(res)
               if c.id.startswith(("T2.", "S2.")))


def test_every_claim_of_the_paper_has_a_record():
    ids = [c.id for c in cl.evaluate(results())]
    assert len(ids) == len(set(ids))
    for needed in ("T2.onset", "T2.width", "T2.amplitude", "T2.state", "S2.2.onset",
                   "S2.2.amplitude", "S2.2.irregular", "S2.3.torsional", "S2.3.mesh_minor",
                   "S2.4.mesh_up", "S2.4.twist_down", "S2.5.suppress", "S2.5.double_sided",
                   "S2.5.amplitude", "S3.1.periodic", "S3.1.Kd_equal", "S3.1.Kd2_gt_Kd1",
                   "S3.1.P_out_equal", "S3.1.path_power", "S3.2.Kd_rise", "T4.modes",
                   "S3.2.chaotic", "S3.2.unsteady_power", "T3.backlash", "T3.kappa",
                   "T3.twist", "T3.helix", "T3.load", *[f"C{n}" for n in range(1, 9)]):
        assert needed in ids, needed
    for c in cl.evaluate(results()):
        assert c.verdict in cl.VERDICTS and c.claim and c.method and c.source


def test_load_results_and_write_claims_round_trip(tmp_path):
    studies = paper_like_studies()
    for name, s in studies.items():
        folder = tmp_path / "studies" / name
        folder.mkdir(parents=True)
        for n, case in enumerate(s["cases"]):
            write_csv(case["rows"], folder / f"case{n + 1}.csv")
        (folder / "summary.json").write_text(json.dumps(s["summary"]))
    powerflow_files.write_json(powerflow_result(), tmp_path / "powerflow" / "powerflow.json")
    nonlinear_files.write_nonlinear(nonlinear_result(), tmp_path / "nonlinear", figures=False)
    loaded = cl.load_results(tmp_path)
    assert sorted(loaded["studies"]) == sorted(studies)
    assert loaded["bifurcation"] is None and loaded["verify"] is None
    # the stages' files read back as their experiments' typed results
    assert loaded["powerflow"] == powerflow_result()
    assert loaded["nonlinear"].points == nonlinear_result().points
    claims = cl.evaluate(loaded)
    assert {c.id: c.verdict for c in claims} == verdicts(results())
    path = cl.write_claims(claims, tmp_path / "claims.json")
    doc = json.loads(path.read_text())
    assert [c["id"] for c in doc["claims"]] == [c.id for c in claims]
    assert sum(doc["counts"].values()) == len(claims)
    assert doc["thresholds"]["EQUAL_TOL"] == cl.EQUAL_TOL


def test_dynamic_state_rules_need_a_rise_with_the_parameter():
    # our model: about the same share of non-periodic separated points for every b
    flat = study("backlash", [0.04, 0.08, 0.12],
                 [rows_for(rms=r, period_sep=0) for r in (0.8, 1.6, 2.4)])
    res = {c.id: c for c in cl.evaluate(results(studies={**paper_like_studies(),
                                                          "backlash": flat}))}
    assert res["T2.state"].verdict == cl.FAILS
    assert "does not depend on b" in res["T2.state"].note
    # κ = 0.3 irregular (70%), but κ = 0.2 more so (100%): partly
    kappa = study("kappa", [0.1, 0.2, 0.3], [
        rows_for(period_sep=1),
        rows_for(period_sep=0),
        rows_for(period_sep=lambda f: 0 if f < 2200 else 2)])
    v = verdicts(results(studies={**paper_like_studies(), "kappa": kappa}))
    assert v["S2.2.irregular"] == cl.PARTLY
    kappa = study("kappa", [0.1, 0.2, 0.3], [rows_for(period_sep=1)] * 2
                  + [rows_for(period_sep=lambda f: 0 if f < 1900 else 2)])
    v = verdicts(results(studies={**paper_like_studies(), "kappa": kappa}))
    assert v["S2.2.irregular"] == cl.FAILS        # only 40% of the band without a period
