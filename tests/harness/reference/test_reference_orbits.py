"""Periodic orbits and Floquet multipliers by the reference solver's shooting (harness/reference/orbits.py).

Newton on x - P(x) = 0 for the stroboscopic map P over n mesh periods (prescribed mesh phase),
the monodromy from the variational equations (saltation matrix = identity, the vector field
being continuous at a contact boundary). Checked against: exp(lambda T) of the linear
time-invariant train (kappa = 0, from the absolute 6-DOF matrices of docs/model.md §2, not the
reduced ones), central finite differences of P through contact events, the period-2 map of a
period-1 orbit, the reference sweep's statistics, and Newton's quadratic rate.
"""
from __future__ import annotations

import time

import numpy as np
import pytest
from scipy.optimize import linear_sum_assignment

from harness.reference import (B_C, BASELINE, OrbitError, PeriodicOrbit, follow_branch,
                               periodic_orbit, stroboscopic_map, sweep)
from harness.reference.orbits import _Problem
from harness.reference.parameters import resolve_params
from harness.reference.reduced import equivalent_masses, pair_masses
from harness.reference.segment import Segment

OMEGA_N = np.sqrt(5e8 / 4.5)
SCALE = np.concatenate([np.full(5, B_C), np.full(5, B_C * OMEGA_N)])   # SI = SCALE * y


def normalised(m: np.ndarray) -> np.ndarray:
    return m / SCALE[:, None] * SCALE[None, :]


