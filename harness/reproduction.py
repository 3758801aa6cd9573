"""Reproduce the paper in one run: studies, power flow, nonlinear states, bifurcation diagrams,
verification, then the claims table and report.html.

    run = reproduce("out/reproduce", quick=True, workers=2)
    run["ok"], run["stages"]     # DIR/report.html, results.md, claims.json, reproduce.json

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

then DIR/reproduce.json (stages, times, settings, versions with the sources' digest),
DIR/report.html and DIR/results.md (the numbers as Markdown: docs/results.md). A stage that
fails does not stop the others: its error is recorded and shown in the report, and `ok` is
False (the CLI exits non-zero). A stage that needs the FMU is skipped if there is none.

Every FMU run uses the study protocol of models/studies.toml ([protocol.set]: the prescribed
mesh phase and the 1e-9 rad A/C imperfection), read by harness/protocol.py load_protocol as
`crossgear study` reads it.
"""
from __future__ import annotations

import json
import platform
import sys
import time
from contextlib import ExitStack, contextmanager
from dataclasses import asdict, dataclass, replace
from datetime import datetime, timezone
from importlib import metadata
from pathlib import Path
from typing import Callable, Iterator, Optional

from harness import fmi, report, report_results
from harness.sources import revision, source_digest
from harness import reproduction_stages as jobs
from harness.experiments import orbit_studies
from harness.experiments import study
from harness.jsondata import jsonable
from harness.output import orbit_studies_files
from harness.parallel import check_workers
from harness.progress import counter_bar
from tqdm import tqdm
from harness.protocol import DEFAULT_MODEL, DEFAULT_STUDIES, DIRECTIONS, ROOT, load_protocol
from harness.reproduction_stages import StageFailed  # noqa: F401  (the public name)
from harness.schedule import Graph, Job, Outcome, _call, outcome_of
from harness.verification import run as verification

RUN_NAME = "reproduce.json"


@dataclass(frozen=True)
class Settings:
    """What each stage runs. FULL is the paper's protocol; QUICK a coarse one for a check of
    the pipeline in about 30 s (the jump region is still resolved: onset and band edges to
    50 Hz)."""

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
    seconds: float = 0.0               # core-seconds: its jobs' times added up
    span: float = 0.0                  # wall seconds from its first job's start to its last end
    summary: str = ""
    error: Optional[str] = None
    detail: Optional[str] = None       # traceback of a failure

    def as_dict(self) -> dict:
        return asdict(self)


OnStageLine = Callable[[str], None]


def _stderr(text: str) -> None:
    """A line on stderr above the progress bar (tqdm.write keeps the bar below it)."""
    tqdm.write(text, file=sys.stderr)
    sys.stderr.flush()


# ---- protocol ---------------------------------------------------------------------------------

def protocol_for(studies_file: Path = DEFAULT_STUDIES, model: Path = DEFAULT_MODEL,
                 settings: Settings = FULL):
    """(grid, study plans, protocol start values) as `crossgear study all` loads them, the
    grid coarsened by `settings` for a quick run."""
    return load_protocol(studies_file, model, df=settings.study_df,
                         settle=settings.study_settle, record=settings.study_record)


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
    out["sources"] = source_digest()       # what decides the numbers (harness/sources.py)
    source = revision()                    # the commit, "(modified)" if a source differs
    if source != "?":
        out["source"] = source
    return out


STAGES = ("fmu", "studies", "study_figures", "powerflow", "nonlinear", "bifurcation", "orbits",
          "verify")

# Estimated seconds of each job on one core of the full run (measured; a quick run's are
# smaller alike): only their order matters, the longest ready job starts first.
COST = {"sweep": 2.0, "orbits_traced": 6.0, "orbits_baseline": 7.0, "verify": 15.0,
        "nonlinear": 5.0, "powerflow": 5.0, "bifurcation": 2.0, "study_figures": 2.0,
        "orbit_figures": 1.0}
# the quick verification's cases, by their first word: their share of its time (measured)
VERIFY_SHARE = {"sweep": 0.33, "periodic": 0.16, "runup": 0.17}


