"""The results a claim reads, loaded from a reproduction's folder (files only, no FMU).
"""
from __future__ import annotations

import json
from pathlib import Path
from typing import Optional

from harness.output.sweep_csv import read_csv


def _json(path: Path) -> Optional[dict]:
    return json.loads(path.read_text()) if path.is_file() else None


def load_results(out_dir: str | Path) -> dict:
    """The results under DIR as written by `crossgear reproduce` (any part may be missing):
    {"studies": {name: {"summary", "cases": [{"value", "rows"}]}}, "powerflow",
    "nonlinear", "bifurcation", "verify", "orbits", "reproduce"}."""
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
            "powerflow": _json(out / "powerflow" / "powerflow.json"),
            "nonlinear": _json(out / "nonlinear" / "nonlinear.json"),
            "bifurcation": _json(out / "bifurcation" / "bifurcation.json"),
            "verify": _json(out / "verify" / "verify.json"),
            "orbits": _json(out / "orbits" / "summary.json"),
            "reproduce": _json(out / "reproduce.json")}
