"""Bifurcation diagrams: Poincaré samples of x1 = δ1/b_c against the mesh frequency, along
the forward and the backward sweep (SPEC §6 protocol). A plain functional API:

    result = bifurcation("out/CrossGearTrain.fmu", df=10.0, samples=50, workers=2,
                         start_values=protocol_set)
    write_bifurcation(result, "out/nonlinear")    # bifurcation.json and bifurcation.png

Each direction is one harness.sweep sweep (one instance, each point continuing from the
previous one): settle `settle` mesh periods, then a record window of `samples` mesh periods
run as one-period doSteps, so u[1..7] is sampled on the Poincaré section once per period
(sweep(..., poincare=samples)); the sweep row's `period` (harness/poincare.py) comes along.
The two directions run in two worker processes (sweep_directions).
"""
from __future__ import annotations

import json
from pathlib import Path
from typing import Any, Mapping, Optional, Sequence

from harness.jsondata import jsonable
from harness import poincare as pc
from harness import sweep as sw

SAMPLES = 50           # Poincaré samples per point: a period up to poincare.P_MAX = 8 repeats
                       # 6 times, and a chaotic point shows its spread
SETTLE = sw.SETTLE     # mesh periods before the samples (SPEC §6)
DIRECTIONS = sw.DIRECTIONS


def _check(df, samples, settle, workers, f_min, f_max) -> list[float]:
    for name, value, lo in (("samples", samples, 1), ("settle", settle, 0),
                            ("workers", workers, 1)):
        if int(value) != value or value < lo:
            raise ValueError(f"{name} = {value!r}: must be an integer >= {lo}")
    return sw.frequencies(f_min, f_max, df)


def bifurcation(fmu_path: str | Path, df: float = sw.DF, samples: int = SAMPLES,
                workers: int = 2, start_values: Optional[Mapping[str, Any]] = None,
                progress: bool = False, settle: int = SETTLE, f_min: float = sw.F_MIN,
                f_max: float = sw.F_MAX, directions: Sequence[str] = DIRECTIONS) -> dict:
    """Poincaré samples of x1 at every point of both sweeps; the JSON-ready result.

    `start_values` are FMU start values and must include the study protocol's
    (models/studies.toml [protocol.set]: mesh_phase_source = 0, the phi0[3] imperfection).
    `progress`: tqdm bars, one per direction. Raises sweep.SweepError if a sweep fails.
    """
    freqs = _check(df, samples, settle, workers, f_min, f_max)
    rows = sw.sweep_directions(fmu_path, list(directions), freqs, settle, samples,
                               dict(start_values or {}), workers=workers, bar=bool(progress),
                               poincare=samples)
    result: dict = {"grid": {"f_min": freqs[0], "f_max": freqs[-1], "df": df,
                             "settle": settle, "samples": samples, "b_c": sw.B_C,
                             "poincare_tol": pc.X_TOL, "start_values": dict(start_values or {})}}
    for d in directions:
        mine = [r for r in rows if r["direction"] == d]
        result[d] = {"f_mesh": [r["f_mesh"] for r in mine],
                     "x1": [[s[0] / sw.B_C for s in r["poincare"]] for r in mine],
                     "period": [int(r["period"]) for r in mine],
                     "poincare_spread": [r["poincare_spread"] for r in mine]}
    return result


# ---- reading the diagram ---------------------------------------------------------------------

def distinct_values(x1: Sequence[float], tol: float = pc.X_TOL) -> int:
    """Number of distinct Poincaré values among the samples of one point (clusters closer
    than tol merged): 1 for period 1, p for period p, about len(x1) for chaos."""
    xs = sorted(x1)
    if not xs:
        return 0
    return 1 + sum(1 for a, b in zip(xs, xs[1:]) if b - a > tol)


def features(result: Mapping) -> dict:
    """Per direction: where period 1 ends, the frequency ranges of each period (0 = none up
    to poincare.P_MAX), ascending in f_mesh."""
    out = {}
    for d in DIRECTIONS:
        part = result.get(d)
        if not part:
            continue
        order = sorted(range(len(part["f_mesh"])), key=lambda i: part["f_mesh"][i])
        f = [part["f_mesh"][i] for i in order]
        p = [part["period"][i] for i in order]
        out[d] = {"ranges": _ranges(f, p), "period1_ends_hz": _first_leave(f, p, d)}
    return out


def _ranges(f: Sequence[float], p: Sequence[int]) -> list[dict]:
    """Runs of equal period: [{"period", "from_hz", "to_hz", "points"}], ascending."""
    runs: list[dict] = []
    for fi, pi in zip(f, p):
        if runs and runs[-1]["period"] == pi:
            runs[-1]["to_hz"], runs[-1]["points"] = fi, runs[-1]["points"] + 1
        else:
            runs.append({"period": pi, "from_hz": fi, "to_hz": fi, "points": 1})
    return runs


def _first_leave(f, p, direction) -> Optional[float]:
    """The first frequency, in the sweep's own order, at which period 1 is lost (None if
    it never is)."""
    pairs = list(zip(f, p)) if direction == "forward" else list(zip(f, p))[::-1]
    for fi, pi in pairs:
        if pi != 1:
            return fi
    return None


def write_bifurcation(result: Mapping, out_dir: str | Path, figure: bool = True) -> Path:
    """DIR/bifurcation.json (with the features) and DIR/bifurcation.png; the JSON's path."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    doc = {**result, "features": features(result)}
    target = out / "bifurcation.json"
    target.write_text(json.dumps(jsonable(doc), indent=1, allow_nan=False) + "\n")
    if figure:
        from harness import nonlinear_plots
        nonlinear_plots.bifurcation_figure(result, out / "bifurcation.png")
    return target