def reproduce(out_dir: str | Path, quick: bool = False, workers: int = 2,
              fmu_path: Optional[str | Path] = None, progress: Optional[OnStageLine] = None,
              verify_level: Optional[str] = None, model: str | Path = DEFAULT_MODEL,
              studies_file: str | Path = DEFAULT_STUDIES, bars: bool = True,
              stages: Optional[set] = None, backend: Optional[str] = None) -> dict:
    """Run every stage into out_dir; returns the run record written to DIR/reproduce.json
    ({"ok", "stages", "settings", "versions", "seconds", "report"}) after writing
    DIR/report.html.

    `quick` uses QUICK settings; `verify_level` overrides the verification level ("quick" or
    "full"); `stages` restricts the run to some of STAGES (the others are "skipped" and the
    report shows what DIR already holds); `bars` shows a tqdm progress bar on stderr;
    `progress(text)` receives one line per stage event (default: stderr); `backend` builds
    the FMU ("native" or "pythonfmu", harness.build.build_fmu) unless `fmu_path` is given.

    Scheduling on `workers` cores (harness/schedule.py): every piece of work of every stage
    is a job on one pool of `workers` processes for the whole run, the longest ready one
    first: each distinct (case, direction) sweep of the studies (a case that builds the same
    model as another is swept once), each distinct study model's periodic orbits (planned
    from the studies file, so they run beside the sweeps; the backlash and load cases are
    derived from the baseline's when its branches are in), the power flow, the nonlinear
    states, each direction of the bifurcation diagram and a quick verification; the files
    that need several of them (a study's CSVs, a case's orbits.json with its sweep jumps)
    are written as their jobs finish, the figures drawn as jobs of their own. Then the
    orbits' summary, a full verification (its own worker pool), the claims and the report."""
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
    run.find_fmu(fmu_path, backend)
    run.read_protocol()
    with run.extracted():
        run.run_jobs()
    run.after_jobs()
    return run.finish()


