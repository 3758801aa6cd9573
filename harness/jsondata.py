"""Plain JSON data from the harness's results: one conversion for every file it writes."""
from __future__ import annotations

import math
from pathlib import Path
from typing import Any, Callable, Optional

import numpy as np


def jsonable(x: Any, nonfinite: Optional[Callable[[float], Any]] = None) -> Any:
    """`x` with numpy scalars and arrays as Python numbers and lists, paths as text, keys as
    text, and every non-finite float replaced by nonfinite(value) (default None: JSON has no
    inf or nan; verify passes str to keep 'inf' readable in its tables)."""
    if isinstance(x, dict):
        return {str(k): jsonable(v, nonfinite) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [jsonable(v, nonfinite) for v in x]
    if isinstance(x, np.ndarray):
        return jsonable(x.tolist(), nonfinite)
    if isinstance(x, np.generic):
        return jsonable(x.item(), nonfinite)
    if isinstance(x, Path):
        return str(x)
    if isinstance(x, float) and not math.isfinite(x):
        return nonfinite(x) if nonfinite is not None else None
    return x


def without_history(points) -> list[dict]:
    """Points as files hold them: the time histories (key "history", kept in memory for the
    figures) left out."""
    return [{k: v for k, v in p.items() if k != "history"} for p in points]
