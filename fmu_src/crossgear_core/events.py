"""Location of contact-boundary events |delta_i| = b_i on a step's dense output.

Each held contact state watches the boundaries it can leave through. A watched boundary is
written as an indicator g = sigma*(delta - target) + eps that is >= 0 while the state holds
and < 0 once it has been left; an event is the first theta in (0, 1] where g turns negative.
The indicator is sampled at the step's midpoint as well as its end, so a short excursion
inside one step (a grazing contact) is still seen, and the root is returned on the far side.

eps is a hysteresis (Reference-FMUs' "state just off the surface"): the step that lands on
an event and the dense output it was located on differ by the local error, so the landing
point can fall a hair short of the boundary. Without eps the new state would see itself
already left and switch back, and the pair would chatter. eps = 10*(atol + rtol*b) moves a
boundary by ~1e-11 m against b ~ 5e-5 m: far inside the tolerance.

With a static transmission error the watched value is the mesh's deflection d_i = delta_i -
e_i (docs/model.md §2.9), e_i taken at the mesh phase of theta: phase0 + w_phase*theta*h
(prescribed) or z_b/r_b times the pinion half's own dense output (rotation). error_samples()
gives it at the five quarter points of a step, from which the screen reads theta = 0, 1/2, 1
and the statistics interpolate it.
"""
from numba import njit

from ._jit import JIT

from .layout import (A1, A2, B1, B2, C1, C2, C_ATOL, C_B, C_COSB, C_INV_RB, C_N_STE, C_RTOL,
                     C_SOURCE, C_ZB, N_MESH)
from .physics import PINION_HALF, error_at_phase

NO_EVENT = 2.0
GEAR_HALF = (A1, A2, C1, C2)      # the other half of each mesh
ROOT_TIME_TOL = 1e-13             # s; far below any mesh period (>= 1e-5 s)
MAX_ROOT_ITER = 100
HYSTERESIS = 10.0
N_ERROR_SAMPLES = 5               # theta = 0, 1/4, 1/2, 3/4, 1: the dense output's degree + 1


@njit(inline="always", **JIT)
def _position(y0, Q, h, theta, z):
    """u of the gear half z on the dense output at theta (rk.dense_eval's one coordinate)."""
    return y0[z] + h * theta * (Q[0, z] + theta * (Q[1, z] + theta * (Q[2, z] + theta * Q[3, z])))


@njit(inline="always", **JIT)
def _pinion_phase(C, phase0, w_phase, theta, h, u_pinion):
    """The mesh phase of a pinion half (before phi0_i) at theta: prescribed or from u."""
    if C[C_SOURCE] == 0.0:
        return phase0 + w_phase * theta * h
    return C[C_ZB] * C[C_INV_RB] * u_pinion


@njit(inline="always", **JIT)
def mesh_delta(y0, Q, h, theta, C, i, phase0, w_phase):
    """d_i = delta_i - e_i on the dense output at theta (only the two coordinates it needs)."""
    uz = _position(y0, Q, h, theta, PINION_HALF[i])
    ux = _position(y0, Q, h, theta, GEAR_HALF[i])
    delta = (ux + uz) * C[C_COSB]
    if C[C_N_STE] > 0.0:
        delta -= error_at_phase(C, i, _pinion_phase(C, phase0, w_phase, theta, h, uz))
    return delta


@njit(**JIT)
def error_samples(y0, Q, h, C, phase0, w_phase, E):
    """e_i at theta = k/4, k = 0..4, into the rows of E (5 x 4), by the operations of
    mesh_delta() (so the same bits)."""
    for k in range(N_ERROR_SAMPLES):
        theta = 0.25 * k
        u1 = _position(y0, Q, h, theta, B1)
        u2 = _position(y0, Q, h, theta, B2)
        for i in range(N_MESH):
            u_pinion = u1 if i == 0 or i == 2 else u2
            E[k, i] = error_at_phase(C, i, _pinion_phase(C, phase0, w_phase, theta, h, u_pinion))


@njit(inline="always", **JIT)
def indicator(y0, Q, h, theta, C, i, sigma, target, phase0, w_phase):
    return (sigma * (mesh_delta(y0, Q, h, theta, C, i, phase0, w_phase) - target)
            + hysteresis(C, i))


@njit(inline="always", **JIT)
def hysteresis(C, i):
    return HYSTERESIS * (C[C_ATOL] + C[C_RTOL] * C[C_B + i])


