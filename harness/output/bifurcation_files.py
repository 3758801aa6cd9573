"""Bifurcation-diagram files: DIR/bifurcation.json (with its features) and bifurcation.png."""
from __future__ import annotations

import json
from pathlib import Path
from typing import Mapping

from harness.analysis.bifurcation import features
from harness.output import nonlinear_plots
from harness.jsondata import jsonable


def write_bifurcation(result: Mapping, out_dir: str | Path, figure: bool = True) -> Path:
    """DIR/bifurcation.json (with the features) and DIR/bifurcation.png; the JSON's path."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    doc = {**result, "features": features(result)}
    target = out / "bifurcation.json"
    target.write_text(json.dumps(jsonable(doc), indent=1, allow_nan=False) + "\n")
    if figure:
        nonlinear_plots.bifurcation_figure(result, out / "bifurcation.png")
    return target
