"""The nonlinear state of operating points, through the FMU: a plain functional API.

    result = state_points("out/CrossGearTrain.fmu", [(550.0, "forward"), (1650.0, "backward")],
                          start_values=protocol_set)
    result.point(550.0, "forward").kind      # NonlinearResult of StatePoint

A point is reached as the sweeps reach it, by the engine's walk along
experiments/powerflow.py approach() (forward from 200 Hz, backward from 3000 Hz, 10 Hz steps,
`settle` mesh periods at every continuation point; mesh_phase_source = 0, so one mesh period is
exactly 1/f_mesh). At the point, in one FMU instance A that carries on along the branch:

1. the largest Lyapunov exponent: a second instance B is re-seeded from A's state (FMI state
   serialization across instances) at the start of every interval and perturbed by a short
   pulse of tau_load1 (which also breaks the A/C symmetry) while A runs the same sub-step
   unperturbed; the separation of B from A in the normalized (x, x') space of δ1..δ7 is read
   once per mesh period (harness/analysis/nonlinear.py lyapunov_intervals). A itself is never
   perturbed, so this is also further settling of A;
2. the time history: `periods` mesh periods in steps of 1/`samples` mesh period (u, v, F_mesh,
   contact), whose every samples-th point lies on the Poincaré section (mesh phase ≡ phi0);
3. classification (harness/analysis/nonlinear.py classify). A stable orbit whose Poincaré samples do
   not repeat yet ("unsettled": λ < 0 but no period within poincare.X_TOL) is settled longer,
   for as long as its measured decay rate says the transient needs (up to `max_extra_settle`
   mesh periods), and recorded again.

Files and figures: harness/output/nonlinear_files.py.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, Callable, Mapping, Optional, Sequence

import numpy as np

from harness import engine, fmi
from harness.jsondata import in_memory
from harness.analysis import nonlinear as nl
from harness.analysis import poincare as pc
from harness.experiments.powerflow import BRANCHES, approach, branch_failed, stops
from harness.progress import counter_bar
from harness.protocol import (B_C, CONTACT_NAMES, DF, F_MAX, F_MIN, F_NAMES,
                              PROTOCOL_SET, SETTLE, U_NAMES, V_NAMES, omega_n)

POINTS = ((550.0, "forward"), (1650.0, "forward"), (1650.0, "backward"))  # paper's points
PERIODS = 200            # mesh periods recorded: 200 Poincaré samples, spectrum resolution f/200
SAMPLES = 32             # communication steps per mesh period: resolves up to the 16th harmonic
MAX_EXTRA_SETTLE = 5000  # mesh periods an unsettled stable orbit may be settled longer

# Lyapunov estimate (harness/analysis/nonlinear.py lyapunov_intervals), separations in x units (b_c):
D_KICK = 1e-5            # separation the pulse kick_tau is made for (scaled linearly to the
                         # targets lyapunov_intervals asks for, 1e-6 .. 1e-4)
FLOOR = 1e-7             # the integrator keeps each trajectory to atol + rtol|δ| ≈ 3e-8 b_c per
                         # step: below ~3x that, A and B could differ by integration error
CEILING = 1e-3           # the nonlinearity (backlash, contact times) acts on the scale b_c: at
                         # 1e-3 b_c the separation's growth is linear to ~0.1 %
ALIGN = 10               # mesh periods before measuring: at 550 Hz the next-faster linear mode
                         # (-193 vs -94 1/s) falls another e^-1.8 behind the least damped one
HORIZON = 200            # mesh periods measured at most per interval (λ ≈ 0: neither limit hit)
INTERVALS = 100          # re-seeded intervals: at 1650 Hz backward ±7 % (1 standard error)
KICK_STEPS = 16          # the pulse lasts 1/16 mesh period: short beside every mode's period

HISTORY_NAMES = U_NAMES + V_NAMES + F_NAMES + CONTACT_NAMES
INPUT_NAMES = ["tau_in", "tau_load1", "tau_load2", "f_mesh"]
PARAM_NAMES = (["beta", "r_a", "r_b", "r_c", "zeta_mesh", "zeta_twist"]
               + [f"J_{h}" for h in ("a1", "a2", "b1", "b2", "c1", "c2")]
               + [f"k_mean[{i}]" for i in range(1, 5)] + [f"k_twist[{j}]" for j in range(1, 4)]
               + [f"b[{i}]" for i in range(1, 5)])

OnStatePoint = Callable[[str, float, str], None]     # (branch, f_mesh, stage)


# ---- the result ---------------------------------------------------------------------------------

@dataclass(frozen=True, kw_only=True)
class StatePoint:
    """The nonlinear state of one operating point on one branch. The fields are
    nonlinear.json's keys, in its order; x = δ/b_c, x' = δ̇/(b_c ω_n) (per DOF lists)."""

    f_mesh: float                        # Hz
    branch: str                          # forward | backward
    kind: str                            # periodic | unsettled | chaotic | quasi-periodic | ...
    period: int                          # Poincaré period (0: none)
    lyapunov_per_s: float                # largest Lyapunov exponent [1/s]
    lyapunov_per_period: float
    lyapunov_spread: float               # its standard error [1/s]
    poincare_spread: float               # largest range of an x_i over the Poincaré samples
    spectrum_peaks_hz: list              # strongest first
    figures: dict = field(default_factory=dict)   # {kind: PNG name} once drawn
    classification: dict                 # reason, return_error, best_period, evidence, ...
    lyapunov: dict                       # the estimate's record (intervals, pulse, limits)
    spectrum: dict                       # signal, peaks [[Hz, amplitude]], resolution
    x: dict                              # {"mean", "std", "min", "max"} of x over the window
    contact_share: dict                  # {"drive", "separated", "back"}: per mesh
    settled_periods: dict                # mesh periods at the point before the window
    window: dict                         # periods, samples_per_period, t_start, t_end
    seconds: dict                        # wall time of each part
    linear_modes: dict                   # {"rate_per_s", "freq_hz"} of the linearized model
    backlash_x: list                     # b_i / b_c, meshes 1..4
    history: Optional[dict] = in_memory()  # t, F, contact, x, xd, Poincaré samples, spectrum


@dataclass(frozen=True)
class NonlinearResult:
    """The state points, in the order asked for, and the settings their caller records with
    them (written to and read from nonlinear.json)."""

    points: tuple[StatePoint, ...]
    settings: Mapping[str, Any] = field(default_factory=dict)

    def point(self, f_mesh: float, branch: str) -> Optional[StatePoint]:
        """The point at f_mesh (to rounding) on branch, or None."""
        return next((p for p in self.points
                     if math.isclose(p.f_mesh, f_mesh) and p.branch == branch), None)


# ---- the model's scales ------------------------------------------------------------------------

def _scales(inst: fmi.Instance) -> dict:
    """ω_n, the linear modes (nl.linear_modes) and the model parameters, read from the FMU."""
    params = fmi.get_values(inst, PARAM_NAMES)
    modes = nl.linear_modes(params)
    return {"omega_n": omega_n(params), "decay": modes.real, "modes": modes,
            "params": params}


def kick_torque(params: Mapping[str, float], omega_n: float, f: float,
                d_kick: float = D_KICK, kick_steps: int = KICK_STEPS) -> float:
    """tau_load1 pulse [N.m] over 1/kick_steps mesh period that separates the normalized
    states by about d_kick: the impulse changes a1's base-circle speed by Δτ·h/(r_a·m_a1),
    which moves δ̇1 by cosβ and δ̇5 by 1 times that, in units of b_c·ω_n."""
    h = 1.0 / (f * kick_steps)
    gain = math.sqrt(1.0 + math.cos(params["beta"]) ** 2)
    return d_kick * B_C * omega_n * params["J_a1"] / (params["r_a"] * h * gain)


def normalized_state(inst: fmi.Instance, omega_n: float) -> np.ndarray:
    """(x1..x7, x'1..x'7) of the instance now."""
    values = fmi.get_values(inst, U_NAMES + V_NAMES)
    x, xd = nl.normalize([values[n] for n in U_NAMES], [values[n] for n in V_NAMES], B_C,
                         omega_n)
    return np.concatenate([x, xd])


# ---- Lyapunov: reference A, re-seeded copy B ----------------------------------------------------

def _pair(a: fmi.Instance, b: fmi.Instance, f: float, omega_n: float, kick_tau: float,
          kick_steps: int):
    """(reseed, advance) for nl.lyapunov_intervals on the instance pair at f [Hz];
    kick_tau [N.m] is the pulse that separates the pair by about D_KICK."""
    period = 1.0 / f
    h_kick = period / kick_steps

    def both(h):
        fmi.do_step(a, h)
        fmi.do_step(b, h)

    def distance():
        return nl.separation(normalized_state(a, omega_n), normalized_state(b, omega_n))

    def reseed(d_target):
        state = fmi.get_state(a)
        data = fmi.serialize_state(a, state)
        fmi.free_state(a, state)
        copy = fmi.deserialize_state(b, data, a.time)
        fmi.set_state(b, copy)
        fmi.free_state(b, copy)
        inputs = fmi.get_values(a, INPUT_NAMES)   # inputs are set values, not state: copy them
        # the response is linear in the pulse: scale the pulse made for D_KICK to d_target
        pulse = kick_tau * d_target / D_KICK
        fmi.set_values(b, {**inputs, "tau_load1": inputs["tau_load1"] + pulse})
        both(h_kick)
        fmi.set_values(b, {"tau_load1": inputs["tau_load1"]})
        d = distance()
        both(period - h_kick)      # finish the period: samples stay on the Poincaré section
        return d

    def advance():
        both(period)
        return period, distance()

    return reseed, advance


def lyapunov(a: fmi.Instance, b: fmi.Instance, f: float, scales: Mapping[str, Any],
             intervals: int = INTERVALS, align: int = ALIGN, horizon: int = HORIZON,
             floor: float = FLOOR, ceiling: float = CEILING,
             kick_steps: int = KICK_STEPS) -> dict:
    """The largest Lyapunov exponent at the current state of A (f_mesh = f, on the section).

    Returns nl.lyapunov_estimate's dict plus per_period, the pulse and the limits used, and
    the least damped linear rate for comparison. A advances by the intervals' periods.
    """
    tau = kick_torque(scales["params"], scales["omega_n"], f, D_KICK, kick_steps)
    reseed, advance = _pair(a, b, f, scales["omega_n"], tau, kick_steps)
    runs = nl.lyapunov_intervals(reseed, advance, intervals, align, horizon, floor, ceiling)
    est = nl.lyapunov_estimate(runs)
    est.update({"per_period": est["per_s"] / f, "kick_tau": tau, "kick_steps": kick_steps,
                "floor": floor, "ceiling": ceiling, "align": align,
                "horizon": horizon, "periods_run": int(sum(1 + align + r.steps for r in runs)),
                "linear_decay_per_s": float(scales["decay"][0]),
                "growth_per_interval": [r.log_growth for r in runs],
                "periods_per_interval": [r.steps for r in runs]})
    return est


# ---- the time history ---------------------------------------------------------------------------

def record_history(inst: fmi.Instance, f: float, periods: int = PERIODS,
                   samples: int = SAMPLES) -> dict:
    """`periods` mesh periods in steps of 1/samples period (engine.History, statistics not
    restarted): arrays t [s], u, v (n x 7, SI), F (n x 4) [N], contact (n x 4) after each
    step. Row samples·k − 1 ends period k: those rows are the Poincaré samples (the record
    starts on the section)."""
    window = engine.Window(int(periods), (), engine.History(int(samples), tuple(HISTORY_NAMES)),
                           reset_stats=False)
    _, hist, t, _ = engine.run_window(inst, f, window)
    return {"t": t, "u": hist[:, :7], "v": hist[:, 7:14], "F": hist[:, 14:18],
            "contact": hist[:, 18:22].astype(int), "samples": int(samples)}


def analyse(history: Mapping[str, Any], f: float, scales: Mapping[str, Any],
            lyap: Mapping[str, Any]) -> tuple[nl.Classification, dict]:
    """Classification and the derived arrays (normalized history, Poincaré samples, spectrum)."""
    x, xd = nl.normalize(history["u"], history["v"], B_C, scales["omega_n"])
    s = history["samples"]
    px, pxd = x[s - 1::s], xd[s - 1::s]
    freqs, amp = nl.amplitude_spectrum(x[:, 0], f * s)
    share = nl.discrete_share(amp)
    c = nl.classify(px, lyap["per_s"], lyap["stderr_per_s"], f, share,
                    nl.resolution_per_s(f, lyap["horizon"]), abs(scales["decay"][0]))
    return c, {"x": x, "xd": xd, "poincare_x": px, "poincare_xd": pxd, "freq": freqs,
               "amp": amp}


# ---- one point ----------------------------------------------------------------------------------

def measure_point(a: fmi.Instance, b: fmi.Instance, f: float, branch: str,
                  scales: Mapping[str, Any], periods: int = PERIODS, samples: int = SAMPLES,
                  max_extra_settle: int = MAX_EXTRA_SETTLE,
                  lyapunov_options: Optional[Mapping[str, Any]] = None,
                  progress: Optional[OnStatePoint] = None,
                  settled: int = SETTLE) -> StatePoint:
    """The point at A's current state at f, `settled` mesh periods after arriving."""
    seconds = {}
    started = time.perf_counter()
    if progress is not None:
        progress(branch, f, "lyapunov")
    lyap = lyapunov(a, b, f, scales, **(lyapunov_options or {}))
    seconds["lyapunov"] = time.perf_counter() - started
    before = {"on_arrival": int(settled), "lyapunov": lyap["periods_run"]}
    extra = 0
    while True:
        if progress is not None:
            progress(branch, f, "record")
        started = time.perf_counter()
        history = record_history(a, f, periods, samples)
        c, derived = analyse(history, f, scales, lyap)
        seconds["record"] = seconds.get("record", 0.0) + time.perf_counter() - started
        need = nl.settle_periods_needed(c.return_error, c.transient_rate_per_period)
        if c.kind != "unsettled" or extra + periods + need > max_extra_settle:
            break
        # the window itself settled `periods` more; run the rest of what the decay needs
        more = max(int(math.ceil(need)) - periods, 0)
        if more:
            fmi.do_step(a, more / f)
        extra += periods + more
    before.update({"extra_for_transient": extra, "total": sum(before.values()) + extra})
    return _state_point(f, branch, c, lyap, history, derived, before, seconds, scales)


