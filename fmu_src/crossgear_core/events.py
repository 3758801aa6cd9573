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
"""
from numba import njit

from ._jit import JIT

from .layout import A1, A2, C1, C2, C_ATOL, C_B, C_COSB, C_RTOL, N_MESH
from .physics import PINION_HALF

NO_EVENT = 2.0
GEAR_HALF = (A1, A2, C1, C2)      # the other half of each mesh
ROOT_TIME_TOL = 1e-13             # s; far below any mesh period (>= 1e-5 s)
MAX_ROOT_ITER = 100
HYSTERESIS = 10.0


@njit(inline="always", **JIT)
def mesh_delta(y0, Q, h, theta, C, i):
    """delta_i on the dense output at theta (only the two coordinates it needs)."""
    x, z = GEAR_HALF[i], PINION_HALF[i]
    ux = y0[x] + h * theta * (Q[0, x] + theta * (Q[1, x] + theta * (Q[2, x] + theta * Q[3, x])))
    uz = y0[z] + h * theta * (Q[0, z] + theta * (Q[1, z] + theta * (Q[2, z] + theta * Q[3, z])))
    return (ux + uz) * C[C_COSB]


@njit(inline="always", **JIT)
def indicator(y0, Q, h, theta, C, i, sigma, target):
    return sigma * (mesh_delta(y0, Q, h, theta, C, i) - target) + hysteresis(C, i)


@njit(inline="always", **JIT)
def hysteresis(C, i):
    return HYSTERESIS * (C[C_ATOL] + C[C_RTOL] * C[C_B + i])


@njit(inline="always", **JIT)
def sample_deltas(y0, Q, h, C, G):
    """delta_1..4 on the dense output at theta = 0, 1/2, 1 into the rows of G (3 x 4), by
    the same operations as mesh_delta() (so the same bits). Straight-line, for the screen."""
    cb = C[C_COSB]
    for row in range(3):
        theta = 0.5 * row
        for i in range(N_MESH):
            x, z = GEAR_HALF[i], PINION_HALF[i]
            ux = y0[x] + h * theta * (Q[0, x] + theta * (Q[1, x] + theta * (Q[2, x]
                                                                             + theta * Q[3, x])))
            uz = y0[z] + h * theta * (Q[0, z] + theta * (Q[1, z] + theta * (Q[2, z]
                                                                             + theta * Q[3, z])))
            G[row, i] = (ux + uz) * cb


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
def first_exit(y0, Q, h, C, i, sigma, target):
    """First theta in [0, 1] at which the indicator turns negative, or NO_EVENT."""
    g0 = indicator(y0, Q, h, 0.0, C, i, sigma, target)
    if g0 < 0.0:
        return 0.0                # left already (round-off at the last switch): switch now
    g_mid = indicator(y0, Q, h, 0.5, C, i, sigma, target)
    if g_mid < 0.0:
        return _root(y0, Q, h, C, i, sigma, target, 0.0, g0, 0.5, g_mid)
    g1 = indicator(y0, Q, h, 1.0, C, i, sigma, target)
    if g1 < 0.0:
        return _root(y0, Q, h, C, i, sigma, target, 0.5, g_mid, 1.0, g1)
    return NO_EVENT


@njit(**JIT)
def _root(y0, Q, h, C, i, sigma, target, ta, ga, tb, gb):
    """Illinois regula falsi on [ta, tb] with ga >= 0 > gb; returns the far-side end."""
    side = 0
    tol = ROOT_TIME_TOL / h
    for _ in range(MAX_ROOT_ITER):
        if tb - ta <= tol:
            break
        tc = tb - gb * (tb - ta) / (gb - ga)
        if not ta < tc < tb:
            tc = 0.5 * (ta + tb)
        gc = indicator(y0, Q, h, tc, C, i, sigma, target)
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
def mesh_event(y0, Q, h, C, i, s_i):
    """(theta, new contact state) of mesh i's first event in the step, theta = NO_EVENT if none."""
    b = C[C_B + i]
    if s_i == 1:                                    # drive flank: leaves when delta < b
        return first_exit(y0, Q, h, C, i, 1.0, b), 0
    if s_i == -1:                                   # back flank: leaves when delta > -b
        return first_exit(y0, Q, h, C, i, -1.0, -b), 0
    up = first_exit(y0, Q, h, C, i, -1.0, b)        # separated: delta > b -> drive flank
    down = first_exit(y0, Q, h, C, i, 1.0, -b)      # delta < -b -> back flank
    if up <= down:
        return up, 1
    return down, -1
