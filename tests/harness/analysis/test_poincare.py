"""harness/analysis/poincare.py on constructed Poincaré sequences: the period is found, never invented."""
from __future__ import annotations

import numpy as np
import pytest

from harness.analysis import poincare as pc


@pytest.mark.parametrize("p", [1, 2, 3, 5, 8])
def test_period_p_sequences(p):
    rng = np.random.default_rng(p)
    cycle = rng.normal(size=(p, 3))
    samples = np.tile(cycle, (20 // p + 2, 1))[:20] + 1e-7 * rng.normal(size=(20, 3))
    assert pc.period(samples, tol=1e-5) == p


def test_quasi_periodic_and_random_have_no_period():
    k = np.arange(40)
    quasi = np.c_[np.sin(2 * np.pi * k * (np.sqrt(5) - 1) / 2), np.cos(2 * np.pi * k * 0.3183)]
    assert pc.period(quasi, tol=1e-5) == 0
    assert pc.period(np.random.default_rng(0).normal(size=(40, 2))) == 0


def test_slow_drift_is_not_periodic():
    # each return moves by 2e-6 < tol, but over 20 returns the point drifts by 4e-5 > tol
    drift = 2e-6 * np.arange(20)
    assert pc.period(drift, tol=1e-5) == 0
    assert pc.period(np.r_[drift[:5], np.full(15, drift[4])][-12:], tol=1e-5) == 1


def test_too_few_samples_do_not_prove_a_period():
    # 3 samples could be read as period 2 (s0 = s2), but one return is no evidence
    assert pc.period([0.0, 1.0, 0.0], tol=1e-9) == 0
    assert pc.period([0.0, 1.0, 0.0, 1.0, 0.0], tol=1e-9) == 2


def test_spread_and_return_error():
    s = np.array([[0.0, 1.0], [0.5, 1.0], [0.0, 1.0], [0.5, 1.0]])
    assert pc.spread(s) == 0.5
    assert pc.return_error(s, 2) == 0.0 and pc.return_error(s, 1) == 0.5
    assert pc.return_error(s, 4) == float("inf")


def test_bad_tolerance_named():
    with pytest.raises(ValueError, match="tol"):
        pc.period([1.0, 1.0, 1.0], tol=-1.0)
