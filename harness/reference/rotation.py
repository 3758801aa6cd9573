"""The reference solver's 6-DOF run under a torque schedule, mesh phase from the rotation.

    sched = schedule(t, tau_in, tau_load1, tau_load2)          # held over [t_k, t_k+1)
    run = simulate_schedule(params, sched, windows=t[::50])    # mesh_phase_source 1 (default)
    run.w_in, run.F_mesh, run.windows[0].stats.F_max

Written from docs/model.md (§2 equations, §2.4 mesh phase, §4 start state, §5 statistics);
it shares no code with the FMU. What it integrates is absolute.py's 6-DOF model with the
rigid-body mode kept, so the mesh phase can follow the pinion's actual rotation
(mesh_phase_source = 1: phi_i = z_b theta_(b-half of mesh i) + phi0_i); the prescribed phase
(mesh_phase_source = 0, f_mesh per interval) runs through the same code, which lets the tests
hold the 6-DOF equations against the reduced solver of simulate.py.

The torques are piecewise constant, held over each communication interval [t_k, t_k+1) as an
FMI master holds its inputs over a doStep; the right-hand side jumps at every t_k, so DOP853
is restarted there (with the step size it had reached). Between the t_k, contact events
|delta_i| = b_i are located on the dense output exactly as simulate.py does (stepping.py:
brentq on the watched functions, grazing touches through their extremum) and DOP853 restarts
at each. Windows of statistics (their boundaries are communication times) are integrated over
every accepted step by window.py's Window: moments by Gauss-Legendre, F_max on the dense
output, shares as exact interval sums, impacts counted at the events.

Tolerances: DOP853 (8th order) at rtol 1e-10, atol 1e-12 on the normalised state
(x = q / b_c, rates in b_c per tau, psi in rad): as in simulate.py, 1e-12 b_c = 5e-17 m is
rtol 1e-10 of the smallest deflection of interest and the rtol term (1e-10 of x ~ 1, 5e-15 m)
governs the deflections; on psi, rtol 1e-10 of |psi| <= 2 pi is 6e-10 rad, which moves a
mesh stiffness by kappa * 6e-10 ~ 1e-10 of itself. The FMU runs at rtol 1e-8, atol 1e-12 m
(docs/model.md §2.8): the reference is 100x tighter and of higher order, so a difference
between the two is the FMU's. Measured on verification/cases.py's run-up (2000 intervals,
5629 steps): at rtol 1e-12, atol 1e-14 (9202 steps) the deltas move by 1.4e-15 m, the forces
by 6e-7 N (2e-9 relative), F_max by 7e-10, the speeds by 2e-12 and the mesh phases by 2e-12
rad, against an FMU-reference difference of 1e-2 N on the forces.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Optional, Sequence

import numpy as np

from .absolute import (A1, B1, B2, C1, PINION_HALF, PRESCRIBED, ROTATION, AbsoluteModel,
                       build, stiffness_variation)
from .parameters import B_C, N_MESH, Torques, resolve_params
from .segment import (LOWER, UPPER, consistent, position_contact, power_flow_mode,
                      transition)
from .simulate import ContactEvent
from .stepping import across_events, step_to_event
from .energy import Ledger
from .start import Start, start
from .window import Window, WindowStats

RTOL = 1e-10
ATOL = 1e-12
W_IN_START = 600.0 * 2.0 * math.pi / 60.0       # rad/s, the FMU's start value (docs/model.md §5)
DEFAULT_PHASE_SOURCE = ROTATION                  # the FMU's defaults
DEFAULT_START_STATE = 1
TWO_PI = 2.0 * math.pi


# ---- inputs -------------------------------------------------------------------------------

@dataclass(frozen=True)
class Schedule:
    """Communication times t_0 < ... < t_n [s] and the inputs held over each [t_k, t_k+1)."""
    t: np.ndarray               # (n+1,)
    tau_in: np.ndarray          # (n,) N.m
    tau_load1: np.ndarray       # (n,)
    tau_load2: np.ndarray       # (n,)
    f_mesh: Optional[np.ndarray] = None   # (n,) Hz, used with mesh_phase_source = 0

    @property
    def n(self) -> int:
        return len(self.t) - 1

    def torques(self, k: int) -> Torques:
        return Torques(float(self.tau_in[k]), float(self.tau_load1[k]),
                       float(self.tau_load2[k]))


def schedule(t, tau_in, tau_load1, tau_load2, f_mesh=None) -> Schedule:
    """A checked Schedule; each input an array of n values or a scalar held throughout."""
    t = np.asarray(t, dtype=float)
    if t.ndim != 1 or len(t) < 2 or not np.all(np.isfinite(t)) or np.any(np.diff(t) <= 0):
        raise ValueError("t must hold at least two finite, strictly increasing communication"
                         " times [s]")
    n = len(t) - 1

    def per_interval(name, value):
        a = np.asarray(value, dtype=float)
        a = np.full(n, float(a)) if a.ndim == 0 else a
        if a.shape != (n,) or not np.all(np.isfinite(a)):
            raise ValueError(f"{name} must be a finite scalar or hold one value per "
                             f"communication interval ({n}), got shape {a.shape}")
        return a
    f = None if f_mesh is None else per_interval("f_mesh", f_mesh)
    if f is not None and np.any(f < 0.0):
        raise ValueError("f_mesh must be >= 0 Hz")
    return Schedule(t, per_interval("tau_in", tau_in), per_interval("tau_load1", tau_load1),
                    per_interval("tau_load2", tau_load2), f)


@dataclass(frozen=True)
class Options:
    """The FMU parameters that the reduced solver does not take (docs/model.md §5.3)."""
    phase_source: int
    start_state: int
    w_in_start: float


def resolve(params: dict | None):
    """(GearTrain, Options) from FMU-named parameters; missing keys take the FMU's defaults
    (mesh_phase_source 1, start_state 1, w_in_start 600 rpm, the baseline train)."""
    p = dict(params or {})
    options = {}
    for key, default in (("mesh_phase_source", DEFAULT_PHASE_SOURCE),
                         ("start_state", DEFAULT_START_STATE)):
        value = p.pop(key, default)
        if value not in (0, 1) or isinstance(value, str):
            raise ValueError(f"{key} must be 0 or 1, got {value!r}")
        options[key] = int(value)
    w = float(p.get("w_in_start", W_IN_START))
    if not math.isfinite(w):
        raise ValueError(f"w_in_start must be finite, got {w!r}")
    train = resolve_params(p)
    if train.ste.any():
        raise ValueError("ste: the static transmission error (docs/model.md §2.9) is in the "
                         "reference's reduced solver (simulate, sweep, periodic_orbit) but not "
                         "yet in its 6-DOF run (simulate_schedule); give ste = 0 here")
    return train, Options(options["mesh_phase_source"], options["start_state"], w)


# ---- results ------------------------------------------------------------------------------

@dataclass(frozen=True)
class WindowResult:
    t_from: float               # s
    t_to: float
    stats: WindowStats          # the FMU's statistics names (Kd with the window's mean tau_in)


@dataclass(frozen=True)
class Energy:
    """Energy balance terms over the run [J] (docs/model.md §5.1):
    work_in - work_load = dissipated + (kinetic_end + strain_end) - (kinetic_0 + strain_0)
    - stiffness_work."""
    work_in: float              # int tau_in w_in dt
    work_load: float            # int tau_load1 w_out1 + tau_load2 w_out2 dt
    dissipated: float           # int sum c delta'^2 dt, meshes and couplings
    stiffness_work: float       # int sum 1/2 k_i' f(delta_i)^2 dt
    kinetic: tuple[float, float]    # at the start and at the end
    strain: tuple[float, float]

    @property
    def residual(self) -> float:
        return (self.work_in - self.work_load - self.dissipated - self.kinetic[1]
                - self.strain[1] + self.kinetic[0] + self.strain[0] + self.stiffness_work)


@dataclass(frozen=True)
class ScheduleResult:
    """Outputs at the communication times t_0..t_n, the FMU's names and signs (§5.4)."""
    t: np.ndarray               # (n+1,)
    w_in: np.ndarray            # (n+1,) theta'_b2 [rad/s]
    w_out1: np.ndarray          # -theta'_a1
    w_out2: np.ndarray          # -theta'_c1
    phi_in: np.ndarray          # theta_b2 [rad]
    phi_out1: np.ndarray        # -theta_a1
    phi_out2: np.ndarray        # -theta_c1
    F_mesh: np.ndarray          # (n+1, 4) normal mesh forces, damping included [N]
    delta: np.ndarray           # (n+1, 7) [m]
    delta_rate: np.ndarray      # (n+1, 7) [m/s]
    contact: np.ndarray         # (n+1, 4) held flanks
    mesh_phase: np.ndarray      # (n+1, 4) phi_i [rad], phi0 included, mod 2 pi
    windows: tuple[WindowResult, ...]
    start: Start
    events: tuple[ContactEvent, ...]
    n_steps: int
    energy: Optional[Energy]


