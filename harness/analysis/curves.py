"""Features of frequency-response curves (docs/model.md §6): onset of separation, jumps, hysteresis.

Pure functions on sweep rows, the lists of dicts harness/experiments/sweep.py produces (keys as
its COLUMNS). A "curve" is the rows of one direction in sweep order: ascending for
forward, descending for backward.

    fw, bw = split_directions(rows)
    onset_frequency(fw)                  # first f (sweep order) where a mesh separates
    find_jumps(fw, "x_rms1")             # [Jump(f_from, f_to, delta), ...]
    hysteresis_bands(fw, bw, "x_rms1")   # [[f_lo, f_hi], ...]
    curve_summary(fw, bw)                # all of the above, JSON-ready

The jump rule (find_jumps). Let y_0..y_{n-1} be the quantity in sweep order and
d_i = y_{i+1} - y_i the steps between neighbours. For each step the local trend is the median
m_i of the other steps d_j in a window of `window` steps either side (d_i itself excluded) and
the local scale is their median absolute deviation s_i = median |d_j - m_i|. Step i is a jump
when

    |d_i - m_i| > k * s_i    and    |d_i - m_i| > floor.

Why this rule: differencing removes a smooth trend (a resonance flank rises steadily; the
steps are then all about equal, and m_i follows them), so only a step out of line with its
neighbours counts. Medians are robust: a jump does not raise the scale against which it, or
the next jump a few points away, is measured (a standard deviation would be inflated by the
jump itself). In a chaotic region the RMS scatters from point to point; s_i grows with the
scatter and the scatter is not reported as jumps. The absolute floor is needed because in
the linear regime the curve is flat to the integrator's tolerance: s_i is ~0 and any
round-off step would otherwise pass. Its default, 1e-3 in x = δ/b_c (50 nm at b_c = 0.05 mm),
is well below the RMS steps at contact loss on our model (~5e-3) and well above the
point-to-point noise of a periodic response. Adjacent flagged steps of the same sign (a jump
spread over two grid points) are merged into one jump.

Jump direction is the sign of the change in sweep order: "up" when the RMS rises as the sweep
proceeds, "down" when it falls. On our model the RMS including the mean drops where the
teeth separate (they spend time in the backlash, docs/model.md §6), so a forward sweep shows a
jump-down where separation starts and a jump-up where contact is regained.
"""
from __future__ import annotations

import statistics
from dataclasses import asdict, dataclass
from typing import Iterable, Mapping, Optional, Sequence

from harness.protocol import N_MESH, SEP_COLUMN
RMS_COLUMNS = tuple(f"x_rms{i}" for i in range(1, 8))
SEP_COLUMNS = tuple(SEP_COLUMN.format(i) for i in range(1, N_MESH + 1))

JUMP_K = 8.0          # a jump's step exceeds the local trend by JUMP_K local scales
JUMP_FLOOR = 1e-3     # ... and by this much, in the quantity's units (x = delta / b_c)
JUMP_WINDOW = 5       # neighbouring steps either side defining the local trend and scale
HYSTERESIS_TOL = 1e-3  # forward and backward differ where |y_fw - y_bw| > this (x units)


@dataclass(frozen=True)
class Jump:
    """A step change between f_from and f_to (neighbours in sweep order, or a merged run)."""

    f_from: float      # Hz, last point before the step (sweep order)
    f_to: float        # Hz, first point after it
    delta: float       # y(f_to) - y(f_from), sign as the sweep proceeds

    @property
    def kind(self) -> str:
        return "up" if self.delta > 0 else "down"

    def as_dict(self) -> dict:
        return {**asdict(self), "kind": self.kind}


def split_directions(rows: Iterable[Mapping]) -> tuple[list[Mapping], list[Mapping]]:
    """(forward rows, backward rows), each in the order given (the sweep order)."""
    fw, bw = [], []
    for r in rows:
        if r["direction"] == "forward":
            fw.append(r)
        elif r["direction"] == "backward":
            bw.append(r)
        else:
            raise ValueError(f"row direction {r['direction']!r}: expected forward or backward")
    return fw, bw


