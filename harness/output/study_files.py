"""A study's files: DIR/<study>/case<N>.csv (both directions), summary.json and figures.

    write_study(result, "studies")      # studies/backlash/{case1.csv, ..., summary.json, *.png}
"""
from __future__ import annotations

import json
from pathlib import Path

from harness.analysis import curves
from harness.experiments.study import StudyResult
from harness.output import plots
from harness.jsondata import jsonable
from harness.output.sweep_csv import write_csv
from harness.protocol import B_C

SUMMARY_SCHEMA = 1
SUMMARY_NAME = "summary.json"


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