# ---- one contact set ------------------------------------------------------------------------

class _Segment:
    """Right-hand side, forces and watched boundaries of one contact set (normalised units).

    x'' and psi'' = A Q - B F: F_i = k_i(phi_i) (delta_i - s_i b_i) [in contact] + c_i delta_i'
    for the meshes, G_j = k_uj delta_(4+j) + c_uj delta_(4+j)' for the couplings. The torque
    and the phase of the current communication interval are set by _Run.segment().
    """

    def __init__(self, model: AbsoluteModel, contact: tuple[int, ...], phase_source: int):
        self.model, self.contact, self.phase_source = model, contact, phase_source
        self.train = model.train
        self.mode = power_flow_mode(contact)
        sigma = np.array(contact, dtype=float)
        e = model.E
        active7 = np.concatenate([sigma != 0, np.ones(3, bool)]).astype(float)
        kb = model.stiffness * B_C * active7           # N per unit x
        self.cb = model.damping * B_C * model.omega_n  # N per unit x'
        self.kb = kb
        bk = model.B * kb[None, :]
        self.K6 = bk @ e
        self.C6 = (model.B * self.cb[None, :]) @ e
        shift7 = np.concatenate([sigma * model.train.backlash / B_C, np.zeros(3)])
        self.k_shift = bk @ shift7
        self.meshes = np.flatnonzero(sigma)
        self.rows = e[self.meshes]
        self.shift = shift7[self.meshes]
        self.Bv = bk[:, self.meshes]
        self.varies = bool(len(self.meshes)) and bool(np.any(model.train.kappa))
        self.separated = sigma == 0
        self.back = sigma < 0
        self.g_b1 = model.phase_gain * B_C           # rad of phase per unit x_5 (delta6)
        self.b1_weight = np.array([float(h == B1) for h in PINION_HALF])
        self.b1_active = self.b1_weight[self.meshes]
        self.phi0_active = model.train.phi0[self.meshes]
        self.e4 = e[:N_MESH]
        self.shift7 = shift7
        harmonics = np.flatnonzero(model.train.kappa)
        self.single = len(harmonics) == 1 and harmonics[0] == 0
        self.kappa1, self.psi1 = float(model.train.kappa[0]), float(model.train.psi[0])
        # One product gives y' without the stiffness variation, the stretch past the flank of
        # the meshes in contact and (rotation mode) their phases: rows 0..11, 12.., 12+m..
        m = len(self.meshes)
        lin = np.zeros((12, 12))
        lin[:5, 5:10] = np.eye(5)
        lin[10, 11] = 1.0
        lin[5:10, :5], lin[5:10, 5:10] = -self.K6[:5], -self.C6[:5]
        lin[11, :5], lin[11, 5:10] = -self.K6[5], -self.C6[5]
        stretch_rows = np.zeros((m, 12))
        stretch_rows[:, :5] = self.rows
        phase_rows = np.zeros((m, 12))
        if phase_source == ROTATION:
            phase_rows[:, 10] = 1.0
            phase_rows[:, 4] = self.g_b1 * self.b1_active
        self.stacked = np.vstack([lin, stretch_rows, phase_rows])
        self.stacked_offset = np.concatenate([np.zeros(12), -self.shift, self.phi0_active])
        self.variation_gain = np.zeros((12, m))
        self.variation_gain[5:10] = self.Bv[:5]
        self.variation_gain[11] = self.Bv[5]
        self.n_active = m
        self.base, self.omega, self.tau0 = 0.0, 0.0, 0.0
        self._watch(contact)

    def _watch(self, contact) -> None:
        """Watched g = d (delta_i -+ b_i), from <= 0 to > 0 (as segment.Segment)."""
        watched = []
        for i, s in enumerate(contact):
            b = self.train.backlash[i] / B_C
            if s >= 0:
                watched.append((i, UPPER, -1.0 if s > 0 else 1.0, b))
            if s <= 0:
                watched.append((i, LOWER, 1.0 if s < 0 else -1.0, -b))
        self.watched = watched
        self.watch_rows = np.array([self.model.E[i] * d for i, _, d, _ in watched])
        self.watch_bounds = np.array([d * bound for _, _, d, bound in watched])

    def deflections(self, tau, y):
        """delta_1..7 / b_c (no transmission error in the 6-DOF run)."""
        return self.model.E @ y[:5]

    def watched_value(self, k: int, tau, y):
        return self.watch_rows[k] @ y[:5] - self.watch_bounds[k]

    def watched_rate(self, k: int, tau, y):
        return self.watch_rows[k] @ y[5:10]

    def boundary(self, tau, y):
        """Watched functions and their tau-derivatives at the first 10 components of y."""
        return (self.watch_rows @ y[:5] - (self.watch_bounds if y.ndim == 1 else
                                            self.watch_bounds[:, None]),
                self.watch_rows @ y[5:10])

    def phases(self, tau, y) -> np.ndarray:
        """phi_1..4 at tau and y (scalar tau and (12,) y, or (n,) and (12, n): then (4, n))."""
        if np.ndim(tau) == 0:
            if self.phase_source == ROTATION:
                return y[10] + self.g_b1 * y[4] * self.b1_weight + self.train.phi0
            return self.base + self.omega * (tau - self.tau0) + self.train.phi0
        if self.phase_source == ROTATION:
            return (y[10][None, :] + self.g_b1 * self.b1_weight[:, None] * y[4][None, :]
                    + self.train.phi0[:, None])
        return (self.base + self.omega * (np.asarray(tau) - self.tau0))[None, :] \
            + self.train.phi0[:, None]

    def phase_rates(self, y) -> np.ndarray:
        """dphi_i/dtau (4,) or (4, n)."""
        if self.phase_source == ROTATION:
            if y.ndim == 1:
                return y[11] + self.g_b1 * y[9] * self.b1_weight
            return y[11][None, :] + self.g_b1 * self.b1_weight[:, None] * y[9][None, :]
        return np.full((4,) + y.shape[1:], self.omega)

    def _variation(self, phi):
        """k/k_mean - 1 at the phases phi (any shape)."""
        if self.single:
            return self.kappa1 * np.cos(phi + self.psi1)
        return stiffness_variation(self.train, phi)

    def rhs(self, tau, y):
        z = self.stacked @ y + self.stacked_offset
        if not self.varies:
            return z[:12]
        m = self.n_active
        phi = z[12 + m:]
        if self.phase_source != ROTATION:
            phi = phi + (self.base + self.omega * (tau - self.tau0))
        return z[:12] - self.variation_gain @ (self._variation(phi) * z[12:12 + m])

    def mesh_forces(self, tau, y) -> np.ndarray:
        """F_1..4 [N] at times tau (n,) and states y (12, n), damping included."""
        force = self.cb[:N_MESH, None] * (self.e4 @ y[5:10])
        if len(self.meshes):
            stiff = self.kb[self.meshes, None] * (self.rows @ y[:5] - self.shift[:, None])
            if self.varies:
                stiff *= 1.0 + self._variation(self.phases(tau, y)[self.meshes])
            force[self.meshes] += stiff
        return force

    def mesh_force(self, mesh: int, tau, y) -> np.ndarray:
        """F of one mesh (0-based) [N] at times tau (n,), states y (12, n)."""
        e = self.model.E[mesh]
        force = self.cb[mesh] * (e @ y[5:10])
        if self.contact[mesh]:
            stiff = self.kb[mesh] * (e @ y[:5] - self.shift7[mesh])
            if self.varies:
                if self.phase_source == ROTATION:
                    phi = y[10] + self.g_b1 * self.b1_weight[mesh] * y[4]
                else:
                    phi = self.base + self.omega * (np.asarray(tau) - self.tau0)
                stiff = stiff * (1.0 + self._variation(phi + self.train.phi0[mesh]))
            force = force + stiff
        return force

    def stretch(self, y) -> np.ndarray:
        """f(delta_i) [m] of the four meshes (0 when separated), (4,) or (4, n)."""
        e4 = self.model.E[:N_MESH]
        sigma = np.array(self.contact, dtype=float)
        b = self.train.backlash
        d = B_C * (e4 @ y[:5])
        shift = sigma * b if y.ndim == 1 else (sigma * b)[:, None]
        active = (sigma != 0) if y.ndim == 1 else (sigma != 0)[:, None]
        return np.where(active, d - shift, 0.0)