def _state_point(f, branch, c: nl.Classification, lyap, history, derived, before,
                 seconds, scales) -> StatePoint:
    px = derived["poincare_x"]
    peaks = nl.spectrum_peaks(derived["freq"], derived["amp"])
    contact, x = history["contact"], derived["x"]
    return StatePoint(
        f_mesh=float(f), branch=branch, kind=c.kind, period=int(c.period),
        lyapunov_per_s=c.lyapunov_per_s, lyapunov_per_period=c.lyapunov_per_period,
        lyapunov_spread=c.lyapunov_stderr_per_s, poincare_spread=pc.spread(px),
        spectrum_peaks_hz=[p for p, _ in peaks],
        classification={"reason": c.reason, "return_error": c.return_error,
                        "best_period": c.best_period, "discrete_share": c.discrete_share,
                        **c.evidence},
        lyapunov={k: v for k, v in lyap.items()},
        spectrum={"signal": "x1", "peaks": [[p, a] for p, a in peaks],
                  "resolution_hz": float(derived["freq"][1]),
                  "discrete_share": c.discrete_share},
        x={"mean": x.mean(axis=0).tolist(), "std": x.std(axis=0).tolist(),
           "min": x.min(axis=0).tolist(), "max": x.max(axis=0).tolist()},
        contact_share={"drive": (contact == 1).mean(axis=0).tolist(),
                       "separated": (contact == 0).mean(axis=0).tolist(),
                       "back": (contact == -1).mean(axis=0).tolist()},
        settled_periods=before,
        window={"periods": int(len(px)), "samples_per_period": history["samples"],
                "t_start": float(history["t"][0] - (history["t"][1] - history["t"][0])),
                "t_end": float(history["t"][-1])},
        seconds=seconds,
        # the model's linear modes and backlash, beside the point for its figures and checks
        linear_modes={"rate_per_s": scales["modes"].real.tolist(),
                      "freq_hz": (scales["modes"].imag / (2 * math.pi)).tolist()},
        backlash_x=[scales["params"][f"b[{i}]"] / B_C for i in range(1, 5)],
        history={"t": history["t"], "F": history["F"], "contact": contact, **derived})


