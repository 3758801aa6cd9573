"""Nonlinear-state files: DIR/nonlinear.json and four figures per operating point.

    write_nonlinear(result, "out/nonlinear")      # NonlinearResult of state_point.py
    read_nonlinear("out/nonlinear/nonlinear.json")
"""
from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

from harness.analysis.poincare import P_MAX, X_TOL
from harness.experiments.state_point import PERIODS, SAMPLES, NonlinearResult, StatePoint
from harness.output import nonlinear_plots
from harness.jsondata import from_record, jsonable, record
from harness.protocol import B_C, DF, SETTLE

NOTES = {
    "kind": "periodic: Poincaré samples (x1..x7 once per mesh period) repeat with `period` "
            "within poincare.X_TOL; unsettled: λ < 0 but not yet repeating after the extra "
            "settling; chaotic: no period and λ > 3 standard errors; quasi-periodic: no period, "
            "|λ| within 3 standard errors and a discrete spectrum; undetermined: none of these",
    "lyapunov": "largest Lyapunov exponent from a reference instance and a copy re-seeded from "
                "it (FMI state serialization) and perturbed by a tau_load1 pulse at the start "
                "of each interval; separation in normalized (x, x') of δ1..δ7; lyapunov_spread "
                "is the standard error of lyapunov_per_s [1/s] over the intervals",
    "poincare_spread": "largest range of any x_i = δ_i/b_c over the Poincaré samples (0 for "
                       "period 1, as in the sweep rows)",
    "spectrum": "amplitude spectrum of x1 over the window, Hann window; spectrum_peaks_hz "
                "strongest first, at least 1 % of the largest",
}


def to_json(result: NonlinearResult) -> dict:
    return jsonable({"points": [record(p) for p in result.points], "notes": NOTES,
                     "settings": dict(result.settings)})


def write_nonlinear(result: NonlinearResult, out_dir: str | Path, figures: bool = True) -> Path:
    """DIR/nonlinear.json and, per point, four PNGs (time, phase, poincare, spectrum) named in
    the point's figures; the settings are the run's defaults updated by the result's. Returns
    the JSON's path."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    if figures:
        result = replace(result, points=tuple(
            replace(p, figures=nonlinear_plots.point_figures(p, out)) for p in result.points))
    settings = {"periods": PERIODS, "samples_per_period": SAMPLES, "settle": SETTLE, "df": DF,
                "b_c": B_C, "poincare_tol": X_TOL, "p_max": P_MAX, **dict(result.settings)}
    target = out / "nonlinear.json"
    target.write_text(json.dumps(to_json(replace(result, settings=settings)), indent=1,
                                 allow_nan=False) + "\n")
    return target


def read_nonlinear(path: str | Path) -> NonlinearResult:
    """The result a nonlinear.json holds (the histories are not in the file)."""
    doc = json.loads(Path(path).read_text())
    return NonlinearResult(tuple(from_record(StatePoint, p) for p in doc["points"]),
                           doc.get("settings") or {})
