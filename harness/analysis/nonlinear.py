"""The nonlinear state of a motion from its samples: pure analysis on arrays, no FMU.

    x, xd = normalize(u, v, b_c, omega_n)            # docs/model.md §6: x = δ/b_c, x' = δ̇/(b_c ω_n)
    f, amp = amplitude_spectrum(x[:, 0], fs)         # one-sided, Hann window, amplitudes
    peaks = spectrum_peaks(f, amp)                   # [(Hz, amplitude), ...] strongest first
    runs = lyapunov_intervals(reseed, advance)       # reseed(d), advance() -> (dt, d)
    lam = lyapunov_estimate(runs)                    # Σ ln(d1/d0) / Σ T and its error
    c = classify(poincare_x, lam["per_s"], lam["stderr_per_s"], f_mesh, discrete_share,
                 resolution_per_s(f_mesh, horizon))   # kind, period, evidence

The largest Lyapunov exponent is estimated from a reference trajectory and a perturbed copy
that is re-seeded from the reference at the start of every interval (the FMU cannot be handed a
state vector, so the classical rescaling of the separation is replaced by re-seeding). The
bookkeeping here does not know what the trajectories are: lyapunov_intervals drives two
callables, so the same estimator runs on an FMU pair (harness/experiments/state_point.py) and on a map
(the logistic map in the tests).

Classification (classify): periodic with period p if the Poincaré samples repeat with period p
(harness/analysis/poincare.py, the same test the sweeps use); otherwise the sign of the Lyapunov
exponent decides: clearly negative means the attractor is a stable periodic orbit whose
transient has not yet decayed in the window ("unsettled"; harness/experiments/state_point.py then settles
longer), clearly positive means chaotic, and an exponent indistinguishable from zero with a
discrete spectrum means quasi-periodic (a torus: motion along it neither grows nor decays).
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from typing import Callable, Mapping, Optional, Sequence

import numpy as np
from scipy import signal

from harness.analysis import poincare as pc
from harness.analysis.six_dof import six_dof

# "Clearly" positive or negative: beyond SIGMAS standard errors of the estimate (the interval
# estimates are averages of many independent intervals, close to normal: 3 sigma leaves ~0.1 %
# chance of calling a zero exponent non-zero).
SIGMAS = 3.0

# A spectrum is discrete (periodic or quasi-periodic) if nearly all its power sits in a few
# sharp peaks. With a Hann window a sinusoid's power lies within ±2 bins of its peak except
# for sidelobe leakage below 1e-4 of it; a broadband (chaotic) spectrum spreads its power over
# many bins. PEAKS peaks cover a torus's strongest combination tones m·f1 + n·f2.
PEAKS = 30
PEAK_HALF_WIDTH = 3            # bins either side of a peak counted as the peak's power
DISCRETE_SHARE = 0.99          # share of power in the peaks above which a spectrum is discrete

KINDS = ("periodic", "quasi-periodic", "chaotic", "unsettled", "undetermined")


# ---- normalization and separation ------------------------------------------------------------

def normalize(u, v, b_c: float, omega_n: float) -> tuple[np.ndarray, np.ndarray]:
    """x = δ/b_c and x' = δ̇/(b_c·ω_n) (docs/model.md §6: dimensionless time τ = ω_n·t)."""
    if not (b_c > 0 and omega_n > 0):
        raise ValueError(f"b_c = {b_c!r} m and omega_n = {omega_n!r} rad/s must be positive")
    return np.asarray(u, float) / b_c, np.asarray(v, float) / (b_c * omega_n)


def separation(state_a, state_b) -> float:
    """Euclidean distance of two normalized states (x and x' of the relative coordinates).

    The relative coordinates δ1..δ7 leave out the rigid-body rotation of the train, which has
    no restoring force (a perturbation of it never decays or grows exponentially) and with a
    prescribed mesh phase does not act back on the deflections.
    """
    return float(np.linalg.norm(np.asarray(state_a, float) - np.asarray(state_b, float)))


# ---- spectrum ------------------------------------------------------------------------------------

