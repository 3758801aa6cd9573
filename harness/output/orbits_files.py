"""Periodic-orbit files: DIR/orbits.json and the figures (output/orbits_plots.py).

    doc = orbits_document(result, sweep_rows)      # the JSON document, plain data
    write_orbits(result, "out/orbits", sweep_rows)  # orbits.json, orbits.png, multipliers_*.png

orbits.json: {"parameter", "settings", "values", "branches": [{"id", "period", "parameter",
"origin", "end", "points": [{<parameter>: value, "f_mesh", "stable", "multipliers": [[re, im],
...], "Kd": [4], "x_rms": [7], "min_gap": [4, m], "sep_frac": [4], "impacts": [4],
"newton_iterations", "residual", "state": [10, SI]}]}], "bifurcations": [{"branch", "kind",
"f_mesh", <parameter>, "multiplier": [re, im], "mesh", "test", "bracket", "child", "Kd",
"x_rms", "min_gap"}], "sweep_jumps": [...], "timing": {...}}. A point's multipliers are those
of its map over `period` mesh periods; min_gap is the smallest |delta_i| - b_i on the orbit
(negative: the mesh separates); sweep_jumps (with sweep rows) lists every jump of the sweeps
and the bifurcations within one grid step of it (analysis/floquet.py jump_explanations).
"""
from __future__ import annotations

import json
from dataclasses import asdict
from pathlib import Path
from typing import Mapping, Optional, Sequence

from harness.analysis import curves, floquet
from harness.jsondata import jsonable, record

PARAMETER_UNITS = {"f_mesh": "Hz"}


def _complex(z) -> list[float]:
    return [float(complex(z).real), float(complex(z).imag)]


def point_record(point, parameter: str) -> dict:
    out = {}
    if parameter != "f_mesh":
        out[parameter] = float(point.lam)
    out.update({
        "f_mesh": float(point.f_mesh),
        "stable": bool(point.stable),
        "multipliers": [_complex(m) for m in point.multipliers],
        "Kd": point.Kd.tolist(),
        "x_rms": point.x_rms.tolist(),
        "min_gap": point.min_gap.tolist(),
        "sep_frac": [float(point.stats[f"sep_frac[{i}]"]) for i in range(1, 5)],
        "impacts": [int(point.stats[f"impacts[{i}]"]) for i in range(1, 5)],
        "newton_iterations": int(point.iterations),
        "residual": float(point.residual),
        "state": point.state.tolist(),
    })
    return out


def bifurcation_record(bif, parameter: str) -> dict:
    out = {"branch": bif.branch, "kind": bif.kind, "f_mesh": float(bif.f_mesh)}
    if parameter != "f_mesh":
        out[parameter] = float(bif.lam)
    out.update({
        "multiplier": _complex(bif.multiplier),
        "mesh": bif.mesh,
        "test": bif.test,
        "bracket": [float(v) for v in bif.bracket],
        "child": bif.child,
        "stable_side": _stable_side(bif),
        "Kd": bif.point.Kd.tolist(),
        "x_rms": bif.point.x_rms.tolist(),
        "min_gap": bif.point.min_gap.tolist(),
    })
    return out


def _stable_side(bif) -> int:
    """Multipliers outside the unit circle at the located point, the critical one left out
    (how many unstable directions the branch has on either side of the bifurcation, apart
    from the one that crosses)."""
    mu = [m for m in bif.point.multipliers if abs(complex(m) - complex(bif.multiplier)) > 1e-12
          and abs(complex(m) - complex(bif.multiplier).conjugate()) > 1e-12]
    return floquet.unstable_count(mu)


def orbits_document(result, sweep_rows: Optional[Sequence[Mapping]] = None) -> dict:
    """orbits.json as plain data (module docstring) from the frozen OrbitsResult
    (experiments/orbits/results.py)."""
    par = result.parameter
    name = par.name
    doc = {
        "parameter": {"name": name, "from": par.start, "to": par.stop, "step": par.max_step,
                      "f_mesh": par.f_mesh, "unit": PARAMETER_UNITS.get(name)},
        "settings": asdict(result.settings),
        "values": dict(result.values),
        "branches": [{"id": b.id, "period": b.period, "parameter": b.parameter,
                      "origin": None if b.origin is None else record(b.origin), "end": b.end,
                      "points": [point_record(p, name) for p in b.points]}
                     for b in result.branches],
        "bifurcations": [bifurcation_record(f, name) for f in result.bifurcations],
        "timing": {"seconds": result.seconds, "evaluations": result.evaluations,
                   "by_purpose": dict(result.counts)},
    }
    if result.derived:
        doc["derived"] = record(result.derived)
    if sweep_rows and name == "f_mesh":
        doc["sweep_jumps"] = sweep_jumps(sweep_rows, doc, tol=par.max_step)
    return doc


def sweep_jumps(rows: Sequence[Mapping], doc: Mapping, tol: float = 10.0) -> list[dict]:
    """Every x_rms1 jump of the sweep rows (curves.find_jumps, per direction) with the
    bifurcations of orbits.json's `doc` that explain it (floquet.jump_explanations)."""
    fw, bw = curves.split_directions(rows)
    by_direction = {d: r for d, r in (("forward", fw), ("backward", bw)) if r}
    jumps = {d: curves.find_jumps(r, "x_rms1") for d, r in by_direction.items()}
    return floquet.jump_explanations(by_direction, doc["bifurcations"], doc["branches"],
                                     jumps, tol)


def write_orbits(result, out_dir: str | Path, sweep_rows: Optional[Sequence[Mapping]] = None,
                 figure: bool = True) -> Path:
    """DIR/orbits.json and, with figure, DIR/orbits.png (the response) and one
    DIR/multipliers_branch<id>.png per branch; the JSON's path."""
    return write_document(orbits_document(result, sweep_rows), out_dir, sweep_rows, figure)


def write_document(doc: Mapping, out_dir: str | Path,
                   sweep_rows: Optional[Sequence[Mapping]] = None, figure: bool = True) -> Path:
    """write_orbits for a document already made (orbits_document)."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    target = out / "orbits.json"
    target.write_text(json.dumps(jsonable(doc), indent=1, allow_nan=False) + "\n")
    if figure:
        from harness.output import orbits_plots
        orbits_plots.response_figure(doc, sweep_rows or (), out / "orbits.png")
        for branch in doc["branches"]:
            orbits_plots.multiplier_figure(doc, branch["id"],
                                           out / f"multipliers_branch{branch['id']}.png")
    return target