# ---- branches ------------------------------------------------------------------------------------

def _check(points, periods, samples, settle) -> list[tuple[float, str]]:
    for name, value, lo in (("periods", periods, pc.MIN_REPEATS * pc.P_MAX + 1),
                            ("samples", samples, 2), ("settle", settle, 0)):
        if int(value) != value or value < lo:
            raise ValueError(f"{name} = {value!r}: must be an integer >= {lo}")
    out = []
    for f, branch in points:
        if branch not in BRANCHES:
            raise ValueError(f"branch {branch!r} at {f!r} Hz: expected one of "
                             f"{', '.join(BRANCHES)}")
        if not (math.isfinite(float(f)) and F_MIN <= float(f) <= F_MAX):
            raise ValueError(f"operating point {f!r} Hz: must lie in [{F_MIN:g}, "
                             f"{F_MAX:g}] Hz, the range of the continuation")
        out.append((float(f), branch))
    if not out:
        raise ValueError("no operating points")
    return out


def _start_values(start_values: Optional[Mapping[str, Any]], f0: float) -> dict:
    values = {**PROTOCOL_SET, **(start_values or {})}
    if values.get("mesh_phase_source") != 0:
        raise ValueError(f"mesh_phase_source = {values.get('mesh_phase_source')!r}: the "
                         "continuation prescribes f_mesh, so it must be 0")
    for name in ("f_mesh", "stats_reset"):
        if name in (start_values or {}):
            raise ValueError(f"start value {name}: is driven by the continuation")
    values["f_mesh"] = f0
    return values