def amplitude_spectrum(x, fs: float) -> tuple[np.ndarray, np.ndarray]:
    """One-sided amplitude spectrum of x sampled at fs [Hz]: (frequencies [Hz], amplitudes).

    The mean is removed and a Hann window applied; amplitudes are scaled so a sinusoid of
    amplitude A on a bin shows A (the window's coherent gain, sum(w)/2, divided out).
    """
    x = np.asarray(x, float)
    if x.ndim != 1 or len(x) < 8:
        raise ValueError(f"spectrum: need a 1-D signal of at least 8 samples, got {x.shape}")
    if not (math.isfinite(fs) and fs > 0):
        raise ValueError(f"spectrum: sampling frequency fs = {fs!r} Hz must be positive")
    w = signal.windows.hann(len(x), sym=False)
    amp = 2.0 * np.abs(np.fft.rfft((x - x.mean()) * w)) / w.sum()
    return np.fft.rfftfreq(len(x), 1.0 / fs), amp


def spectrum_peaks(freqs, amp, max_peaks: int = 10, rel_height: float = 1e-2
                   ) -> list[tuple[float, float]]:
    """The strongest local maxima, at least rel_height of the largest: [(Hz, amplitude)].

    Peak frequencies are refined by a parabola through the log amplitudes of the three bins
    around the maximum (exact for a Gaussian main lobe, within ~1 % of a bin for Hann).
    """
    freqs, amp = np.asarray(freqs, float), np.asarray(amp, float)
    if amp.max(initial=0.0) <= 0:
        return []
    idx, _ = signal.find_peaks(amp, height=rel_height * amp.max())
    idx = idx[np.argsort(amp[idx])[::-1]][:max_peaks]
    df = freqs[1] - freqs[0]
    out = []
    for i in idx:
        a, b, c = np.log(np.maximum(amp[i - 1:i + 2], 1e-300))
        denom = a - 2 * b + c
        shift = 0.5 * (a - c) / denom if denom < 0 else 0.0
        out.append((float(freqs[i] + shift * df), float(amp[i])))
    return out


def discrete_share(amp, n_peaks: int = PEAKS, half_width: int = PEAK_HALF_WIDTH) -> float:
    """Share of the spectrum's power within ±half_width bins of its n_peaks largest peaks."""
    power = np.asarray(amp, float) ** 2
    total = power.sum()
    if total <= 0:
        return 1.0          # a constant signal: no broadband content at all
    idx, _ = signal.find_peaks(power)
    idx = idx[np.argsort(power[idx])[::-1]][:n_peaks]
    covered = np.zeros(len(power), bool)
    for i in idx:
        covered[max(i - half_width, 0):i + half_width + 1] = True
    return float(power[covered].sum() / total)


# ---- Lyapunov exponent from two trajectories ---------------------------------------------------

@dataclass
class Interval:
    """One re-seeded run of the perturbed trajectory beside the reference."""

    log_growth: float      # ln(d_end / d_start) over the measured part
    duration: float        # time of the measured part (same unit as advance's dt)
    steps: int             # sampling steps in the measured part
    d_kick: float          # separation right after the perturbation
    d_start: float         # after the alignment steps: start of the measured part
    d_end: float
    d_max: float           # largest separation seen (linear range check)
    ended: str             # "floor", "ceiling" or "horizon"
    half_log_growth: tuple = (0.0, 0.0)   # the measured part's two halves: ln growth ...
    half_duration: tuple = (0.0, 0.0)     # ... and time (equal rates: the growth is aligned)


