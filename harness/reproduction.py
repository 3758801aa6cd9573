"""Reproduce the paper in one run: studies, power flow, nonlinear states, bifurcation diagrams,
verification, then the claims table and report.html.

    run = reproduce("out/reproduce", quick=True, workers=2)
    run["ok"], run["stages"]            # DIR/report.html, DIR/claims.json, DIR/reproduce.json

Stages, in order, each through the public function of its module, each writing under DIR:

    fmu          models/baseline.toml exported to DIR/CrossGearTrain.fmu (unless fmu_path)
    studies      experiments.study run_studies + output.study_files, every study of
                 models/studies.toml -> DIR/studies/<name>/
    powerflow    experiments.powerflow at 550 and 1650 Hz, both branches -> DIR/powerflow/
    nonlinear    experiments.state_point at 550 fwd, 1650 fwd, 1650 bwd -> DIR/nonlinear/
    bifurcation  experiments.bifurcation, Poincaré samples along both sweeps
                 -> DIR/bifurcation/
    orbits       experiments.orbit_studies: the periodic-orbit branches, Floquet multipliers
                 and bifurcations of every distinct study case on its sweep grid (the
                 baseline to period 2), each sweep jump matched to a bifurcation
                 -> DIR/orbits/<case>/, DIR/orbits/summary.json and landmarks.png
    verify       verification.run run_verify + output.verify_files -> DIR/verify/
    claims       harness.claims on the files written -> DIR/claims.json

then DIR/reproduce.json (stages, times, settings, versions) and DIR/report.html. A stage that
fails does not stop the others: its error is recorded and shown in the report, and `ok` is
False (the CLI exits non-zero). A stage that needs the FMU is skipped if there is none.

Every FMU run uses the study protocol of models/studies.toml ([protocol.set]: the prescribed
mesh phase and the 1e-9 rad A/C imperfection), read by harness/protocol.py load_protocol as
`crossgear study` reads it.
"""
from __future__ import annotations

import json
import platform
import subprocess
import sys
import time
import traceback
from concurrent.futures import as_completed
from dataclasses import asdict, dataclass
from datetime import datetime, timezone
from importlib import metadata
from pathlib import Path
from typing import Callable, Mapping, Optional

from harness import claims as cl
from harness import engine, report
from harness.build import build_fmu
from harness.experiments import bifurcation as bf
from harness.experiments import orbit_studies
from harness.experiments import powerflow as pf
from harness.experiments import state_point
from harness.experiments import study as st
from harness.output import bifurcation_files, nonlinear_files, orbit_studies_files
from harness.output import orbits_plots, plots, powerflow_files
from harness.output import study_files, verify_files
from harness.jsondata import jsonable
from harness.output.sweep_csv import read_csv
from harness.parallel import check_workers, process_pool
from harness.progress import counter_bar
from harness.protocol import DEFAULT_MODEL, DEFAULT_STUDIES, ROOT, load_protocol
from harness.verification import run as verification

RUN_NAME = "reproduce.json"
OPERATING_POINTS = pf.FREQS                   # Hz, docs/model.md §7 / paper §3
STATE_POINTS = state_point.POINTS


@dataclass(frozen=True)
class Settings:
    """What each stage runs. FULL is the paper's protocol; QUICK a coarse one for a check in
    under a minute (the jump region is still resolved: onset and band edges to 50 Hz)."""

    quick: bool
    study_df: Optional[float]          # Hz; None = the studies file's protocol
    study_settle: Optional[int]        # mesh periods
    study_record: Optional[int]
    continuation_df: float             # Hz, steps of the power flow / state point approach
    continuation_settle: int           # mesh periods at every continuation point
    powerflow_periods: int             # mesh periods recorded at an operating point
    nonlinear_periods: int             # mesh periods recorded at a state point
    bifurcation_df: float              # Hz
    bifurcation_samples: int           # Poincaré samples per point
    bifurcation_settle: int            # mesh periods settled at every point
    verify_level: str                  # "quick" or "full"
    orbits_period: int                 # longest period traced for the non-baseline cases


# orbits_period: the full run traces every study case to period 2, so that the backward end of
# each case's hysteresis (a period-2 fold in the baseline) is found, not only the baseline's.
FULL = Settings(quick=False, study_df=None, study_settle=None, study_record=None,
                continuation_df=10.0, continuation_settle=200, powerflow_periods=1000,
                nonlinear_periods=200,
                bifurcation_df=10.0, bifurcation_samples=50, bifurcation_settle=200,
                verify_level="quick", orbits_period=2)
