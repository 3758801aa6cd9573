"""What a co-simulation run records, the same for every master: one row per statistics window.

At the end of each window (a communication point that is a multiple of the window; the clock
component restarts the gear's statistics at the step that follows) a master reads

- instantaneous values: the speeds, the torques the gear received, its mesh frequency;
- the gear's window statistics: F_max, sep_frac and Kd of the four meshes, which cover exactly
  the window just finished (integrated over every internal step, not sampled).

`columns()` names the row; `reads(system)` says where each value comes from as
(component, variable). Every master fills the same rows, so their results compare column by
column.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Callable, Optional

import numpy as np

from harness.cosim.system import CROSSGEARTRAIN, System

MESHES = (1, 2, 3, 4)
# CSV column -> the gear's variable (instantaneous at the window's end)
GEAR_VALUES = {"w_in": "w_in", "w_out1": "w_out1", "w_out2": "w_out2", "tau_in": "tau_in",
               "tau_load1": "tau_load1", "tau_load2": "tau_load2", "f_mesh": "mesh_freq"}
# CSV column -> the gear's window statistic
GEAR_STATISTICS = {**{f"F_max{i}": f"F_max[{i}]" for i in MESHES},
                   **{f"sep{i}": f"sep_frac[{i}]" for i in MESHES},
                   **{f"Kd{i}": f"Kd[{i}]" for i in MESHES},
                   # window means of the shaft powers (integrated by the gear over every
                   # internal step): the energy balance of the run
                   "P_in_mean": "P_mean_in", "P_out1_mean": "P_mean_out1",
                   "P_out2_mean": "P_mean_out2"}
MASTERS = ("fmpy", "libcosim", "ecos")


def columns() -> list[str]:
    return ["time", *GEAR_VALUES, *GEAR_STATISTICS]


def gear_name(system: System) -> str:
    """The CrossGearTrain component (the first, if there were several)."""
    for c in system.components:
        if c.kind == CROSSGEARTRAIN:
            return c.name
    raise ValueError(f"system {system.name}: no CrossGearTrain component")


def reads(system: System) -> list[tuple[str, str]]:
    """(component, variable) of every column after time, in column order (all Real).

    A gear input fed by a connection is read at its source (the governor's tau for tau_in):
    masters differ in when they copy connections relative to their observers (libcosim's
    last-value observer sees the input the step just used, our loop the one the next step
    will use), while an output at a communication point means the same under all three."""
    gear = gear_name(system)
    feeds = {c.target_variable: (c.source_component, c.source_variable)
             for c in system.connections if c.target_component == gear}
    return [feeds.get(v, (gear, v)) for v in (*GEAR_VALUES.values(), *GEAR_STATISTICS.values())]


def window_steps(system: System) -> int:
    """Communication steps per window; the window must hold a whole number of steps."""
    n = round(system.window / system.step)
    if n < 1 or abs(n * system.step - system.window) > 1e-9 * system.window:
        raise ValueError(f"system {system.name}: the window {system.window!r} s is not a "
                         f"whole number of communication steps of {system.step!r} s")
    return n


@dataclass
class Timing:
    """Wall seconds by where they went; `master` is everything outside the FMUs' doStep."""
    total: float = 0.0
    do_step: dict = field(default_factory=dict)    # component -> seconds inside doStep
    note: str = ""
    threads: str = "the calling thread"            # where the master called the FMUs

    @property
    def master(self) -> float:
        return self.total - sum(self.do_step.values())


@dataclass
class CosimResult:
    master: str
    system: str
    scenario: str
    step: float
    window: float
    duration: float
    rows: np.ndarray              # (windows, len(columns()))
    timing: Timing

    @property
    def columns(self) -> list[str]:
        return columns()

    def column(self, name: str) -> np.ndarray:
        return self.rows[:, self.columns.index(name)]

    @property
    def wall_per_simulated_second(self) -> float:
        return self.timing.total / self.duration


class WindowProgress:
    """Calls on_window(done, total) after each window; times the run."""

    def __init__(self, total: int, on_window: Optional[Callable[[int, int], None]]):
        self.total, self.done = total, 0
        self.on_window = on_window
        self.start = time.perf_counter()

    def window(self) -> None:
        self.done += 1
        if self.on_window is not None:
            self.on_window(self.done, self.total)

    def elapsed(self) -> float:
        return time.perf_counter() - self.start