def _column(rows: Sequence[Mapping], column: str) -> list[float]:
    try:
        return [float(r[column]) for r in rows]
    except KeyError:
        raise KeyError(f"sweep rows have no column {column!r}") from None


def onset_frequency(rows: Sequence[Mapping], meshes: Sequence[int] = range(1, N_MESH + 1)
                    ) -> Optional[float]:
    """First f_mesh in sweep order at which any of `meshes` separates (sep_i > 0); None if none."""
    for r in rows:
        if any(float(r[SEP_COLUMN.format(i)]) > 0.0 for i in meshes):
            return float(r["f_mesh"])
    return None


def onset_per_mesh(rows: Sequence[Mapping]) -> dict[str, Optional[float]]:
    """{'sep1': onset of mesh 1, ...} in sweep order (None where the mesh never separates)."""
    return {f"sep{i}": onset_frequency(rows, (i,)) for i in range(1, N_MESH + 1)}


def separated_frequencies(rows: Sequence[Mapping]) -> list[float]:
    """Frequencies at which any mesh separates, in sweep order."""
    return [float(r["f_mesh"]) for r in rows
            if any(float(r[c]) > 0.0 for c in SEP_COLUMNS)]


def jump_steps(y: Sequence[float], k: float = JUMP_K, floor: float = JUMP_FLOOR,
               window: int = JUMP_WINDOW) -> list[int]:
    """Indices i of the steps y[i] -> y[i+1] that are jumps by the module's rule."""
    if k <= 0 or floor < 0 or window < 1:
        raise ValueError(f"jump rule: k = {k!r} must be > 0, floor = {floor!r} >= 0, "
                         f"window = {window!r} >= 1")
    d = [b - a for a, b in zip(y, y[1:])]
    flagged = []
    for i, di in enumerate(d):
        others = d[max(0, i - window):i] + d[i + 1:i + 1 + window]
        if others:
            trend = statistics.median(others)
            scale = statistics.median(abs(x - trend) for x in others)
        else:
            trend, scale = 0.0, 0.0
        excess = abs(di - trend)
        if excess > k * scale and excess > floor:
            flagged.append(i)
    return flagged


def find_jumps(rows: Sequence[Mapping], column: str = "x_rms1", k: float = JUMP_K,
               floor: float = JUMP_FLOOR, window: int = JUMP_WINDOW) -> list[Jump]:
    """Jumps of `column` along one direction's rows (sweep order), merged where adjacent."""
    y = _column(rows, column)
    f = _column(rows, "f_mesh")
    jumps: list[Jump] = []
    last = None
    for i in jump_steps(y, k, floor, window):
        delta = y[i + 1] - y[i]
        if last is not None and i == last + 1 and jumps and (delta > 0) == (jumps[-1].delta > 0):
            prev = jumps[-1]
            jumps[-1] = Jump(prev.f_from, f[i + 1], prev.delta + delta)
        else:
            jumps.append(Jump(f[i], f[i + 1], delta))
        last = i
    return jumps


def main_jump(jumps: Sequence[Jump], kind: str) -> Optional[Jump]:
    """The largest jump of `kind` ('up' or 'down'), None if there is none."""
    if kind not in ("up", "down"):
        raise ValueError(f"jump kind {kind!r}: expected up or down")
    chosen = [j for j in jumps if j.kind == kind]
    return max(chosen, key=lambda j: abs(j.delta)) if chosen else None


def bands(freqs: Sequence[float], flags: Sequence[bool]) -> list[list[float]]:
    """Contiguous runs of True in `flags` (grid order) as [f_lo, f_hi] intervals, ascending."""
    pairs = sorted(zip(freqs, flags))
    out: list[list[float]] = []
    run: Optional[list[float]] = None
    for f, flag in pairs:
        if flag:
            if run is None:
                run = [f, f]
                out.append(run)
            else:
                run[1] = f
        else:
            run = None
    return out