# The full run verifies at the quick level: `crossgear verify --full` (the whole default sweep
# in both solvers) takes ~20 minutes on 2 cores, twice the run's 10-minute budget. Its reports,
# written to DIR/verify_full/<case>/ by `crossgear verify --full -o DIR/verify_full/<case>`,
# are shown in the report beside the quick level's (`--verify full` runs it here).
# Quick: 50 Hz steps still show the baseline's jump region and hysteresis (measured: forward
# onset 1750 Hz, backward separation down to 1400 Hz; the 10 Hz grid gives 1740 and 1380 Hz),
# but its upper end comes out at 2350 instead of 2810 Hz: 50 Hz steps throw the continuation
# off the separated motion earlier. Quick is a check of the pipeline, not the paper's
# numbers. The operating points are approached on the same coarse grid, so they sit on
# the branches the quick studies show. 100 settle periods are 17 time constants of the least damped mode (decay 94 1/s) at
# 550 Hz and still 3 at 3000 Hz, where continuation starts each point next to its orbit;
# 50 recorded periods are exact for periodic points (whole periods) and a shorter average in
# the chaotic band. The other windows are halved or less in the same spirit. The orbits
# trace the cases other than the baseline to period 1 only (the baseline to period 2 in
# both): period-2 branches are most of the stage's cost.
QUICK = Settings(quick=True, study_df=50.0, study_settle=100, study_record=50,
                 continuation_df=50.0, continuation_settle=100, powerflow_periods=200,
                 nonlinear_periods=100,
                 bifurcation_df=50.0, bifurcation_samples=20, bifurcation_settle=100,
                 verify_level="quick", orbits_period=1)


@dataclass
class Stage:
    name: str
    status: str = "skipped"            # ok | failed | skipped
    seconds: float = 0.0
    summary: str = ""
    error: Optional[str] = None
    detail: Optional[str] = None       # traceback of a failure

    def as_dict(self) -> dict:
        return asdict(self)


class StageFailed(RuntimeError):
    """A stage finished but reports a failure (its outputs are written); message = why."""

    def __init__(self, message: str, summary: str = ""):
        super().__init__(message)
        self.summary = summary


Progress = Callable[[str], None]


def _stderr(text: str) -> None:
    print(text, file=sys.stderr, flush=True)


# ---- protocol ---------------------------------------------------------------------------------

def protocol_for(studies_file: Path = DEFAULT_STUDIES, model: Path = DEFAULT_MODEL,
                 settings: Settings = FULL):
    """(grid, study plans, protocol start values) as `crossgear study all` loads them, the
    grid coarsened by `settings` for a quick run."""
    return load_protocol(studies_file, model, df=settings.study_df,
                         settle=settings.study_settle, record=settings.study_record)


# ---- stages -----------------------------------------------------------------------------------

def _stage_fmu(out: Path, model: Path) -> tuple[Path, str]:
    path = build_fmu(model, out)
    return path, f"{path.name} ({path.stat().st_size / 1e6:.2f} MB) from {model.name}"


def _stage_studies(fmu_path: Path, out: Path, grid, plans, workers: int, bars: bool) -> str:
    n_points = len(grid.frequencies()) * 2 * sum(len(p.cases) for p in plans)
    bar = counter_bar(bars, "studies", n_points)

    def progress(done, total, text):
        bar.set_postfix_str(text, refresh=False)
        bar.update(done - bar.n)
    try:
        results = st.run_studies(plans, fmu_path, grid, workers=workers, progress=progress)
    finally:
        bar.close()
    errors = []
    for res in results:
        study_files.write_study(res, out / "studies", figures=False)   # figures: a stage of their own
        errors += res.errors
    curves = sum(len(c.rows) for r in results for c in r.cases)
    summary = (f"{len(results)} studies, {curves} curves of {len(grid.frequencies())} points "
               f"({grid.f_min:g}-{grid.f_max:g} Hz step {grid.df:g}, settle {grid.settle}, "
               f"record {grid.record})")
    if errors:
        raise StageFailed("; ".join(errors), summary)
    return summary