def run_branch(folder: str | Path, freqs: Sequence[float], branch: str,
               start_values: Optional[Mapping[str, Any]] = None, periods: int = PERIODS,
               samples: int = SAMPLES, settle: int = SETTLE, df: float = DF,
               max_extra_settle: int = MAX_EXTRA_SETTLE,
               lyapunov_options: Optional[Mapping[str, Any]] = None,
               progress: Optional[OnStatePoint] = None) -> list[StatePoint]:
    """The points `freqs` of one branch, in visiting order: two instances (A, B)."""
    path = approach(freqs, branch, df)
    values = _start_values(start_values, path[0][0])
    points: list[StatePoint] = []
    try:
        with fmi.instance(folder, values, instance_name=f"state-{branch}-A") as a, \
                fmi.instance(folder, values, instance_name=f"state-{branch}-B") as b:
            scales = _scales(a)
            started = time.perf_counter()
            for arrived in engine.walk(a, stops(path), settle):
                if progress is not None:
                    progress(branch, arrived.f_mesh, "continuation")
                if path[arrived.index][1]:
                    reach = time.perf_counter() - started
                    point = measure_point(a, b, arrived.f_mesh, branch, scales, periods,
                                          samples, max_extra_settle, lyapunov_options,
                                          progress, settle)
                    points.append(replace(point, seconds={**point.seconds,
                                                          "approach": reach}))
                    started = time.perf_counter()
    except fmi.FMUError as exc:
        raise branch_failed(exc, branch, path, points) from None
    return points


