"""Statistics over the recording window, integrated exactly over the solver's trajectory.

Each accepted step (cut at contact events and at the window start) is one DOP853 dense-output
polynomial of degree 7 in tau, so 8-point Gauss-Legendre integrates delta (degree 7) and delta^2
(degree 14) exactly up to rounding. Contact states are constant between events, so the
separation, back-flank and power-flow-mode times are sums of exact interval lengths. F_max is
located on the dense output: sampled at the nodes and both ends, refined on a zooming grid
wherever a parabola through the samples comes close to the running maximum.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .parameters import B_C, N_MESH

GAUSS_NODES, GAUSS_WEIGHTS = np.polynomial.legendre.leggauss(8)
# A step's peak is refined when the parabola through its best three samples comes within this
# share of the running maximum. The samples are <= 0.2 h apart, so the parabola misses a smooth
# peak by O((0.2 omega h)^3 / 6) |F|, ~1e-6 |F| at the omega h ~ 0.2 of rtol <= 1e-8: 1e-4
# leaves a wide safety factor and still skips the steps away from a peak.
REFINE_MARGIN = 1e-4


@dataclass(frozen=True)
class WindowStats:
    """Statistics of the window, the FMU's names (docs/model.md §5) in SI units; arrays 0-based."""
    stat_time: float
    rms_u: np.ndarray       # (7,) RMS of delta_i including the mean [m]
    mean_u: np.ndarray      # (7,)
    std_u: np.ndarray       # (7,) standard deviation [m] (docs/model.md §6: reported beside the RMS)
    F_max: np.ndarray       # (4,) largest normal force incl. damping [N]
    Kd: np.ndarray          # (4,) F_max / F_nom, F_nom = tau_in / (4 r_b cos beta)
    sep_frac: np.ndarray    # (4,) time share with |delta_i| <= b_i
    back_frac: np.ndarray   # (4,) time share with delta_i < -b_i
    impacts: np.ndarray     # (4,) contact onsets (int)
    mode_frac: np.ndarray   # (6,) time share of power-flow modes 0..5

    def as_fmu_names(self) -> dict[str, float]:
        """Flat dict keyed like the FMU's outputs: 'rms_u[1]', 'mode_frac[0]', ..."""
        out: dict[str, float] = {"stat_time": self.stat_time}
        for name in ("rms_u", "mean_u", "std_u", "F_max", "Kd", "sep_frac", "back_frac",
                     "impacts"):
            for i, v in enumerate(getattr(self, name), 1):
                out[f"{name}[{i}]"] = v.item()
        for m, v in enumerate(self.mode_frac):
            out[f"mode_frac[{m}]"] = v.item()
        return out


@dataclass
class Window:
    """Accumulates the window [tau_from, tau_end] (normalised time) step by step."""
    E: np.ndarray
    tau_from: float
    duration: float = 0.0
    shift: np.ndarray | None = None     # first delta of the window: sums are taken about it
    sum_d: np.ndarray = field(default_factory=lambda: np.zeros(7))
    sum_d2: np.ndarray = field(default_factory=lambda: np.zeros(7))
    sep: np.ndarray = field(default_factory=lambda: np.zeros(N_MESH))
    back: np.ndarray = field(default_factory=lambda: np.zeros(N_MESH))
    mode: np.ndarray = field(default_factory=lambda: np.zeros(6))
    impacts: np.ndarray = field(default_factory=lambda: np.zeros(N_MESH, dtype=int))
    f_max: np.ndarray = field(default_factory=lambda: np.full(N_MESH, -np.inf))

    def add(self, segment, dense, ta: float, tb: float) -> None:
        """Integrate over [ta, tb], inside one step of one contact set."""
        h = tb - ta
        taus = np.concatenate([[ta], ta + 0.5 * h * (GAUSS_NODES + 1.0), [tb]])
        y = dense(taus)
        delta = B_C * segment.deflections(taus[1:-1], y[:, 1:-1])     # the FMU's u (§2.9)
        if self.shift is None:
            self.shift = delta[:, 0].copy()
        d = delta - self.shift[:, None]
        w = 0.5 * h * GAUSS_WEIGHTS
        self.sum_d += d @ w
        self.sum_d2 += (d * d) @ w
        self.duration += h
        self.sep += h * segment.separated
        self.back += h * segment.back
        self.mode[segment.mode] += h
        self._peaks(segment, dense, taus, y)

    def _peaks(self, segment, dense, taus, y) -> None:
        force = segment.mesh_forces(taus, y)
        j = np.argmax(force, axis=1)
        best = force[np.arange(N_MESH), j]
        estimate = np.maximum(best, _vertex_values(taus, force, j))
        running = self.f_max
        close = estimate >= running - REFINE_MARGIN * np.maximum(np.abs(best), np.abs(running))
        for i in np.flatnonzero(close | ~np.isfinite(running)):
            best[i] = max(best[i], _refine(segment, dense, int(i), taus, int(j[i])))
        np.maximum(running, best, out=running)

    def count_onset(self, mesh: int) -> None:
        self.impacts[mesh] += 1

    def result(self, tau_in: float, r_b: float, beta: float, omega_n: float) -> WindowStats:
        t = self.duration
        nan7, nan4 = np.full(7, np.nan), np.full(N_MESH, np.nan)
        if t <= 0.0:
            return WindowStats(0.0, nan7, nan7, nan7, nan4, nan4, nan4, nan4,
                               self.impacts.copy(), np.full(6, np.nan))
        m1 = self.sum_d / t
        var = np.maximum(self.sum_d2 / t - m1 * m1, 0.0)
        mean = self.shift + m1
        f_nom = tau_in / (4.0 * r_b * np.cos(beta))
        kd = self.f_max / f_nom if f_nom != 0.0 else nan4
        return WindowStats(
            stat_time=t / omega_n, rms_u=np.sqrt(var + mean * mean), mean_u=mean,
            std_u=np.sqrt(var), F_max=self.f_max.copy(), Kd=kd, sep_frac=self.sep / t,
            back_frac=self.back / t, impacts=self.impacts.copy(), mode_frac=self.mode / t)