def _stage_powerflow(fmu_path: Path, out: Path, protocol: Mapping, s: Settings,
                     bars: bool) -> str:
    folder = out / "powerflow"
    total = sum(len(pf.approach(OPERATING_POINTS, b, s.continuation_df)) for b in pf.BRANCHES)
    bar = counter_bar(bars, "power flow", total)

    def progress(branch, f, is_target):
        bar.set_postfix_str(f"{branch} {f:g} Hz", refresh=False)
        bar.update(1)
    settings = {"freqs": list(OPERATING_POINTS), "periods": s.powerflow_periods,
                "settle": s.continuation_settle, "df": s.continuation_df, "set": dict(protocol),
                "samples_per_period": pf.SAMPLES_PER_PERIOD}
    try:
        points = pf.powerflow(fmu_path, OPERATING_POINTS, s.powerflow_periods,
                              s.continuation_settle, s.continuation_df, start_values=protocol,
                              progress=progress)
    except engine.PartialResult as exc:
        if exc.done:
            powerflow_files.figures(exc.done, folder)
            powerflow_files.write_json(exc.done, folder / "powerflow.json", settings)
        raise
    finally:
        bar.close()
    powerflow_files.figures(points, folder)
    powerflow_files.write_json(points, folder / "powerflow.json", settings)
    return f"{len(points)} points, window {s.powerflow_periods} mesh periods"


def _stage_nonlinear(fmu_path: Path, out: Path, protocol: Mapping, s: Settings,
                     bars: bool) -> str:
    points = state_point.state_points(fmu_path, points=list(STATE_POINTS),
                                      periods=s.nonlinear_periods, start_values=dict(protocol),
                                      settle=s.continuation_settle, df=s.continuation_df,
                                      progress=True if bars else None)
    nonlinear_files.write_nonlinear(points, out / "nonlinear")
    return ", ".join(f"{p['f_mesh']:g} Hz {p['branch']}: {p['kind']}"
                     + (f" (period {p['period']})" if p.get("period") else "")
                     for p in points)


def _stage_bifurcation(fmu_path: Path, out: Path, protocol: Mapping, s: Settings, workers: int,
                       bars: bool) -> str:
    result = bf.bifurcation(fmu_path, df=s.bifurcation_df, samples=s.bifurcation_samples,
                            workers=workers, start_values=dict(protocol),
                            settle=s.bifurcation_settle, progress=bool(bars))
    bifurcation_files.write_bifurcation(result, out / "bifurcation")
    n = {d: len((result.get(d) or {}).get("f_mesh", [])) for d in ("forward", "backward")}
    return (f"forward {n['forward']} and backward {n['backward']} points, "
            f"{s.bifurcation_samples} Poincaré samples each, step {s.bifurcation_df:g} Hz")


def _stage_orbit_case(fmu_path: Path, out: Path, job: orbit_studies.CaseJob) -> str:
    """One distinct study model's branches (a job of the orbits stage, on one core)."""
    result = orbit_studies.run_case(fmu_path, job)
    orbit_studies_files.write_case(result, job, out / "orbits", figure=job.baseline)
    return job.key


def _stage_orbits_summary(out: Path) -> str:
    summary = orbit_studies_files.studies_summary(out / "orbits")
    orbits_plots.landmarks_figure(summary, out / "orbits" / "landmarks.png")
    cases = [c for s in summary["studies"].values() for c in s["cases"]]
    base = next((c for c in cases if c["key"] == "baseline"), None)
    text = f"{len(cases)} study cases ({len({c['key'] for c in cases})} distinct models)"
    if base and base["hysteresis"] and base["hysteresis"]["band_hz"]:
        lo, hi = base["hysteresis"]["band_hz"]
        text += f"; baseline hysteresis between bifurcations at {lo:.2f} and {hi:.2f} Hz"
    return text


def _study_figures(folder: Path) -> str:
    """The figures of one study written by the studies stage (its CSVs and summary.json)."""
    summary = json.loads((folder / "summary.json").read_text())
    curves = [(c["value"], read_csv(folder / c["csv"])) for c in summary["cases"]]
    written = plots.study_figures(summary["study"], summary["label"], curves, folder)
    return f"{summary['study']}: {len(written)} figures"


