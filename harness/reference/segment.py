"""One contact set: its right-hand side, its boundary functions and what a crossing changes.

Between two contact events every mesh keeps its state sigma_i (+1 drive flank, 0 separated,
-1 back flank), so the right-hand side is smooth and linear in y = (x, x'):

    x'' = load - K_sigma x - C x' - sum_(i in contact) kappa_i(tau) (E_i x - sigma_i b_i) k_i,

K_sigma the mean stiffness of the twists and the meshes in contact, C all damping (it acts
also when separated), kappa_i(tau) = k_i(t)/k_mean_i - 1 the stiffness variation. With a static
transmission error e_i(tau) (docs/model.md §2.9) each mesh's spring acts on d_i = E_i x - e_i
and its damper on d_i': the right-hand side gains k-columns times e (meshes in contact,
varying with kappa too) and c-columns times e', and the watched functions become
d*(E_i x - e_i -+ b_i), so the boundaries move with the mesh phase.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .parameters import B_C, N_MESH
from .reduced import ReducedModel

UPPER, LOWER = 0, 1   # boundary delta = +b (drive flank) and delta = -b (back flank)
ALL_MESHES = np.arange(N_MESH)


@dataclass(frozen=True)
class Forcing:
    """Mesh phase phi_i(tau) = omega * tau + alpha_i, the stiffness harmonics and the static
    transmission error's (docs/model.md §2.4, §2.9)."""
    omega: float            # normalised mesh frequency Omega = 2 pi f_mesh / omega_n
    alpha: np.ndarray       # (4,) phase of each mesh at tau = 0, phi0_i included
    order: np.ndarray       # harmonic numbers j with kappa_j != 0
    kappa: np.ndarray
    psi: np.ndarray
    ste_order: np.ndarray = field(default_factory=lambda: np.zeros(0))  # j with ste_j != 0
    ste: np.ndarray = field(default_factory=lambda: np.zeros(0))        # ste_j / b_c
    ste_phase: np.ndarray = field(default_factory=lambda: np.zeros(0))

    def _phase(self, tau, meshes):
        tau = np.asarray(tau, dtype=float)
        alpha = self.alpha[meshes]
        return (alpha[:, None] if tau.ndim else alpha) + self.omega * tau

    def variation(self, tau, meshes) -> np.ndarray:
        """k_i/k_mean_i - 1 for the given meshes; tau scalar -> (m,), tau (n,) -> (m, n)."""
        arg = self._phase(tau, meshes)
        total = np.zeros_like(arg)
        for j, kappa, psi in zip(self.order, self.kappa, self.psi):
            total += kappa * np.cos(j * arg + psi)
        return total

    @property
    def has_error(self) -> bool:
        return len(self.ste_order) > 0

    def error(self, tau, meshes) -> np.ndarray:
        """e_i / b_c of the given meshes (shapes as variation())."""
        arg = self._phase(tau, meshes)
        total = np.zeros_like(arg)
        for j, amplitude, chi in zip(self.ste_order, self.ste, self.ste_phase):
            total += amplitude * np.cos(j * arg + chi)
        return total

    def error_rate(self, tau, meshes) -> np.ndarray:
        """d(e_i / b_c)/dtau of the given meshes."""
        arg = self._phase(tau, meshes)
        total = np.zeros_like(arg)
        for j, amplitude, chi in zip(self.ste_order, self.ste, self.ste_phase):
            total -= (j * self.omega * amplitude) * np.sin(j * arg + chi)
        return total


def make_forcing(train, omega: float, phase0: float) -> Forcing:
    order = np.flatnonzero(train.kappa) + 1
    ste_order = np.flatnonzero(train.ste) + 1
    return Forcing(omega=omega, alpha=phase0 + train.phi0, order=order.astype(float),
                   kappa=train.kappa[order - 1], psi=train.psi[order - 1],
                   ste_order=ste_order.astype(float), ste=train.ste[ste_order - 1] / B_C,
                   ste_phase=train.ste_phase[ste_order - 1])


def transition(sigma: int, boundary: int, zero_backlash: bool) -> int:
    """Contact state after crossing `boundary` in the only direction watched from `sigma`."""
    if boundary == UPPER:
        new = 1 if sigma == 0 else 0
        return -1 if (new == 0 and zero_backlash) else new
    new = -1 if sigma == 0 else 0
    return 1 if (new == 0 and zero_backlash) else new


