"""The work of each stage of `crossgear reproduce` (harness/reproduction.py schedules it).

Functions at module level with plain arguments, so a worker process can run them: each one
computes one piece (a sweep, a study case's orbits, the power flow, ...) or writes what the
pieces gave (in the parent). A function that finishes a stage returns the stage's one-line
summary; one that fails raises (StageFailed when its files are written but report a
failure).
"""
from __future__ import annotations

import json
import sys
from dataclasses import replace
from pathlib import Path
from typing import Mapping, Optional, Sequence

from harness import claims as cl
from harness import engine, fmi
from harness.build import build_fmu
from harness.experiments import bifurcation as bf
from harness.experiments import orbit_studies
from harness.experiments import powerflow as pf
from harness.experiments import state_point
from harness.experiments import study
from harness.experiments.sweep import sweep_direction
from harness.output import bifurcation_files, nonlinear_files, orbit_studies_files
from harness.output import orbits_plots, plots, powerflow_files
from harness.output import study_files, verify_files
from harness.protocol import DIRECTIONS
from harness.verification import run as verification

OPERATING_POINTS = pf.FREQS                   # Hz, docs/model.md §7 / paper §3
STATE_POINTS = state_point.POINTS


class StageFailed(RuntimeError):
    """A stage finished but reports a failure (its outputs are written); message = why."""

    def __init__(self, message: str, summary: str = ""):
        super().__init__(message)
        self.summary = summary


def _stderr(text: str) -> None:
    print(text, file=sys.stderr, flush=True)


def fmu(out: Path, model: Path, backend: Optional[str] = None) -> tuple[Path, str]:
    path = build_fmu(model, out, backend=backend)
    kind = fmi.model_description(path).generationTool or "?"
    return path, (f"{path.name} ({path.stat().st_size / 1e6:.2f} MB, {kind}) from "
                  f"{model.name}")


# ---- studies --------------------------------------------------------------------------------

def sweep(folder: str, direction: str, freqs: Sequence[float], settle: int, record: int,
          start_values: Mapping) -> tuple:
    """One (case, direction) sweep of a study: (rows, seconds, error or None); the rows
    before a failure are kept (experiments/study.py)."""
    return study.sweep_job(folder, direction, freqs, settle, record, start_values)


def write_studies(results: Sequence[study.StudyResult], out: Path, grid) -> str:
    """DIR/studies/<study>/: the CSVs and summary.json of every study (the figures are jobs
    of their own)."""
    errors = []
    for res in results:
        study_files.write_study(res, out / "studies", figures=False)
        errors += res.errors
    curves = sum(len(c.rows) for r in results for c in r.cases)
    summary = (f"{len(results)} studies, {curves} curves of {len(grid.frequencies())} points "
               f"({grid.f_min:g}-{grid.f_max:g} Hz step {grid.df:g}, settle {grid.settle}, "
               f"record {grid.record})")
    if errors:
        raise StageFailed("; ".join(errors), summary)
    return summary


def study_figures(name: str, label: str, curves: list, folder: str) -> str:
    """The figures of one study from its cases' rows [(value, rows)]."""
    written = plots.study_figures(name, label, curves, Path(folder))
    return f"{name}: {len(written)} figures"


# ---- orbits ---------------------------------------------------------------------------------

def orbit_case(folder: str, job: orbit_studies.CaseJob):
    """One distinct study model's branches, traced (one core)."""
    return orbit_studies.run_case(folder, job)


def write_orbit_case(result, job: orbit_studies.CaseJob, out: Path,
                     rows: list) -> tuple[str, list]:
    """DIR/orbits/<case>/orbits.json and members.json (the figures: orbit_figures): the
    one-line summary and each member's sweep jumps (for orbits_summary)."""
    jumps = orbit_studies_files.write_case(result, job, out / "orbits", rows, figure=False)
    how = (f"derived from the baseline (load x{result.derived.load_factor:g}, backlash "
           f"{result.derived.shift_m * 1e3:+g} mm)" if result.derived
           else f"traced in {result.seconds:.1f} s")
    return f"{job.key}: {sum(len(b.points) for b in result.branches)} orbits, {how}", jumps


def orbit_figures(out: str, key: str, rows: list) -> str:
    """The figures of one case's orbits.json (the response and the multipliers)."""
    folder = Path(out) / "orbits" / key
    doc = json.loads((folder / "orbits.json").read_text())
    orbits_plots.response_figure(doc, rows, folder / "orbits.png")
    for branch in doc["branches"]:
        orbits_plots.multiplier_figure(doc, branch["id"],
                                       folder / f"multipliers_branch{branch['id']}.png")
    return f"{key}: {1 + len(doc['branches'])} figures"


