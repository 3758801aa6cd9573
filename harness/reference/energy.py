"""The energy balance of the 6-DOF run (docs/model.md §5.1), for rotation.py's energy=True:
the work of the input and the loads, the damping loss and the work of the varying stiffness,
integrated over every step by 8-point Gauss-Legendre, and the kinetic and strain energy at an
instant."""
from __future__ import annotations

import numpy as np

from .absolute import A1, B2, C1, AbsoluteModel, stiffness_slope, stiffness_variation
from .parameters import B_C, N_MESH
from .window import GAUSS_NODES, GAUSS_WEIGHTS


class Ledger:
    """The energy balance terms, integrated over every step by 8-point Gauss-Legendre."""

    def __init__(self, model: AbsoluteModel):
        self.model = model
        self.work_in = self.work_load = self.dissipated = self.stiffness_work = 0.0
        self.q = np.zeros(6)

    def kinetic(self, y) -> float:
        _, v = self.model.absolute(y)
        return float(0.5 * self.model.m @ (v * v))

    def strain(self, seg, tau, y) -> float:
        m = self.model
        f = seg.stretch(y)
        k = m.train.k_mean * (1.0 + stiffness_variation(m.train, seg.phases(tau, y)))
        twist = B_C * (m.E[N_MESH:] @ y[:5])
        return float(0.5 * k @ (f * f) + 0.5 * m.train.k_twist @ (twist * twist))

    def add(self, seg, dense, ta: float, tb: float) -> None:
        m = self.model
        h = tb - ta
        taus = ta + 0.5 * h * (GAUSS_NODES + 1.0)
        w = 0.5 * h * GAUSS_WEIGHTS / m.omega_n        # dt weights [s]
        y = dense(taus)
        _, v = m.absolute(y)
        p_in = self.q[B2] * v[B2]
        p_load = -(self.q[A1] * v[A1] + self.q[C1] * v[C1])
        rate = B_C * m.omega_n * (m.E @ y[5:10])
        f = seg.stretch(y)
        phases = seg.phases(taus, y)
        k_rate = (m.train.k_mean[:, None] * stiffness_slope(m.train, phases)
                  * seg.phase_rates(y) * m.omega_n)
        self.work_in += float(p_in @ w)
        self.work_load += float(p_load @ w)
        self.dissipated += float((m.damping @ (rate * rate)) @ w)
        self.stiffness_work += float((0.5 * (k_rate * f * f).sum(axis=0)) @ w)
