"""`crossgear verify`: the verification levels and their run.

    report = run_verify(fmu_path, level="quick")     # Report: checks, cases, seconds
    write_reports(report, "out/verify")              # harness/output/verify_files.py

Every case runs the FMU (through the engine) and the reference solver on the same problem
(verification/problem.py) and compares one quantity against a tolerance written down with
its justification (verification/tolerances.py).
"""
from __future__ import annotations

import time
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any, Callable, Mapping, Optional, Sequence

from harness import fmi
from harness.jsondata import jsonable
from harness.protocol import RECORD, SETTLE, frequencies
from harness.verification import full
from harness.verification.cases import (case_modes, case_periodic, case_static, case_sweep,
                                        case_transient)
from harness.verification.problem import Problem, make_problem
from harness.verification.resume import Resume, fingerprint
from harness.verification.runup import (RUNUP, RUNUP_SEPARATING, case_runup,
                                        case_runup_separating)
from harness.verification.ste import SEPARATING, case_ste_linear, case_ste_separating, with_values
from harness.verification.tolerances import TOLERANCES, Report, Tolerance

# Mesh periods of a chaotic point's statistics: over 8 FMU runs 1e-6 apart the mean of the
# 100-period Kd spreads by up to 4.4 % over 2000 periods and 2.2 % over 10000 (baseline 1650 Hz
# backward and 1750 Hz forward, k_twist 5e7 1770 Hz forward), against the required 5 %
# (verification/full.py, CHAOTIC_BLOCK, N_CHAOTIC_RUNS).
CHAOTIC_WINDOW = 10000


@dataclass(frozen=True)
class FullSweep:
    """The whole-sweep case of the full level: the default sweep both ways (docs/model.md
    §6), the chaotic points over `window` periods in blocks of `block`, the exit spread."""

    freqs: tuple[float, ...] = tuple(frequencies())
    settle: int = SETTLE
    record: int = RECORD
    f_chaotic: float = 1650.0          # Hz, the backward branch's chaotic point
    window: int = CHAOTIC_WINDOW
    block: int = full.CHAOTIC_BLOCK
    workers: int = 2                   # the two directions in two processes


FULL_SWEEP = FullSweep()


@dataclass(frozen=True)
class SteSweep:
    """The full level's swept transmission-error case: 1 um of error (verification/ste.py
    SEPARATING) swept both ways over `freqs`, where it separates from 1000 Hz on."""

    freqs: tuple[float, ...] = (800.0, 900.0, 1000.0, 1100.0, 1200.0, 1300.0, 1400.0)
    settle: int = 50
    record: int = 30


STE_SWEEP = SteSweep()


# ---- levels -------------------------------------------------------------------------------------

def plan(level: str) -> list[tuple[str, Callable[[Problem], Any]]]:
    """The (name, function) cases of a level."""
    runup = (f"runup {RUNUP.w_start_rpm:g}-{RUNUP.w_end_rpm:g} rpm", case_runup)
    # the static transmission error (docs/model.md §2.9): after the cases that existed, which
    # keep their order and numbers
    ste = [*[(f"ste_linear {f:g} Hz", lambda pb, f=f: case_ste_linear(pb, f))
             for f in (550.0, 1000.0, 1500.0)],
           ("ste_periodic 1000 Hz", lambda pb: case_ste_separating(pb, 1000.0))]
    quick = [
        ("static forces", case_static),
        ("modes", case_modes),
        ("transient 550 Hz", lambda pb: case_transient(pb, 550.0)),
        ("transient 1650 Hz", lambda pb: case_transient(pb, 1650.0)),
        ("transient_tight 550 Hz", lambda pb: case_transient(pb, 550.0, tight=True)),
        ("transient_tight 1650 Hz", lambda pb: case_transient(pb, 1650.0, tight=True)),
        ("periodic 550 Hz", lambda pb: case_periodic(pb, 550.0)),
        ("periodic 1000 Hz", lambda pb: case_periodic(pb, 1000.0)),
        ("sweep 600-1200 Hz", lambda pb: case_sweep(pb, [600.0, 800.0, 1000.0, 1200.0],
                                                    50, 30)),
        runup,
        *ste,
    ]
    if level == "quick":
        return quick
    if level != "full":
        raise ValueError(f"level {level!r}: expected quick or full")
    return quick[:6] + [
        ("periodic 300 Hz", lambda pb: case_periodic(pb, 300.0)),
        ("periodic 550 Hz", lambda pb: case_periodic(pb, 550.0)),
        ("periodic 1000 Hz", lambda pb: case_periodic(pb, 1000.0)),
        runup,
        (f"runup separating {RUNUP_SEPARATING.w_start_rpm:g}-"
         f"{RUNUP_SEPARATING.w_end_rpm:g} rpm", case_runup_separating),
        ("sweep default, chaotic points, exit spread", _full_sweep),
        *ste,
        (f"ste sweep {STE_SWEEP.freqs[0]:g}-{STE_SWEEP.freqs[-1]:g} Hz", _ste_sweep),
    ]


def _ste_sweep(pb: Problem):
    c = STE_SWEEP
    return case_sweep(with_values(pb, SEPARATING), list(c.freqs), c.settle, c.record,
                      label="ste_sweep")


def _full_sweep(pb: Problem):
    c = FULL_SWEEP
    return full.case_full_sweep(pb, list(c.freqs), c.settle, c.record, c.f_chaotic, c.window,
                                workers=c.workers, say=pb.say, bars=pb.bars, block=c.block)


