"""A study's files: DIR/<study>/case<N>.csv (both directions), summary.json and figures.

    write_study(result, "studies")      # studies/backlash/{case1.csv, ..., summary.json, *.png}
"""
from __future__ import annotations

import hashlib
import json
import os
import shutil
from dataclasses import asdict
from pathlib import Path
from typing import Sequence

from harness.analysis import curves
from harness.experiments.study import JobKey, StudyResult
from harness.output import plots
from harness.jsondata import jsonable
from harness.output.sweep_csv import write_csv
from harness.protocol import B_C, DIRECTIONS, Grid, StudyPlan

SUMMARY_SCHEMA = 1
SUMMARY_NAME = "summary.json"
JOBS_DIR = ".jobs"        # DIR/<study>/.jobs/: the sweeps finished so far, while a study runs


def case_csv_name(index: int) -> str:
    return f"case{index + 1}.csv"


def summary(result: StudyResult) -> dict:
    """The JSON summary of a study: per case the features of both directions' curves."""
    plan, grid = result.plan, result.grid
    cases = []
    for case in result.cases:
        fw, bw = case.rows.get("forward", []), case.rows.get("backward", [])
        cases.append({
            "case": case.index + 1,
            "value": case.value,
            "start_values": case.start_values,
            "csv": case_csv_name(case.index),
            "seconds": case.seconds,
            "errors": case.errors,
            "curves": curves.curve_summary(fw, bw),
        })
    return jsonable({
        "schema": SUMMARY_SCHEMA,
        "study": plan.name,
        "label": plan.label,
        "values": list(plan.values),
        "grid": {"f_min": grid.f_min, "f_max": grid.f_max, "df": grid.df,
                 "settle": grid.settle, "record": grid.record, "b_c": B_C},
        "workers": result.workers,
        "wall_seconds": result.wall_seconds,
        "cases": cases,
    })


def write_study(result: StudyResult, out_dir: str | Path, figures: bool = True) -> Path:
    """Write DIR/<study>/: case<N>.csv (both directions), summary.json and the figures."""
    folder = Path(out_dir) / result.plan.name
    folder.mkdir(parents=True, exist_ok=True)
    for case in result.cases:
        write_csv(case.all_rows(), folder / case_csv_name(case.index))
    with open(folder / SUMMARY_NAME, "w") as fh:
        json.dump(summary(result), fh, indent=1, allow_nan=False)
        fh.write("\n")
    if figures:
        plots.study_figures(result.plan.name, result.plan.label,
                            [(c.value, c.all_rows()) for c in result.cases], folder)
    return folder


class JobCache:
    """The sweeps of a study kept as they finish, so that a study interrupted (Ctrl-C, a kill)
    and started again with the same arguments runs only the sweeps it lacks and writes the
    same files. A kept sweep counts only if its FMU build (fmi.build_identity), grid, case
    values and direction are the same; the cache is removed once a study is written whole."""

    def __init__(self, out_dir: str | Path, plans: Sequence[StudyPlan], grid: Grid,
                 identity: str):
        self.out, self.grid, self.identity = Path(out_dir), grid, identity
        self.plans = {p.name: p for p in plans}

    def _path(self, key: JobKey) -> Path:
        study, case, direction = key
        return self.out / study / JOBS_DIR / f"{case_csv_name(case)[:-4]}-{direction}.json"

    def _fingerprint(self, key: JobKey) -> str:
        study, case, direction = key
        text = json.dumps(jsonable({"build": self.identity, "grid": asdict(self.grid),
                                    "case": self.plans[study].cases[case],
                                    "direction": direction}), sort_keys=True)
        return hashlib.sha256(text.encode()).hexdigest()

    def finished(self) -> dict:
        """{key: (rows, seconds)} of the kept sweeps that match this run."""
        out = {}
        for name, plan in self.plans.items():
            for case in range(len(plan.cases)):
                for direction in DIRECTIONS:
                    key = (name, case, direction)
                    try:
                        doc = json.loads(self._path(key).read_text())
                    except (OSError, ValueError):
                        continue
                    if doc.get("fingerprint") == self._fingerprint(key):
                        out[key] = (doc["rows"], doc["seconds"])
        return out

    def keep(self, key: JobKey, rows: list, seconds: float) -> None:
        """One finished sweep, written aside and renamed (a kill leaves no half file)."""
        path = self._path(key)
        path.parent.mkdir(parents=True, exist_ok=True)
        partial = path.with_name(f"{path.name}.{os.getpid()}.tmp")
        partial.write_text(json.dumps({"fingerprint": self._fingerprint(key), "rows": rows,
                                       "seconds": seconds}))
        partial.replace(path)

    def clear(self, result: StudyResult) -> None:
        """Remove a study's kept sweeps once its files are written and no sweep failed."""
        if not result.errors:
            shutil.rmtree(self.out / result.plan.name / JOBS_DIR, ignore_errors=True)