def _stage_verify(fmu_path: Path, out: Path, level: str, protocol: Mapping) -> str:
    def say(name, seconds, checks):
        if checks is None:                    # a message from inside a long case
            _stderr(f"    verify: {name}")
            return
        bad = sum(not c.passed for c in checks)
        _stderr(f"    verify {name}: {len(checks) - bad}/{len(checks)} pass ({seconds:.1f} s)")
    result = verification.run_verify(fmu_path, level, progress=say, model_values=protocol)
    verify_files.write_reports(result, out / "verify")
    text = verify_files.summary(result)
    if not result.passed:
        failed = [f"{c.case}: {c.quantity}" for c in result.checks if not c.passed]
        raise StageFailed(f"{len(failed)} checks fail: " + "; ".join(failed[:8])
                          + (" ..." if len(failed) > 8 else ""), text)
    return text


def _stage_claims(out: Path) -> str:
    claims = cl.evaluate(cl.load_results(out))
    cl.write_claims(claims, out / "claims.json")
    counts = {v: sum(c.verdict == v for c in claims) for v in cl.VERDICTS}
    return ", ".join(f"{n} {v}" for v, n in counts.items())


# ---- bookkeeping ---------------------------------------------------------------------------------

def versions() -> dict:
    """Versions of the interpreter, the packages the results depend on, and the source tree."""
    out = {"python": platform.python_version(), "platform": platform.platform()}
    for dist in ("crossgeartrain", "fmpy", "pythonfmu", "numpy", "scipy", "numba",
                 "matplotlib"):
        try:
            out[dist] = metadata.version(dist)
        except metadata.PackageNotFoundError:
            out[dist] = None
    try:
        rev = subprocess.run(["git", "-C", str(ROOT), "rev-parse", "--short", "HEAD"],
                             capture_output=True, text=True, timeout=10)
        dirty = subprocess.run(["git", "-C", str(ROOT), "status", "--porcelain"],
                               capture_output=True, text=True, timeout=10)
        if rev.returncode == 0:
            out["source"] = rev.stdout.strip() + (" (modified)" if dirty.stdout.strip() else "")
    except (OSError, subprocess.SubprocessError):
        pass
    return out


def _execute(func: Callable[..., str], args: tuple) -> dict:
    """Run one stage function; its outcome as a plain dict (picklable across processes)."""
    started = time.perf_counter()
    out = {"status": "ok", "summary": "", "error": None, "detail": None}
    try:
        out["summary"] = func(*args) or ""
    except Exception as exc:      # a failing stage must not lose the others
        out["status"] = "failed"
        out["error"] = f"{type(exc).__name__}: {' '.join(str(exc).split())}"
        out["summary"] = getattr(exc, "summary", "") or ""
        if not isinstance(exc, StageFailed):
            out["detail"] = traceback.format_exc()
    out["seconds"] = time.perf_counter() - started
    return out


def _record(stage: Stage, outcome: Mapping, progress: Progress) -> None:
    """Merge an outcome into a stage (several outcomes of one stage: seconds add up, a
    failure wins) and report it."""
    first = stage.status == "skipped"
    stage.seconds = outcome["seconds"] if first else stage.seconds + outcome["seconds"]
    if outcome["status"] == "failed":
        stage.status = "failed"
        stage.error = "; ".join(e for e in (None if first else stage.error, outcome["error"])
                                if e)
        stage.detail = outcome["detail"] or stage.detail
    elif first:
        stage.status = "ok"
    if outcome["summary"]:
        stage.summary = (outcome["summary"] if first or not stage.summary
                         else f"{stage.summary}; {outcome['summary']}")
    line = f"[reproduce] {stage.name}: {outcome['status']} ({outcome['seconds']:.1f} s)"
    if outcome["summary"]:
        line += f" {outcome['summary']}"
    if outcome["error"]:
        line += f"\n[reproduce] {stage.name}: error: {outcome['error']}"
    progress(line)


def _run_here(stage: Stage, func, args, progress: Progress) -> None:
    progress(f"[reproduce] {stage.name} ...")
    _record(stage, _execute(func, args), progress)


def _run_concurrently(jobs: list, workers: int, progress: Progress) -> None:
    """jobs = [(stage, func, args)], each using one core, on `workers` spawned processes
    (longest first, as listed); serially in this process if workers == 1."""
    if workers == 1 or len(jobs) <= 1:
        for stage, func, args in jobs:
            _run_here(stage, func, args, progress)
        return
    names = sorted({stage.name for stage, _, _ in jobs}, key=[j[0].name for j in jobs].index)
    progress(f"[reproduce] {', '.join(names)} ... ({workers} processes)")
    with process_pool(min(workers, len(jobs))) as pool:
        futures = {pool.submit(_execute, func, args): stage for stage, func, args in jobs}
        for fut in as_completed(futures):
            try:
                outcome = fut.result()
            except Exception as exc:   # the worker process died
                outcome = {"status": "failed", "summary": "", "detail": None, "seconds": 0.0,
                           "error": f"worker process: {type(exc).__name__}: {exc}"}
            _record(futures[fut], outcome, progress)


