"""advance(): the compiled adaptive integration of one communication step.

Dormand-Prince 5(4) with error control (rk.py), contact-boundary events located on the dense
output and landed on by a shortened step (events.py), statistics over every accepted step
(statistics.py). All state lives in S, so the controller's next step size, the contact
states and the statistics carry over between calls: how the time is cut into communication
steps changes the result only within the tolerance.

advance() takes the state out of S and puts it back; _integrate() runs the loop of steps. A
step that finds an event is followed by a landing step of theta*h onto the boundary, which
runs through the same code as a trial step (landing = True skips the error test and the event
search): one inlined copy of the step, not two. The loop's decisions on arrays (the event
screen, the statistics' optional parts) stay in _integrate() itself: an inlined helper that
takes arrays and branches costs a reference-count pair per call that numba cannot prune (see
_jit), which measured 10 % of a step for the statistics, 3 % for the event screen. The helpers
it calls take scalars, or are straight-line.

Result codes (one enumeration, turned into messages at the Python boundary).
"""
import numpy as np
from numba import njit

from ._jit import JIT

from .events import (N_ERROR_SAMPLES, NO_EVENT, ROOT_TIME_TOL, error_samples, hysteresis,
                     may_leave, mesh_event, sample_deltas)
from .layout import (B2, C_B, C_ENERGY_BOOKKEEPING, C_N_STE, C_PITCH, C_VARIATIONAL, C_W_N, N_DOF,
                     N_MESH, N_REL, N_SENS, N_Y, S_H, S_MODE, S_N_EVENTS, S_N_REJECT, S_N_RHS,
                     S_N_STEPS, S_PHASE, S_PHI, S_PITCHES, S_ST_FMAX, S_ST_IMP, S_T, S_Y)
from .physics import TWO_PI, power_flow_mode, prescribed_rate, rhs, scratch
from .rk import ERROR_EXPONENT, N_DENSE, N_STAGES, dense_coefficients, error_norm, rk_step
from .statistics import N_COEF, accumulate, energy_bookkeeping as statistics_energy, \
    error_polynomial, force_rates, refined_peak
from .variational import sensitivity_step

OK = 0
STEP_TOO_SMALL = 1
NOT_FINITE = 2
TOO_MANY_STEPS = 3
BAD_INPUT = 4

SAFETY = 0.9
MIN_FACTOR = 0.2
MAX_FACTOR = 10.0
MAX_STEPS_PER_CALL = 50_000_000
FIRST_STEP_PERIODS = 1e-3      # first step, in periods of the first mesh natural frequency
RIGID_MODE = (1.0, 1.0, -1.0, -1.0, 1.0, 1.0)

_MESSAGES = {
    STEP_TOO_SMALL: "the integrator's step size fell below round-off at t = {t:.9g} s "
                    "(tolerances too tight, or the state diverged)",
    NOT_FINITE: "the state became non-finite at t = {t:.9g} s",
    TOO_MANY_STEPS: "more than 5e7 internal steps in one communication step at t = {t:.9g} s",
    BAD_INPUT: "an input is not finite at t = {t:.9g} s",
}


def status_message(status: int, S) -> str:
    return _MESSAGES.get(status, "integrator status {status}").format(t=S[S_T], status=status)


@njit(**JIT)
def advance(S, C, U, t_end):
    """Integrate the state S from S[S_T] to t_end under inputs U. Returns a result code.

    Here the state is taken out of S and put back; _integrate() runs the loop of steps.
    """
    if not _inputs_finite(U):
        return BAD_INPUT
    y = S[S_Y:S_Y + N_Y].copy()
    s = np.empty(N_MESH, dtype=np.int64)
    for i in range(N_MESH):
        s[i] = int(S[S_MODE + i])
    # the variational equations (variational.py): the sensitivities advance with each
    # accepted step; off, their arrays are a single row that nothing touches
    variational = C[C_VARIATIONAL] != 0.0
    PH = np.zeros((N_SENS if variational else 1) * N_Y)
    if variational:
        for n in range(N_SENS * N_Y):
            PH[n] = S[S_PHI + n]
    status, t, phase, h, n_rhs = _integrate(S, C, U, t_end, y, s, PH, variational)
    S[S_T] = t
    S[S_Y:S_Y + N_Y] = y
    for i in range(N_MESH):
        S[S_MODE + i] = s[i]
    S[S_PHASE] = phase
    S[S_H] = h
    if variational:
        for n in range(N_SENS * N_Y):
            S[S_PHI + n] = PH[n]
    S[S_N_RHS] += n_rhs
    return status