def _tolerances(tolerances: Optional[Mapping[str, float]]) -> dict:
    tol = dict(TOLERANCES)
    for key, value in (tolerances or {}).items():
        if key not in tol:
            raise ValueError(f"unknown tolerance {key!r}; known: {', '.join(sorted(tol))}")
        tol[key] = Tolerance(float(value), tol[key].kind, tol[key].why + " (OVERRIDDEN)")
    return tol


def case_names(level: str) -> list[str]:
    """The names of a level's cases, in the order a report lists them."""
    return [name for name, _ in plan(level)]


def run_case(fmu_path: str | Path, level: str, name: str,
             fmu_start_values: Optional[Mapping[str, Any]] = None,
             tolerances: Optional[Mapping[str, float]] = None,
             model_values: Optional[Mapping[str, Any]] = None) -> tuple:
    """One case of a level on its own, (checks, extra data, seconds): the cases share no
    state, so a level's cases can run side by side (reproduce runs the quick level's on its
    worker pool) and report() puts them together as run_verify would have."""
    func = dict(plan(level))[name]
    with fmi.extracted(fmu_path) as folder:
        pb = make_problem(folder, fmi.model_description(folder), model_values,
                          fmu_start_values, _tolerances(tolerances))
        pb.fmu_file = Path(fmu_path)
        t0 = time.perf_counter()
        out = func(pb)
    checks, extra = out if isinstance(out, tuple) else (out, None)
    return checks, extra, time.perf_counter() - t0


def report(fmu_path: str | Path, level: str, results: Mapping[str, tuple],
           fmu_start_values: Optional[Mapping[str, Any]] = None,
           tolerances: Optional[Mapping[str, float]] = None,
           model_values: Optional[Mapping[str, Any]] = None,
           seconds: Optional[float] = None) -> Report:
    """The Report of a level from its cases' run_case() results {name: (checks, extra,
    seconds)}, in the level's order; `seconds`: the run's wall time (default: the cases'
    sum)."""
    tol = _tolerances(tolerances)
    out = Report(level, str(fmu_path))
    for name in case_names(level):
        if name not in results:          # a run of some cases only (run_verify's `only`)
            continue
        checks, extra, took = results[name]
        out.checks += checks
        out.cases[name] = {"seconds": took, **({"data": extra} if extra else {})}
    out.seconds = sum(r[2] for r in results.values()) if seconds is None else seconds
    out.cases["_tolerances"] = {k: asdict(v) for k, v in tol.items()}
    with fmi.extracted(fmu_path) as folder:
        pb = make_problem(folder, fmi.model_description(folder), model_values,
                          fmu_start_values, tol)
    out.cases["_model_values"] = {k: jsonable(v, str) for k, v in pb.model_values.items()}
    return out


def run_verify(fmu_path: str | Path, level: str = "quick",
               fmu_start_values: Optional[Mapping[str, Any]] = None,
               tolerances: Optional[Mapping[str, float]] = None,
               progress: Optional[Callable[[str, Optional[float], Optional[list]], None]]
               = None,
               model_values: Optional[Mapping[str, Any]] = None, bars: bool = False,
               scheduler: Optional[str] = None,
               resume_dir: Optional[str | Path] = None,
               only: Optional[Sequence[str]] = None) -> Report:
    """Run the cases of `level` ('quick' or 'full'); `fmu_start_values` go to the FMU only,
    `tolerances` override TOLERANCES values by case key (e.g. {'static_forces': 1e-20}),
    `model_values` (parameters by FMU name: the study protocol's imperfection, a study case)
    go to the FMU and the reference alike. progress(case, seconds, checks) after each case;
    progress(message, None, None) for progress inside a long case. `scheduler`: the full
    level's two sweep directions run on the Dask cluster at that address. `resume_dir`: the
    full level keeps its long parts there as they finish and reads back what an interrupted
    run of the same arguments kept (verification/resume.py); removed when the run ends.
    `only`: the names of the level's cases to run (default all)."""
    tol = _tolerances(tolerances)
    cases = [(n, f) for n, f in plan(level) if only is None or n in only]
    started = time.perf_counter()
    results = {}
    with fmi.extracted(fmu_path) as folder:
        pb = make_problem(folder, fmi.model_description(folder), model_values,
                          fmu_start_values, tol,
                          say=(lambda text: progress(text, None, None)) if progress else
                          (lambda text: None), bars=bars)
        pb.fmu_file, pb.scheduler = Path(fmu_path), scheduler
        if resume_dir is not None and level == "full":
            pb.resume = Resume(resume_dir, fingerprint({
                "build": fmi.build_identity(fmu_path), "level": level,
                "model": pb.model_values, "fmu": pb.fmu_values,
                "tolerances": {k: t.value for k, t in tol.items()},
                "sweep": asdict(FULL_SWEEP)}))
        for name, func in cases:
            t0 = time.perf_counter()
            out = func(pb)
            checks, extra = out if isinstance(out, tuple) else (out, None)
            results[name] = (checks, extra, time.perf_counter() - t0)
            if progress is not None:
                progress(name, results[name][2], checks)
    if pb.resume is not None:
        pb.resume.clear()                       # every case ran: nothing left to resume
    return report(fmu_path, level, results, fmu_start_values, tolerances, model_values,
                  seconds=time.perf_counter() - started)