def match(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """b reordered to pair each a[k] with its nearest b (one to one)."""
    rows, cols = linear_sum_assignment(np.abs(a[:, None] - b[None, :]))
    return b[cols[np.argsort(rows)]]


@pytest.fixture(scope="module")
def orbit_550() -> PeriodicOrbit:
    return periodic_orbit(BASELINE, None, 550.0)


@pytest.fixture(scope="module")
def orbit_1745() -> PeriodicOrbit:
    """On the forward branch past grazing (1739.8 Hz): meshes 1, 3 separate briefly."""
    return periodic_orbit(BASELINE, None, 1745.0)


# --- the variational system -------------------------------------------------------------------

@pytest.mark.parametrize("contact", [(1, 1, 1, 1), (0, 1, -1, 1), (0, 0, 0, 0), (1, -1, 0, 1)])
def test_segment_jacobian_is_the_derivative_of_the_right_hand_side(contact):
    # two harmonics and distinct mesh offsets, so every term of A(tau) is exercised
    params = {"kappa[1]": 0.15, "kappa[2]": 0.05, "psi[2]": 0.7, "phi0[2]": 0.3, "phi0[3]": -1.1,
              "phi0[4]": 2.0}
    prob = _Problem(params, None, 1234.0, 1)
    var = prob.variational(contact)
    seg = Segment(prob.model, prob.forcing, contact)
    rng = np.random.default_rng(1)
    for tau in (0.0, 0.37, 5.9):
        y = rng.normal(size=10)
        h = 1e-6
        fd = np.column_stack([(seg.rhs(tau, y + h * e) - seg.rhs(tau, y - h * e)) / (2 * h)
                              for e in np.eye(10)])
        assert np.abs(var.jacobian(tau) - fd).max() < 1e-8 * np.abs(fd).max()


def absolute_linear_eigenvalues(params) -> np.ndarray:
    """The 10 elastic eigenvalues [1/s] of M u'' + C u' + K u = Q, absolute 6-DOF (§2.2, §2.5,
    §2.7), all meshes in contact, mean stiffness: the 12 of the first-order form minus the
    rigid-body pair at 0."""
    train = resolve_params(params)
    c = np.cos(train.beta)
    d = np.array([[c, 0, c, 0, 0, 0], [0, c, 0, c, 0, 0], [0, 0, c, 0, c, 0],
                  [0, 0, 0, c, 0, c], [1, -1, 0, 0, 0, 0], [0, 0, 1, -1, 0, 0],
                  [0, 0, 0, 0, 1, -1]], float)
    m = equivalent_masses(train)
    k = np.concatenate([train.k_mean, train.k_twist])
    pairs = ((0, 2), (1, 3), (2, 4), (3, 5)), ((0, 1), (2, 3), (4, 5))
    zeta = np.array([train.zeta_mesh] * 4 + [train.zeta_twist] * 3)
    cd = 2 * zeta * np.sqrt(k * np.concatenate([pair_masses(m, pairs[0]),
                                                 pair_masses(m, pairs[1])]))
    a = np.zeros((12, 12))
    a[:6, 6:] = np.eye(6)
    a[6:, :6] = -(d.T @ (k[:, None] * d)) / m[:, None]
    a[6:, 6:] = -(d.T @ (cd[:, None] * d)) / m[:, None]
    lam = np.linalg.eigvals(a)
    lam = lam[np.argsort(np.abs(lam))]
    assert np.abs(lam[:2]).max() < 1e-6 * np.abs(lam).max()      # the rigid-body pair
    return lam[2:]


@pytest.mark.parametrize("f_mesh", [550.0, 1650.0])
def test_linear_multipliers_are_exp_lambda_T(f_mesh):
    params = dict(BASELINE, **{"kappa[1]": 0.0})
    orbit = periodic_orbit(params, None, f_mesh)
    assert orbit.iterations <= 1 and orbit.in_contact
    expected = np.exp(absolute_linear_eigenvalues(params) * orbit.period)
    mu = orbit.multipliers
    err = np.abs(mu - match(mu, expected)) / np.abs(mu)
    assert err.max() < 1e-8, err.max()
    assert np.all(np.diff(np.abs(mu)) <= 1e-15)          # sorted by decreasing modulus
    assert orbit.stable


def test_monodromy_matches_finite_differences_through_contact_events(orbit_1745):
    o = orbit_1745
    assert len(o.events) == 4         # meshes 1 and 3 leave and regain contact once each
    h = 1e-6                           # normalised (b_c): FD truncation ~h^2 |P'''| + noise/h
    fd = np.zeros((10, 10))
    for j in range(10):
        dx = np.zeros(10)
        dx[j] = h * SCALE[j]
        plus = stroboscopic_map(BASELINE, None, o.f_mesh, o.x + dx, monodromy=False).image
        minus = stroboscopic_map(BASELINE, None, o.f_mesh, o.x - dx, monodromy=False).image
        fd[:, j] = (plus - minus) / (2 * dx[j])
    assert np.abs(normalised(o.monodromy) - normalised(fd)).max() < 1e-6


def test_period_two_map_of_the_period_one_orbit(orbit_550):
    two = periodic_orbit(BASELINE, None, 550.0, n=2, guess=orbit_550)
    assert two.iterations == 0 and two.n == 2 and two.period == pytest.approx(2 / 550.0)
    assert np.abs((two.x - orbit_550.x) / SCALE).max() < 1e-10
    squared = orbit_550.multipliers ** 2
    assert np.abs(two.multipliers - match(two.multipliers, squared)).max() < 1e-9
    np.testing.assert_allclose(two.rms_x, orbit_550.rms_x, rtol=1e-10)


# --- Newton -----------------------------------------------------------------------------------

def quadratic_ratios(history, floor=1e-10):
    e = np.asarray(history)
    return [e[k + 1] / e[k] ** 2 for k in range(len(e) - 1) if e[k] > floor]


def test_newton_at_550_hz_is_quadratic(orbit_550):
    # in contact all along with a margin of 3e-7 m: P is affine near x*, one step lands
    o = orbit_550
    assert o.in_contact and o.stable and o.residual < 1e-10
    assert max(quadratic_ratios(o.residual_history)) < 1e-3
    # a guess whose first period separates meshes 1 and 3 (a velocity kick of 0.0105 b_c
    # omega_n): the iterates return to the contact region, then one step lands
    kick = o.x.copy()
    kick[5:] += np.array([1.0, -1.0, 0.5, 0.3, 0.2]) * B_C * OMEGA_N * 0.0105
    assert stroboscopic_map(BASELINE, None, 550.0, kick, monodromy=False).events
    again = periodic_orbit(BASELINE, None, 550.0, guess=kick)
    assert again.iterations >= 2
    assert max(quadratic_ratios(again.residual_history)) < 1e3
    assert np.abs((again.x - o.x) / SCALE).max() < 1e-10


def test_newton_is_quadratic_on_an_orbit_with_separation(orbit_1745):
    # the nonlinear case: the orbit crosses contact boundaries, P is not affine near x*
    o = orbit_1745
    assert o.iterations >= 3 and o.residual < 1e-10
    ratios = quadratic_ratios(o.residual_history)
    assert max(ratios[1:]) < 1e4, ratios          # measured ~2e3 once in the basin


def test_newton_failure_raises_with_history():
    with pytest.raises(OrbitError) as info:
        periodic_orbit(BASELINE, None, 1749.0, max_iter=3)    # past the fold, from statics
    assert len(info.value.history) == 4


# --- the orbit's statistics and gaps ----------------------------------------------------------

def test_gaps_cross_zero_at_grazing(orbit_1745):
    before = periodic_orbit(BASELINE, None, 1730.0)
    assert before.in_contact and np.all(before.min_gap > 0) and not before.events
    assert np.all(before.stats.sep_frac == 0.0)
    after = orbit_1745
    sep = after.min_gap < 0
    np.testing.assert_array_equal(sep, [True, False, True, False])
    np.testing.assert_array_equal(after.stats.sep_frac > 0, sep)
    assert np.all(after.max_gap > 0)                 # none separated all along
    assert after.stable


@pytest.mark.slow
def test_orbit_reproduces_the_sweep_at_550_hz(orbit_550):
    point = sweep(BASELINE, None, [550.0], settle_periods=200, record_periods=100)[0]
    np.testing.assert_allclose(orbit_550.rms_x, point.stats.rms_u / B_C, rtol=1e-6)
    np.testing.assert_allclose(orbit_550.stats.mean_u, point.stats.mean_u, rtol=1e-6)
    np.testing.assert_allclose(orbit_550.Kd, point.stats.Kd, rtol=1e-6)
    # and the sweep's end state lies on the orbit (the section after 300 whole periods)
    end = np.concatenate([point.final.delta[[0, 1, 2, 3, 5]],
                          point.final.delta_rate[[0, 1, 2, 3, 5]]])
    assert np.abs((end - orbit_550.x) / SCALE).max() < 1e-8


# --- continuation -----------------------------------------------------------------------------

@pytest.mark.slow
def test_branch_ends_at_a_fold_near_1748_9_hz():
    start = periodic_orbit(BASELINE, None, 1748.0)
    t0 = time.perf_counter()
    branch = follow_branch(BASELINE, None, [1748.5, 1748.75, 1748.85, 1748.87, 1748.875, 1748.9],
                           guess=start)
    assert time.perf_counter() - t0 < 60
    assert branch.reason == "newton failed" and branch.stopped_at == 1748.9
    last = branch.orbits[-1]
    assert last.f_mesh == 1748.875 and last.stable
    mu = last.multipliers[np.argmin(np.abs(last.multipliers - 1))]
    assert mu.imag == 0 and 0.98 < mu.real < 1.0           # the real multiplier heading for +1
    assert branch.fold_estimate() == pytest.approx(1748.876, abs=2e-3)