def lyapunov_intervals(reseed: Callable[[float], float],
                       advance: Callable[[], tuple[float, float]],
                       intervals: int = 30, align: int = 10, horizon: int = 200,
                       floor: float = 1e-7, ceiling: float = 1e-3,
                       progress: Optional[Callable[[int, int], None]] = None
                       ) -> list[Interval]:
    """Run `intervals` re-seeded perturbations; the measured growth of each.

    reseed(d) copies the reference state into the perturbed trajectory, perturbs it by about
    d and returns the separation it made; advance() advances both by one sampling step and
    returns (dt, separation). The first `align` steps are not measured: a perturbation starts
    in a fixed direction, and its components along the faster-decaying directions must die
    out before the growth it shows is the largest exponent's. The measured part then runs
    until the separation leaves [floor, ceiling] (below floor numerical error of the
    trajectories would be measured, above ceiling the nonlinearity) or `horizon` steps have
    passed. The first perturbation is sqrt(floor·ceiling); later ones start a decade inside
    the end of the range the separation moves away from (floor·10 if it grew, ceiling/10 if
    it decayed), so each interval measures over as many decades as the range allows.
    """
    for name, n, lo in (("intervals", intervals, 1), ("align", align, 0), ("horizon", horizon, 1)):
        if int(n) != n or n < lo:
            raise ValueError(f"{name} = {n!r}: must be an integer >= {lo}")
    if not 0 < 100 * floor < ceiling:
        raise ValueError(f"floor = {floor!r}, ceiling = {ceiling!r}: need 0 < 100·floor < "
                         "ceiling (a decade inside each end)")
    runs, target = [], math.sqrt(floor * ceiling)
    for j in range(intervals):
        runs.append(_one_interval(reseed, advance, target, align, horizon, floor, ceiling))
        target = {"floor": ceiling / 10, "ceiling": floor * 10}.get(runs[-1].ended,
                                                                     math.sqrt(floor * ceiling))
        if progress is not None:
            progress(j + 1, intervals)
    return runs


def _one_interval(reseed, advance, target, align, horizon, floor, ceiling) -> Interval:
    d_kick = d = float(reseed(target))
    if not d_kick > 0:
        raise ValueError(f"the perturbation left the trajectories {d_kick!r} apart: it must "
                         "separate them (increase the perturbation)")
    d_max = d
    for _ in range(align):
        _, d = advance()
        d_max = max(d_max, d)
    d_start, ended = d, "horizon"
    if not floor <= d_start <= ceiling:
        # the separation already left the measurable range while aligning: this interval
        # cannot measure anything (d_start outside the range is noise or nonlinear)
        return Interval(0.0, 0.0, 0, d_kick, d_start, d_start, d_max,
                        "floor" if d_start < floor else "ceiling")
    times, seps = [0.0], [d_start]
    while len(seps) <= horizon:
        dt, d = advance()
        times.append(times[-1] + dt)
        seps.append(d)
        if d < floor or d > ceiling:
            ended = "floor" if d < floor else "ceiling"
            break
    mid = len(seps) // 2
    halves = (math.log(seps[mid] / d_start), math.log(d / seps[mid]))
    return Interval(math.log(d / d_start), times[-1], len(seps) - 1, d_kick, d_start, d,
                    max(d_max, max(seps)), ended, halves, (times[mid], times[-1] - times[mid]))


def lyapunov_estimate(runs: Sequence[Interval]) -> dict:
    """λ = Σ ln(d_end/d_start) / Σ T over the intervals, with its standard error.

    halves_per_s: the same ratio over the first and the second half of each measured part;
    they agree when the alignment steps sufficed (a periodic orbit repeats every interval
    exactly, so its standard error is zero and this is the check that is left).

    The error is the ratio estimator's: the scatter of the intervals' growth about λ·T,
    var(λ) = n/(n-1) Σ (l_j − λ T_j)² / (Σ T)². Intervals that measured nothing (left the
    range while aligning) are counted in "unmeasured" and left out.
    """
    used = [r for r in runs if r.duration > 0]
    n = len(used)
    logs = np.array([r.log_growth for r in used])
    times = np.array([r.duration for r in used])
    lam = logs.sum() / times.sum() if n else math.nan
    resid = logs - lam * times
    stderr = math.sqrt(n / (n - 1) * (resid ** 2).sum()) / times.sum() if n > 1 else math.inf
    halves = [_ratio([r.half_log_growth[i] for r in used], [r.half_duration[i] for r in used])
              for i in (0, 1)]
    return {"per_s": float(lam), "stderr_per_s": float(stderr),
            "std_per_s": float(np.std(logs / times, ddof=1)) if n > 1 else math.nan,
            "halves_per_s": halves,
            "intervals": n, "unmeasured": len(runs) - n, "duration": float(times.sum()),
            "d_kick_median": float(np.median([r.d_kick for r in runs])) if runs else math.nan,
            "d_max": float(max((r.d_max for r in runs), default=math.nan)),
            "ended": {k: sum(r.ended == k for r in runs) for k in ("floor", "ceiling", "horizon")}}


def _ratio(logs, times) -> float:
    return float(sum(logs) / sum(times)) if sum(times) > 0 else math.nan


