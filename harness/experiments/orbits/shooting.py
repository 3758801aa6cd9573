"""The stroboscopic map through one FMU instance (ShootingMap): P_n, its monodromy from the
variational equations or by differences, and the window's extremes.

Part of harness.experiments.orbits; the method is docs/orbits.md ("The method").
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Mapping, Optional

import numpy as np

from harness import engine, fmi
from harness.analysis import floquet
from harness.protocol import B_C, OMEGA_N_NAMES, omega_n

from .settings import (B_NAMES, D_MAX_NAMES, D_MIN_NAMES, N_X, ORBIT_STATS, OrbitError,
                       OrbitSettings, Parameter, START_NAMES, TRANSITION_F_NAMES, TRANSITION_NAMES,
                       X_NAMES)


@dataclass(frozen=True)
class Evaluation:
    y: np.ndarray                       # scaled state after the map's n periods
    stats: Mapping[str, float]
    m: Optional[np.ndarray] = None      # (10, 10) DP_n(x), asked for with monodromy=True
    p: Optional[np.ndarray] = None      # (10,) dP_n / d(lam / scale)
    returns: Optional[np.ndarray] = None  # (n, 10) scaled states after 1, 2, .. n periods


class ShootingMap:
    """P_n through one FMU instance that is in initialization mode when handed over
    (fmi.instance(..., initialize=False)); `values` are its start values (set again after
    each fmi2Reset with restart="reset")."""

    def __init__(self, inst: fmi.Instance, values: Mapping[str, Any], parameter: Parameter,
                 settings: OrbitSettings = OrbitSettings()):
        self.inst, self.values = inst, dict(values)
        self.parameter, self.settings = parameter, settings
        fixed = fmi.get_values(inst, list(OMEGA_N_NAMES) + ["r_a", "r_b"])
        self.model = fixed
        self.omega_n = omega_n(fixed)
        self.scale = np.array([B_C] * 5 + [B_C * self.omega_n] * 5)
        atol = float(fmi.get_value(inst, "atol"))
        self.newton_tol = max(settings.newton_tol, 100.0 * atol / B_C)
        self.evaluations = 0
        self.counts = {"newton": 0, "difference": 0, "sample": 0, "settle": 0}
        self.variational = settings.monodromy == "variational"
        if self.variational and "variational" not in inst.variables:
            raise OrbitError("this FMU has no variational equations (docs/model.md §5.6: an "
                             "FMU built before them): build it again with crossgear export, "
                             "or take the monodromy by differences (OrbitSettings(monodromy="
                             "'differences'))")
        self._backlash = None
        self._pre = fmi.get_state(inst) if settings.restart == "state" else None

    # -- one start --
    def _start(self, x: Optional[np.ndarray], lam: float, start_state: int = 2,
               purpose: str = "newton", variational: bool = False) -> float:
        inst = self.inst
        if self._pre is not None:
            fmi.set_state(inst, self._pre)
            inst.time = 0.0
        else:
            fmi.reset(inst, 0.0)
            fmi.set_values(inst, self.values)
        f = self.parameter.frequency(lam)
        values = {"f_mesh": f, **self.parameter.values(lam, self.model)}
        if start_state != 2:
            values["start_state"] = start_state
        if variational:                  # the restored start has it off
            values["variational"] = True
        if x is not None:
            values.update(zip(START_NAMES, (np.asarray(x, dtype=float) * self.scale).tolist()))
        fmi.set_values(inst, values)
        fmi.exit_initialization(inst)
        self.evaluations += 1
        self.counts[purpose] += 1
        return f

    def _read_x(self) -> np.ndarray:
        values = fmi.get_values(self.inst, list(X_NAMES))
        return np.array([values[n] for n in X_NAMES]) / self.scale

    def run(self, x, lam: float, period: int, stats: bool = False,
            purpose: str = "newton", monodromy: bool = False) -> Evaluation:
        """P_n(x) at lam, with stats=True the orbit's window statistics, with monodromy=True
        also M = DP_n(x) and p = dP_n / d(lam / scale): from the FMU's variational equations
        in the same run (settings.monodromy "variational"), else by differences."""
        variational = monodromy and self.variational
        f = self._start(x, lam, purpose=purpose, variational=variational)
        got, returns = self._window(f, period, ORBIT_STATS if stats else ())
        y = returns[-1]
        if not monodromy:
            return Evaluation(y, got, returns=returns)
        if variational:
            m, p = self._transition(x, lam, period, y)
        else:                        # the check: differences planned from the run's extremes
            extremes_of = got if stats else self.run(x, lam, period, stats=True,
                                                     purpose="sample").stats
            distance, crossing = floquet.boundary_distance(*extremes(
                Evaluation(y, extremes_of)), self.backlash)
            m, p = self.jacobian(x, lam, period, y, (distance / B_C, crossing))
        return Evaluation(y, got, m, p, returns)

    def _window(self, f: float, period: int, stats) -> tuple[dict, np.ndarray]:
        """The map's run from the start: (statistics from initialization, scaled states on
        the section after each mesh period). One doStep for period 1; a period-n map steps
        one period at a time, every evaluation alike, so that its returns (the true period,
        finish()) come from the same run."""
        if period == 1:
            window = engine.Window(1, stats=stats, sampling=engine.Poincare(0),
                                   reset_stats=False)
            got, _, _, _ = engine.run_window(self.inst, f, window)
            return got, self._read_x()[None, :]
        window = engine.Window(int(period), stats=stats,
                               sampling=engine.Poincare(int(period), X_NAMES),
                               reset_stats=False)
        got, samples, _, _ = engine.run_window(self.inst, f, window)
        return got, samples / self.scale

    def _transition(self, x, lam: float, period: int, y: np.ndarray
                    ) -> tuple[np.ndarray, np.ndarray]:
        """(M, p) of the run just made with variational on, scaled like x: the FMU gives
        d state / d state(0) and d state / d f_mesh in SI (docs/model.md §5.6). p of another
        parameter than f_mesh is a forward difference of 1e-6 of its scale (one run)."""
        got = fmi.get_values(self.inst, list(TRANSITION_NAMES + TRANSITION_F_NAMES))
        values = np.array(list(got.values()))
        m = values[:N_X * N_X].reshape(N_X, N_X) * self.scale[None, :] / self.scale[:, None]
        if self.parameter.name == "f_mesh":
            p = values[N_X * N_X:] / self.scale * self.parameter.scale
        else:
            p = self._parameter_difference(x, lam, period, y, 1e-6)
        return m, p

    def _parameter_difference(self, x, lam: float, period: int, y: np.ndarray,
                              h: float) -> np.ndarray:
        """dP_n / d(lam / scale) by a forward difference of h (of the scale), backward at
        the top of the variable's range."""
        dlam = h * self.parameter.scale
        try:
            return (self._moved(x, lam + dlam, period) - y) / h
        except fmi.FMUError:
            return (y - self._moved(x, lam - dlam, period)) / h

    def settled(self, lam: float, periods: int) -> np.ndarray:
        """The scaled state after `periods` mesh periods from the paper's start (start_state
        0) at lam: a first guess for Newton, on the engine's walk."""
        f = self._start(None, lam, start_state=0, purpose="settle")
        stop = engine.Stop(f, {})
        for _ in engine.walk(self.inst, [stop], settle=int(periods)):
            pass
        end = engine.end_state(self.inst)
        u, v = end.u, end.v
        return np.concatenate([u[[0, 1, 2, 3, 5]], v[[0, 1, 2, 3, 5]]]) / self.scale

    # -- derivatives --
    def _moved(self, x, lam: float, period: int) -> np.ndarray:
        return self.run(x, lam, period, purpose="difference").y

    @property
    def backlash(self) -> np.ndarray:
        """b[1..4] [m] of the map's model."""
        if self._backlash is None:
            self._backlash = np.array(list(fmi.get_values(self.inst, list(B_NAMES)).values()))
        return self._backlash

    def fd_plan(self, geometry: tuple[float, bool]) -> tuple[float, bool]:
        """(step, central) of the differences (module docstring; the check of the
        variational equations). In one contact set the map is affine, so the only error is
        the map's noise over the step: forward differences, the step as large as stays
        inside the contact set, 0.1 of the distance d to the nearest boundary (at most 1e-2;
        a rate perturbation h moves a delta by at most ~2.2 h, omega_n over the lowest mode).
        Across boundaries the map is smooth only within about d: central differences of step
        0.003 d (at most fd_step, at least 3e-8)."""
        distance, crossing = geometry
        if not crossing:
            return max(min(1e-2, 0.1 * distance), 1e-9), False
        return min(self.settings.fd_step, max(0.003 * distance, 3e-8)), True

    def jacobian(self, x, lam: float, period: int, y0: np.ndarray,
                 geometry: tuple[float, bool]) -> tuple[np.ndarray, np.ndarray]:
        """(M, p): M = DP_n(x) by differences through the FMU planned by fd_plan from the
        orbit's `geometry` (distance of its extremes from the nearest contact boundary in x
        units, whether it crosses one), p = dP_n / d(lam/scale) by a forward difference of
        the same step."""
        h, central = self.fd_plan(geometry)
        x = np.asarray(x, dtype=float)
        m = np.empty((N_X, N_X))
        for j in range(N_X):
            e = x.copy()
            e[j] += h
            if central:
                w = x.copy()
                w[j] -= h
                m[:, j] = (self._moved(e, lam, period) - self._moved(w, lam, period)) / (2 * h)
            else:
                m[:, j] = (self._moved(e, lam, period) - y0) / h
        return m, self._parameter_difference(x, lam, period, y0, h)


def extremes(ev: Evaluation) -> tuple[np.ndarray, np.ndarray]:
    """(smallest, largest) delta_1..4 [m] over the run: the FMU's window extremes, located on
    its dense output (u_min, u_max; docs/model.md §5.5)."""
    return (np.array([ev.stats[n] for n in D_MIN_NAMES]),
            np.array([ev.stats[n] for n in D_MAX_NAMES]))