@njit(inline="always", **JIT)
def sample_deltas(y0, Q, h, C, E, G):
    """d_1..4 on the dense output at theta = 0, 1/2, 1 into the rows of G (3 x 4), by
    the same operations as mesh_delta() (so the same bits): the error from rows 0, 2, 4 of
    error_samples()' E, subtracted only when there is one. Straight-line, for the screen."""
    cb = C[C_COSB]
    for row in range(3):
        theta = 0.5 * row
        for i in range(N_MESH):
            G[row, i] = (_position(y0, Q, h, theta, GEAR_HALF[i])
                         + _position(y0, Q, h, theta, PINION_HALF[i])) * cb
    if C[C_N_STE] > 0.0:
        for row in range(3):
            for i in range(N_MESH):
                G[row, i] -= E[2 * row, i]


@njit(inline="always", **JIT)
def may_leave(s_i, b, eps, d0, d_mid, d1):
    """Whether a held contact state s_i sees any of its boundaries crossed at the samples
    delta(0), delta(1/2), delta(1): the indicators of first_exit(), on scalars.

    False means mesh_event() would find no event, so the common step (no mesh near a
    boundary) costs three samples and a few comparisons per mesh, and mesh_event() runs
    only for the meshes that pass this screen.
    """
    if s_i == 1:
        return min(d0, d_mid, d1) - b + eps < 0.0
    if s_i == -1:
        return -(max(d0, d_mid, d1) - (-b)) + eps < 0.0
    return (-(max(d0, d_mid, d1) - b) + eps < 0.0) or (min(d0, d_mid, d1) - (-b) + eps < 0.0)


@njit(inline="always", **JIT)
def first_exit(y0, Q, h, C, i, sigma, target, phase0, w_phase):
    """First theta in [0, 1] at which the indicator turns negative, or NO_EVENT."""
    g0 = indicator(y0, Q, h, 0.0, C, i, sigma, target, phase0, w_phase)
    if g0 < 0.0:
        return 0.0                # left already (round-off at the last switch): switch now
    g_mid = indicator(y0, Q, h, 0.5, C, i, sigma, target, phase0, w_phase)
    if g_mid < 0.0:
        return _root(y0, Q, h, C, i, sigma, target, phase0, w_phase, 0.0, g0, 0.5, g_mid)
    g1 = indicator(y0, Q, h, 1.0, C, i, sigma, target, phase0, w_phase)
    if g1 < 0.0:
        return _root(y0, Q, h, C, i, sigma, target, phase0, w_phase, 0.5, g_mid, 1.0, g1)
    return NO_EVENT


@njit(**JIT)
def _root(y0, Q, h, C, i, sigma, target, phase0, w_phase, ta, ga, tb, gb):
    """Illinois regula falsi on [ta, tb] with ga >= 0 > gb; returns the far-side end."""
    side = 0
    tol = ROOT_TIME_TOL / h
    for _ in range(MAX_ROOT_ITER):
        if tb - ta <= tol:
            break
        tc = tb - gb * (tb - ta) / (gb - ga)
        if not ta < tc < tb:
            tc = 0.5 * (ta + tb)
        gc = indicator(y0, Q, h, tc, C, i, sigma, target, phase0, w_phase)
        if gc < 0.0:
            tb, gb = tc, gc
            if side == -1:
                ga *= 0.5
            side = -1
        else:
            ta, ga = tc, gc
            if side == 1:
                gb *= 0.5
            side = 1
    return tb


@njit(**JIT)
def mesh_event(y0, Q, h, C, i, s_i, phase0, w_phase):
    """(theta, new contact state) of mesh i's first event in the step, theta = NO_EVENT if
    none; phase0, w_phase: the base phase at the step's start and its rate (prescribed)."""
    b = C[C_B + i]
    if s_i == 1:                                    # drive flank: leaves when d < b
        return first_exit(y0, Q, h, C, i, 1.0, b, phase0, w_phase), 0
    if s_i == -1:                                   # back flank: leaves when d > -b
        return first_exit(y0, Q, h, C, i, -1.0, -b, phase0, w_phase), 0
    up = first_exit(y0, Q, h, C, i, -1.0, b, phase0, w_phase)     # separated: d > b -> drive
    down = first_exit(y0, Q, h, C, i, 1.0, -b, phase0, w_phase)   # d < -b -> back flank
    if up <= down:
        return up, 1
    return down, -1
