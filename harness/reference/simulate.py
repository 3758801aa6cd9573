"""One run of the reference solver: DOP853 between contact events, restarted at each event.

Each step's contact events are located on its dense output (stepping.py: never stepped over);
the step is cut at the earliest, the contact set changes and DOP853 restarts there with the
last step size.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .parameters import B_C, N_MESH, resolve_inputs, resolve_params
from .reduced import INDEPENDENT, reduce
from .segment import (ALL_MESHES, Segment, consistent, make_forcing, position_contact,
                      transition)
from .statics import static_state
from .stepping import IntegrationError, across_events, step_to_event
from .window import Window, WindowStats

RTOL = 1e-10
# atol in normalised units (x = delta/b_c, x' = dx/dtau). The baseline's dynamic deflections
# and their rates are ~1e-2 (static deflection 0.37 um = 0.007 b_c), the twists ~1e-2 too; so
# atol = 1e-12 is rtol = 1e-10 of the smallest quantities of interest (5e-20 m), and the rtol
# term (1e-10 of x ~ 1, i.e. 5e-18 m) governs the mesh coordinates.
ATOL = 1e-12

@dataclass(frozen=True)
class State:
    """Full state of the relative motion: restart a run from a previous run's final state.

    delta, delta_rate: the 7 relative displacements [m] and rates [m/s]; only 5 are
    independent (delta1..4, delta6), delta5 and delta7 are checked against them. contact: flank
    of each mesh (+1, 0, -1); None derives it from position. mesh_phase: 2 pi int f_mesh dt at t
    [rad], phi0 excluded, so the stiffness phase stays continuous when f_mesh changes.
    """
    t: float
    mesh_phase: float
    delta: np.ndarray
    delta_rate: np.ndarray
    contact: tuple[int, ...] | None = None


@dataclass(frozen=True)
class ContactEvent:
    t: float            # s
    mesh: int           # 1..4
    before: int         # contact state before and after: +1 drive, 0 separated, -1 back
    after: int


@dataclass(frozen=True)
class RunResult:
    t: np.ndarray               # (n,) requested times [s]
    delta: np.ndarray           # (n, 7) [m]
    delta_rate: np.ndarray      # (n, 7) [m/s]
    force: np.ndarray           # (n, 4) normal mesh forces F_1..4 [N], damping included
    stats: WindowStats          # of the FMU's u: d_i = delta_i - e_i for the meshes
    final: State
    events: tuple[ContactEvent, ...]
    n_steps: int                # accepted DOP853 steps
    ste: np.ndarray | None = None       # (n, 4) static transmission error e_i [m] (§2.9)
    ste_rate: np.ndarray | None = None  # (n, 4) its rate [m/s]

    @property
    def deflection(self) -> np.ndarray:
        """(n, 4) the FMU's u[1..4]: d_i = delta_i - e_i (delta_i without an error)."""
        d = self.delta[:, :N_MESH]
        return d if self.ste is None else d - self.ste

    @property
    def deflection_rate(self) -> np.ndarray:
        """(n, 4) the FMU's v[1..4]: d_i'."""
        v = self.delta_rate[:, :N_MESH]
        return v if self.ste_rate is None else v - self.ste_rate


def _state_to_y(model, state: State) -> np.ndarray:
    delta, rate = (np.asarray(a, dtype=float) for a in (state.delta, state.delta_rate))
    if delta.shape != (7,) or rate.shape != (7,):
        raise ValueError("state0.delta and state0.delta_rate must have 7 entries (delta_1..7)")
    for name, v in (("delta", delta), ("delta_rate", rate)):
        q = v[list(INDEPENDENT)]
        gap = np.abs(model.E @ q - v).max()
        if gap > 1e-9 * (np.abs(v).max() + (B_C if name == "delta" else 0.0)) + 1e-300:
            raise ValueError(f"state0.{name} violates delta5 + delta6 = (delta1 - delta2)/cos(beta)"
                             f" or delta6 + delta7 = (delta3 - delta4)/cos(beta) by {gap:.3g}")
    return np.concatenate([delta[list(INDEPENDENT)] / B_C,
                           rate[list(INDEPENDENT)] / (B_C * model.omega_n)])


