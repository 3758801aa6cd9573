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

The rotation mode (mesh_phase_source = 1) needs the absolute angle the reduced form drops: it
is rotation.py's 6-DOF run (absolute.py, rigid-body mode kept; start.py, the start states of
docs/model.md §4 with start_state 0 or 1), driven like an FMU by torques held over each
communication interval:

    schedule(t, tau_in, tau_load1, tau_load2, f_mesh=None) -> Schedule
    simulate_schedule(params, sched, windows=None, energy=False) -> ScheduleResult
        speeds, angles, F_mesh, deltas at every communication time t_k; WindowStats of each
        window between consecutive `windows` boundaries; params take mesh_phase_source
        (1 rotation, default; 0 prescribed by sched.f_mesh), start_state (1 default, 0) and
        w_in_start [rad/s] besides the train's parameters.

The static transmission error (docs/model.md §2.9): keys ste[1..5] [m], ste_phase[1..5] [rad]
(0 when left out) in simulate, sweep and the orbits; RunResult.ste, .deflection (d = delta - e,
the FMU's u) and the statistics of d. Its exact steady response for the linear train
(kappa = 0, in contact throughout), from the reduced matrices apart from the event solver:

    linear_response(params, inputs, f_mesh) -> LinearResponse   (linear.py)

Periodic orbits of the prescribed-phase model by shooting on the stroboscopic map over n mesh
periods (orbits.py; monodromy from the variational equations, saltation = identity):

    periodic_orbit(params, inputs, f_mesh, n=1, guess=None, tol=1e-10) -> PeriodicOrbit
        Newton on x - P(x) = 0; x* (delta1..4, delta6 and rates, SI) at mesh phase 0, the
        monodromy, Floquet multipliers, stability, RMS of x_i, Kd, the gaps |delta_i| - b_i.
    stroboscopic_map(params, inputs, f_mesh, x, n=1) -> MapResult     P(x) and dP/dx
    follow_branch(params, inputs, freqs, n=1, guess=None, min_step=None) -> Branch
        natural continuation in f_mesh (each orbit the next one's guess), Branch.fold_estimate()
"""
from .parameters import B_C, BASELINE, BASELINE_INPUTS, GearTrain, resolve_inputs, resolve_params
from .reduced import ReducedModel, reduce
from .orbits import (Branch, MapResult, OrbitError, PeriodicOrbit, follow_branch, periodic_orbit,
                     stroboscopic_map)
from .rotation import Schedule, ScheduleResult, WindowResult, schedule, simulate_schedule
from .start import StartError
from .simulate import ATOL, RTOL, ContactEvent, IntegrationError, RunResult, State, simulate
from .statics import modal_frequencies, static_mesh_forces
from .linear import LinearResponse, LinearResponseError, linear_response
from .sweep import SweepPoint, sweep
from .window import WindowStats

__all__ = [
    "ATOL", "B_C", "BASELINE", "BASELINE_INPUTS", "ContactEvent", "GearTrain",
    "LinearResponse", "LinearResponseError", "linear_response",
    "IntegrationError", "ReducedModel", "RTOL", "RunResult", "Schedule", "ScheduleResult",
    "StartError", "State", "SweepPoint", "WindowResult", "WindowStats", "modal_frequencies",
    "reduce", "resolve_inputs", "resolve_params", "schedule", "simulate",
    "simulate_schedule", "static_mesh_forces", "sweep",
    "Branch", "MapResult", "OrbitError", "PeriodicOrbit", "follow_branch", "periodic_orbit",
    "stroboscopic_map",
]
