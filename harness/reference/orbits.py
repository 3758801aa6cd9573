"""Periodic orbits and Floquet multipliers by the reference solver's own shooting.

Prescribed mesh phase (mesh_phase_source = 0): the equations of the relative motion are
periodic in t with the mesh period 1/f_mesh, so the **stroboscopic map** P over n mesh periods,
T = n / f_mesh, of the 10-dimensional vibration state

    x = (delta1, delta2, delta3, delta4, delta6, and their rates)      [m, m/s]

(the independent coordinates of docs/model.md §2.2; delta5, delta7 follow by delta = E q), taken
on the section "mesh phase = 0 mod 2 pi" (every run starts at t = 0 with the mesh phase 0 and
ends after n whole turns of it), has the period-n orbits as its fixed points x* = P(x*).
P is evaluated by `simulate()` itself (DOP853 between located contact events, State).

**Monodromy.** M = dP/dx is the product of the flows' Jacobians of the contact segments the
orbit passes through. Inside a segment (contact set sigma held) the equations are linear in the
state, y' = A_sigma(tau) y + b_sigma(tau), A_sigma = the segment's linear part plus the
stiffness variation of its meshes in contact (segment.py), so the variational equation
Phi' = A_sigma(tau) Phi does not involve the state at all: integrating it "alongside" the
state or afterwards over the same segments, whose limits the state run located, is the same
equation. It is integrated segment by segment with DOP853 at VAR_RTOL (1e-12), the matrix
carried across each event unchanged:

**the saltation matrix is the identity.** At a contact event the jump of the Jacobian is
S = I + (F+ - F-) n^T / (n^T F-), F-+ the vector field just before and after the event and n the
normal of the boundary |delta_i| = b_i. The mesh force k_i(phi) f(delta_i) + c_i delta_i' is
continuous across the boundary (f(delta) = delta -+ b and 0 meet at delta = +-b; only the slope
of f jumps), so F+ = F- there, S = I, and a perturbation's shift of the event time changes the
state only to second order. (At grazing, n^T F- = 0: P stays continuous and differentiable at
the grazing orbit itself, but its Jacobian is not Lipschitz there, so Newton loses its quadratic
rate when an orbit grazes.)

**Accuracy.** The state is integrated at the reference's tolerances (RTOL 1e-10, ATOL 1e-12 in
the normalised state x = delta/b_c) unless given; the variational system at VAR_RTOL = 1e-12,
VAR_ATOL = 1e-14. Measured (tests/harness/reference/test_reference_orbits.py and its notes):
against exp(lambda T) of the linear, time-invariant train (kappa = 0, all meshes in contact) the
multipliers agree to 1.5e-12 relative at 550 Hz and 4e-13 at 1650 Hz (1.4e-10 with
var_rtol = 1e-10); at kappa = 0.2 they move by 6e-13 (550 Hz, in contact) and 2e-10 (1745 Hz,
with contact events: the event times and x* carry the state's rtol) against rtol 1e-12,
var_rtol 1e-13. Central differences of P (h = 1e-6 b_c) agree with the variational monodromy
to ~1e-7 through contact events. Newton's residual floor (the state integration's error over
one period) is ~1e-13..5e-12 in normalised units (of b_c); the default tol 1e-10 stays above it.

Newton is done in the normalised state y = (x, x') = (q/b_c, q_dot/(b_c omega_n)) of
docs/model.md §6.1; residuals are reported there (max norm, units of b_c), the orbit's state,
monodromy and statistics in SI.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Callable

import numpy as np
from scipy.integrate import solve_ivp

from .parameters import B_C, N_MESH, resolve_inputs, resolve_params
from .reduced import INDEPENDENT, ReducedModel, reduce
from .segment import ALL_MESHES, Segment, make_forcing, position_contact
from .simulate import ATOL, RTOL, ContactEvent, IntegrationError, State, simulate
from .statics import static_state
from .window import WindowStats

VAR_RTOL = 1e-12            # variational system: relative tolerance ...
VAR_ATOL = 1e-14            # ... and absolute, on Phi's entries (O(1) in normalised units)
NEWTON_TOL = 1e-10          # max-norm of y - P(y), normalised (units of b_c), for convergence
MAX_ITER = 20
SAMPLES_PER_PERIOD = 256    # trajectory samples per mesh period for the gaps (cubic Hermite)


class OrbitError(RuntimeError):
    """Newton did not converge (or the shooting failed); `history` holds the residuals."""

    def __init__(self, message: str, history: tuple[float, ...] = ()):
        super().__init__(message)
        self.history = history


@dataclass(frozen=True)
class MapResult:
    """One evaluation of the stroboscopic map from x (SI) over n mesh periods."""
    x: np.ndarray               # (10,) start state [m, m/s]
    image: np.ndarray           # (10,) P(x) [m, m/s]
    monodromy: np.ndarray | None    # (10, 10) dP/dx in SI coordinates (None if not asked)
    stats: WindowStats          # window statistics over the n periods
    events: tuple[ContactEvent, ...]
    min_gap: np.ndarray         # (4,) min over the run of |delta_i| - b_i [m]
    max_gap: np.ndarray         # (4,) max over the run of |delta_i| - b_i [m]
    n_steps: int


@dataclass(frozen=True)
class PeriodicOrbit:
    """A period-n orbit of the prescribed-phase model on the section mesh phase = 0.

    x: the orbit's start state x* (delta1..4, delta6 [m], then their rates [m/s]) at mesh phase
    0; state: the same as a State (t = 0, all seven deltas) to start simulate() from.
    monodromy: dP/dx at x* in the same SI coordinates (so its blocks carry units); its
    eigenvalues, the Floquet multipliers, do not depend on the coordinates. multipliers: sorted
    by decreasing modulus; stable: all |mu| < 1. residual_history: max-norm of y - P(y) in
    normalised units (b_c) at each Newton iterate, the last one is `residual`.
    rms_x, Kd: RMS of x_i = delta_i/b_c including the mean (i = 1..7) and F_max,i/F_nom over the
    n periods (the reference's window statistics, `stats`). min_gap, max_gap: min and max over
    the orbit of g_i(t) = |delta_i(t)| - b_i [m], positive in contact (either flank), negative
    inside the backlash, zero on a flank. A mesh in contact all along grazes when min_gap
    reaches 0; a mesh separated all along, when max_gap does.
    """
    f_mesh: float
    n: int
    period: float               # n / f_mesh [s]
    x: np.ndarray
    state: State
    iterations: int
    residual: float
    residual_history: tuple[float, ...]
    monodromy: np.ndarray
    multipliers: np.ndarray
    stable: bool
    rms_x: np.ndarray
    Kd: np.ndarray
    stats: WindowStats
    min_gap: np.ndarray
    max_gap: np.ndarray
    events: tuple[ContactEvent, ...]    # contact events along the orbit (t from 0)
    seconds: float = 0.0                # wall time of the shooting

    @property
    def spectral_radius(self) -> float:
        return float(np.abs(self.multipliers[0]))

    @property
    def in_contact(self) -> bool:
        """All four meshes in contact all along the orbit (no contact event)."""
        return not self.events and bool(np.all(self.min_gap > 0.0))


class _Problem:
    """The model, the forcing at phase 0 and the SI <-> normalised scaling of one f_mesh."""

    def __init__(self, params, inputs, f_mesh: float, n: int, var_rtol: float = VAR_RTOL,
                 var_atol: float = VAR_ATOL):
        f_mesh = float(f_mesh)
        if not np.isfinite(f_mesh) or f_mesh <= 0.0:
            raise ValueError(f"f_mesh must be finite and > 0 Hz, got {f_mesh!r}")
        if int(n) != n or n < 1:
            raise ValueError(f"n must be an integer >= 1 (mesh periods), got {n!r}")
        self.params, self.inputs = params, inputs
        self.train, self.torques = resolve_params(params), resolve_inputs(inputs)
        self.model: ReducedModel = reduce(self.train, self.torques)
        self.f_mesh, self.n = f_mesh, int(n)
        self.period = self.n / f_mesh
        w = self.model.omega_n
        self.forcing = make_forcing(self.train, 2.0 * np.pi * f_mesh / w, 0.0)
        self.scale = np.concatenate([np.full(5, B_C), np.full(5, B_C * w)])   # SI = scale * y
        self.segments: dict[tuple, _Variational] = {}
        self.var_tol = (float(var_rtol), float(var_atol))

    def to_state(self, x: np.ndarray) -> State:
        e = self.model.E
        return State(0.0, 0.0, e @ x[:5], e @ x[5:], None)

    def variational(self, contact) -> _Variational:
        if contact not in self.segments:
            self.segments[contact] = _Variational(Segment(self.model, self.forcing, contact),
                                                  *self.var_tol)
        return self.segments[contact]


class _Variational:
    """Phi' = A(tau) Phi of one contact set: A = the segment's linear part plus, per mesh in
    contact, its stiffness variation var_i(tau) times d(force)/dx (segment.Segment.rhs)."""

    def __init__(self, seg: Segment, rtol: float, atol: float):
        self.seg, self.rtol, self.atol = seg, rtol, atol
        self.linear = seg.linear
        # dy[5:] += gain @ (var * (rows @ y[:5] - shift)): d/dy[:5] = sum_m var_m gain_m rows_m
        self.parts = [np.outer(seg.gain[:, k], seg.rows[k]) for k in range(len(seg.meshes))]
        self.varies = seg.varies

    def jacobian(self, tau: float) -> np.ndarray:
        if not self.varies:
            return self.linear
        a = self.linear.copy()
        var = self.seg.forcing.variation(tau, self.seg.meshes)
        for v, part in zip(var, self.parts):
            a[5:, :5] += v * part
        return a

    def propagate(self, phi: np.ndarray, tau0: float, tau1: float) -> np.ndarray:
        """Phi(tau1) from Phi(tau0) (10 x 10); DOP853 also with constant coefficients, so the
        linear check (tests) exercises the same route as every other case."""
        def rhs(tau, p):
            return (self.jacobian(tau) @ p.reshape(10, 10)).ravel()

        sol = solve_ivp(rhs, (tau0, tau1), phi.ravel(), method="DOP853", rtol=self.rtol,
                        atol=self.atol)
        if sol.status != 0:
            raise IntegrationError(f"variational equations failed on [{tau0}, {tau1}] "
                                   f"(tau): {sol.message}")
        return sol.y[:, -1].reshape(10, 10)


def _as_x(guess, prob: _Problem) -> np.ndarray:
    if guess is None:
        q, _ = static_state(prob.model)
        return np.concatenate([q * B_C, np.zeros(5)])
    if isinstance(guess, PeriodicOrbit):
        return np.array(guess.x, dtype=float)
    if isinstance(guess, State):
        turns = guess.mesh_phase / (2.0 * np.pi)
        if abs(turns - round(turns)) > 1e-6:
            raise ValueError("a State guess must lie on the section mesh phase = 0 mod 2 pi, "
                             f"got mesh_phase = {guess.mesh_phase!r} rad")
        d, v = np.asarray(guess.delta, float), np.asarray(guess.delta_rate, float)
        return np.concatenate([d[list(INDEPENDENT)], v[list(INDEPENDENT)]])
    x = np.asarray(guess, dtype=float)
    if x.shape != (10,):
        raise ValueError("guess must be a PeriodicOrbit, a State or 10 values (delta1..4, "
                         f"delta6 [m] and their rates [m/s]), got shape {x.shape}")
    return x


def _hermite_extremes(t, d, v):
    """min and max of |d| over [t0, tK] from samples d, v = d' (columns), cubic Hermite."""
    h = np.diff(t)[:, None]
    d0, d1, v0, v1 = d[:-1], d[1:], v[:-1] * h, v[1:] * h
    # p(s) = d0 + v0 s + c2 s^2 + c3 s^3 on s in [0, 1]
    c2 = 3 * (d1 - d0) - 2 * v0 - v1
    c3 = 2 * (d0 - d1) + v0 + v1
    values = [d0, d1]
    # p'(s) = v0 + 2 c2 s + 3 c3 s^2 = 0
    qa, qb, qc = 3 * c3, 2 * c2, v0
    disc = qb * qb - 4 * qa * qc
    sq = np.sqrt(np.maximum(disc, 0.0))
    with np.errstate(divide="ignore", invalid="ignore"):
        quadratic = qa != 0
        linear_root = np.where(~quadratic & (qb != 0), -qc / np.where(qb != 0, qb, 1.0), np.nan)
        for s in (np.where(quadratic, (-qb + sq) / (2 * qa), np.nan),
                  np.where(quadratic, (-qb - sq) / (2 * qa), np.nan), linear_root):
            ok = (disc >= 0) & np.isfinite(s) & (s > 0) & (s < 1)
            s = np.where(ok, s, 0.0)
            values.append(np.where(ok, d0 + s * (v0 + s * (c2 + s * c3)), d0))
    vals = np.stack(values)
    lo, hi = vals.min(axis=0), vals.max(axis=0)
    absmin = np.where((lo <= 0.0) & (hi >= 0.0), 0.0, np.minimum(np.abs(lo), np.abs(hi)))
    absmax = np.maximum(np.abs(lo), np.abs(hi))
    return absmin.min(axis=0), absmax.max(axis=0)


def stroboscopic_map(params: dict | None, inputs: dict | None, f_mesh: float, x, n: int = 1,
                     monodromy: bool = True, rtol: float = RTOL, atol: float = ATOL,
                     var_rtol: float = VAR_RTOL, var_atol: float = VAR_ATOL) -> MapResult:
    """P(x) over n mesh periods from x at mesh phase 0, and (monodromy=True) M = dP/dx.

    x: 10 values (delta1..4, delta6 [m], their rates [m/s]), a State on the section or a
    PeriodicOrbit. rtol, atol: the state integration (simulate()); var_rtol, var_atol: the
    variational system's (normalised units).
    """
    prob = _Problem(params, inputs, f_mesh, n, var_rtol, var_atol)
    return _evaluate(prob, _as_x(x, prob), monodromy, rtol, atol)


def _evaluate(prob: _Problem, x: np.ndarray, want_m: bool, rtol, atol) -> MapResult:
    samples = prob.n * SAMPLES_PER_PERIOD
    t_eval = np.linspace(0.0, prob.period, samples + 1)
    run = simulate(prob.params, prob.inputs, prob.f_mesh, prob.period, record_from=0.0,
                   t_eval=t_eval, state0=prob.to_state(x), rtol=rtol, atol=atol)
    final = run.final
    image = np.concatenate([np.asarray(final.delta)[list(INDEPENDENT)],
                            np.asarray(final.delta_rate)[list(INDEPENDENT)]])
    b = prob.train.backlash
    absmin, absmax = _hermite_extremes(run.t, run.deflection, run.deflection_rate)
    mono = _monodromy(prob, x, run.events) if want_m else None
    return MapResult(x=x, image=image, monodromy=mono, stats=run.stats, events=run.events,
                     min_gap=absmin - b, max_gap=absmax - b, n_steps=run.n_steps)


def _monodromy(prob: _Problem, x: np.ndarray, events) -> np.ndarray:
    """Product of the segments' flow Jacobians (saltation = identity), in SI coordinates.

    The segments are those of the state run: its start contact set (from position, as
    simulate() derives it) and every ContactEvent it recorded, in order.
    """
    w = prob.model.omega_n
    # d_i = delta_i - e_i at phase 0 (docs/model.md §2.9), as simulate() derives the set
    delta = prob.model.E[:N_MESH] @ (x[:5] / B_C) - prob.forcing.error(0.0, ALL_MESHES)
    b = prob.model.backlash_norm
    contact = [position_contact(delta[i], b[i]) for i in range(N_MESH)]
    tau_end = prob.period * w
    phi = np.eye(10)
    tau, k = 0.0, 0
    while True:
        t_next = min(events[k].t * w if k < len(events) else tau_end, tau_end)
        if t_next > tau:
            phi = prob.variational(tuple(contact)).propagate(phi, tau, t_next)
            tau = t_next
        if k >= len(events):
            break
        while k < len(events) and events[k].t * w <= tau:   # all events at this instant
            contact[events[k].mesh - 1] = events[k].after
            k += 1
    return prob.scale[:, None] * phi / prob.scale[None, :]


def _sorted_eigenvalues(m: np.ndarray) -> np.ndarray:
    mu = np.linalg.eigvals(m)
    return mu[np.lexsort((-mu.imag, -np.abs(mu)))]


def periodic_orbit(params: dict | None = None, inputs: dict | None = None,
                   f_mesh: float = 550.0, n: int = 1, guess=None, tol: float = NEWTON_TOL,
                   max_iter: int = MAX_ITER, rtol: float = RTOL, atol: float = ATOL,
                   var_rtol: float = VAR_RTOL, var_atol: float = VAR_ATOL) -> PeriodicOrbit:
    """Period-n orbit by Newton on x - P(x) = 0 with the Jacobian I - M (M variational).

    guess: a PeriodicOrbit (natural continuation), a State on the section (mesh phase 0 mod
    2 pi; its t is ignored) or 10 values (SI); default the static equilibrium at mean stiffness,
    rates zero. tol: max-norm of y - P(y) in normalised units (b_c). Each iterate costs one
    state run over n periods plus the variational system. Raises OrbitError (with .history)
    if Newton does not reach tol in max_iter steps or the Jacobian is singular; rtol, atol:
    the state integration's, var_rtol, var_atol: the variational system's.
    """
    started = time.perf_counter()
    prob = _Problem(params, inputs, f_mesh, n, var_rtol, var_atol)
    x = _as_x(guess, prob)
    history: list[float] = []
    for it in range(max_iter + 1):
        ev = _evaluate(prob, x, True, rtol, atol)
        r = (x - ev.image) / prob.scale
        history.append(float(np.abs(r).max()))
        if history[-1] <= tol:
            return _orbit(prob, ev, it, history, time.perf_counter() - started)
        if it == max_iter:
            break
        jac = np.eye(10) - ev.monodromy / prob.scale[:, None] * prob.scale[None, :]
        try:
            step = np.linalg.solve(jac, r)
        except np.linalg.LinAlgError:
            raise OrbitError(f"singular Jacobian I - M at f_mesh = {prob.f_mesh:g} Hz "
                             f"(a multiplier at 1)", tuple(history)) from None
        if not np.all(np.isfinite(step)):
            raise OrbitError(f"Newton step not finite at f_mesh = {prob.f_mesh:g} Hz",
                             tuple(history))
        x = x - step * prob.scale
    raise OrbitError(f"Newton did not converge at f_mesh = {prob.f_mesh:g} Hz (n = {prob.n}) "
                     f"in {max_iter} steps: residuals {['%.3g' % h for h in history]}",
                     tuple(history))


def _orbit(prob: _Problem, ev: MapResult, iterations: int, history, seconds) -> PeriodicOrbit:
    mu = _sorted_eigenvalues(ev.monodromy)
    return PeriodicOrbit(
        f_mesh=prob.f_mesh, n=prob.n, period=prob.period, x=ev.x.copy(),
        state=prob.to_state(ev.x), iterations=iterations, residual=history[-1],
        residual_history=tuple(history), monodromy=ev.monodromy, multipliers=mu,
        stable=bool(np.all(np.abs(mu) < 1.0)), rms_x=ev.stats.rms_u / B_C, Kd=ev.stats.Kd,
        stats=ev.stats, min_gap=ev.min_gap, max_gap=ev.max_gap, events=ev.events,
        seconds=seconds)


@dataclass(frozen=True)
class Branch:
    """Natural continuation in f_mesh: the orbits found, in order, and why it stopped.

    reason: "completed", "unstable" (the last orbit has a multiplier outside the unit circle),
    "grazing" (the last orbit lost contact on a mesh that was in contact all along before) or
    "newton failed" (at stopped_at, after the step halving down to min_step; `failure` has
    the residuals).
    """
    orbits: tuple[PeriodicOrbit, ...]
    stopped_at: float | None        # f_mesh [Hz] where it stopped (None: ran through)
    reason: str
    failure: OrbitError | None = field(default=None, compare=False)

    @property
    def f_mesh(self) -> np.ndarray:
        return np.array([o.f_mesh for o in self.orbits])

    def fold_estimate(self) -> float | None:
        """f_mesh [Hz] of a fold ahead of the last orbit, or None if it does not look like one.

        Near a fold (saddle-node) one real multiplier mu approaches +1 as sqrt(f_fold - f), so
        det(I - M)^2 = prod_k (1 - mu_k)^2 goes to zero linearly in f: a line through the last
        three orbits gives f_fold. None unless det^2 falls monotonically towards the end and
        the line meets zero ahead of the last orbit. An extrapolation: it is as good as the
        line; at the baseline's fold det^2 is linear to ~5 % over the last 0.5 Hz.
        """
        if len(self.orbits) < 3:
            return None
        f = np.array([o.f_mesh for o in self.orbits[-3:]])
        d = np.array([np.prod(1.0 - o.multipliers).real ** 2 for o in self.orbits[-3:]])
        direction = np.sign(f[-1] - f[0])
        if not (np.all(np.diff(f) * direction > 0) and np.all(np.diff(d) < 0)):
            return None
        slope, offset = np.polyfit(f, d, 1)
        fold = -offset / slope
        return float(fold) if (fold - f[-1]) * direction >= 0.0 else None


def follow_branch(params: dict | None, inputs: dict | None, freqs, n: int = 1, guess=None,
                  tol: float = NEWTON_TOL, stop_unstable: bool = True,
                  stop_grazing: bool = False, min_step: float | None = None,
                  max_iter: int = 10,
                  progress: Callable[[PeriodicOrbit], None] | None = None,
                  rtol: float = RTOL, atol: float = ATOL) -> Branch:
    """Natural continuation over `freqs` [Hz] in the given order, each orbit the next's guess.

    guess: for the first frequency (periodic_orbit's default if None). Stops when Newton fails
    (max_iter steps), when (stop_unstable) a multiplier leaves the unit circle, or when
    (stop_grazing) a mesh in contact all along the previous orbit loses contact on this one
    (min_gap <= 0); an unstable or grazing orbit is kept as the last one. min_step [Hz]: on a
    failure, retry halfway between the last orbit and the failing frequency, down to steps of
    min_step, so the branch's end is approached (and located) to within min_step.
    progress(orbit) is called after each orbit.
    """
    targets = [float(f) for f in np.atleast_1d(freqs)]
    orbits: list[PeriodicOrbit] = []
    current = guess
    i = 0
    while i < len(targets):
        f = targets[i]
        try:
            orbit = periodic_orbit(params, inputs, f, n=n, guess=current, tol=tol,
                                   max_iter=max_iter, rtol=rtol, atol=atol)
        except (OrbitError, IntegrationError) as exc:
            last = orbits[-1].f_mesh if orbits else None
            if min_step is not None and last is not None and abs(f - last) > min_step:
                targets.insert(i, 0.5 * (last + f))
                continue
            err = exc if isinstance(exc, OrbitError) else OrbitError(str(exc))
            return Branch(tuple(orbits), f, "newton failed", err)
        orbits.append(orbit)
        i += 1
        if progress is not None:
            progress(orbit)
        if stop_unstable and not orbit.stable:
            return Branch(tuple(orbits), f, "unstable")
        if stop_grazing and len(orbits) > 1 and np.any(
                (orbits[-2].min_gap > 0.0) & (orbit.min_gap <= 0.0)):
            return Branch(tuple(orbits), f, "grazing")
        current = orbit
    return Branch(tuple(orbits), None, "completed")