def state_points(fmu_path: str | Path, points: Sequence[tuple[float, str]] = POINTS,
                 periods: int = PERIODS, samples: int = SAMPLES,
                 start_values: Optional[Mapping[str, Any]] = None, settle: int = SETTLE,
                 df: float = DF, max_extra_settle: int = MAX_EXTRA_SETTLE,
                 lyapunov_options: Optional[Mapping[str, Any]] = None,
                 progress: Optional[OnStatePoint] | bool = None) -> NonlinearResult:
    """The nonlinear state of each (f_mesh [Hz], branch) point, in the order given (no
    settings: the caller records its own with dataclasses.replace).

    `start_values` are FMU start values and must include the study protocol's
    (models/studies.toml [protocol.set]: mesh_phase_source = 0 and the phi0[3] imperfection);
    f_mesh is driven here. Each branch runs in its own pair of instances, visiting its points
    in sweep order. `progress`: a callable (branch, f_mesh, stage) or True for a tqdm bar.
    """
    wanted = _check(points, periods, samples, settle)
    _start_values(start_values, F_MIN)
    report, bar = _progress(progress, wanted, df)
    done: list[StatePoint] = []
    try:
        path = Path(fmu_path)
        if path.is_dir():
            _branches(path, wanted, done, start_values, periods, samples, settle, df,
                      max_extra_settle, lyapunov_options, report)
        else:
            with fmi.extracted(path) as folder:
                _branches(folder, wanted, done, start_values, periods, samples, settle, df,
                          max_extra_settle, lyapunov_options, report)
    finally:
        if bar is not None:
            bar.close()
    by = {(p.f_mesh, p.branch): p for p in done}
    return NonlinearResult(tuple(by[key] for key in wanted))


def _branches(folder, wanted, done, *args) -> None:
    for branch in BRANCHES:
        freqs = [f for f, b in wanted if b == branch]
        if not freqs:
            continue
        try:
            done.extend(run_branch(folder, freqs, branch, *args))
        except engine.PartialResult as exc:
            raise engine.PartialResult(str(exc), done + exc.done, exc.where) from None


def _progress(progress, wanted, df):
    """(callable or None, tqdm bar or None) for state_points' `progress` argument."""
    if progress is True:
        total = sum(len(approach([f for f, b in wanted if b == br], br, df))
                    for br in BRANCHES if any(b == br for _, b in wanted))
        bar = counter_bar(True, "state points", total)

        def report(branch, f, stage):
            bar.set_postfix_str(f"{branch} {f:g} Hz {stage}", refresh=stage != "continuation")
            if stage == "continuation":
                bar.update(1)
        return report, bar
    return (progress or None), None