def _vertex(t: np.ndarray, f: np.ndarray) -> tuple[float, float]:
    """(tau, value) of the parabola through three samples; the middle sample if not concave."""
    (t0, t1, t2), (f0, f1, f2) = t, f
    d01, d12 = (f1 - f0) / (t1 - t0), (f2 - f1) / (t2 - t1)
    curvature = (d12 - d01) / (t2 - t0)
    if not curvature < 0.0:
        return t1, f1
    tv = 0.5 * (t0 + t1) - d01 / (2.0 * curvature)
    tv = min(max(tv, t0), t2)
    return tv, f0 + (tv - t0) * (d01 + curvature * (tv - t1))


def _vertex_values(taus: np.ndarray, force: np.ndarray, j: np.ndarray) -> np.ndarray:
    """Peak of the parabola through each row's best sample and its neighbours (or -inf)."""
    k = np.clip(j, 1, len(taus) - 2)
    rows = np.arange(force.shape[0])
    t0, t1, t2 = taus[k - 1], taus[k], taus[k + 1]
    f0, f1, f2 = force[rows, k - 1], force[rows, k], force[rows, k + 1]
    d01, d12 = (f1 - f0) / (t1 - t0), (f2 - f1) / (t2 - t1)
    curvature = (d12 - d01) / (t2 - t0)
    concave = curvature < 0.0
    safe = np.where(concave, curvature, -1.0)
    tv = np.clip(0.5 * (t0 + t1) - d01 / (2.0 * safe), t0, t2)
    value = f0 + (tv - t0) * (d01 + safe * (tv - t1))
    return np.where(concave, value, -np.inf)


ZOOM_POINTS, ZOOM_ROUNDS = 17, 3


def _refine(segment, dense, mesh: int, taus: np.ndarray, j: int) -> float:
    """Largest force of `mesh` near sample j on the dense output.

    Three rounds of a 17-point grid, each keeping the two cells around its best point, shrink
    the bracket 512-fold; a parabola through the last best three points then locates the peak
    to O(cell^3): below 1e-12 of the force for the brackets met at rtol <= 1e-8.
    """
    lo, hi = taus[max(j - 1, 0)], taus[min(j + 1, len(taus) - 1)]
    best = -np.inf
    for _ in range(ZOOM_ROUNDS):
        grid = np.linspace(lo, hi, ZOOM_POINTS)
        f = segment.mesh_force(mesh, grid, dense(grid))
        k = int(np.argmax(f))
        best = max(best, f[k])
        lo, hi = grid[max(k - 1, 0)], grid[min(k + 1, ZOOM_POINTS - 1)]
    k = min(max(k, 1), ZOOM_POINTS - 2)
    tv, _ = _vertex(grid[k - 1:k + 2], f[k - 1:k + 2])
    at_vertex = segment.mesh_force(mesh, np.array([tv]), dense(np.array([tv])))[0]
    return max(best, at_vertex)