STAGES = ("fmu", "studies", "study_figures", "powerflow", "nonlinear", "bifurcation", "orbits",
          "verify")


def reproduce(out_dir: str | Path, quick: bool = False, workers: int = 2,
              fmu_path: Optional[str | Path] = None, progress: Optional[Progress] = None,
              verify_level: Optional[str] = None, model: str | Path = DEFAULT_MODEL,
              studies_file: str | Path = DEFAULT_STUDIES, bars: bool = True,
              stages: Optional[set] = None) -> dict:
    """Run every stage into out_dir; returns the run record written to DIR/reproduce.json
    ({"ok", "stages", "settings", "versions", "seconds", "report"}) after writing
    DIR/report.html.

    `quick` uses QUICK settings; `verify_level` overrides the verification level ("quick" or
    "full"); `stages` restricts the run to some of STAGES (the others are "skipped" and the
    report shows what DIR already holds); `bars` shows tqdm progress bars on stderr;
    `progress(text)` receives one line per stage event (default: stderr).

    Scheduling on `workers` cores: the studies (their own worker pool), then the one-core
    stages side by side (the orbits of each study case, baseline first, study figures, power
    flow, nonlinear states, and a quick verification), the orbits' summary, then the
    bifurcation diagram (two directions in parallel) and a full
    verification (its own worker pool)."""
    check_workers(workers)
    s = QUICK if quick else FULL
    level = verify_level or s.verify_level
    if level not in ("quick", "full"):
        raise ValueError(f"verify_level = {level!r}: expected quick or full")
    if stages is not None and not set(stages) <= set(STAGES):
        raise ValueError(f"stages {sorted(set(stages) - set(STAGES))}: expected some of "
                         f"{', '.join(STAGES)}")
    wanted = set(STAGES) if stages is None else set(stages)
    if "studies" in wanted:
        wanted.add("study_figures")          # new study results are always drawn
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    run = _Run(out, s, level, workers, bars, wanted, Path(model), Path(studies_file),
               progress or _stderr)
    run.record["settings"]["fmu"] = str(fmu_path) if fmu_path else None
    run.find_fmu(fmu_path)
    run.read_protocol()
    run.stages_in_order()
    return run.finish()


