"""Periodic orbits of every study case: where the bifurcations lie and how they move.

    jobs = case_jobs("out/studies", fmu)        # one per distinct model of the studies
    result = run_case(fmu, jobs[0])             # its branches (experiments/orbits.py)

output/orbit_studies_files.py writes each case's orbits.json with its members' sweep jumps
and the summary across the studies.

A study case is run as its sweeps were (the start values recorded in the study's
summary.json: the protocol's plus the case's), on the study's frequency grid (the branch's
largest step and grid = the sweep step, so the sweep's points compare one to one and a jump
is explained within one grid step). Cases that build the same model are run once: the four
baseline cases (κ 0.2, β 15°, k_u 1e8, τ 100 N·m) are one model, and a case value equal to
the FMU's own start value changes nothing.

The baseline (the FMU's own model under the protocol) is always traced to period 2: the
period-1 branch and the period-2 branches born at its period doublings (the backward sweep's
hysteresis ends at a period-2 fold). The other cases are traced to `case_period`: the full
reproduction traces them to period 2 too (some 50 s per case on the full grid, against 13 s
for the period-1 branch alone), the quick one to period 1 (grazing onset, folds, period
doublings and Neimark-Sacker points of the period-1 branch); a jump out of a period-2
stretch of a case traced to period 1 is listed as not explained by a traced branch.
"""
from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping, Optional

from harness import fmi
from harness.experiments import orbits as ob

BASELINE_PERIOD = 2          # the longest period traced for the baseline model
CASE_PERIOD = 1              # and for every other case, unless case_jobs is told otherwise


@dataclass(frozen=True)
class Member:
    """A study case that runs a job's model."""

    study: str
    label: str                # the studied quantity and its unit
    case: int                 # 1-based, as the study's CSV names
    value: Optional[float]    # the studied quantity, in the study's label unit
    csv: str                  # the case's sweep CSV (both directions)


@dataclass(frozen=True)
class CaseJob:
    key: str                  # folder under DIR/orbits: the first member's <study>_case<k>
    values: dict              # FMU start values (SI) of the sweeps
    changed: dict             # those that differ from the FMU's own start values
    grid: tuple               # (f_min, f_max, df) Hz
    members: tuple            # Member, ...
    case_period: int = CASE_PERIOD   # the longest period traced if not the baseline

    @property
    def baseline(self) -> bool:
        return not self.changed

    @property
    def max_period(self) -> int:
        return max(BASELINE_PERIOD, self.case_period) if self.baseline else self.case_period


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


def case_jobs(studies_dir: str | Path, fmu: str | Path,
              protocol: Optional[Mapping[str, Any]] = None,
              case_period: int = CASE_PERIOD) -> list[CaseJob]:
    """One job per distinct model of DIR/studies/*/summary.json, the baseline first (it is
    the longest); `protocol` (the [protocol.set] values) is left out of the comparison;
    `case_period`: the longest period traced for the cases other than the baseline."""
    if not 1 <= int(case_period) <= ob.MAX_PERIOD:
        raise ValueError(f"case_period = {case_period!r}: must be 1..{ob.MAX_PERIOD}")
    starts = _starts(fmu)
    protocol = dict(protocol or {})
    jobs: dict[tuple, dict] = {}
    for path in sorted(Path(studies_dir).glob("*/summary.json")):
        summary = json.loads(path.read_text())
        g = summary["grid"]
        grid = (float(g["f_min"]), float(g["f_max"]), float(g["df"]))
        for case in summary["cases"]:
            values = dict(case["start_values"])
            changed = _changed(values, starts, protocol)
            identity = (grid, tuple(sorted((k, repr(v)) for k, v in changed.items())))
            member = Member(summary["study"], summary["label"], int(case["case"]), case.get("value"),
                            str(path.parent / case["csv"]))
            key = "baseline" if not changed else f"{summary['study']}_case{case['case']}"
            job = jobs.setdefault(identity, {"key": key,
                                             "values": values, "changed": changed,
                                             "grid": grid, "members": []})
            job["members"].append(member)
    out = [CaseJob(j["key"], j["values"], j["changed"], j["grid"], tuple(j["members"]),
                   int(case_period)) for j in jobs.values()]
    return sorted(out, key=lambda j: not j.baseline)


def run_case(fmu: str | Path, job: CaseJob,
             progress: Optional[ob.Progress] = None) -> ob.OrbitsResult:
    """The job's branches on its grid, to its longest period (experiments/orbits.py)."""
    f_min, f_max, df = job.grid
    return ob.orbits(fmu, values=job.values, parameter=ob.frequency_parameter(f_min, f_max, df),
                     max_period=job.max_period, progress=progress)