# ---- the run ------------------------------------------------------------------------------

class _Run:
    def __init__(self, model: AbsoluteModel, sched: Schedule, options: Options,
                 window_index: Sequence[int], rtol: float, atol: float, energy: bool):
        self.model, self.sched, self.options = model, sched, options
        self.rtol, self.atol = rtol, atol
        self.tau = model.omega_n * sched.t
        self.segments: dict[tuple, _Segment] = {}
        self.events: list[ContactEvent] = []
        self.n_steps = 0
        self.h: Optional[float] = None
        self.window_index = list(window_index)
        self.windows: list[WindowResult] = []
        self.window: Optional[Window] = None
        self.next_window = 0
        self.ledger = Ledger(model) if energy else None
        self.interval = 0
        self.load = np.zeros(6)
        self.base = 0.0          # prescribed base phase at the interval start, mod 2 pi
        self.omega = 0.0

    # -- intervals
    def segment(self, contact) -> _Segment:
        seg = self.segments.get(contact)
        if seg is None:
            seg = self.segments[contact] = _Segment(self.model, contact,
                                                    self.options.phase_source)
        seg.stacked_offset[5:10] = self.load[:5] + seg.k_shift[:5]
        seg.stacked_offset[11] = self.load[5] + seg.k_shift[5]
        seg.base, seg.omega, seg.tau0 = self.base, self.omega, self.tau[self.interval]
        return seg

    def at(self, k: int, contact) -> _Segment:
        """The segment of `contact` set for the instant t_k (its prescribed phase there)."""
        seg = self.segment(contact)
        seg.base, seg.tau0 = self.base, self.tau[k]
        return seg

    def set_interval(self, k: int) -> None:
        self.interval = k
        q = self.model.forces(self.sched.torques(k))
        self.load = self.model.A @ q
        if self.ledger is not None:
            self.ledger.q = q
        f = 0.0 if self.sched.f_mesh is None else float(self.sched.f_mesh[k])
        self.omega = TWO_PI * f / self.model.omega_n

    def windows_at(self, k: int) -> None:
        """Close the window ending at communication point k, open the one starting there."""
        idx = self.window_index
        if self.window is not None and k == idx[self.next_window]:
            self.close_window(idx[self.next_window - 1], k)
        if self.window is None and self.next_window < len(idx) - 1 and \
                k == idx[self.next_window]:
            self.window = Window(self.model.E, float(self.tau[k]))
            self.next_window += 1

    def close_window(self, k0: int, k1: int) -> None:
        t = self.sched.t
        dt = np.diff(t[k0:k1 + 1])
        tau_in = float(self.sched.tau_in[k0:k1] @ dt / (t[k1] - t[k0]))
        stats = self.window.result(tau_in, self.model.r_b, self.model.train.beta,
                                   self.model.omega_n)
        self.windows.append(WindowResult(float(t[k0]), float(t[k1]), stats))
        self.window = None

    def integrate(self, y, contact, ta: float, tb: float):
        y, contact, self.h = across_events(y, contact, ta, tb, self.h, segment=self.segment,
                                           advance=self.advance, switch=self.switch,
                                           where=self.where, rtol=self.rtol, atol=self.atol)
        return y, contact

    def advance(self, solver, seg):
        while True:
            proposal = solver.h_abs
            # the watched functions read the relative coordinates, the first 10 components
            taken = step_to_event(solver, seg, self.where, watched=10)
            self.n_steps += 1
            t_old, t_stop, hits, dense = taken.t_old, taken.t_stop, taken.hits, taken.dense
            y_stop = taken.y_stop
            if t_stop > t_old:
                if self.window is not None:
                    self.window.add(seg, dense, t_old, t_stop)
                if self.ledger is not None:
                    self.ledger.add(seg, dense, t_old, t_stop)
            finished = solver.status == "finished"
            # the step size to go on with: a last step cut short by the interval's end says
            # nothing about the step the error control allows, so keep the one it proposed
            self.h = max(solver.h_abs, proposal) if finished else solver.h_abs
            if hits or finished:
                return t_stop, np.array(y_stop, dtype=float), self.h, hits

    def switch(self, seg, contact, hits, tau, y):
        new = list(contact)
        crossed = set()
        b = self.model.train.backlash / B_C
        for _, k in hits:
            mesh, boundary, _, _ = seg.watched[k]
            new[mesh] = transition(contact[mesh], boundary, b[mesh] == 0.0)
            crossed.add(mesh)
        delta = self.model.E[:N_MESH] @ y[:5]
        for i in set(range(N_MESH)) - crossed:
            if not consistent(new[i], delta[i], b[i]):
                new[i] = position_contact(delta[i], b[i])
        for i in range(N_MESH):
            if new[i] != contact[i]:
                self.events.append(ContactEvent(tau / self.model.omega_n, i + 1, contact[i],
                                                new[i]))
                if self.window is not None and new[i] != 0:
                    self.window.count_onset(i)
        return tuple(new)

    def where(self, tau) -> str:
        return f"t = {tau / self.model.omega_n:.9g} s (tau = {tau:.9g})"


