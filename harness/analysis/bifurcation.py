"""Reading a bifurcation diagram (experiments/bifurcation.py): pure functions on its
BifurcationResult (read by attribute: analysis sits below the experiments).

    features(result)            # per direction: runs of equal period, where period 1 ends
    distinct_values(x1)         # distinct Poincaré values of one point
"""
from __future__ import annotations

from typing import Optional, Sequence

from harness.analysis.poincare import X_TOL
from harness.protocol import DIRECTIONS


def distinct_values(x1: Sequence[float], tol: float = X_TOL) -> int:
    """Number of distinct Poincaré values among the samples of one point (clusters closer
    than tol merged): 1 for period 1, p for period p, about len(x1) for chaos."""
    xs = sorted(x1)
    if not xs:
        return 0
    return 1 + sum(1 for a, b in zip(xs, xs[1:]) if b - a > tol)


def features(result) -> dict:
    """Per direction swept: where period 1 ends, the frequency ranges of each period (0 =
    none up to poincare.P_MAX), ascending in f_mesh."""
    out = {}
    for d in DIRECTIONS:
        part = result.branch(d)
        if part is None:
            continue
        order = sorted(range(len(part.f_mesh)), key=lambda i: part.f_mesh[i])
        f = [part.f_mesh[i] for i in order]
        p = [part.period[i] for i in order]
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