@njit(**JIT)
def _integrate(S, C, U, t_end, y, s, PH, variational):
    """The loop of steps from S[S_T] to t_end on the state y, s, PH (changed in place); returns
    (status, t, phase, h, n_rhs). Called, not inlined: once per advance() (inlined, numba's
    inliner took 51 s over it, not 10). Its work arrays are made once, before the loop."""
    K, Q, y_new, y_stage, e, buf, w, R0, R1, RE = _step_arrays()
    F0, dF0, F1, dF1, coef, vcoef, peak_theta, EP, EV = _statistics_arrays()
    G, theta_mesh, next_state, eps, E = _event_arrays(C)
    PH_new, KP, z_sens, w_sens, k_eff, k_phase, c_phase, f_force = \
        _sensitivity_arrays(variational)
    t, phase, h, pitch = S[S_T], S[S_PHASE], _first_step_size(S, C), C[C_PITCH]
    mode, w_phase = power_flow_mode(s[0], s[1], s[2], s[3]), prescribed_rate(C, U)
    energy_bookkeeping, with_error = C[C_ENERGY_BOOKKEEPING] != 0.0, C[C_N_STE] > 0.0
    _first_stage(y, s, C, U, phase, K, w, F0, dF0, R0, buf)
    n_rhs, status, steps, err_sens, landing, truncated = 1, OK, 0, 0.0, False, False
    h_try, h_next, theta_event, theta_limit = h, h, NO_EVENT, 0.0
    while t < t_end:
        if not landing:                             # landing: h_try is set (_land_on_event)
            status, stop, h_try, truncated, steps = _trial_step_size(t, t_end, h, steps)
            if stop:
                break
        rk_step(y, s, C, U, phase, w_phase, h_try, K, y_new, y_stage, w)
        force_rates(y_new, K, N_STAGES, s, C, U, w, F1, dF1, R0, buf)
        n_rhs += N_STAGES
        if variational:
            err_sens = sensitivity_step(y, y_new, K, s, C, U, phase, w_phase, h_try, PH,
                                        PH_new, KP, y_stage, z_sens, w_sens, k_eff, k_phase,
                                        c_phase, f_force)
        if not landing:
            err = error_norm(y, y_new, K, h_try, C, e, R0, R1, RE)
            status, accepted, h, h_next = _step_size_control(err, err_sens, variational, h_try,
                                                             h, h_next, truncated)
            if status != OK:
                break
            if not accepted:                        # again from y, with the shorter h
                S[S_N_REJECT] += 1.0
                continue
        dense_coefficients(K, Q)
        if with_error:
            error_samples(y, Q, h_try, C, phase, w_phase, E)
        if not landing:                 # screen the meshes; locate only where one has crossed
            sample_deltas(y, Q, h_try, C, E, G)
            theta_event = NO_EVENT
            for i in range(N_MESH):
                theta_mesh[i] = NO_EVENT
                next_state[i] = 1 if s[i] == 0 else 0      # what mesh_event gives with none
                if may_leave(s[i], C[C_B + i], eps[i], G[0, i], G[1, i], G[2, i]):
                    theta_mesh[i], next_state[i] = mesh_event(y, Q, h_try, C, i, s[i], phase,
                                                              w_phase)
                theta_event = min(theta_event, theta_mesh[i])
            landing, h_try, theta_limit = _land_on_event(theta_event, h_try, theta_limit)
            if landing:
                continue
        h_taken = h_try if theta_event == NO_EVENT or landing else 0.0
        if h_taken > 0.0:                           # statistics.py, from y and Q
            if with_error:
                error_polynomial(E, h_taken, EP, EV)
            accumulate(S, C, U, y, Q, h_taken, s, mode, F0, dF0, F1, dF1, EP, EV, coef, vcoef,
                       buf, R0, peak_theta)
            for i in range(N_MESH):                 # before y moves on: measured from y, Q
                if peak_theta[i] > 0.0:
                    S[S_ST_FMAX + i] = max(S[S_ST_FMAX + i], refined_peak(
                        C, y, Q, h_taken, s, phase, w_phase, i, peak_theta[i], buf, w))
            if energy_bookkeeping:
                statistics_energy(S, C, U, y, Q, h_taken, s, phase, w_phase, vcoef, buf, w)
            _move_to_step_end(y, y_new, K, F0, dF0, F1, dF1, PH, PH_new)
        landing = False
        if theta_event != NO_EVENT:
            mode = _switch_contacts(S, C, y, s, theta_mesh, next_state, theta_limit,
                                    phase + w_phase * h_taken)
        t = t_end if (truncated and theta_event == NO_EVENT) else t + h_taken
        phase = _advance_phase(phase, w_phase, h_taken)
        if y[B2] > pitch or y[B2] < -pitch:
            _rebase(y, S, pitch)
        if theta_event != NO_EVENT:                 # the force law changed: no FSAL
            _first_stage(y, s, C, U, phase, K, w, F0, dF0, R0, buf)
            n_rhs += 1
        h = h_next
        S[S_N_STEPS] += 1.0
    return status, t, phase, h, n_rhs