def _window_index(t: np.ndarray, windows) -> list[int]:
    if windows is None or len(windows) == 0:
        return []
    w = np.asarray(windows, dtype=float)
    if w.ndim != 1 or len(w) < 2 or np.any(np.diff(w) <= 0):
        raise ValueError("windows must be at least two strictly increasing communication "
                         "times (the window boundaries)")
    idx = np.searchsorted(t, w)
    tol = 1e-9 * (t[-1] - t[0])
    bad = [float(x) for x, i in zip(w, idx)
           if i >= len(t) or abs(t[min(i, len(t) - 1)] - x) > tol]
    if bad:
        raise ValueError(f"window boundary {bad[0]!r} s is not a communication time")
    return [int(i) for i in idx]


def simulate_schedule(params: dict | None, sched: Schedule, windows=None,
                      rtol: float = RTOL, atol: float = ATOL,
                      energy: bool = False) -> ScheduleResult:
    """Integrate the 6-DOF model over the schedule from the start state of docs/model.md §4.

    params: FMU-named parameters (missing: the FMU's defaults), including
    `mesh_phase_source` (1 rotation, the default; 0 prescribed by sched.f_mesh),
    `start_state` (1 quasi-static, the default; 0 mean stiffness) and `w_in_start` [rad/s].
    The start state uses the torques of the first interval. windows: boundaries (each a
    communication time) of consecutive statistics windows. energy: also integrate the energy
    balance terms (ScheduleResult.energy).
    """
    train, options = resolve(params)
    if options.phase_source == PRESCRIBED and sched.f_mesh is None:
        raise ValueError("mesh_phase_source = 0 needs the schedule's f_mesh")
    if not 100 * np.finfo(float).eps <= rtol <= 1e-3 or not 0.0 < atol:
        raise ValueError(f"rtol must be in [2.2e-14, 1e-3] and atol > 0; got {rtol!r}, {atol!r}")
    if sched.t[0] != 0.0:
        raise ValueError("the schedule must start at t = 0 (the start state)")
    model = build(train)
    f0 = 0.0 if sched.f_mesh is None else float(sched.f_mesh[0])
    st = start(model, sched.torques(0), options.start_state, options.phase_source,
               options.w_in_start, f0)
    run = _Run(model, sched, options, _window_index(sched.t, windows), rtol, atol, energy)
    y, contact = model.state(st.u, st.v), st.contact
    n = sched.n
    ys = np.empty((n + 1, 12))
    contacts = np.empty((n + 1, N_MESH), dtype=int)
    pitches = np.zeros(n + 1, dtype=np.int64)
    forces = np.empty((n + 1, N_MESH))
    phases = np.empty((n + 1, N_MESH))
    wraps = 0

    def record(k):
        seg = run.at(k, contact)
        ys[k], contacts[k], pitches[k] = y, contact, wraps
        tau = run.tau[k]
        forces[k] = seg.mesh_forces(np.array([tau]), y[:, None])[:, 0]
        phases[k] = np.mod(seg.phases(tau, y), TWO_PI)

    run.set_interval(0)
    record(0)
    if run.ledger is not None:
        e0 = (run.ledger.kinetic(y), run.ledger.strain(run.at(0, contact), run.tau[0], y))
    for k in range(n):
        run.windows_at(k)
        turns = math.floor(y[10] / TWO_PI)       # keep psi in [0, 2 pi): whole pitches apart
        if turns:
            y = y.copy()
            y[10] -= TWO_PI * turns
            wraps += turns
        run.set_interval(k)
        y, contact = run.integrate(y, contact, float(run.tau[k]), float(run.tau[k + 1]))
        run.base = math.fmod(run.base + run.omega * (run.tau[k + 1] - run.tau[k]), TWO_PI)
        record(k + 1)
    run.windows_at(n)
    ledger = None
    if run.ledger is not None:
        e1 = (run.ledger.kinetic(y), run.ledger.strain(run.at(n, contact), run.tau[n], y))
        lg = run.ledger
        ledger = Energy(lg.work_in, lg.work_load, lg.dissipated, lg.stiffness_work,
                        (e0[0], e1[0]), (e0[1], e1[1]))
    return _result(model, sched, ys, pitches, contacts, forces, phases, run, st, ledger)


def _result(model, sched, ys, pitches, contacts, forces, phases, run, st, ledger):
    u, v = model.absolute(ys.T)
    shift = pitches * model.pitch                       # whole pitches of u_b2 carried apart
    radius = model.train.radius
    u_b2 = u[B2] + shift
    u_a1, u_c1 = u[A1] - shift, u[C1] - shift           # the rigid-body mode: n_a = n_c = +1
    e = model.E
    return ScheduleResult(
        t=sched.t.copy(), w_in=v[B2] / radius[B2], w_out1=-v[A1] / radius[A1],
        w_out2=-v[C1] / radius[C1],
        phi_in=(ys[:, 10] + TWO_PI * pitches) / model.z_b,
        phi_out1=-u_a1 / radius[A1], phi_out2=-u_c1 / radius[C1],
        F_mesh=forces, delta=(B_C * (e @ ys[:, :5].T)).T,
        delta_rate=(B_C * model.omega_n * (e @ ys[:, 5:10].T)).T,
        contact=contacts, mesh_phase=phases, windows=tuple(run.windows), start=st,
        events=tuple(run.events), n_steps=run.n_steps, energy=ledger)
