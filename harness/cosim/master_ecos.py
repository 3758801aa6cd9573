"""The ecos master (Vico/ecos) through ecospy, reading the SSP package itself.

ecos parses the SystemStructure.ssd, applies the parameter set named after the scenario, and
steps every model by the fixed step (Jacobi, connections copied after each step and during
initialization). Its time accumulates t += h, so its communication points differ from k*h in
the last bits (tests/harness/cosim/test_masters.py); `step(n)` takes exactly n steps. Every FMU
call is made on the calling thread unless TBB's pool is asked for (harness.cosim.master_threads).
"""
from __future__ import annotations

from pathlib import Path
from typing import Callable, Optional

import numpy as np

from harness import fmi
from harness.cosim import master_threads
from harness.cosim.recording import CosimResult, WindowProgress, Timing, columns, reads, window_steps
from harness.cosim.system import System


def run(system: System, ssp: str | Path,
        on_window: Optional[Callable[[int, int], None]] = None,
        threads: str = master_threads.DEFAULT) -> CosimResult:
    """`threads`: "calling" (TBB limited to this thread: every FMU call is made on it) or
    "pool" (ecos' default, TBB's parallel_for); harness.cosim.master_threads."""
    from ecospy import EcosSimulation

    n_window = window_steps(system)
    n_windows = system.steps // n_window
    identifiers = [f"{component}::{name}" for component, name in reads(system)]
    rows = np.empty((n_windows, len(columns())))
    with master_threads.calling_thread_tbb(threads) as outcome, \
            EcosSimulation(step_size=system.step, ssp_path=str(Path(ssp))) as sim:
        progress = WindowProgress(n_windows, on_window)
        sim.init(parameter_set=system.scenario)
        for w in range(n_windows):
            sim.step(n_window)
            rows[w, 0] = (w + 1) * n_window * system.step
            rows[w, 1:] = [sim.get_real(i) for i in identifiers]
            progress.window()
        timing = Timing(total=progress.elapsed(), note="ecos does not report time per model",
                        threads=outcome.describe("TBB's worker pool"))
        sim.terminate()
    return CosimResult("ecos", system.name, system.scenario, system.step, system.window,
                       n_windows * n_window * system.step, rows, timing)
