"""Bifurcation diagrams: Poincaré samples of x1 = δ1/b_c against the mesh frequency, along
the forward and the backward sweep (docs/model.md §6 protocol). A plain functional API:

    result = bifurcation("out/CrossGearTrain.fmu", df=10.0, samples=50, workers=2,
                         start_values=protocol_set)
    result.branch("forward").period   # BifurcationResult of BifurcationBranch
    features(result)        # analysis/bifurcation.py; files: output/bifurcation_files.py

Each direction is one experiments/sweep.py sweep (one instance, each point continuing from the
previous one): settle `settle` mesh periods, then a record window of `samples` mesh periods
run as one-period doSteps, so u[1..7] is sampled on the Poincaré section once per period
(sweep(..., poincare=samples)); the sweep row's `period` (analysis/poincare.py) comes along.
The two directions run in two worker processes (sweep_directions).
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping, Optional, Sequence

from harness.analysis.poincare import X_TOL
from harness.experiments.sweep import sweep_directions
from harness.protocol import B_C, DF, DIRECTIONS, F_MAX, F_MIN, SETTLE, frequencies

SAMPLES = 50           # Poincaré samples per point: a period up to poincare.P_MAX = 8 repeats
                       # 6 times, and a chaotic point shows its spread


@dataclass(frozen=True, kw_only=True)
class BifurcationBranch:
    """One sweep direction's points, in the sweep's order (ascending f_mesh forward,
    descending backward); the lists run over the points. In bifurcation.json the branch is
    the value of its direction's key, with the fields after `direction`."""

    direction: str                   # forward | backward
    f_mesh: list                     # Hz
    x1: list                         # per point: its Poincaré samples of x1 = δ1/b_c
    period: list                     # per point: the sweep row's Poincaré period (0: none)
    poincare_spread: list            # per point: largest range of an x_i over the samples


@dataclass(frozen=True)
class BifurcationResult:
    """The diagram: its grid (f_min, f_max, df, settle, samples, b_c, poincare_tol,
    start_values and what the caller records beside them) and the branches swept, in
    DIRECTIONS order."""

    grid: Mapping[str, Any]
    branches: tuple[BifurcationBranch, ...]

    def branch(self, direction: str) -> Optional[BifurcationBranch]:
        return next((b for b in self.branches if b.direction == direction), None)


def _check(df, samples, settle, workers, f_min, f_max) -> list[float]:
    for name, value, lo in (("samples", samples, 1), ("settle", settle, 0),
                            ("workers", workers, 1)):
        if int(value) != value or value < lo:
            raise ValueError(f"{name} = {value!r}: must be an integer >= {lo}")
    return frequencies(f_min, f_max, df)


def bifurcation(fmu_path: str | Path, df: float = DF, samples: int = SAMPLES,
                workers: int = 2, start_values: Optional[Mapping[str, Any]] = None,
                progress: bool = False, settle: int = SETTLE, f_min: float = F_MIN,
                f_max: float = F_MAX, directions: Sequence[str] = DIRECTIONS
                ) -> BifurcationResult:
    """Poincaré samples of x1 at every point of both sweeps.

    `start_values` are FMU start values and must include the study protocol's
    (models/studies.toml [protocol.set]: mesh_phase_source = 0, the phi0[3] imperfection).
    `progress`: tqdm bars, one per direction. Raises engine.PartialResult if a sweep fails.
    """
    freqs = _check(df, samples, settle, workers, f_min, f_max)
    rows = sweep_directions(fmu_path, list(directions), freqs, settle, samples,
                            dict(start_values or {}), workers=workers, bar=bool(progress),
                            poincare=samples)
    grid = {"f_min": freqs[0], "f_max": freqs[-1], "df": df, "settle": settle,
            "samples": samples, "b_c": B_C, "poincare_tol": X_TOL,
            "start_values": dict(start_values or {})}
    branches = []
    for d in directions:
        mine = [r for r in rows if r["direction"] == d]
        branches.append(BifurcationBranch(
            direction=d, f_mesh=[r["f_mesh"] for r in mine],
            x1=[[s[0] / B_C for s in r["poincare"]] for r in mine],
            period=[int(r["period"]) for r in mine],
            poincare_spread=[r["poincare_spread"] for r in mine]))
    return BifurcationResult(grid, tuple(branches))


def joined(parts: Sequence[BifurcationResult]) -> BifurcationResult:
    """One diagram from results of one direction each (the grid of the first), its
    branches in DIRECTIONS order."""
    branches = [b for p in parts for b in p.branches]
    return BifurcationResult(parts[0].grid, tuple(
        sorted(branches, key=lambda b: DIRECTIONS.index(b.direction))))