def consistent(sigma: int, delta: float, b: float) -> bool:
    """Whether the (normalised) displacement lies where the contact state says, ties allowed."""
    if sigma > 0:
        return delta >= b
    if sigma < 0:
        return delta <= -b
    return -b <= delta <= b


def position_contact(delta: float, b: float) -> int:
    """Contact state from position alone; on a boundary the mesh counts as touching."""
    if delta >= b:
        return 1
    return -1 if delta <= -b else 0


def power_flow_mode(contact) -> int:
    """docs/model.md §7: 0 none, 1 one mesh, 2 both of one side, 3 one each side, 4 three, 5 all."""
    side_a = int(contact[0] != 0) + int(contact[1] != 0)
    side_c = int(contact[2] != 0) + int(contact[3] != 0)
    n = side_a + side_c
    if n == 2:
        return 2 if side_a != 1 else 3
    return (0, 1, None, 4, 5)[n]


class Segment:
    """Right-hand side and watched boundaries of one contact set (normalised units)."""

    def __init__(self, model: ReducedModel, forcing: Forcing, contact: tuple[int, ...]):
        self.contact = contact
        self.mode = power_flow_mode(contact)
        self.model, self.forcing = model, forcing
        sigma = np.array(contact, dtype=float)
        active = np.concatenate([sigma != 0, np.ones(3, bool)])
        k_active = model.k_norm * active
        shift = np.zeros(7)
        shift[:N_MESH] = sigma * model.backlash_norm
        self.linear = np.zeros((10, 10))
        self.linear[:5, 5:] = np.eye(5)
        self.linear[5:, :5] = -k_active @ model.E
        self.linear[5:, 5:] = -model.c_norm @ model.E
        self.offset = np.concatenate([np.zeros(5), model.load_norm + k_active @ shift])
        self.meshes = np.flatnonzero(sigma)
        self.separated = sigma == 0
        self.back = sigma < 0
        self.varies = bool(len(self.meshes)) and bool(len(forcing.order))
        self.rows = model.E[self.meshes]
        self.shift = shift[self.meshes]
        # one product gives y' and the deflections past the flank of the meshes in contact
        self.stacked = np.vstack([self.linear, np.hstack([self.rows, np.zeros_like(self.rows)])])
        self.stacked_offset = np.concatenate([self.offset, -self.shift])
        self.gain = -model.k_norm[:, self.meshes]
        self._single = len(forcing.order) == 1 and forcing.order[0] == 1
        self._phase = forcing.alpha[self.meshes] + (forcing.psi[0] if self._single else 0.0)
        self._damping_gain = model.damping[:N_MESH] * (B_C * model.omega_n)
        self._stiff_gain = model.stiffness[self.meshes] * B_C
        self._slot = {int(i): k for k, i in enumerate(self.meshes)}
        # the static transmission error (docs/model.md §2.9): every mesh's damping acts on
        # d' = delta' - e', the springs in contact on d - e; the same right-hand side as
        # without it, plus these terms (none when ste = 0: the same operations as before)
        self._error = forcing.has_error
        self._k_contact = model.k_norm[:, self.meshes]
        self._c_mesh = model.c_norm[:, :N_MESH]
        self._watch(model, contact)

    def _watch(self, model: ReducedModel, contact) -> None:
        """Boundaries watched from this set: g = d*(delta_i -+ b_i) must go from <= 0 to > 0."""
        watched = []
        for i, s in enumerate(contact):
            b = model.backlash_norm[i]
            if s >= 0:      # in drive contact: leave downward; separated: reach +b upward
                watched.append((i, UPPER, -1.0 if s > 0 else 1.0, b))
            if s <= 0:      # in back contact: leave upward; separated: reach -b downward
                watched.append((i, LOWER, 1.0 if s < 0 else -1.0, -b))
        self.watched = watched
        self.watch_rows = np.array([model.E[i] * d for i, _, d, _ in watched])
        self.watch_bounds = np.array([d * bound for _, _, d, bound in watched])
        self.watch_mesh = np.array([i for i, _, _, _ in watched], dtype=int)
        self.watch_sign = np.array([d for _, _, d, _ in watched])

    def rhs(self, tau, y):
        if self._error:
            return self._rhs_with_error(tau, y)
        if not self.varies:
            return self.linear @ y + self.offset
        z = self.stacked @ y + self.stacked_offset
        dy = z[:10]
        if self._single:
            var = self.forcing.kappa[0] * np.cos(self.forcing.omega * tau + self._phase)
        else:
            var = self.forcing.variation(tau, self.meshes)
        dy[5:] += self.gain @ (var * z[10:])
        return dy

    def _rhs_with_error(self, tau, y):
        f = self.forcing
        dy = self.linear @ y + self.offset
        dy[5:] += self._c_mesh @ f.error_rate(tau, ALL_MESHES)
        if len(self.meshes):
            error = f.error(tau, self.meshes)
            dy[5:] += self._k_contact @ error
            if self.varies:
                past = self.rows @ y[:5] - self.shift - error   # d_i - sigma_i b_i
                dy[5:] += self.gain @ (f.variation(tau, self.meshes) * past)
        return dy

    def boundary(self, tau, y) -> tuple[np.ndarray, np.ndarray]:
        """Watched functions d*g and their tau-derivatives at time tau and state y (or times
        (n,) and states, columns)."""
        bounds = self.watch_bounds if y.ndim == 1 else self.watch_bounds[:, None]
        g, dg = self.watch_rows @ y[:5] - bounds, self.watch_rows @ y[5:]
        if self._error:
            sign = self.watch_sign if y.ndim == 1 else self.watch_sign[:, None]
            g = g - sign * self.forcing.error(tau, self.watch_mesh)
            dg = dg - sign * self.forcing.error_rate(tau, self.watch_mesh)
        return g, dg

    def watched_value(self, k: int, tau, y) -> np.ndarray:
        """Watched function k at time(s) tau and state(s) y."""
        g = self.watch_rows[k] @ y[:5] - self.watch_bounds[k]
        if self._error:
            g = g - self.watch_sign[k] * self.forcing.error(tau, self.watch_mesh[k:k + 1])[0]
        return g

    def watched_rate(self, k: int, tau, y) -> np.ndarray:
        """The tau-derivative of watched function k."""
        dg = self.watch_rows[k] @ y[5:]
        if self._error:
            dg = dg - self.watch_sign[k] * self.forcing.error_rate(
                tau, self.watch_mesh[k:k + 1])[0]
        return dg

    def deflections(self, tau, y) -> np.ndarray:
        """The FMU's u[1..7] / b_c (docs/model.md §2.9): the meshes' d_i = delta_i - e_i,
        the twists delta_5..7; at times tau (n,) and states y (10, n)."""
        d = self.model.E @ y[:5]
        if self._error:
            d[:N_MESH] -= self.forcing.error(tau, ALL_MESHES)
        return d

    def deflection_rates(self, tau, y) -> np.ndarray:
        d = self.model.E @ y[5:]
        if self._error:
            d[:N_MESH] -= self.forcing.error_rate(tau, ALL_MESHES)
        return d

    def mesh_forces(self, tau: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Normal forces F_1..4 [N] at times tau (n,) and states y (10, n), damping included."""
        m = self.model
        rates = m.E[:N_MESH] @ y[5:]
        if self._error:
            rates = rates - self.forcing.error_rate(tau, ALL_MESHES)
        force = self._damping_gain[:, None] * rates
        if len(self.meshes):
            past = self.rows @ y[:5] - self.shift[:, None]
            if self._error:
                past = past - self.forcing.error(tau, self.meshes)
            stiff = self._stiff_gain[:, None] * past
            if len(self.forcing.order):
                stiff *= 1.0 + self.forcing.variation(tau, self.meshes)
            force[self.meshes] += stiff
        return force

    def mesh_force(self, mesh: int, tau: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Normal force [N] of one mesh (0-based) at times tau (n,), states y (10, n)."""
        m = self.model
        rate = m.E[mesh] @ y[5:]
        if self._error:
            rate = rate - self.forcing.error_rate(tau, np.array([mesh]))[0]
        force = self._damping_gain[mesh] * rate
        if self.contact[mesh]:
            k = self._slot[mesh]
            past = m.E[mesh] @ y[:5] - self.shift[k]
            if self._error:
                past = past - self.forcing.error(tau, self.meshes[k:k + 1])[0]
            stiff = self._stiff_gain[k] * past
            if len(self.forcing.order):
                stiff *= 1.0 + self.forcing.variation(tau, self.meshes[k:k + 1])[0]
            force = force + stiff
        return force
