"""Sweep rows as CSV: the fixed column order of experiments/sweep.py COLUMNS, floats exact."""
from __future__ import annotations

import csv
from pathlib import Path
from typing import Iterable

from harness.experiments.sweep import COLUMNS, INT_COLUMNS, Row


def _text(value) -> str:
    if isinstance(value, float):
        return repr(value)          # repr round-trips a float exactly
    return str(value)


def write_csv(rows: Iterable[Row], path: str | Path) -> Path:
    """Write rows with the fixed column order COLUMNS (floats at full precision)."""
    path = Path(path)
    if path.parent != Path(""):
        path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "w", newline="") as fh:
        writer = csv.writer(fh)
        writer.writerow(COLUMNS)
        for row in rows:
            writer.writerow([_text(row[c]) for c in COLUMNS])
    return path


def read_csv(path: str | Path) -> list[Row]:
    """Rows of a sweep CSV, numbers as float (impacts and period as int)."""
    with open(path, newline="") as fh:
        out = []
        for rec in csv.DictReader(fh):
            row: Row = {}
            for k, v in rec.items():
                row[k] = v if k == "direction" else (int(v) if k in INT_COLUMNS
                                                      else float(v))
            out.append(row)
    return out
