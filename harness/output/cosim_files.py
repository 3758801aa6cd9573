"""A co-simulation's rows as DIR/cosim.csv (one row per scenario and window, floats exact) and
its summary as DIR/cosim.json."""
from __future__ import annotations

import csv
import json
from pathlib import Path
from typing import Sequence

import numpy as np

from harness.cosim.recording import CosimResult, columns
from harness.jsondata import jsonable

SEPARATED = 0.01     # a window counts as separated when a mesh spends 1 % of it separated


def write_csv(results: Sequence[CosimResult], path: str | Path) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "w", newline="") as fh:
        writer = csv.writer(fh)
        writer.writerow(["scenario", *columns()])
        for r in results:
            for row in r.rows:
                writer.writerow([r.scenario, *(repr(float(v)) for v in row)])
    return path


def read_csv(path: str | Path) -> dict[str, dict[str, np.ndarray]]:
    """{scenario: {column: values}} of a cosim.csv."""
    out: dict[str, dict[str, list]] = {}
    with open(path, newline="") as fh:
        for rec in csv.DictReader(fh):
            table = out.setdefault(rec.pop("scenario"), {c: [] for c in rec})
            for c, v in rec.items():
                table[c].append(float(v))
    return {s: {c: np.array(v) for c, v in t.items()} for s, t in out.items()}


def separation_band(result: CosimResult) -> dict:
    """Mesh frequencies at which the windows first and last show separation (any mesh, 1 %
    of the window), in the order the scenario passes them; None if none separates."""
    sep = np.max([result.column(f"sep{i}") for i in range(1, 5)], axis=0)
    f = result.column("f_mesh")
    hit = np.flatnonzero(sep >= SEPARATED)
    if hit.size == 0:
        return {"first_hz": None, "last_hz": None, "windows": 0}
    return {"first_hz": float(f[hit[0]]), "last_hz": float(f[hit[-1]]),
            "windows": int(hit.size)}


def summary(result: CosimResult) -> dict:
    t = result.timing
    return {"master": result.master, "system": result.system, "scenario": result.scenario,
            "step": result.step, "window": result.window, "duration": result.duration,
            "windows": int(result.rows.shape[0]),
            "wall_seconds": t.total,
            "wall_per_simulated_second": result.wall_per_simulated_second,
            "do_step_seconds": t.do_step, "master_seconds": t.master if t.do_step else None,
            "timing_note": t.note, "fmu_calls_on": t.threads,
            "separation": separation_band(result),
            "F_max_peak": [float(result.column(f"F_max{i}").max()) for i in range(1, 5)]}


def write_json(results: Sequence[CosimResult], path: str | Path, extra: dict) -> Path:
    path = Path(path)
    data = {**extra, "runs": [summary(r) for r in results]}
    path.write_text(json.dumps(jsonable(data), indent=1) + "\n")
    return path