def _initial(model, forcing, state0: State | None):
    """(t0, y0, contact) of a run: the static equilibrium at t = 0 (with the error there,
    docs/model.md §2.9), or state0 (its contact set checked against d = delta - e)."""
    if state0 is None:
        error0 = forcing.error(0.0, ALL_MESHES) * B_C
        x, contact = static_state(model, error0)
        return 0.0, np.concatenate([x, np.zeros(5)]), tuple(int(c) for c in contact)
    y = _state_to_y(model, state0)
    delta = model.E[:N_MESH] @ y[:5] - forcing.error(0.0, ALL_MESHES)
    b = model.backlash_norm
    if state0.contact is None:
        contact = tuple(position_contact(delta[i], b[i]) for i in range(N_MESH))
    else:
        contact = tuple(int(c) for c in state0.contact)
        bad = [i + 1 for i in range(N_MESH) if contact[i] not in (-1, 0, 1)
               or not consistent(contact[i], delta[i], b[i])]
        if bad:
            raise ValueError(f"state0.contact[{bad[0]}] = {contact[bad[0] - 1]} does not match"
                             f" delta[{bad[0]}]; allowed: +1 if delta >= b, 0 if |delta| <= b,"
                             " -1 if delta <= -b")
    return float(state0.t), y, contact


def _check_times(t0, t_end, record_from, t_eval):
    if not np.isfinite(t_end) or t_end <= t0:
        raise ValueError(f"t_end must be finite and > the start time {t0!r} s, got {t_end!r}")
    rec = t0 if record_from is None else float(record_from)
    if not t0 <= rec <= t_end:
        raise ValueError(f"record_from must be in [{t0!r}, {t_end!r}] s, got {record_from!r}")
    te = np.atleast_1d(np.asarray([] if t_eval is None else t_eval, dtype=float))
    if te.size and (np.any(np.diff(te) < 0) or te[0] < t0 or te[-1] > t_end):
        raise ValueError(f"t_eval must be ascending inside [{t0!r}, {t_end!r}] s")
    return rec, te


def simulate(params: dict | None = None, inputs: dict | None = None, f_mesh: float = 550.0,
             t_end: float = 0.1, record_from: float | None = None, t_eval=None,
             state0: State | None = None, rtol: float = RTOL, atol: float = ATOL,
             max_events: int = 10_000_000) -> RunResult:
    """Integrate from state0 (default: static equilibrium at t = 0) to t_end [s].

    f_mesh [Hz] constant over the run; mesh phase phi_i = mesh_phase + 2 pi f_mesh (t - t0)
    + phi0_i. Statistics over [record_from, t_end] (default the whole run); trajectory at t_eval.
    """
    train, torques = resolve_params(params), resolve_inputs(inputs)
    f_mesh = float(f_mesh)
    if not np.isfinite(f_mesh) or f_mesh < 0.0:
        raise ValueError(f"f_mesh must be finite and >= 0 Hz, got {f_mesh!r}")
    if not 100 * np.finfo(float).eps <= rtol <= 1e-3 or not 0.0 < atol:
        raise ValueError(f"rtol must be in [2.2e-14, 1e-3] and atol > 0; got {rtol!r}, {atol!r}")
    model = reduce(train, torques)
    w = model.omega_n
    phase0 = 0.0 if state0 is None else float(state0.mesh_phase)
    forcing = make_forcing(train, 2.0 * np.pi * f_mesh / w, phase0)
    t0, y0, contact = _initial(model, forcing, state0)
    rec, te = _check_times(t0, float(t_end), record_from, t_eval)
    run = _Run(model, forcing, (rec - t0) * w, (te - t0) * w, rtol, atol, max_events, t0)
    y, contact = run.integrate(y0, contact, (float(t_end) - t0) * w)
    stats = run.window.result(torques.tau_in, train.radius[2], train.beta, w)
    phase = np.fmod(phase0 + 2.0 * np.pi * f_mesh * (float(t_end) - t0), 2.0 * np.pi)
    final = State(float(t_end), float(phase), B_C * (model.E @ y[:5]),
                  B_C * w * (model.E @ y[5:]), contact)
    ys = np.concatenate(run.samples or [np.zeros((0, 10))]).T
    return RunResult(t=te, delta=(B_C * (model.E @ ys[:5])).T,
                     delta_rate=(B_C * w * (model.E @ ys[5:])).T,
                     force=np.concatenate(run.forces or [np.zeros((0, N_MESH))]),
                     stats=stats, final=final,
                     events=tuple(run.events), n_steps=run.n_steps,
                     ste=(B_C * forcing.error((te - t0) * w, ALL_MESHES)).T
                     if forcing.has_error else None,
                     ste_rate=(B_C * w * forcing.error_rate((te - t0) * w, ALL_MESHES)).T
                     if forcing.has_error else None)


