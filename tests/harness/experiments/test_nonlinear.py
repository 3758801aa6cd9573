"""The nonlinear state of a point and the bifurcation diagram (harness/analysis/nonlinear.py,
state_point.py, bifurcation.py and their CLIs).

Pure analysis on synthetic signals: period-p Poincaré sequences, a quasi-periodic signal, a
decaying transient, the logistic map's Lyapunov exponent, a spectrum peak, the linearized
modes against Rayleigh damping. Through the FMU: 550 Hz forward is period 1 with a negative
exponent near the least damped linear rate and a linear-range perturbation; a short
bifurcation; the CLIs. Slow: 1650 Hz backward is chaotic; the full diagram agrees with the
state-point analysis at a period-2 point it finds itself.
"""
from __future__ import annotations

import json
import math

import numpy as np
import pytest

from harness import cli
from harness.experiments import bifurcation as bf
from harness.analysis import bifurcation as bifurcation_analysis
from harness.output import bifurcation_files, nonlinear_files
from harness.analysis import nonlinear as nl
from harness.analysis import poincare as pc
from harness.experiments import state_point as sp

F = 550.0          # Hz, mesh frequency of the synthetic signals
K = 200            # Poincaré samples of the synthetic signals (the state points' default)
# Noise far below poincare.X_TOL = 1e-5, standing for the integrator's error on a settled
# orbit (~2e-6 of b_c, poincare.py)
NOISE = 1e-8
RNG_SEED = 5


@pytest.fixture(scope="module")
def protocol():
    """The study protocol's FMU values, read from models/studies.toml as the CLI does."""
    from harness.protocol import protocol_set
    return protocol_set()


# ---- Poincaré sequences and classification --------------------------------------------------

