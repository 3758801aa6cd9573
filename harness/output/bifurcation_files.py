"""Bifurcation-diagram files: DIR/bifurcation.json (with its features) and bifurcation.png.

    write_bifurcation(result, "out/bifurcation")      # BifurcationResult
    read_bifurcation("out/bifurcation/bifurcation.json")
"""
from __future__ import annotations

import json
from pathlib import Path

from harness.analysis.bifurcation import features
from harness.experiments.bifurcation import BifurcationBranch, BifurcationResult
from harness.output import nonlinear_plots
from harness.jsondata import jsonable

BRANCH_KEYS = ("f_mesh", "x1", "period", "poincare_spread")   # a branch's record, in order


def to_json(result: BifurcationResult) -> dict:
    """{"grid", then each branch under its direction, then "features"}."""
    doc = {"grid": dict(result.grid)}
    for b in result.branches:
        doc[b.direction] = {k: getattr(b, k) for k in BRANCH_KEYS}
    doc["features"] = features(result)
    return jsonable(doc)


def write_bifurcation(result: BifurcationResult, out_dir: str | Path,
                      figure: bool = True) -> Path:
    """DIR/bifurcation.json (with the features) and DIR/bifurcation.png; the JSON's path."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    target = out / "bifurcation.json"
    target.write_text(json.dumps(to_json(result), indent=1, allow_nan=False) + "\n")
    if figure:
        nonlinear_plots.bifurcation_figure(result, out / "bifurcation.png")
    return target


def read_bifurcation(path: str | Path) -> BifurcationResult:
    """The result a bifurcation.json holds (its features are derived: left out)."""
    doc = json.loads(Path(path).read_text())
    branches = tuple(BifurcationBranch(direction=d, **{k: doc[d][k] for k in BRANCH_KEYS})
                     for d in doc if d not in ("grid", "features"))
    return BifurcationResult(doc.get("grid") or {}, branches)