# ---- the work arrays, made once per advance() -------------------------------------------

@njit(inline="always", **JIT)
def _step_arrays():
    """A Dormand-Prince step's: the stages K (FSAL: N_STAGES + 1 rows), the dense output's
    coefficients Q, y_new, y_stage, the error e, buf, a force evaluation's scratch w and
    the relative motions R0, R1, RE of the error norm."""
    return (np.empty((N_STAGES + 1, N_Y)), np.empty((N_DENSE, N_Y)), np.empty(N_Y),
            np.empty(N_Y), np.empty(N_Y), np.empty(N_Y), scratch(), np.empty((2, N_REL)),
            np.empty((2, N_REL)), np.empty((2, N_REL)))


@njit(inline="always", **JIT)
def _statistics_arrays():
    """The statistics': the mesh forces F and their rates dF at the step's two ends, the
    polynomial coefficients coef, vcoef, the peaks to refine peak_theta, and the
    transmission error's interpolants EP, EV (zeros without one)."""
    return (np.empty(N_MESH), np.empty(N_MESH), np.empty(N_MESH), np.empty(N_MESH),
            np.empty((N_COEF, N_REL)), np.empty((N_COEF, N_REL)), np.empty(N_MESH),
            np.zeros((N_COEF, N_REL)), np.zeros((N_COEF, N_REL)))


@njit(inline="always", **JIT)
def _event_arrays(C):
    """The event search's: the screen's samples G, each mesh's event theta_mesh and the
    state it enters next_state, each mesh's hysteresis eps (events.py), and the
    transmission error at the quarter points E (zeros without one)."""
    eps = np.empty(N_MESH)
    for i in range(N_MESH):
        eps[i] = hysteresis(C, i)
    return (np.empty((3, N_MESH)), np.empty(N_MESH), np.empty(N_MESH, dtype=np.int64), eps,
            np.zeros((N_ERROR_SAMPLES, N_MESH)))


@njit(inline="always", **JIT)
def _sensitivity_arrays(variational):
    """The variational equations' (variational.sensitivity_step), N_SENS rows of N_Y (one
    that nothing touches when off): the sensitivities at the trial step's end PH_new,
    their stages KP, z_sens, a scratch w_sens and the per-mesh terms."""
    n_sens = N_SENS if variational else 1
    return (np.zeros(n_sens * N_Y), np.empty((N_STAGES + 1, n_sens * N_Y)),
            np.empty(n_sens * N_Y), scratch(), np.empty(N_MESH), np.empty(N_MESH),
            np.zeros(N_MESH), np.zeros(N_MESH))


# ---- the parts of one step --------------------------------------------------------------

@njit(inline="always", **JIT)
def _inputs_finite(U):
    """The Real inputs tau_in..f_mesh (not the meshes) are finite: one that is not would
    reach the state through the first force evaluation."""
    for n in range(4):
        if not np.isfinite(U[n]):
            return False
    return True


@njit(inline="always", **JIT)
def _first_stage(y, s, C, U, phase, K, w, F, dF, R, buf):
    """K[0] = f(y) and the force rates at y: a step's first stage where it is not the last
    stage of the step before (at the start, and after the force law has changed)."""
    rhs(y, s, C, U, phase, K, 0, w)
    force_rates(y, K, 0, s, C, U, w, F, dF, R, buf)


@njit(inline="always", **JIT)
def _first_step_size(S, C):
    """The step size the controller left in S, or (none yet: h = 0) a small fraction of the
    first mesh natural period, which the controller then grows by up to MAX_FACTOR a step."""
    h = S[S_H]
    if h <= 0.0:
        h = FIRST_STEP_PERIODS * TWO_PI / C[C_W_N]
    return h


@njit(inline="always", **JIT)
def _trial_step_size(t, t_end, h, steps):
    """The size of the next trial step from t: h, or what is left to t_end when h reaches
    past it (truncated: the step is cut short by t_end, not by the error test).

    Returns (status, stop, h_try, truncated, steps); stop: end the loop, at t_end (status OK,
    reached up to round-off) or with a result code; steps: the trial steps of this call,
    this one counted.
    """
    remaining = t_end - t
    if remaining <= 4e-16 * max(abs(t_end), 1.0):
        return OK, True, h, False, steps
    steps += 1
    if steps > MAX_STEPS_PER_CALL:
        return TOO_MANY_STEPS, True, h, False, steps
    truncated = h >= remaining
    h_try = remaining if truncated else h
    if h_try <= 1e-15 * max(abs(t), 1.0):
        return STEP_TOO_SMALL, True, h_try, truncated, steps
    return OK, False, h_try, truncated, steps


