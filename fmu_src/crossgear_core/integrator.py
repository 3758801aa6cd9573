"""advance(): the compiled adaptive integration of one communication step.

Dormand-Prince 5(4) with error control (rk.py), contact-boundary events located on the dense
output and landed on by a shortened step (events.py), statistics over every accepted step
(statistics.py). All state lives in S, so the controller's next step size, the contact
states and the statistics carry over between calls: how the time is cut into communication
steps changes the result only within the tolerance.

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
def advance(S, C, U, t_end):
    """Integrate the state S from S[S_T] to t_end under inputs U. Returns a result code."""
    for n in range(4):                  # the Real inputs tau_in..f_mesh (not the meshes)
        if not np.isfinite(U[n]):
            return BAD_INPUT
    t = S[S_T]
    y = S[S_Y:S_Y + N_Y].copy()
    s = np.empty(N_MESH, dtype=np.int64)
    for i in range(N_MESH):
        s[i] = int(S[S_MODE + i])
    mode = power_flow_mode(s[0], s[1], s[2], s[3])
    phase = S[S_PHASE]
    w_phase = prescribed_rate(C, U)
    pitch = C[C_PITCH]

    K = np.empty((N_STAGES + 1, N_Y))
    Q = np.empty((N_DENSE, N_Y))
    y_new = np.empty(N_Y)
    y_stage = np.empty(N_Y)
    e = np.empty(N_Y)
    buf = np.empty(N_Y)
    w = scratch()
    R0, R1, RE = np.empty((2, N_REL)), np.empty((2, N_REL)), np.empty((2, N_REL))
    G = np.empty((3, N_MESH))
    theta_mesh = np.empty(N_MESH)
    peak_theta = np.empty(N_MESH)
    F0, dF0, F1, dF1 = np.empty(N_MESH), np.empty(N_MESH), np.empty(N_MESH), np.empty(N_MESH)
    coef, vcoef = np.empty((N_COEF, N_REL)), np.empty((N_COEF, N_REL))
    next_state = np.empty(N_MESH, dtype=np.int64)
    eps = np.empty(N_MESH)
    for i in range(N_MESH):
        eps[i] = hysteresis(C, i)
    energy_bookkeeping = C[C_ENERGY_BOOKKEEPING] != 0.0
    # the transmission error on the dense output (events, statistics): zeros without one
    with_error = C[C_N_STE] > 0.0
    E = np.zeros((N_ERROR_SAMPLES, N_MESH))
    EP, EV = np.zeros((N_COEF, N_REL)), np.zeros((N_COEF, N_REL))
    # the variational equations (variational.py): the sensitivities advance with each
    # accepted step; off, their arrays are a single row that nothing touches
    variational = C[C_VARIATIONAL] != 0.0
    n_sens = N_SENS if variational else 1
    PH = np.zeros(n_sens * N_Y)
    PH_new = np.zeros(n_sens * N_Y)
    KP = np.empty((N_STAGES + 1, n_sens * N_Y))
    z_sens = np.empty(n_sens * N_Y)
    k_eff, k_phase = np.empty(N_MESH), np.empty(N_MESH)
    c_phase, f_force = np.zeros(N_MESH), np.zeros(N_MESH)
    w_sens = scratch()
    err_sens = 0.0
    if variational:
        for n in range(N_SENS * N_Y):
            PH[n] = S[S_PHI + n]

    h = S[S_H]
    if h <= 0.0:
        h = FIRST_STEP_PERIODS * TWO_PI / C[C_W_N]
    rhs(y, s, C, U, phase, K, 0, w)
    force_rates(y, K, 0, s, C, U, w, F0, dF0, R0, buf)
    n_rhs = 1
    status = OK
    steps = 0
    # A step that finds an event is followed by a landing step of theta*h onto the boundary.
    # The landing step runs through the same code as a trial step (landing = True skips the
    # error test and the event search): one inlined copy of the step, not two.
    landing = False
    truncated = False
    h_try = h
    h_next = h
    theta_event = NO_EVENT
    theta_limit = 0.0
    while t < t_end:
        if landing:
            h_try = theta_event * h_try
        else:
            remaining = t_end - t
            if remaining <= 4e-16 * max(abs(t_end), 1.0):
                break                               # t_end reached up to round-off
            steps += 1
            if steps > MAX_STEPS_PER_CALL:
                status = TOO_MANY_STEPS
                break
            truncated = h >= remaining
            h_try = remaining if truncated else h
            if h_try <= 1e-15 * max(abs(t), 1.0):
                status = STEP_TOO_SMALL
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
            if variational:                         # the step controls them too, up to
                err = max(err, err_sens)            # variational.CONTROL_LIMIT
            if not np.isfinite(err):
                status = NOT_FINITE
                break
            if err > 1.0:
                h = h_try * max(MIN_FACTOR, SAFETY * err ** ERROR_EXPONENT)
                S[S_N_REJECT] += 1.0
                continue
            factor = MAX_FACTOR if err == 0.0 else min(MAX_FACTOR,
                                                       SAFETY * err ** ERROR_EXPONENT)
            h_next = h_try * factor
            if truncated:
                h_next = max(h_next, h)             # a step cut short by t_end is no verdict

        dense_coefficients(K, Q)
        if with_error:
            error_samples(y, Q, h_try, C, phase, w_phase, E)
        if not landing:
            # screen all four meshes on three samples; locate only where one has crossed
            sample_deltas(y, Q, h_try, C, E, G)
            theta_event = NO_EVENT
            for i in range(N_MESH):
                theta_mesh[i] = NO_EVENT
                next_state[i] = 1 if s[i] == 0 else 0      # what mesh_event gives with none
                if may_leave(s[i], C[C_B + i], eps[i], G[0, i], G[1, i], G[2, i]):
                    theta_mesh[i], next_state[i] = mesh_event(y, Q, h_try, C, i, s[i], phase,
                                                              w_phase)
                theta_event = min(theta_event, theta_mesh[i])
            if theta_event != NO_EVENT:
                theta_limit = theta_event + ROOT_TIME_TOL / h_try
                if theta_event > 0.0:               # land on the boundary with a fresh step
                    landing = True
                    continue
        h_taken = h_try if theta_event == NO_EVENT or landing else 0.0
        if h_taken > 0.0:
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
            if variational:
                for n in range(N_SENS * N_Y):
                    PH[n] = PH_new[n]
            for n in range(N_Y):
                y[n] = y_new[n]
                K[0, n] = K[N_STAGES, n]            # first same as last
            for i in range(N_MESH):
                F0[i] = F1[i]
                dF0[i] = dF1[i]
        landing = False
        if theta_event != NO_EVENT:
            _switch_contacts(S, C, y, s, theta_mesh, next_state, theta_limit,
                             phase + w_phase * h_taken)
            mode = power_flow_mode(s[0], s[1], s[2], s[3])
            S[S_N_EVENTS] += 1.0
        t = t_end if (truncated and theta_event == NO_EVENT) else t + h_taken
        phase += w_phase * h_taken
        while phase >= TWO_PI:                      # less than a turn per step: no fmod
            phase -= TWO_PI
        if y[B2] > pitch or y[B2] < -pitch:
            _rebase(y, S, pitch)
        if theta_event != NO_EVENT:
            rhs(y, s, C, U, phase, K, 0, w)         # the force law changed: no FSAL
            force_rates(y, K, 0, s, C, U, w, F0, dF0, R0, buf)
            n_rhs += 1
        h = h_next
        S[S_N_STEPS] += 1.0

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
def _switch_contacts(S, C, y, s, theta_mesh, next_state, theta_limit, phase):
    """Switch the meshes whose boundary lies at the event, and any other mesh that the
    landing step shows on the far side of its boundary (two boundaries met at one instant);
    phase: the base phase at y (prescribed mode).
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
