"""The results a claim reads, loaded from a reproduction's folder (files only, no FMU).
"""
from __future__ import annotations

import json
from pathlib import Path
from typing import Callable, Optional

from harness.output.bifurcation_files import read_bifurcation
from harness.output.nonlinear_files import read_nonlinear
from harness.output.powerflow_files import read_powerflow
from harness.output.sweep_csv import read_csv


def _json(path: Path) -> Optional[dict]:
    return json.loads(path.read_text()) if path.is_file() else None


def _read(read: Callable, path: Path):
    """The typed result of a stage's file, None if the stage wrote none."""
    return read(path) if path.is_file() else None


def load_results(out_dir: str | Path) -> dict:
    """The results under DIR as written by `crossgear reproduce` (any part may be missing):
    {"studies": {name: {"summary", "cases": [{"value", "rows"}]}}, "powerflow"
    (PowerflowResult), "nonlinear" (NonlinearResult), "bifurcation" (BifurcationResult),
    "verify", "orbits", "reproduce"}."""
    out = Path(out_dir)
    studies = {}
    for folder in sorted((out / "studies").glob("*/summary.json")):
        summary = json.loads(folder.read_text())
        cases = []
        for case in summary["cases"]:
            csv = folder.parent / case["csv"]
            cases.append({"value": case["value"],
                          "rows": read_csv(csv) if csv.is_file() else []})
        studies[summary["study"]] = {"summary": summary, "cases": cases,
                                     "folder": str(folder.parent)}
    return {"studies": studies,
            "powerflow": _read(read_powerflow, out / "powerflow" / "powerflow.json"),
            "nonlinear": _read(read_nonlinear, out / "nonlinear" / "nonlinear.json"),
            "bifurcation": _read(read_bifurcation, out / "bifurcation" / "bifurcation.json"),
            "verify": _json(out / "verify" / "verify.json"),
            "orbits": _json(out / "orbits" / "summary.json"),
            "reproduce": _json(out / "reproduce.json")}
