"""The continuation engine: one FMU instance walked along a path of operating points.

    stops = frequency_path(frequencies(200, 3000, 10))
    with fmi.instance(fmu_path, start_values) as inst:
        for point in walk(inst, stops, settle=200, window=Window(record=100)):
            point.f_mesh, point.stats["Kd[1]"], point.poincare   # frozen, typed results

At each stop the walk sets the operating point (the mesh frequency and any other inputs or
tunable values of the stop), settles `settle` mesh periods in one communication step, and
then, if the stop records, runs a `Window`: the statistics restart at its start (stats_reset,
docs/model.md §5) and are read at its end, and outputs are sampled during it as the window's
sampling says:

* `Poincare(periods)`: the last `periods` mesh periods run as one-period steps, the outputs
  read after each, so the samples lie on the Poincaré section (the sweeps);
* `History(per_period)`: the whole window in `per_period` steps per mesh period, the outputs
  read after each (time histories for power flow and the nonlinear state of a point).

The motion continues from stop to stop in the same instance: a sweep is a walk over
frequencies, a parameter continuation a walk over another value at a fixed frequency. The
state can be kept at the end of each point (`keep_state`: the FMU's serialized state, to
continue from later in another instance; `keep_end`: the deltas and rates read from the
outputs, to start the reference solver there). Each point comes back as a frozen `Point`
which reads like the reference solver's `SweepPoint` (f_mesh, stats, poincare, final).

A stop that fails raises `StopFailed` naming its frequency; an experiment then raises
`PartialResult`, carrying what it finished before the failure and where it failed.

Why the two samplings step differently: a History window places its k-th communication point
at t0 + k·h, so that thousands of sub-steps accumulate no rounding in the model's time; a
Poincaré window chains each one-period step from the end of the previous one. The model
advances to the master's t + h (docs/model.md §5), so the two differ in the last bit of the
time, and a chaotic point amplifies that: each is kept as the experiments have always run it,
so their numbers stay reproducible.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Iterable, Iterator, Mapping, Optional, Sequence

import numpy as np

from harness import fmi
from harness.protocol import N_MESH, N_MODE, N_U, POINCARE, RECORD, U_NAMES, V_NAMES

# the window statistics a sweep row is made of (docs/model.md §5)
SWEEP_STATS = (
    tuple(f"rms_u[{i}]" for i in range(1, N_U + 1))
    + tuple(f"mean_u[{i}]" for i in range(1, N_U + 1))
    + tuple(f"Kd[{i}]" for i in range(1, N_MESH + 1))
    + tuple(f"sep_frac[{i}]" for i in range(1, N_MESH + 1))
    + tuple(f"impacts[{i}]" for i in range(1, N_MESH + 1))
    + tuple(f"mode_frac[{m}]" for m in range(N_MODE))
    + tuple(f"back_frac[{i}]" for i in range(1, N_MESH + 1))
)


class PartialResult(fmi.FMUError):
    """A walk (or a set of walks) failed; `done` holds what was finished before the failure,
    `where` says where it failed ({"direction": ..., "f_mesh": ...} or similar)."""

    def __init__(self, message: str, done: Sequence = (), where: Optional[Mapping] = None):
        super().__init__(message)
        self.done = list(done)
        self.where = dict(where or {})

    def __reduce__(self):   # picklable across worker processes, results included
        return (type(self), (str(self), self.done, self.where))


class StopFailed(fmi.FMUError):
    """The FMU failed at a stop of a walk: `f_mesh` [Hz] and `index` say which."""

    def __init__(self, message: str, f_mesh: float, index: int):
        super().__init__(message)
        self.f_mesh, self.index = f_mesh, index

    def __reduce__(self):
        return (type(self), (str(self), self.f_mesh, self.index))


def failed_at(exc: fmi.FMUError, f_default: float) -> float:
    """The mesh frequency a failure happened at: its stop's, else f_default (a failure
    before the walk, such as a start value the FMU refuses at instantiation)."""
    return exc.f_mesh if isinstance(exc, StopFailed) else f_default


# ---- what a walk visits and records -------------------------------------------------------

@dataclass(frozen=True)
class Stop:
    """One operating point of a path: the mesh frequency [Hz], other values set there (FMU
    names, SI), and whether a window is measured there."""

    f_mesh: float
    values: Mapping[str, Any] = field(default_factory=dict)
    measured: bool = True          # False: the walk only passes through


def frequency_path(freqs: Iterable[float], targets: Optional[Iterable[float]] = None
                   ) -> list[Stop]:
    """Stops at `freqs` in the order given; with `targets`, only those are measured."""
    wanted = None if targets is None else [float(t) for t in targets]
    return [Stop(float(f), {}, wanted is None or any(abs(f - t) <= 1e-9 for t in wanted))
            for f in freqs]


def parameter_path(name: str, values: Iterable[Any], f_mesh: float) -> list[Stop]:
    """Stops setting `name` to each of `values` in turn at a fixed mesh frequency."""
    return [Stop(float(f_mesh), {name: v}) for v in values]


@dataclass(frozen=True)
class Poincare:
    """Sample `names` once per mesh period over the last `periods` periods of the window."""

    periods: int = POINCARE
    names: tuple[str, ...] = tuple(U_NAMES)


@dataclass(frozen=True)
class History:
    """Sample `names` after each of `per_period` steps per mesh period over the window."""

    per_period: int = 20
    names: tuple[str, ...] = tuple(U_NAMES)


@dataclass(frozen=True)
class Window:
    """The recorded part of a point: `record` mesh periods, statistics `stats` read at its end
    (restarted at its start unless reset_stats is False), outputs sampled by `sampling`
    (default: the sweeps' Poincaré samples of the last min(20, record) periods)."""

    record: int = RECORD
    stats: tuple[str, ...] = SWEEP_STATS
    sampling: Optional[Poincare | History] = None
    reset_stats: bool = True

    def __post_init__(self):
        if int(self.record) != self.record or self.record < 1:
            raise ValueError(f"record = {self.record!r}: must be an integer >= 1 mesh periods")
        if self.sampling is None:
            object.__setattr__(self, "sampling", Poincare(min(POINCARE, int(self.record))))
        s = self.sampling
        if isinstance(s, Poincare) and (int(s.periods) != s.periods
                                        or not 0 <= s.periods <= self.record):
            raise ValueError(f"poincare = {s.periods!r}: must be an integer in [0, record = "
                             f"{self.record}] mesh periods")
        if isinstance(s, History) and (int(s.per_period) != s.per_period or s.per_period < 1):
            raise ValueError(f"samples per period = {s.per_period!r}: must be an integer >= 1")


# ---- what a walk gives back ---------------------------------------------------------------

@dataclass(frozen=True)
class SavedState:
    """An FMU state serialized by the FMU (fmi2SerializeFMUstate) and the time it was taken."""

    data: bytes
    time: float


@dataclass(frozen=True)
class EndState:
    """The motion at the end of a point as outputs: deltas u[1..7] [m], rates v[1..7] [m/s]."""

    time: float
    u: np.ndarray
    v: np.ndarray


@dataclass(frozen=True)
class Point:
    """One stop of a walk. For a stop that does not record: stats empty, no samples."""

    index: int                              # position on the path
    f_mesh: float                           # Hz
    values: Mapping[str, Any]               # the stop's other values
    recorded: bool
    stats: Mapping[str, Any]                # statistics outputs at the window's end
    samples: np.ndarray                     # (K, len(sampling.names)) sampled outputs
    times: np.ndarray                       # (K,) the samples' times [s]
    sample_names: tuple[str, ...] = ()
    t_start: float = math.nan               # the window's start and end [s]
    t_end: float = math.nan
    final: Optional[SavedState] = None      # with keep_state
    end: Optional[EndState] = None          # with keep_end

    @property
    def poincare(self) -> np.ndarray:
        """The sampled u[1..7] [m] (K x 7) of a Poincaré window, as reference points have."""
        return self.samples


# ---- the walk -----------------------------------------------------------------------------

def arrive(inst: fmi.Instance, stop: Stop, settle: int) -> None:
    """Set the stop's operating point and settle `settle` mesh periods in one step."""
    fmi.set_values(inst, {"f_mesh": stop.f_mesh, "stats_reset": False, **stop.values})
    if settle:
        fmi.do_step(inst, settle / stop.f_mesh)


def run_window(inst: fmi.Instance, f: float, window: Window
               ) -> tuple[dict, np.ndarray, np.ndarray, float]:
    """Run the window at mesh frequency f: (stats, samples, sample times, window start)."""
    t0 = inst.time
    if window.reset_stats:
        fmi.set_values(inst, {"stats_reset": True})
    if isinstance(window.sampling, History):
        samples, times = _history(inst, f, window)
    else:
        samples, times = _poincare(inst, f, window)
    stats = fmi.get_values(inst, list(window.stats)) if window.stats else {}
    return stats, samples, times, t0


def _poincare(inst: fmi.Instance, f: float, window: Window) -> tuple[np.ndarray, np.ndarray]:
    """The window as one step of the unsampled head, then one-period steps sampled."""
    n_sampled = window.sampling.periods
    head = window.record - n_sampled
    steps = ([head] if head else []) + [1] * n_sampled       # mesh periods per doStep
    names = list(window.sampling.names)
    samples, times = [], []
    for k, periods in enumerate(steps):
        fmi.do_step(inst, periods / f)
        if k == 0 and window.reset_stats:
            fmi.set_values(inst, {"stats_reset": False})
        if periods == 1 and k >= len(steps) - n_sampled:
            samples.append(list(fmi.get_values(inst, names).values()))
            times.append(inst.time)
    return _array(samples, len(names)), np.asarray(times, dtype=float)


def _history(inst: fmi.Instance, f: float, window: Window) -> tuple[np.ndarray, np.ndarray]:
    """The window in per_period steps per mesh period at t0 + k·h, sampled after each."""
    per_period = int(window.sampling.per_period)
    names = list(window.sampling.names)
    h = 1.0 / (f * per_period)
    n = int(window.record) * per_period
    t0 = inst.time
    samples, times = np.empty((n, len(names))), np.empty(n)
    for k in range(n):
        inst.time = t0 + k * h          # no rounding accumulated over the steps
        fmi.do_step(inst, h)
        if k == 0 and window.reset_stats:
            fmi.set_values(inst, {"stats_reset": False})
        times[k] = t0 + (k + 1) * h
        samples[k] = list(fmi.get_values(inst, names).values())
    inst.time = t0 + n * h
    return samples, times


def _array(rows: list, width: int) -> np.ndarray:
    return np.asarray(rows, dtype=float) if rows else np.zeros((0, width))


def save_state(inst: fmi.Instance) -> SavedState:
    """The instance's state now, serialized (the FMU's state handle is freed again)."""
    state = fmi.get_state(inst)
    try:
        return SavedState(fmi.serialize_state(inst, state), inst.time)
    finally:
        fmi.free_state(inst, state)


def restore_state(inst: fmi.Instance, saved: SavedState) -> None:
    """Continue `inst` from a state saved by save_state (in this or another instance)."""
    state = fmi.deserialize_state(inst, saved.data, saved.time)
    fmi.set_state(inst, state)
    fmi.free_state(inst, state)


def end_state(inst: fmi.Instance) -> EndState:
    """The deltas and rates the FMU outputs now."""
    values = fmi.get_values(inst, list(U_NAMES) + list(V_NAMES))
    return EndState(float(inst.time), np.array([values[n] for n in U_NAMES], dtype=float),
                    np.array([values[n] for n in V_NAMES], dtype=float))


def walk(inst: fmi.Instance, stops: Sequence[Stop], settle: int,
         window: Optional[Window] = None, keep_state: bool = False,
         keep_end: bool = False) -> Iterator[Point]:
    """Visit `stops` in order in one instance, yielding a Point after each.

    Without a window no stop records (a continuation that only arrives, as the approach to an
    operating point; the caller may run its own measurement on `inst` before asking for the
    next point). The caller may stop early. An FMU failure at a stop raises StopFailed,
    which names the stop's frequency.
    """
    if int(settle) != settle or settle < 0:
        raise ValueError(f"settle = {settle!r}: must be an integer >= 0 mesh periods")
    for i, stop in enumerate(stops):
        if not (math.isfinite(stop.f_mesh) and stop.f_mesh > 0):
            raise ValueError(f"f_mesh = {stop.f_mesh!r} Hz at stop {i}: must be positive")
        try:
            point = _visit(inst, i, stop, settle, window, keep_state, keep_end)
        except fmi.FMUError as exc:
            raise StopFailed(str(exc), stop.f_mesh, i) from None
        yield point


def _visit(inst, i: int, stop: Stop, settle: int, window: Optional[Window], keep_state: bool,
           keep_end: bool) -> Point:
    arrive(inst, stop, settle)
    recorded = window is not None and stop.measured
    if recorded:
        stats, samples, times, t0 = run_window(inst, stop.f_mesh, window)
        names = tuple(window.sampling.names)
    else:
        stats, samples, times, t0, names = {}, np.zeros((0, 0)), np.zeros(0), inst.time, ()
    return Point(i, stop.f_mesh, dict(stop.values), recorded, stats, samples, times, names,
                 t0, inst.time, save_state(inst) if keep_state else None,
                 end_state(inst) if keep_end else None)