# ---- the linearized model: the decay rate a stable orbit should show -----------------------------

def linear_modes(values: Mapping[str, float]) -> np.ndarray:
    """Eigenvalues s = rate + i·ω [1/s] of the elastic modes of docs/model.md §2 linearized about full
    contact with the mean stiffness, one per mode (ω >= 0), least damped first; the
    rigid-body mode is left out.

    `values` holds FMU names: beta, r_a r_b r_c, J_a1 … J_c2, k_mean[1..4], k_twist[1..3],
    zeta_mesh, zeta_twist. On a periodic orbit that stays in contact the largest Lyapunov
    exponent is the least damped Floquet exponent, close to the first rate.
    """
    model = six_dof(values)
    m, d, k, c = model.m, model.D, model.k, model.c
    stiff, damp = d.T @ np.diag(k) @ d, d.T @ np.diag(c) @ d
    inv_m = np.diag(1.0 / m)
    a = np.block([[np.zeros((6, 6)), np.eye(6)], [-inv_m @ stiff, -inv_m @ damp]])
    eig = np.linalg.eigvals(a)
    # the rigid-body mode is a double eigenvalue 0; an underdamped mode is a conjugate pair
    elastic = eig[(np.abs(eig) > 1e-6 * np.abs(eig).max()) & (eig.imag >= 0)]
    return elastic[np.argsort(-elastic.real)]


# ---- classification ------------------------------------------------------------------------------

@dataclass
class Classification:
    kind: str                         # one of KINDS
    period: int                       # mesh periods (periodic only; 0 otherwise)
    lyapunov_per_s: float
    lyapunov_per_period: float
    lyapunov_stderr_per_s: float
    return_error: float               # Poincaré mismatch at `period` (or the best p), x units
    best_period: int                  # smallest p whose return error is near the least one
    discrete_share: float             # spectrum power share in its peaks
    transient_rate_per_period: float  # decay of the unsettled transient (nan otherwise)
    reason: str
    evidence: dict = field(default_factory=dict)

    def as_dict(self) -> dict:
        return asdict(self)


def return_errors(x_samples, p_max: int = pc.P_MAX) -> dict[int, float]:
    """{p: poincare.return_error(samples, p)} for the periods the window can show."""
    s = pc.as_samples(x_samples)
    return {p: pc.return_error(s, p) for p in range(1, p_max + 1)
            if len(s) >= pc.MIN_REPEATS * p + 1}


def best_period(errors: Mapping[int, float]) -> int:
    """The smallest p whose return error is within a factor 2 of the least: every multiple of
    the true period returns as well as the period itself, the fundamental is the smallest."""
    least = min(errors.values())
    return min(p for p, e in errors.items() if e <= 2.0 * least)