def _by_frequency(rows: Sequence[Mapping]) -> dict[float, Mapping]:
    return {float(r["f_mesh"]): r for r in rows}


def hysteresis_bands(forward: Sequence[Mapping], backward: Sequence[Mapping],
                     column: str = "x_rms1", tol: float = HYSTERESIS_TOL) -> list[list[float]]:
    """[f_lo, f_hi] intervals of the common grid where |forward - backward| > tol in `column`.

    Points on only one direction's grid are ignored; a band is a run of neighbouring common
    grid points (frequencies where the two agree split the band).
    """
    fw, bw = _by_frequency(forward), _by_frequency(backward)
    common = sorted(set(fw) & set(bw))
    flags = [abs(float(fw[f][column]) - float(bw[f][column])) > tol for f in common]
    return bands(common, flags)


def separation_bands(forward: Sequence[Mapping], backward: Sequence[Mapping]
                     ) -> list[list[float]]:
    """Intervals where one direction separates (any sep_i > 0) and the other does not."""
    fw, bw = _by_frequency(forward), _by_frequency(backward)
    common = sorted(set(fw) & set(bw))

    def sep(r):
        return any(float(r[c]) > 0.0 for c in SEP_COLUMNS)
    return bands(common, [sep(fw[f]) != sep(bw[f]) for f in common])


def maximum(rows: Sequence[Mapping], column: str) -> dict:
    """{'value': max of column, 'f_mesh': where} (the first such point in sweep order)."""
    y = _column(rows, column)
    if not y:
        return {"value": None, "f_mesh": None}
    i = max(range(len(y)), key=lambda j: (y[j], -j))
    return {"value": y[i], "f_mesh": float(rows[i]["f_mesh"])}


def _jump_record(j: Optional[Jump]) -> Optional[dict]:
    return None if j is None else j.as_dict()


def direction_summary(rows: Sequence[Mapping], columns: Sequence[str] = RMS_COLUMNS,
                      k: float = JUMP_K, floor: float = JUMP_FLOOR,
                      window: int = JUMP_WINDOW) -> dict:
    """JSON-ready features of one direction: onset, separated range, per column the jumps."""
    sep = separated_frequencies(rows)
    out = {
        "points": len(rows),
        "onset": onset_frequency(rows),
        "onset_per_mesh": onset_per_mesh(rows),
        "separated_range": [min(sep), max(sep)] if sep else None,
        "separated_points": len(sep),
        "columns": {},
    }
    for c in columns:
        jumps = find_jumps(rows, c, k, floor, window)
        out["columns"][c] = {
            "jump_up": _jump_record(main_jump(jumps, "up")),
            "jump_down": _jump_record(main_jump(jumps, "down")),
            "jumps": [j.as_dict() for j in jumps],
            "max": maximum(rows, c),
        }
    return out


def curve_summary(forward: Sequence[Mapping], backward: Sequence[Mapping],
                  columns: Sequence[str] = RMS_COLUMNS, k: float = JUMP_K,
                  floor: float = JUMP_FLOOR, window: int = JUMP_WINDOW,
                  tol: float = HYSTERESIS_TOL) -> dict:
    """Both directions' features and the hysteresis bands per column, JSON-ready."""
    return {
        "rule": {"jump_k": k, "jump_floor": floor, "jump_window": window,
                 "hysteresis_tol": tol},
        "forward": direction_summary(forward, columns, k, floor, window),
        "backward": direction_summary(backward, columns, k, floor, window),
        "hysteresis": {c: hysteresis_bands(forward, backward, c, tol) for c in columns},
        "separation_hysteresis": separation_bands(forward, backward),
    }


def band_width(intervals: Sequence[Sequence[float]]) -> float:
    """Total width [Hz] of [f_lo, f_hi] intervals (a single-point band has width 0)."""
    return float(sum(hi - lo for lo, hi in intervals))