def orbits_summary(out: Path, cases: Sequence[orbit_studies_files.CaseWritten]) -> str:
    """DIR/orbits/summary.json and landmarks.png from the cases written in this run
    ((job, typed OrbitsResult, each member's sweep jumps))."""
    summary = orbit_studies_files.studies_summary(out / "orbits", cases)
    orbits_plots.landmarks_figure(summary, out / "orbits" / "landmarks.png")
    cases = [c for s in summary["studies"].values() for c in s["cases"]]
    base = next((c for c in cases if c["key"] == "baseline"), None)
    text = f"{len(cases)} study cases ({len({c['key'] for c in cases})} distinct models)"
    if base and base["hysteresis"] and base["hysteresis"]["band_hz"]:
        lo, hi = base["hysteresis"]["band_hz"]
        text += f"; baseline hysteresis between bifurcations at {lo:.2f} and {hi:.2f} Hz"
    return text


# ---- the operating points, the diagram, the verification, the claims --------------------------

def powerflow(fmu_path: Path, out: Path, protocol: Mapping, s) -> str:
    folder = out / "powerflow"
    settings = {"freqs": list(OPERATING_POINTS), "periods": s.powerflow_periods,
                "settle": s.continuation_settle, "df": s.continuation_df, "set": dict(protocol),
                "samples_per_period": pf.SAMPLES_PER_PERIOD}
    try:
        result = pf.powerflow(fmu_path, OPERATING_POINTS, s.powerflow_periods,
                              s.continuation_settle, s.continuation_df, start_values=protocol)
    except engine.PartialResult as exc:
        if exc.done:
            _write_powerflow(pf.PowerflowResult(tuple(exc.done)), folder, settings)
        raise
    _write_powerflow(result, folder, settings)
    return f"{len(result.points)} points, window {s.powerflow_periods} mesh periods"


def _write_powerflow(result: pf.PowerflowResult, folder: Path, settings: Mapping) -> None:
    result = powerflow_files.with_figures(result, folder)
    powerflow_files.write_json(replace(result, settings=settings), folder / "powerflow.json")


def nonlinear(fmu_path: Path, out: Path, protocol: Mapping, s) -> str:
    result = state_point.state_points(fmu_path, points=list(STATE_POINTS),
                                      periods=s.nonlinear_periods, start_values=dict(protocol),
                                      settle=s.continuation_settle, df=s.continuation_df)
    nonlinear_files.write_nonlinear(result, out / "nonlinear")
    return ", ".join(f"{p.f_mesh:g} Hz {p.branch}: {p.kind}"
                     + (f" (period {p.period})" if p.period else "")
                     for p in result.points)


def bifurcation_direction(fmu_path: Path, protocol: Mapping, s,
                          direction: str) -> bf.BifurcationResult:
    """One direction's Poincaré samples (experiments/bifurcation.py, one core)."""
    return bf.bifurcation(fmu_path, df=s.bifurcation_df, samples=s.bifurcation_samples,
                          workers=1, start_values=dict(protocol), settle=s.bifurcation_settle,
                          directions=[direction])


def write_bifurcation(parts: Sequence[bf.BifurcationResult], out: Path, s) -> str:
    """Both directions' results as one (as bifurcation() with both gives it), written."""
    result = bf.joined(parts)
    bifurcation_files.write_bifurcation(result, out / "bifurcation")
    n = {d: len(b.f_mesh) if (b := result.branch(d)) is not None else 0 for d in DIRECTIONS}
    return (f"forward {n['forward']} and backward {n['backward']} points, "
            f"{s.bifurcation_samples} Poincaré samples each, step {s.bifurcation_df:g} Hz")


def verify(fmu_path: Path, out: Path, level: str, protocol: Mapping) -> str:
    def say(name, seconds, checks):
        if checks is None:                    # a message from inside a long case
            _stderr(f"    verify: {name}")
            return
        bad = sum(not c.passed for c in checks)
        _stderr(f"    verify {name}: {len(checks) - bad}/{len(checks)} pass ({seconds:.1f} s)")
    return _verified(verification.run_verify(fmu_path, level, progress=say,
                                             model_values=protocol), out)


def verify_case(fmu_path: Path, level: str, name: str, protocol: Mapping) -> tuple:
    """One case of a verification level (verification/run.py run_case, one core)."""
    return verification.run_case(fmu_path, level, name, model_values=protocol)


def write_verify(results: Mapping[str, tuple], fmu_path: Path, out: Path, level: str,
                 protocol: Mapping) -> str:
    """The level's report from its cases' results, written to DIR/verify/."""
    return _verified(verification.report(fmu_path, level, results, model_values=protocol),
                     out)


def _verified(result, out: Path) -> str:
    verify_files.write_reports(result, out / "verify")
    text = verify_files.summary(result)
    if not result.passed:
        failed = [f"{c.case}: {c.quantity}" for c in result.checks if not c.passed]
        raise StageFailed(f"{len(failed)} checks fail: " + "; ".join(failed[:8])
                          + (" ..." if len(failed) > 8 else ""), text)
    return text


def claims(out: Path) -> str:
    found = cl.evaluate(cl.load_results(out))
    cl.write_claims(found, out / "claims.json")
    counts = {v: sum(c.verdict == v for c in found) for v in cl.VERDICTS}
    return ", ".join(f"{n} {v}" for v, n in counts.items())