class _Run:
    """The event loop of one run, in normalised time tau measured from the run's start."""

    def __init__(self, model, forcing, tau_rec, tau_eval, rtol, atol, max_events, t0):
        self.model, self.forcing = model, forcing
        self.tau_rec, self.tau_eval = tau_rec, tau_eval
        self.rtol, self.atol, self.max_events, self.t0 = rtol, atol, max_events, t0
        self.window = Window(model.E, tau_rec)
        self.samples: list[np.ndarray] = []
        self.forces: list[np.ndarray] = []
        self.events: list[ContactEvent] = []
        self.segments: dict[tuple, Segment] = {}
        self.n_steps = 0
        self._next_eval = 0

    def _segment(self, contact) -> Segment:
        if contact not in self.segments:
            self.segments[contact] = Segment(self.model, self.forcing, contact)
        return self.segments[contact]

    def _where(self, tau) -> str:
        return f"t = {self.t0 + tau / self.model.omega_n:.9g} s (tau = {tau:.9g})"

    def integrate(self, y, contact, tau_end):
        self._sample_upto(0.0, lambda t: np.repeat(y[:, None], len(t), axis=1),
                          self._segment(contact))
        y, contact, _ = across_events(y, contact, 0.0, tau_end, None, segment=self._segment,
                                      advance=self._advance, switch=self._switch,
                                      where=self._where, rtol=self.rtol, atol=self.atol)
        return y, contact

    def _advance(self, solver, seg):
        """Step until the first contact event or the end: (tau, y, step size, hits)."""
        while True:
            taken = step_to_event(solver, seg, self._where)
            self.n_steps += 1
            lo = max(taken.t_old, self.tau_rec)
            if taken.t_stop > lo:
                self.window.add(seg, taken.dense, lo, taken.t_stop)
            self._sample_upto(taken.t_stop, taken.dense, seg)
            if taken.hits or solver.status == "finished":
                return taken.t_stop, np.array(taken.y_stop), solver.step_size, taken.hits

    def _sample_upto(self, tau, dense, seg) -> None:
        """Trajectory at the requested times up to tau (inclusive), from this step's output."""
        start = self._next_eval
        stop = int(np.searchsorted(self.tau_eval, tau, side="right"))
        if stop > start:
            taus = self.tau_eval[start:stop]
            y = np.asarray(dense(taus), dtype=float).reshape(10, -1)
            self.samples.append(y.T)
            self.forces.append(seg.mesh_forces(taus, y).T)
            self._next_eval = stop

    def _switch(self, seg, contact, hits, tau, y):
        """New contact set after the merged crossings `hits` at tau; others checked by sign."""
        new = list(contact)
        crossed = set()
        for _, k in hits:
            mesh, boundary, _, _ = seg.watched[k]
            new[mesh] = transition(contact[mesh], boundary, self.model.backlash_norm[mesh] == 0.0)
            crossed.add(mesh)
        delta = seg.deflections(tau, y)[:N_MESH]            # d_i = delta_i - e_i
        b = self.model.backlash_norm
        for i in set(range(N_MESH)) - crossed:
            if not consistent(new[i], delta[i], b[i]):
                new[i] = position_contact(delta[i], b[i])
        for i in range(N_MESH):
            if new[i] != contact[i]:
                self._record(tau, i, contact[i], new[i])
        return tuple(new)

    def _record(self, tau, mesh, before, after) -> None:
        if len(self.events) >= self.max_events:
            raise IntegrationError(f"more than {self.max_events} contact events by "
                                   f"{self._where(tau)}")
        self.events.append(ContactEvent(self.t0 + tau / self.model.omega_n, mesh + 1,
                                        before, after))
        if after != 0 and before != after and tau >= self.tau_rec:
            self.window.count_onset(mesh)
