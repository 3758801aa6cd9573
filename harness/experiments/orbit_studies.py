"""Periodic orbits of every study case: where the bifurcations lie and how they move.

    jobs = case_jobs(plans, grid, fmu)          # one per distinct model of the studies
    result = run_case(fmu, jobs[0])             # the baseline's branches (experiments/orbits/)
    result, why = derived(result, jobs[k])      # a backlash or load case from them

output/orbit_studies_files.py writes each case's orbits.json with its members' sweep jumps
and the summary across the studies.

A study case is run as its sweeps are (the study plan's start values: the protocol's plus the
case's), on the study's frequency grid (the branch's largest step and grid = the sweep step,
so the sweep's points compare one to one and a jump is explained within one grid step). The
plan is all a job needs, so the orbits run beside the sweeps, not after them. Cases that build
the same model are run once: the four baseline cases (κ 0.2, β 15°, k_u 1e8, τ 100 N·m) are
one model, and a case value equal to the FMU's own start value changes nothing.

The baseline (the FMU's own model under the protocol) is always traced to period 2: the
period-1 branch and the period-2 branches born at its period doublings (the backward sweep's
hysteresis ends at a period-2 fold). The backlash and load cases are the baseline's by the
model's homogeneity as long as no orbit reaches a back flank (docs/model.md §6.4,
experiments/homogeneity.py): they are mapped from its branches, the condition checked on
every point, and traced only where it fails. The other cases are traced to `case_period`:
the full reproduction traces them to period 2 too (each case's sweeps settle on period-2
orbits somewhere), the quick one to period 1 (grazing onset, folds, period doublings and
Neimark-Sacker points of the period-1 branch); a jump out of a period-2 stretch of a case
traced to period 1 is listed as not explained by a traced branch.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any, Mapping, Optional, Sequence

from harness import fmi
from harness.experiments import homogeneity as hg
from harness.experiments import orbits as ob
from harness.protocol import Grid, StudyPlan

BASELINE_PERIOD = 2          # the longest period traced for the baseline model
CASE_PERIOD = 1              # and for every other case, unless case_jobs is told otherwise


@dataclass(frozen=True)
class Member:
    """A study case that runs a job's model."""

    study: str
    label: str                # the studied quantity and its unit
    case: int                 # 1-based, as the study's CSV names
    value: Optional[float]    # the studied quantity, in the study's label unit
    csv: str                  # the case's sweep CSV (both directions), under DIR/studies


@dataclass(frozen=True)
class CaseJob:
    key: str                  # folder under DIR/orbits: the first member's <study>_case<k>
    values: dict              # FMU start values (SI) of the sweeps
    changed: dict             # those that differ from the FMU's own start values
    grid: tuple               # (f_min, f_max, df) Hz
    members: tuple            # Member, ...
    case_period: int = CASE_PERIOD   # the longest period traced if not the baseline
    scaling: Optional[hg.Scaling] = None   # derivable from the baseline (homogeneity)

    @property
    def baseline(self) -> bool:
        return not self.changed

    @property
    def max_period(self) -> int:
        """The longest period traced; a derived case has the baseline's branches."""
        if self.baseline or self.scaling is not None:
            return max(BASELINE_PERIOD, self.case_period)
        return self.case_period


def _starts(fmu: str | Path) -> dict[str, float]:
    out = {}
    for v in fmi.model_description(fmu).modelVariables:
        try:
            out[v.name] = float(v.start)
        except (TypeError, ValueError):
            pass
    return out


def _changed(values: Mapping[str, Any], starts: Mapping[str, float],
             protocol: Mapping[str, Any]) -> dict:
    """The values that make a case differ from the FMU's model run under the protocol."""
    out = {}
    for name, value in values.items():
        if name in protocol and protocol[name] == value:
            continue
        start = starts.get(name)
        if start is not None and math.isclose(float(value), start, rel_tol=1e-12,
                                              abs_tol=1e-300):
            continue
        out[name] = value
    return out


def case_jobs(plans: Sequence[StudyPlan], grid: Grid, fmu: str | Path,
              protocol: Optional[Mapping[str, Any]] = None,
              case_period: int = CASE_PERIOD) -> list[CaseJob]:
    """One job per distinct model of the study plans (as the studies sweep them: the plans'
    start values on `grid`), the baseline first (it is the longest); `protocol` (the
    [protocol.set] values) is left out of the comparison; `case_period`: the longest period
    traced for the cases other than the baseline. A case that is the baseline's by the
    model's homogeneity (experiments/homogeneity.py: a uniform backlash, proportional
    torques) gets `scaling`: derive it from the baseline's branches (derived())."""
    if not 1 <= int(case_period) <= ob.MAX_PERIOD:
        raise ValueError(f"case_period = {case_period!r}: must be 1..{ob.MAX_PERIOD}")
    starts = _starts(fmu)
    protocol = dict(protocol or {})
    span = (float(grid.f_min), float(grid.f_max), float(grid.df))
    jobs: dict[tuple, dict] = {}
    for plan in plans:
        for index, case in enumerate(plan.cases):
            values = dict(case)
            changed = _changed(values, starts, protocol)
            identity = tuple(sorted((k, repr(v)) for k, v in changed.items()))
            member = Member(plan.name, plan.label, index + 1, plan.value(index),
                            f"{plan.name}/case{index + 1}.csv")
            key = "baseline" if not changed else f"{plan.name}_case{index + 1}"
            job = jobs.setdefault(identity, {"key": key, "values": values, "changed": changed,
                                             "members": []})
            job["members"].append(member)
    out = [CaseJob(j["key"], j["values"], j["changed"], span, tuple(j["members"]),
                   int(case_period)) for j in jobs.values()]
    out.sort(key=lambda j: not j.baseline)
    base = out[0] if out and out[0].baseline else None
    if base is None:
        return out
    full = lambda v: {**starts, **protocol, **v}           # noqa: E731
    return [replace(j, scaling=hg.scaling(full(base.values), full(j.values)))
            if not j.baseline else j for j in out]


def derived(base: ob.OrbitsResult, job: CaseJob) -> tuple[Optional[ob.OrbitsResult], str]:
    """(the job's result mapped from the baseline's, "") if the homogeneity holds on it,
    else (None, why): then the job is traced (run_case)."""
    result = hg.derive(base, job.scaling, job.values)
    ok, why = hg.holds(base, result)
    return (result, "") if ok else (None, why)


def run_case(fmu: str | Path, job: CaseJob,
             progress: Optional[ob.OnOrbitPoint] = None) -> ob.OrbitsResult:
    """The job's branches on its grid, to its longest period (experiments/orbits/)."""
    f_min, f_max, df = job.grid
    return ob.orbits(fmu, values=job.values, parameter=ob.frequency_parameter(f_min, f_max, df),
                     max_period=job.max_period, progress=progress)
