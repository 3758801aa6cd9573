"""Independent reference solver of the cross-connected double helical gear train (docs/model.md §8).

Written from docs/model.md alone, sharing no code with fmu_src: the paper's normalised form
(tau = omega_n t, x = delta / b_c, rigid-body mode eliminated, 5 relative coordinates
delta1..4, delta6), scipy's DOP853 at rtol 1e-10, restarted at every contact-boundary event
|delta_i| = b_i located on the dense output, so no kink is stepped over. Mesh phase prescribed
(mesh_phase_source = 0): phi_i = 2 pi f_mesh t + phi0_i.

Public API (parameters and inputs are plain dicts keyed by the FMU's names, SI units; missing
keys take BASELINE / BASELINE_INPUTS, unknown keys raise ValueError):

    simulate(params, inputs, f_mesh, t_end, record_from=None, t_eval=None, state0=None,
             rtol=1e-10, atol=1e-12) -> RunResult
        trajectory delta, delta_rate [m, m/s] and force [N] at t_eval; window statistics
        (WindowStats, the FMU's stat names) over [record_from, t_end]; the final State.
    State(t, mesh_phase, delta[7], delta_rate[7], contact=None)
        start a run from any state (7 deltas, checked against the two compatibility
        conditions) or continue from RunResult.final.
    sweep(params, inputs, freqs, settle_periods=200, record_periods=100, state0=None,
          progress=None) -> list[SweepPoint]   (each point continues from the last)
    static_mesh_forces(params, tau_in, tau_load1, tau_load2) -> F_1..4 [N]
    modal_frequencies(params) -> the 5 elastic natural frequencies [Hz]
"""
from .parameters import B_C, BASELINE, BASELINE_INPUTS, GearTrain, resolve_inputs, resolve_params
from .reduced import ReducedModel, reduce
from .simulate import ATOL, RTOL, ContactEvent, IntegrationError, RunResult, State, simulate
from .statics import modal_frequencies, static_mesh_forces
from .sweep import SweepPoint, sweep
from .window import WindowStats

__all__ = [
    "ATOL", "B_C", "BASELINE", "BASELINE_INPUTS", "ContactEvent", "GearTrain",
    "IntegrationError", "ReducedModel", "RTOL", "RunResult", "State", "SweepPoint",
    "WindowStats", "modal_frequencies", "reduce", "resolve_inputs", "resolve_params",
    "simulate", "static_mesh_forces", "sweep",
]