def drift(x_samples, p: int) -> float:
    """Return error at p over the second half of the window divided by that over the first
    half: ≈ 1 for a motion that has settled on its attractor (a torus or a chaotic attractor
    fills the same set in both halves), e^{rate·K/2} for a transient decaying at `rate` per
    mesh period; nan if a half is too short to show p."""
    s = pc.as_samples(x_samples)
    first, second = s[:len(s) // 2], s[len(s) // 2:]
    if len(first) < pc.MIN_REPEATS * p + 1:
        return math.nan
    e1, e2 = pc.return_error(first, p), pc.return_error(second, p)
    return e2 / e1 if e1 > 0 else math.nan


def resolution_per_s(f_mesh: float, horizon: int) -> float:
    """The smallest |λ| [1/s] told from zero by intervals of `horizon` mesh periods: the rate
    that changes a separation by a decade within the horizon. Along a torus the separation
    wanders without a trend (measured at 2730 Hz forward: ln growth −3.8 .. +2.9 per
    interval, mean +0.6), so a smaller rate is indistinguishable from λ = 0."""
    return math.log(10.0) * f_mesh / horizon


DRIFT_SETTLED = 0.5    # drift below this: the samples' spread halves within K/2 periods


def classify(x_samples, lyapunov_per_s: float, lyapunov_stderr_per_s: float, f_mesh: float,
             share: float, resolution: float = 0.0, decay_scale: float = math.inf,
             tol: float = pc.X_TOL) -> Classification:
    """Kind of motion from its Poincaré samples (K x n, normalized), λ ± its error [1/s], the
    spectrum's discrete share, the λ resolution [1/s] (resolution_per_s) and the decay rate
    [1/s] a stable orbit typically shows (|least damped linear rate|). Rules:

    1. periodic: poincare.period finds p <= P_MAX; failing that, a longer period with at
       least three returns in the window (p <= (K - 1) / 3);
    2. chaotic: no period, λ > 0 beyond its error and the resolution;
    3. unsettled: no period, but λ < 0 beyond its error and the resolution (a stable orbit
       that the window caught before its transient died out), or the samples' spread
       shrinks by DRIFT_SETTLED from the first half of the window to the second (a transient
       too slow for λ to resolve, near a bifurcation);
    4. quasi-periodic: no period, λ ≈ 0 (within both), a discrete spectrum, and λ resolved
       to better than half of decay_scale (else a stable orbit's λ could hide in the error);
    5. undetermined: none of these.
    """
    if not (math.isfinite(f_mesh) and f_mesh > 0):
        raise ValueError(f"f_mesh = {f_mesh!r} Hz: must be positive")
    s = pc.as_samples(x_samples)
    errors = return_errors(s)
    if not errors:
        raise ValueError(f"classify: {len(s)} Poincaré samples cannot show even period 1 "
                         f"(need {pc.MIN_REPEATS + 1})")
    p = pc.period(s, tol) or pc.period(s, tol, p_max=(len(s) - 1) // (pc.MIN_REPEATS + 1))
    best = p or best_period(errors)
    lam, err = float(lyapunov_per_s), float(lyapunov_stderr_per_s)
    margin = max(SIGMAS * err, resolution) if math.isfinite(err) else math.inf
    ratio = drift(s, best)
    decaying = ratio < DRIFT_SETTLED
    rate = math.nan
    text = f"λ = {lam:.3g} ± {err:.2g} 1/s (resolution {resolution:.2g} 1/s)"
    if p:
        kind = "periodic"
        reason = f"Poincaré samples repeat with period {p} to {pc.return_error(s, p):.1e}"
        if lam > margin:
            reason += f"; but {text} > 0: inconsistent, an unstable orbit cannot be settled on"
    elif lam > margin:
        kind = "chaotic"
        reason = f"no period; {text} > 0"
    elif lam < -margin or decaying:
        kind = "unsettled"
        rate = lam / f_mesh if lam < -margin else 2.0 * math.log(ratio) / len(s)
        reason = (f"{text}, drift {ratio:.2g}: a stable motion whose transient has not died "
                  f"out (best period {best}: {errors[best]:.1e} > {tol:g})")
    elif math.isfinite(lam) and share >= DISCRETE_SHARE and margin < 0.5 * decay_scale:
        kind = "quasi-periodic"
        reason = (f"no period; {text} ≈ 0, drift {ratio:.2g}, and a discrete spectrum "
                  f"({share:.4f} of the power in {PEAKS} peaks)")
    else:
        kind = "undetermined"
        reason = (f"no period; {text} not clearly non-zero, {share:.4f} of the spectrum's "
                  f"power in {PEAKS} peaks (discrete: >= {DISCRETE_SHARE}), λ error against "
                  f"half the decay scale {0.5 * decay_scale:.3g} 1/s")
    return Classification(kind, p, lam, lam / f_mesh, err,
                          pc.return_error(s, p) if p else errors[best], best, float(share),
                          rate, reason,
                          {"return_errors": {str(k): v for k, v in errors.items()},
                           "drift": ratio, "resolution_per_s": resolution,
                           "decay_scale_per_s": decay_scale, "tol": tol,
                           "sigmas": SIGMAS, "discrete_threshold": DISCRETE_SHARE})


def settle_periods_needed(return_error: float, rate_per_period: float,
                          tol: float = pc.X_TOL, margin: float = 1.5) -> float:
    """Mesh periods for a transient of size `return_error` decaying at the (negative) rate
    to fall below tol, times `margin` (the decay rate is an estimate); inf if not decaying."""
    if not rate_per_period < 0:
        return math.inf
    if return_error <= tol:
        return 0.0
    return margin * math.log(return_error / tol) / -rate_per_period