class _Run:
    """One reproduction: its stages, the FMU and protocol they share, the run record."""

    def __init__(self, out: Path, s: Settings, level: str, workers: int, bars: bool,
                 wanted: set, model: Path, studies_file: Path, progress: OnStageLine):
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
        self.folder: Optional[Path] = None       # the FMU extracted once for every job
        self.grid = self.plans = self.protocol = None
        self.graph = Graph()
        self.bar = None
        self._summaries: set = set()             # keys of jobs whose value is their summary
        self._first_start: dict = {}             # stage -> perf_counter of its first job
        self.sweeps: dict = {}                   # (study, case, direction) -> job key
        self.orbit_jobs: dict = {}               # case key -> CaseJob
        self.orbit_results: dict = {}            # case key -> OrbitsResult
        # case key -> (CaseJob, OrbitsResult, each member's sweep jumps), once its files are
        # written: what the orbits' summary is made of
        self.orbits_written: dict = {}

    # ---- setting up ----
    def find_fmu(self, fmu_path, backend: Optional[str] = None) -> None:
        """The FMU given, else built into DIR (stage fmu), else one DIR already holds."""
        stage = self.stages["fmu"]
        if fmu_path is not None:
            path = Path(fmu_path)
            if path.is_file():
                stage.status, stage.summary, self.fmu = "ok", f"given: {path}", path
            else:
                stage.status, stage.error = "failed", f"{path}: no such FMU file"
        elif "fmu" in self.wanted:
            self.progress("[reproduce] fmu ...")
            started = time.perf_counter()
            try:
                self.fmu, stage.summary = jobs.fmu(self.out, self.model, backend)
                stage.status = "ok"
            except Exception as exc:
                stage.status, stage.error = "failed", f"{type(exc).__name__}: {exc}"
            stage.seconds = stage.span = time.perf_counter() - started
            self._said(stage)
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

    @contextmanager
    def extracted(self) -> Iterator[None]:
        """The FMU extracted once for the sweeps and orbits, for the block (a file that is
        not an FMU fails those stages, named by ready())."""
        if self.fmu is None:
            yield
            return
        with ExitStack() as stack:
            try:
                folder = stack.enter_context(fmi.extracted(self.fmu))
                fmi.model_description(folder)
                self.folder = folder
            except Exception as exc:
                self.fmu_error = f"{self.fmu}: not a readable FMU: {type(exc).__name__}: {exc}"
            try:
                yield
            finally:
                self.folder = None

    def ready(self, name: str, needs_protocol: bool = True, needs_folder: bool = False
              ) -> bool:
        if name not in self.wanted:
            return False
        stage = self.stages[name]
        if self.fmu is None and name != "study_figures":
            stage.status, stage.error = "failed", "no FMU (the fmu stage failed)"
        elif needs_folder and self.folder is None:
            stage.status = "failed"
            stage.error = getattr(self, "fmu_error", "the FMU could not be extracted")
        elif needs_protocol and self.protocol is None:
            stage.status = "failed"
            stage.error = f"the study protocol could not be read: {self.record['protocol_error']}"
        if stage.status == "failed":
            self.progress(f"[reproduce] {name}: not run: {stage.error}")
            return False
        return True

    def add(self, stage: str, key: str, func, args: tuple = (), cost: float = 0.1,
            needs: tuple = (), here: bool = False, summary: bool = False,
            after: tuple = (), tail: float = 0.0) -> None:
        """A job of `stage`; here=True for one on results held in this process (a closure,
        a bound method), which never goes to a worker."""
        self.graph.add(Job(key, func, args, cost, needs, here, stage, after, tail))
        if summary:
            self._summaries.add(key)
        if self.bar is not None:
            self.bar.total = round(self.bar.total + cost, 1)

    # ---- the jobs ----
    def run_jobs(self) -> None:
        self.plan_studies()
        self.plan_orbits()
        s, fmu, out, protocol = self.s, self.fmu, self.out, self.protocol
        scale = 0.3 if s.quick else 1.0
        if self.level == "quick" and self.ready("verify", needs_protocol=False):
            cases = {name: f"verify {name}" for name in verification.case_names(self.level)}
            for name, key in cases.items():
                self.add("verify", key, jobs.verify_case, (fmu, self.level, name, protocol),
                         COST["verify"] * VERIFY_SHARE.get(name.split()[0], 0.05))
            self.add("verify", "verify", lambda: jobs.write_verify(
                {n: self.graph.outcomes[k].value for n, k in cases.items()}, fmu, out,
                self.level, protocol), needs=tuple(cases.values()), here=True, summary=True)
        if self.ready("nonlinear"):
            self.add("nonlinear", "nonlinear", jobs.nonlinear, (fmu, out, protocol, s),
                     COST["nonlinear"] * scale, summary=True)
        if self.ready("powerflow"):
            self.add("powerflow", "powerflow", jobs.powerflow, (fmu, out, protocol, s),
                     COST["powerflow"] * scale, summary=True)
        if self.ready("bifurcation"):
            parts = tuple(f"bifurcation {d}" for d in DIRECTIONS)
            for key, d in zip(parts, DIRECTIONS):
                self.add("bifurcation", key, jobs.bifurcation_direction,
                         (fmu, protocol, s, d), COST["bifurcation"] * scale)
            self.add("bifurcation", "bifurcation", lambda: jobs.write_bifurcation(
                [self.graph.outcomes[k].value for k in parts], out, s), needs=parts,
                here=True, summary=True)
        if not self.graph.jobs:
            return
        self.bar = counter_bar(self.bars, "reproduce", 0)
        self.bar.total = round(sum(j.cost for j in self.graph.jobs.values()), 1)
        self.progress(f"[reproduce] {len(self.graph.jobs)} jobs on {self.workers} "
                      f"process{'es' if self.workers > 1 else ''}: "
                      + ", ".join(sorted({j.stage for j in self.graph.jobs.values()})))
        try:
            self.graph.run(self.workers, done=self.on_done)
        finally:
            self.bar.close()

    def plan_studies(self) -> None:
        """A sweep job per distinct (case values, direction), then the studies' files."""
        if not self.ready("studies", needs_folder=True):
            return
        grid, freqs = self.grid, self.grid.frequencies()
        # every study's figures wait for all the sweeps: the chain behind each of them
        figures = len(self.plans) * COST["study_figures"] / self.workers
        first: dict = {}
        for plan in self.plans:
            for index, case in enumerate(plan.cases):
                for d in DIRECTIONS:
                    identity = (tuple(sorted((k, repr(v)) for k, v in case.items())), d)
                    key = first.get(identity)
                    if key is None:
                        key = first[identity] = f"sweep {plan.name} case{index + 1} {d}"
                        self.add("studies", key, jobs.sweep,
                                 (str(self.folder), d, freqs, grid.settle, grid.record,
                                  dict(case)), COST["sweep"] * len(freqs) * (
                                      grid.settle + grid.record) / (281 * 300),
                                 tail=figures)
                    self.sweeps[(plan.name, index, d)] = key
        self.add("studies", "studies", self.write_studies,
                 after=tuple(dict.fromkeys(self.sweeps.values())), here=True, summary=True)

    def write_studies(self) -> str:
        results = []
        for plan in self.plans:
            cases = tuple(study.case_result(i, plan.value(i), c, self.case_outcomes(plan.name, i))
                          for i, c in enumerate(plan.cases))
            results.append(study.StudyResult(plan, self.grid, cases, 0.0, self.workers))
        self.study_results = {r.plan.name: r for r in results}
        try:
            return jobs.write_studies(results, self.out, self.grid)
        finally:
            if "study_figures" in self.wanted:
                for r in results:
                    folder = self.out / "studies" / r.plan.name
                    self.add("study_figures", f"figures {r.plan.name}", jobs.study_figures,
                             (r.plan.name, r.plan.label, [(c.value, c.all_rows())
                                                          for c in r.cases], str(folder)),
                             COST["study_figures"], summary=True)

    def case_outcomes(self, study: str, index: int) -> dict:
        """A study case's sweeps by direction: (rows, seconds, error or None, origin None:
        the run does not tell a copied sweep from its own)."""
        out = {}
        for d in DIRECTIONS:
            outcome = self.graph.outcomes[self.sweeps[(study, index, d)]]
            rows, seconds, error = (outcome.value if outcome.ok else
                                    ([], outcome.seconds, f"{d} sweep failed: {outcome.error}"))
            out[d] = (rows, seconds, error, None)
        return out

    def plan_orbits(self) -> None:
        """A trace job per distinct study model (the baseline's first: the others' derived
        branches wait for it), each case's files once it and its members' sweeps are in."""
        if not self.ready("orbits", needs_folder=True):
            return
        stage = self.stages["orbits"]
        try:
            planned = orbit_studies.case_jobs(self.plans, self.grid, self.folder, self.protocol,
                                              self.s.orbits_period)
        except Exception as exc:
            stage.status, stage.error = "failed", f"{type(exc).__name__}: {exc}"
            self.progress(f"[reproduce] orbits: not run: {stage.error}")
            return
        if "studies" not in self.wanted:
            missing = [m.csv for j in planned for m in j.members
                       if not (self.out / "studies" / m.csv).is_file()]
            if missing:
                stage.status = "failed"
                stage.error = (f"no study results under {self.out / 'studies'} to follow "
                               f"({missing[0]} missing: the studies stage)")
                self.progress(f"[reproduce] orbits: not run: {stage.error}")
                return
        scale = (len(self.grid.frequencies()) / 281) if self.s.quick else 1.0
        for job in planned:
            self.orbit_jobs[job.key] = job
            key = f"orbits {job.key}"
            if job.scaling is not None and not planned[0].baseline:
                job = self.orbit_jobs[job.key] = replace(job, scaling=None)
            if job.scaling is not None:
                self.add("orbits", key, self.derive_orbits, (job,), needs=("orbits baseline",),
                         here=True)
            else:
                cost = COST["orbits_baseline" if job.baseline else "orbits_traced"] * scale
                self.add("orbits", key, jobs.orbit_case, (str(self.folder), job), cost,
                         tail=COST["orbit_figures"] if job.baseline else 0.0)

    def derive_orbits(self, job) -> object:
        """A backlash or load case from the baseline's branches, or (the condition fails)
        a trace job for it."""
        base = self.graph.outcomes["orbits baseline"].value
        result, why = orbit_studies.derived(base, job)
        if result is None:
            self.progress(f"[reproduce] orbits: {job.key} is traced: {why}")
            self.add("orbits", f"orbits {job.key} traced", jobs.orbit_case,
                     (str(self.folder), replace(job, scaling=None)), COST["orbits_traced"])
        return result

    def on_done(self, job: Job, outcome: Outcome) -> None:
        """A job finished: its stage's record, the bar, and the work it makes possible."""
        self.record.setdefault("jobs", []).append({
            "key": job.key, "stage": job.stage, "where": "here" if job.here else "worker",
            "start_s": outcome.started - self.started, "seconds": outcome.seconds,
            "ok": outcome.ok})
        self._merge(self.stages[job.stage], job.key, outcome,
                    job.key in self._summaries)
        if self.bar is not None:
            self.bar.set_postfix_str(job.key, refresh=False)
            self.bar.update(job.cost)
        if job.stage == "orbits" and outcome.ok and outcome.value is not None \
                and not job.key.startswith(("write ", "figures ")):
            self.orbits_in(job, outcome.value)

    def _merge(self, stage: Stage, key: str, outcome: Outcome, says: bool) -> None:
        """One job's outcome into its stage's record: seconds add up (core-seconds; span
        from its first start to its last finish), a failure wins, the summary of a job that
        finishes a stage (says) is kept, and a line reports it (and any failure)."""
        first = stage.status == "skipped"
        stage.seconds = outcome.seconds if first else stage.seconds + outcome.seconds
        start = self._first_start.setdefault(stage.name, outcome.started)
        stage.span = outcome.finished - start
        if first:
            stage.status = "ok"
        if not outcome.ok:
            stage.status = "failed"
            stage.error = "; ".join(e for e in (stage.error, f"{key}: {outcome.error}") if e)
            stage.detail = outcome.detail or stage.detail
        summary = (outcome.value if outcome.ok else outcome.summary) if says else ""
        if summary:
            stage.summary = summary if not stage.summary else f"{stage.summary}; {summary}"
        if says or not outcome.ok:
            line = (f"[reproduce] {stage.name}: {'ok' if outcome.ok else 'failed'} "
                    f"({outcome.seconds:.1f} s)" + (f" {summary}" if summary else ""))
            if outcome.error:
                line += f"\n[reproduce] {stage.name}: error: {outcome.error}"
            self.progress(line)

    def orbits_in(self, job: Job, result) -> None:
        """A case's branches are in: its files once its members' sweeps are, its figures
        (the baseline's) after that."""
        case = self.orbit_jobs[job.key.removeprefix("orbits ").removesuffix(" traced")]
        self.orbit_results[case.key] = result
        needs = tuple(dict.fromkeys(self.sweeps[(m.study, m.case - 1, d)]
                                    for m in case.members for d in DIRECTIONS)
                      ) if "studies" in self.wanted else ()
        self.add("orbits", f"write {case.key}", self.write_orbits, (case, result),
                 after=needs + (("studies",) if needs else ()), here=True, summary=True)

    def member_rows(self, case) -> list:
        if "studies" not in self.wanted:
            return orbit_studies_files.member_rows(case, self.out / "studies")
        return [self.study_results[m.study].cases[m.case - 1].all_rows()
                for m in case.members]

    def write_orbits(self, case, result) -> str:
        rows = self.member_rows(case)
        text, jumps = jobs.write_orbit_case(result, case, self.out, rows)
        self.orbits_written[case.key] = (case, result, jumps)
        if case.baseline:
            self.add("orbits", f"figures {case.key}", jobs.orbit_figures,
                     (str(self.out), case.key, rows[0]), COST["orbit_figures"])
        return text

    # ---- after the jobs ----
    def after_jobs(self) -> None:
        run, out = self.stages, self.out
        if "orbits" in self.wanted and self.orbits_written:
            self._run_here(run["orbits"], jobs.orbits_summary,
                           (out, list(self.orbits_written.values())))
        if self.level == "full" and self.ready("verify", needs_protocol=False):
            self._run_here(run["verify"], jobs.verify, (self.fmu, out, self.level,
                                                        self.protocol))
        self._run_here(run["claims"], jobs.claims, (out,))

    def _run_here(self, stage: Stage, func, args) -> None:
        self.progress(f"[reproduce] {stage.name} ...")
        started = time.perf_counter()
        self._merge(stage, stage.name, outcome_of(_call(func, args), started), True)

    def _said(self, stage: Stage) -> None:
        line = f"[reproduce] {stage.name}: {stage.status} ({stage.seconds:.1f} s)"
        line += f" {stage.summary}" if stage.summary else ""
        line += f"\n[reproduce] {stage.name}: error: {stage.error}" if stage.error else ""
        self.progress(line)

    def finish(self) -> dict:
        """DIR/reproduce.json and DIR/report.html; the run record."""
        record, stages = self.record, self.stages.values()
        record["stages"] = [st_.as_dict() for st_ in stages]
        record["ok"] = all(st_.status != "failed" for st_ in stages)
        record["seconds"] = time.perf_counter() - self.started
        (self.out / RUN_NAME).write_text(json.dumps(jsonable(record, str), indent=1) + "\n")
        t0 = time.perf_counter()
        path = report.write_report(self.out)
        record["report"] = str(path)
        record["results"] = str(report_results.write_results_md(self.out))
        self.progress(f"[reproduce] report: {path} ({time.perf_counter() - t0:.1f} s); total "
                      f"{time.perf_counter() - self.started:.1f} s; "
                      + ("every stage ran" if record["ok"] else "FAILED: " + ", ".join(
                          st_.name for st_ in stages if st_.status == "failed")))
        return record
