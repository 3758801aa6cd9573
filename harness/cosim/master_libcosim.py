"""The libcosim master (DNV's Open Simulation Platform) through libcosimpy, reading the OSP
system structure.

libcosim keeps time in integer nanoseconds and steps every slave by the base step (fixed-step
algorithm), copying connections after each step and during initialization, like our fmpy loop.
A time-series observer of the recorded variables reads the gear at the end of each window.
Every FMU call is made on the calling thread unless libcosim's worker pool is asked for
(harness.cosim.master_threads says why and how). libcosim's own log is set to
warnings: at its default (debug) level it costs 60 % more wall time (measured by hand, 3.4
against 2.1 s per simulated second).
"""
from __future__ import annotations

from pathlib import Path
from typing import Callable, Mapping, Optional

import numpy as np

from harness import fmi
from harness.cosim import master_threads
from harness.cosim.recording import CosimResult, WindowProgress, Timing, columns, reads, window_steps
from harness.cosim.system import System

OSP_FILE = "OspSystemStructure.xml"


def run(system: System, osp_folder: str | Path, fmus: Mapping[str, str | Path],
        on_window: Optional[Callable[[int, int], None]] = None,
        threads: str = master_threads.DEFAULT) -> CosimResult:
    """Run OSP_FOLDER/OspSystemStructure.xml (written from `system` by write_osp); `fmus`
    ({component: FMU}) give the value references (libcosim addresses variables by
    reference). `threads`: "calling" (libcosim's pool gets no worker: every FMU call is made
    on this thread) or "pool" (libcosim's default); harness.cosim.master_threads."""
    execution_module, enums, cosim_log, observers = master_threads.import_libcosimpy()
    CosimVariableType = enums.CosimVariableType

    cosim_log.log_output_level(cosim_log.CosimLogLevel.WARNING)
    n_window = window_steps(system)
    n_windows = system.steps // n_window
    with master_threads.calling_thread_libcosim(threads) as outcome:
        execution = execution_module.CosimExecution.from_osp_config_file(
            osp_path=str(Path(osp_folder)))
    # A time-series observer of the recorded variables only: a last-value observer exposes
    # every variable of every slave, which libcosim then reads after every step (the gear's
    # 170 values through pythonfmu). Measured back to back on the hold scenario: 6.7-7.2 s
    # per simulated second against 9.6-9.8 with a last-value observer.
    observer = observers.CosimObserver.create_time_series(buffer_size=2 * n_window)
    execution.add_observer(observer=observer)
    described = {}                    # component -> its variables by name, parsed once
    where = []                        # per column: (slave index, value reference)
    for component, name in reads(system):
        if component not in described:
            described[component] = fmi.variables_by_name(
                fmi.model_description(fmus[component], validate=False))
        where.append((_slave_index(execution, component),
                      described[component][name].valueReference))
    for i, vr in sorted(set(where)):
        observer.start_time_series(slave_index=i, value_reference=vr,
                                   variable_type=CosimVariableType.REAL)
    rows = np.empty((n_windows, len(columns())))
    progress = WindowProgress(n_windows, on_window)
    step_ns = int(round(system.step * 1e9))
    for w in range(n_windows):
        if not execution.step(step_count=n_window):
            raise fmi.FMUError(f"libcosim: a step of the window ending at "
                               f"{(w + 1) * n_window * system.step!r} s failed")
        rows[w, 0] = (w + 1) * n_window * step_ns / 1e9
        end = (w + 1) * n_window          # libcosim's step number at the window's end
        rows[w, 1:] = [_sample(observer, i, vr, end) for i, vr in where]
        progress.window()
    timing = Timing(total=progress.elapsed(), note="libcosim does not report time per slave",
                    threads=outcome.describe("libcosim's worker pool"))
    return CosimResult("libcosim", system.name, system.scenario, system.step, system.window,
                       n_windows * n_window * system.step, rows, timing)


def _sample(observer, slave: int, vr: int, step: int) -> float:
    # libcosimpy returns (time points [ns], step numbers, values)
    _, steps, values = observer.time_series_real_samples(slave_index=slave, value_reference=vr,
                                                         from_step=step, sample_count=1)
    if list(steps) != [step]:
        raise fmi.FMUError(f"libcosim: no sample of slave {slave}, variable {vr} at step {step} "
                           f"(got steps {list(steps)})")
    return values[0]


def _slave_index(execution, name: str) -> int:
    for info in execution.slave_infos():
        got = info.name.decode() if isinstance(info.name, bytes) else info.name
        if got == name:
            return info.index
    raise fmi.FMUError(f"libcosim: no slave named {name!r} in the OSP system structure")