def _periodic_samples(p: int, k: int = K) -> np.ndarray:
    rng = np.random.default_rng(RNG_SEED + p)
    orbit = 1.0 + 0.05 * rng.normal(size=(p, 7))     # p distinct points of a period-p orbit
    return np.tile(orbit, (k // p + 1, 1))[:k] + NOISE * rng.normal(size=(k, 7))


@pytest.mark.parametrize("p", [1, 2, 3])
def test_periodic_sequences_are_classified_with_their_period(p):
    c = nl.classify(_periodic_samples(p), -95.0, 0.5, F, 1.0, nl.resolution_per_s(F, 200))
    assert (c.kind, c.period, c.best_period) == ("periodic", p, p)
    assert c.return_error < pc.X_TOL


def test_a_long_period_beyond_p_max_is_still_periodic():
    p = pc.P_MAX + 3
    c = nl.classify(_periodic_samples(p), -95.0, 0.5, F, 1.0)
    assert (c.kind, c.period) == ("periodic", p)


def _two_sines(periods: int = K, samples: int = 32):
    """x1 = 1 + 0.01 sin(2π f t) + 0.01 sin(2π r f t), r the golden ratio (incommensurate)."""
    r = (math.sqrt(5.0) - 1.0) / 2.0
    t = np.arange(1, periods * samples + 1) / (F * samples)
    x = 1.0 + 0.01 * np.sin(2 * np.pi * F * t) + 0.01 * np.sin(2 * np.pi * r * F * t)
    return t, x, samples, r


def test_two_incommensurate_sines_are_quasi_periodic_not_periodic():
    t, x, s, _ = _two_sines()
    freqs, amp = nl.amplitude_spectrum(x, F * s)
    share = nl.discrete_share(amp)
    poincare_x = x[s - 1::s]
    assert share >= nl.DISCRETE_SHARE
    c = nl.classify(poincare_x, 0.5, 1.0, F, share, nl.resolution_per_s(F, 200), 94.0)
    assert c.period == 0 and c.kind == "quasi-periodic"
    # λ ≈ 0, but measured too coarsely to exclude a stable orbit's decay (~94 1/s): no claim
    assert nl.classify(poincare_x, 0.5, 1.0, F, share, 100.0, 94.0).kind == "undetermined"
    # the same samples with a clearly positive or negative exponent
    assert nl.classify(poincare_x, 200.0, 10.0, F, share, 30.0).kind == "chaotic"
    assert nl.classify(poincare_x, -90.0, 1.0, F, share, 30.0).kind == "unsettled"


def test_a_decaying_transient_is_unsettled_and_says_how_long_to_settle():
    rate = -0.05                                       # per mesh period
    k = np.arange(K)[:, None]
    samples = 1.0 + 1e-2 * np.exp(rate * k) * np.ones((1, 7))
    c = nl.classify(samples, 0.0, 1.0, F, 1.0, resolution=50.0)   # λ unresolved: drift decides
    assert c.kind == "unsettled" and c.period == 0
    # the drift over half the window measures the rate (the range of each half is set by its
    # first sample: exact for a pure exponential)
    assert c.transient_rate_per_period == pytest.approx(rate, rel=0.02)
    need = nl.settle_periods_needed(c.return_error, rate)
    assert need == pytest.approx(1.5 * math.log(c.return_error / pc.X_TOL) / -rate)
    assert nl.settle_periods_needed(c.return_error, 0.0) == math.inf


def test_classify_rejects_bad_input():
    with pytest.raises(ValueError, match="f_mesh"):
        nl.classify(_periodic_samples(1), -1.0, 0.1, 0.0, 1.0)
    with pytest.raises(ValueError, match="Poincaré samples"):
        nl.classify(np.ones((2, 7)), -1.0, 0.1, F, 1.0)


# ---- spectrum --------------------------------------------------------------------------------

def test_spectrum_peak_at_a_known_frequency():
    fs, n = 20000.0, 4000                               # 5 Hz bins
    t = np.arange(n) / fs
    on_bin, off_bin = 1250.0, 3127.3
    x = 0.3 * np.sin(2 * np.pi * on_bin * t) + 0.1 * np.sin(2 * np.pi * off_bin * t + 1.0)
    freqs, amp = nl.amplitude_spectrum(x, fs)
    peaks = nl.spectrum_peaks(freqs, amp)
    (f1, a1), (f2, _) = peaks[:2]
    assert f1 == pytest.approx(on_bin, abs=1e-9)
    # on a bin the Hann gain is exact; the other tone, ~375 bins away, leaks ~1e-9 through
    # the window's sidelobes (falling as 1/bins³)
    assert a1 == pytest.approx(0.3, rel=1e-6)
    # off a bin the parabola through the log amplitudes places the peak within 5 % of a bin
    assert f2 == pytest.approx(off_bin, abs=0.05 * fs / n)
    assert len(peaks) == 2                              # sidelobes stay below 1 % of the peak


def test_spectrum_rejects_bad_input():
    with pytest.raises(ValueError, match="at least 8 samples"):
        nl.amplitude_spectrum([1.0, 2.0], 100.0)
    with pytest.raises(ValueError, match="sampling frequency"):
        nl.amplitude_spectrum(np.ones(64), 0.0)


# ---- Lyapunov bookkeeping ----------------------------------------------------------------------

def _logistic():
    """reseed/advance for two copies of the logistic map x -> 4 x (1 - x)."""
    state = {"a": 0.1234, "b": 0.1234}

    def step(x):
        return 4.0 * x * (1.0 - x)

    def reseed(d):
        state["b"] = state["a"] + (d if state["a"] < 0.5 else -d)
        return abs(state["b"] - state["a"])

    def advance():
        state["a"], state["b"] = step(state["a"]), step(state["b"])
        return 1.0, abs(state["b"] - state["a"])
    return reseed, advance


def test_logistic_map_at_r4_has_lyapunov_ln2_per_step():
    reseed, advance = _logistic()
    # 1-D: no directions to align; the range keeps 8 decades between roundoff (1e-16 of x)
    # and the map's nonlinearity (curvature 8 on [0, 1])
    runs = nl.lyapunov_intervals(reseed, advance, intervals=3000, align=0, horizon=100,
                                 floor=1e-12, ceiling=1e-4)
    est = nl.lyapunov_estimate(runs)
    assert est["stderr_per_s"] < 0.03
    assert est["per_s"] == pytest.approx(math.log(2.0), abs=4 * est["stderr_per_s"])


def test_lyapunov_intervals_reject_bad_input():
    reseed, advance = _logistic()
    with pytest.raises(ValueError, match="perturbation"):
        nl.lyapunov_intervals(lambda d: 0.0, advance, intervals=1)
    with pytest.raises(ValueError, match="intervals"):
        nl.lyapunov_intervals(reseed, advance, intervals=0)
    with pytest.raises(ValueError, match="floor"):
        nl.lyapunov_intervals(reseed, advance, floor=1e-4, ceiling=1e-3)


# ---- the linearized model ----------------------------------------------------------------------

def _params(k_twist: float) -> dict:
    halves = ("a1", "a2", "b1", "b2", "c1", "c2")
    return {"beta": math.radians(15.0), "r_a": 0.1, "r_b": 0.1, "r_c": 0.1,
            **{f"J_{h}": 0.09 for h in halves}, **{f"k_mean[{i}]": 5e8 for i in range(1, 5)},
            **{f"k_twist[{j}]": k_twist for j in range(1, 4)},
            "zeta_mesh": 0.02, "zeta_twist": 0.02}


def test_linear_modes_with_rayleigh_damping():
    """Equal stiffness and masses everywhere make c = α·k with α = 2ζ·sqrt(m_e/k) the same for
    every element: proportional damping, so every mode has Re s = -ζ |s|² / ω_n exactly."""
    values = _params(k_twist=5e8)
    modes = nl.linear_modes(values)
    omega_n = math.sqrt(5e8 / 4.5)
    assert len(modes) == 5                       # six halves less the rigid-body rotation
    np.testing.assert_allclose(modes.real, -0.02 * np.abs(modes) ** 2 / omega_n, rtol=1e-9)
    assert np.all(np.diff(modes.real) <= 0)      # least damped first


# ---- through the FMU ---------------------------------------------------------------------------

FAST_LYAPUNOV = {"intervals": 20}    # a periodic orbit repeats every interval: 20 is plenty


@pytest.fixture(scope="module")
def point_550(fmu_path, protocol):
    return sp.state_points(fmu_path, [(550.0, "forward")], periods=40, start_values=protocol,
                           lyapunov_options=FAST_LYAPUNOV).points[0]


def test_550_forward_is_period_1_with_a_negative_lyapunov_exponent(point_550):
    p = point_550
    assert (p.kind, p.period) == ("periodic", 1)
    assert p.poincare_spread < pc.X_TOL
    least = p.linear_modes["rate_per_s"][0]
    assert p.lyapunov_per_s < 0
    # the orbit stays in contact: the exponent is the least damped Floquet exponent, which the
    # κ = 0.2 stiffness modulation moves from the mean-stiffness rate by O(κ²) ≈ 4 %; the
    # separation beats between the two least damped modes (-94 and -98 1/s), which biases a
    # finite interval by ~10 % (halves_per_s): 25 % covers both
    assert p.lyapunov_per_s == pytest.approx(least, rel=0.25)
    assert p.lyapunov_per_period == pytest.approx(p.lyapunov_per_s / 550.0)
    # harmonics of the mesh frequency only
    assert p.spectrum_peaks_hz[0] == pytest.approx(550.0, rel=1e-6)
    for f in p.spectrum_peaks_hz:
        assert f / 550.0 == pytest.approx(round(f / 550.0), abs=1e-3)


def test_the_perturbation_stays_linear(point_550, fmu_path, protocol):
    lyap = point_550.lyapunov
    # the largest separation is a decade inside b_c / 100: linear to well under 1 %
    assert lyap["d_max"] < 1e-2 * 0.1
    assert lyap["ended"]["floor"] == lyap["intervals"]          # every interval decayed
    # all separations 10x smaller: a linear response gives the same exponent; the nonlinearity
    # (~d/b_c <= 1e-4) and the integration noise (measured below 1e-11 b_c) are far below 1 %
    small = sp.state_points(fmu_path, [(550.0, "forward")], periods=20, start_values=protocol,
                            lyapunov_options={**FAST_LYAPUNOV, "floor": sp.FLOOR / 10,
                                              "ceiling": sp.CEILING / 10}).points[0]
    assert small.lyapunov["d_max"] < lyap["d_max"] / 5
    assert small.lyapunov_per_s == pytest.approx(point_550.lyapunov_per_s, rel=1e-2)


def test_a_state_point_reads_back_from_its_file(point_550, tmp_path):
    written = nonlinear_files.write_nonlinear(sp.NonlinearResult((point_550,)), tmp_path,
                                              figures=False)
    typed = nonlinear_files.read_nonlinear(written)
    assert typed.point(550.0, "forward").kind == point_550.kind
    assert typed.points[0].history is None            # the histories stay in memory
    assert nonlinear_files.to_json(typed) == json.loads(written.read_text())


def test_a_point_caught_in_its_transient_is_settled_longer(fmu_path, protocol):
    """2410 Hz forward is the first period-1 point after the forward sweep's non-periodic band
    (1750..2400 Hz, bifurcation diagram): arriving at 2400 Hz with 2 mesh periods per
    continuation point and a token Lyapunov run (12 periods), the window still sees the
    transient of that band; the drift of the Poincaré samples says so and how long it needs.
    (With 20 periods per point whether the transient is still there depended on the last bits
    of the arithmetic, which differ between CPUs: numba compiles for the host.)"""
    p = sp.state_points(fmu_path, [(2400.0, "forward")], settle=2,
                        start_values=protocol,
                        lyapunov_options={"intervals": 2, "align": 0, "horizon": 5}).points[0]
    assert p.settled_periods["extra_for_transient"] > 0
    assert p.kind == "periodic"
    assert p.settled_periods["total"] == (2 + p.settled_periods["lyapunov"]
                                          + p.settled_periods["extra_for_transient"])


def test_state_points_reject_bad_input(protocol):
    with pytest.raises(ValueError, match="branch 'sideways'"):
        sp.state_points("unused.fmu", [(550.0, "sideways")], start_values=protocol)
    with pytest.raises(ValueError, match=r"must lie in \[200, 3000\]"):
        sp.state_points("unused.fmu", [(5000.0, "forward")], start_values=protocol)
    with pytest.raises(ValueError, match="periods = 5"):
        sp.state_points("unused.fmu", [(550.0, "forward")], periods=5, start_values=protocol)
    with pytest.raises(ValueError, match="mesh_phase_source"):
        sp.state_points("unused.fmu", [(550.0, "forward")],
                        start_values={**protocol, "mesh_phase_source": 1})


def test_short_bifurcation_has_one_value_per_periodic_point(fmu_path, protocol, tmp_path):
    result = bf.bifurcation(fmu_path, df=50.0, samples=10, workers=1, start_values=protocol,
                            f_min=500.0, f_max=600.0)
    assert [b.direction for b in result.branches] == list(bf.DIRECTIONS)
    for d in bf.DIRECTIONS:
        part = result.branch(d)
        assert sorted(part.f_mesh) == [500.0, 550.0, 600.0]
        assert all(len(x) == 10 for x in part.x1)
        assert part.period == [1, 1, 1]
        assert [bifurcation_analysis.distinct_values(x) for x in part.x1] == [1, 1, 1]
    assert result.grid["samples"] == 10 and result.grid["df"] == 50.0
    path = bifurcation_files.write_bifurcation(result, tmp_path)
    doc = json.loads(path.read_text())
    assert list(doc) == ["grid", "forward", "backward", "features"]
    assert doc["features"]["forward"]["period1_ends_hz"] is None
    assert (tmp_path / "bifurcation.png").stat().st_size > 0
    # the file reads back as the result it was written from
    assert bifurcation_files.read_bifurcation(path) == result


def test_nonlinear_cli_writes_its_json(fmu_path, tmp_path):
    code = cli.main(["nonlinear", "--fmu", str(fmu_path), "--no-default-points", "--freq", "550",
                               "--branch", "forward", "--periods", "20", "--intervals", "5",
                               "--no-progress", "-o", str(tmp_path)])
    assert code == 0
    doc = json.loads((tmp_path / "nonlinear.json").read_text())
    (p,) = doc["points"]
    for key in ("f_mesh", "branch", "kind", "period", "lyapunov_per_s", "lyapunov_per_period",
                "lyapunov_spread", "poincare_spread", "spectrum_peaks_hz", "figures"):
        assert key in p
    assert (p["f_mesh"], p["branch"], p["kind"]) == (550.0, "forward", "periodic")
    assert set(p["figures"]) == set(("time", "phase", "poincare", "spectrum"))
    for name in p["figures"].values():
        assert (tmp_path / name).stat().st_size > 0
    assert doc["settings"]["start_values"]["mesh_phase_source"] == 0
    assert doc["settings"]["start_values"]["phi0[3]"] > 0        # the protocol's imperfection


def test_bifurcation_cli_writes_its_json(fmu_path, tmp_path):
    code = cli.main(["bifurcation", "--fmu", str(fmu_path), "--fmin", "500", "--fmax", "550",
                                 "--df", "50", "--samples", "5", "--settle", "50",
                                 "--workers", "1", "--no-progress", "--no-figure",
                                 "-o", str(tmp_path)])
    assert code == 0
    doc = json.loads((tmp_path / "bifurcation.json").read_text())
    assert doc["forward"]["f_mesh"] == [500.0, 550.0]
    assert doc["backward"]["f_mesh"] == [550.0, 500.0]


@pytest.mark.parametrize("args, message", [
    (["--periods", "5"], "--periods 5"),
    (["--freq", "5000"], "--freq 5000"),
    (["--intervals", "1"], "--intervals 1"),
])
def test_nonlinear_cli_usage_errors(args, message, capsys, tmp_path):
    assert cli.main(["nonlinear", *args, "--no-progress", "-o", str(tmp_path)]) == 2
    assert message in capsys.readouterr().err


# ---- slow: the jump region -----------------------------------------------------------------------

@pytest.mark.slow
def test_1650_backward_is_chaotic(fmu_path, protocol):
    p = sp.state_points(fmu_path, [(1650.0, "backward")], start_values=protocol).points[0]
    assert p.kind == "chaotic" and p.period == 0
    assert p.lyapunov_per_s > nl.SIGMAS * p.lyapunov_spread
    assert p.lyapunov_per_s > p.classification["resolution_per_s"]
    # chaotic growth saturates at the attractor's size; the ceiling keeps it far below that
    assert p.lyapunov["d_max"] < 1e-2
    # broadband: less of the power in the peaks than any discrete spectrum
    assert p.classification["discrete_share"] < nl.DISCRETE_SHARE


@pytest.mark.slow
def test_bifurcation_diagram_agrees_with_the_state_point_analysis(fmu_path, protocol):
    result = bf.bifurcation(fmu_path, samples=50, workers=2, start_values=protocol)
    for part in result.branches:
        for f, x1, p in zip(part.f_mesh, part.x1, part.period):
            if p:   # a periodic point shows p distinct values of x1 (one per return)
                assert bifurcation_analysis.distinct_values(x1) <= p, (part.direction, f)
    # the first period-2 point of the backward sweep, reached the same way by the state point
    back = result.branch("backward")
    f2 = next(f for f, p in zip(back.f_mesh, back.period) if p == 2)
    point = sp.state_points(fmu_path, [(f2, "backward")], periods=50, start_values=protocol,
                            lyapunov_options={"intervals": 20}).points[0]
    assert (point.kind, point.period) == ("periodic", 2)
    assert point.lyapunov_per_s < 0
    assert min(point.spectrum_peaks_hz) == pytest.approx(f2 / 2, rel=1e-3)   # subharmonic