@njit(inline="always", **JIT)
def _step_size_control(err, err_sens, variational, h_try, h, h_next, truncated):
    """The error test of a trial step of h_try (err: its error norm, <= 1 passes; with the
    variational equations their err_sens too: the step controls them as well, up to
    variational.CONTROL_LIMIT) and the step sizes it sets: on scalars only, so it inlines
    without a reference count (see _jit).

    Returns (status, accepted, h, h_next). Rejected: h is the shorter size to try again
    with. Accepted: h_next is the size after this step; a step cut short by t_end
    (truncated) is no verdict on h, so h_next does not fall below it.
    """
    if variational:
        err = max(err, err_sens)
    if not np.isfinite(err):
        return NOT_FINITE, False, h, h_next
    if err > 1.0:
        return OK, False, h_try * max(MIN_FACTOR, SAFETY * err ** ERROR_EXPONENT), h_next
    factor = MAX_FACTOR if err == 0.0 else min(MAX_FACTOR, SAFETY * err ** ERROR_EXPONENT)
    h_next = h_try * factor
    if truncated:
        h_next = max(h_next, h)
    return OK, True, h, h_next


@njit(inline="always", **JIT)
def _land_on_event(theta_event, h_try, theta_limit):
    """What the event search's first event, at theta_event of the trial step of h_try, asks
    for: (landing, h_try, theta_limit). At theta > 0 the landing step of theta*h_try onto the
    boundary; at 0 (a boundary left already, round-off at the last switch) a switch now,
    with no step. theta_limit: the events the landing reaches as well (_switch_contacts)."""
    if theta_event != NO_EVENT:
        theta_limit = theta_event + ROOT_TIME_TOL / h_try
        if theta_event > 0.0:
            return True, theta_event * h_try, theta_limit
    return False, h_try, theta_limit


@njit(inline="always", **JIT)
def _move_to_step_end(y, y_new, K, F0, dF0, F1, dF1, PH, PH_new):
    """The state at the start of the next step is the end of the step taken: y, the first
    stage (first same as last: the last stage is f at the new point), the force rates and
    the sensitivities. Straight-line (see _jit): the sensitivities without a test of
    variational, whose off state is a single row of zeros that nothing reads."""
    for n in range(PH.size):
        PH[n] = PH_new[n]
    for n in range(N_Y):
        y[n] = y_new[n]
        K[0, n] = K[N_STAGES, n]
    for i in range(N_MESH):
        F0[i] = F1[i]
        dF0[i] = dF1[i]


@njit(inline="always", **JIT)
def _advance_phase(phase, w_phase, h):
    """The prescribed base phase after a step of h, kept in [0, 2 pi): less than a turn per
    step, so a subtraction, not an fmod."""
    phase += w_phase * h
    while phase >= TWO_PI:
        phase -= TWO_PI
    return phase


@njit(**JIT)
def _rebase(y, S, pitch):
    """Keep u bounded: shift the rigid-body mode by whole pinion pitches.

    Deflections are unchanged (the mode deflects nothing) and so are the mesh phases in
    rotation mode (z_b * theta_b moves by whole turns); S_PITCHES keeps the count so the
    absolute shaft angles are restored in the outputs.
    """
    while y[B2] > pitch or y[B2] < -pitch:
        sign = 1.0 if y[B2] > pitch else -1.0
        for x in range(N_DOF):
            y[x] += sign * RIGID_MODE[x] * pitch
        S[S_PITCHES] += sign


@njit(**JIT)
def _switch_contacts(S, C, y, s, theta_mesh, next_state, theta_limit, phase):
    """Switch the meshes whose boundary lies at the event, and any other mesh that the
    landing step shows on the far side of its boundary (two boundaries met at one instant);
    phase: the base phase at y (prescribed mode). Counts the event; returns the power-flow
    mode of the new contact states.
    """
    no_step = np.zeros((N_DENSE, N_Y))
    for i in range(N_MESH):
        new_state = next_state[i]
        if theta_mesh[i] > theta_limit:
            theta_i, new_state = mesh_event(y, no_step, 1.0, C, i, s[i], phase, 0.0)
            if theta_i != 0.0:
                continue
        if s[i] == 0:
            S[S_ST_IMP + i] += 1.0                  # contact onset
        s[i] = new_state
    S[S_N_EVENTS] += 1.0
    return power_flow_mode(s[0], s[1], s[2], s[3])