class _Run:
    """One reproduction: its stages, the FMU and protocol they share, the run record."""

    def __init__(self, out: Path, s: Settings, level: str, workers: int, bars: bool,
                 wanted: set, model: Path, studies_file: Path, progress: Progress):
        self.out, self.s, self.level, self.workers, self.bars = out, s, level, workers, bars
        self.wanted, self.model, self.studies_file, self.progress = (wanted, model,
                                                                     studies_file, progress)
        self.started = time.perf_counter()
        self.record: dict = {
            "started": datetime.now(timezone.utc).isoformat(timespec="seconds"),
            "settings": {**asdict(s), "verify_level": level, "workers": workers,
                         "model": str(model), "studies": str(studies_file), "fmu": None,
                         "out": str(out)},
            "versions": versions()}
        self.stages = {n: Stage(n) for n in (*STAGES, "claims")}
        self.fmu: Optional[Path] = None
        self.grid = self.plans = self.protocol = None

    def find_fmu(self, fmu_path) -> None:
        """The FMU given, else built into DIR (stage fmu), else one DIR already holds."""
        stage = self.stages["fmu"]
        if fmu_path is not None:
            path = Path(fmu_path)
            if path.is_file():
                stage.status, stage.summary, self.fmu = "ok", f"given: {path}", path
            else:
                stage.status, stage.error = "failed", f"{path}: no such FMU file"
        elif "fmu" in self.wanted:
            def build():
                self.fmu, text = _stage_fmu(self.out, self.model)
                return text
            _run_here(stage, build, (), self.progress)
        elif (self.out / "CrossGearTrain.fmu").is_file():
            self.fmu = self.out / "CrossGearTrain.fmu"

    def read_protocol(self) -> None:
        """The study protocol, shared by every FMU run."""
        try:
            self.grid, self.plans, self.protocol = protocol_for(self.studies_file, self.model,
                                                                self.s)
            self.record["settings"]["protocol"] = self.protocol
            self.record["settings"]["grid"] = asdict(self.grid)
        except Exception as exc:
            self.record["protocol_error"] = f"{type(exc).__name__}: {exc}"

    def ready(self, name: str, needs_protocol: bool = True) -> bool:
        if name not in self.wanted:
            return False
        stage = self.stages[name]
        if self.fmu is None and name != "study_figures":
            stage.status, stage.error = "failed", "no FMU (the fmu stage failed)"
        elif needs_protocol and self.protocol is None:
            stage.status = "failed"
            stage.error = f"the study protocol could not be read: {self.record['protocol_error']}"
        if stage.status == "failed":
            self.progress(f"[reproduce] {name}: not run: {stage.error}")
            return False
        return True

    def stages_in_order(self) -> None:
        run, fmu, out, s, protocol = self.stages, self.fmu, self.out, self.s, self.protocol
        if self.ready("studies"):
            _run_here(run["studies"], _stage_studies,
                      (fmu, out, self.grid, self.plans, self.workers, self.bars), self.progress)
        one_core = self.orbit_jobs()
        if self.level == "quick" and self.ready("verify", needs_protocol=False):
            one_core.append((run["verify"], _stage_verify, (fmu, out, self.level, protocol)))
        if self.ready("nonlinear"):
            one_core.append((run["nonlinear"], _stage_nonlinear, (fmu, out, protocol, s, False)))
        if self.ready("powerflow"):
            one_core.append((run["powerflow"], _stage_powerflow, (fmu, out, protocol, s, False)))
        if self.ready("study_figures", needs_protocol=False):
            folders = sorted((out / "studies").glob("*/summary.json"))
            one_core += [(run["study_figures"], _study_figures, (f.parent,)) for f in folders]
            if not folders:
                run["study_figures"].status = "failed"
                run["study_figures"].error = "no study results to draw"
        _run_concurrently(one_core, self.workers, self.progress)
        if "orbits" in self.wanted and any((out / "orbits").glob("*/members.json")):
            _run_here(run["orbits"], _stage_orbits_summary, (out,), self.progress)
        if self.ready("bifurcation"):
            _run_here(run["bifurcation"], _stage_bifurcation,
                      (fmu, out, protocol, s, self.workers, self.bars), self.progress)
        if self.level == "full" and self.ready("verify", needs_protocol=False):
            _run_here(run["verify"], _stage_verify, (fmu, out, self.level, protocol),
                      self.progress)
        _run_here(run["claims"], _stage_claims, (out,), self.progress)

    def orbit_jobs(self) -> list:
        """The orbits stage's jobs, one per distinct model of the studies in DIR (the
        baseline first: it is the longest), for the one-core pool."""
        if not self.ready("orbits"):
            return []
        stage = self.stages["orbits"]
        try:
            jobs = orbit_studies.case_jobs(self.out / "studies", self.fmu, self.protocol,
                                           self.s.orbits_period)
        except Exception as exc:
            jobs, stage.error = [], f"{type(exc).__name__}: {exc}"
        else:
            stage.error = None if jobs else (f"no study results under {self.out / 'studies'} "
                                             "to follow (the studies stage)")
        if stage.error:
            stage.status = "failed"
            self.progress(f"[reproduce] orbits: not run: {stage.error}")
            return []
        return [(stage, _stage_orbit_case, (self.fmu, self.out, job)) for job in jobs]

    def finish(self) -> dict:
        """DIR/reproduce.json and DIR/report.html; the run record."""
        record, stages = self.record, self.stages.values()
        record["stages"] = [st.as_dict() for st in stages]
        record["ok"] = all(st.status != "failed" for st in stages)
        record["seconds"] = time.perf_counter() - self.started
        (self.out / RUN_NAME).write_text(json.dumps(jsonable(record, str), indent=1) + "\n")
        t0 = time.perf_counter()
        path = report.write_report(self.out)
        record["report"] = str(path)
        self.progress(f"[reproduce] report: {path} ({time.perf_counter() - t0:.1f} s); total "
                      f"{time.perf_counter() - self.started:.1f} s; "
                      + ("every stage ran" if record["ok"] else "FAILED: " + ", ".join(
                          st.name for st in stages if st.status == "failed")))
        return record
