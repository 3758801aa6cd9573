"""One gear-train instance: parameters, inputs, state and outputs, with no FMI in sight.

The slave is a thin mapping of FMI calls onto this class; benchmarks and tests drive it
directly. All numbers live in four flat float64 arrays (layout.py), so a state is one array
copy and serializes as versioned JSON data.
"""
from __future__ import annotations

import math
import time
from pathlib import Path

import numpy as np

from . import layout as L
from . import variables as V
from .constants import derive_constants
from .equilibrium import given_state, quasi_static_state, static_state
from .integrator import advance, status_message
from .outputs import fill_outputs
from .statistics import reset_statistics
from .variational import start_sensitivities

STATE_FORMAT = "crossgeartrain-state"


class ModelError(ValueError):
    """A refused parameter, input or call, with a message naming what and why."""


# the parameters derive_constants() reads: all but the start state's (docs/model.md §4),
# which a shooting method changes at every restart while the constants stay the same
_CONSTANT_SLOTS = np.array([v.slot for v in V.of(V.PARAMETER)
                            if v.slot not in (L.P_START_STATE, L.P_W_START, L.P_START_PHASE,
                                              L.P_START_TWIST, L.P_START_TWIST_RATE,
                                              *L.P_START_MESH, *L.P_START_MESH_RATE)])


class Snapshot:
    """An in-memory state of one GearTrain (snapshot()): copies of its four arrays, restored
    as they are (restore()), without the checks a state from outside needs (set_state()).
    as_state() is the get_state() form, for serialization."""

    __slots__ = ("P", "U", "C", "S", "initialized")

    def __init__(self, P, U, C, S, initialized: bool):
        self.P, self.U, self.C, self.S = P, U, C, S
        self.initialized = initialized

    def as_state(self) -> dict:
        return {"format": STATE_FORMAT, "version": L.STATE_VERSION,
                "initialized": self.initialized, "P": self.P.tolist(), "U": self.U.tolist(),
                "C": self.C.tolist(), "S": self.S.tolist()}


class GearTrain:
    """The cross-connected double helical gear train of docs/model.md §2 as a steppable model."""

    def __init__(self, parameters: dict | None = None, inputs: dict | None = None,
                 energy_bookkeeping: bool = False):
        """energy_bookkeeping: also integrate the damping loss (S_ST_DAMP) and the work of
        the time-varying stiffness (S_ST_PARAM), which only an energy balance needs and no
        FMU output shows; they cost two force evaluations per step, so the FMU leaves them
        off."""
        self.energy_bookkeeping = energy_bookkeeping
        self.P = np.array([v.start for v in V.of(V.PARAMETER)], dtype=np.float64)
        self.U = np.array([float(v.start) for v in V.of(V.INPUT)], dtype=np.float64)
        self.C = np.zeros(L.N_C)
        self.S = np.zeros(L.N_S)
        self.O = np.zeros(V.N_OUTPUTS)
        self.initialized = False
        self._outputs_valid = False
        self._start_inputs = None     # inputs at initialize(), until the first step
        self._constants = (None, None)  # (parameter bytes, C): derive_constants() memo
        for name, value in (parameters or {}).items():
            self.set_parameter(name, value)
        for name, value in (inputs or {}).items():
            self.set_input(name, value)

    # ---- values by FMU name ----
    def set_parameter(self, name: str, value) -> None:
        var = _variable(name, V.PARAMETER)
        if self.initialized:
            raise ModelError(f"{name} is a fixed parameter: it can only be set before "
                             "initialization")
        _check(var, value)
        self.P[var.slot] = float(value)

    def set_input(self, name: str, value) -> None:
        var = _variable(name, V.INPUT)
        _check(var, value)
        self.U[var.slot] = float(value)
        self._outputs_valid = False

    def value(self, name: str) -> float:
        var = V.BY_NAME.get(name)
        if var is None:
            raise ModelError(f"no FMU variable named {name!r}")
        if var.causality == V.PARAMETER:
            return float(self.P[var.slot])
        if var.causality == V.INPUT:
            return float(self.U[var.slot])
        return float(self.outputs()[var.slot])

    # ---- life cycle ----
    def initialize(self, start_time: float = 0.0) -> None:
        """Derive constants and start from the start state (start_state: docs/model.md §4)
        under the present inputs."""
        self.C = self._derived_constants(self.P)
        self.S = np.zeros(L.N_S)
        self.S[L.S_T] = start_time
        try:
            phase = 0.0
            if self.P[L.P_START_STATE] == 0:
                y, modes = static_state(self.C, self.U, self.P[L.P_W_START])
            elif self.P[L.P_START_STATE] == 1:
                y, modes = quasi_static_state(self.C, self.U, self.P[L.P_W_START],
                                              self.U[L.U_F_MESH])
            else:
                y, modes, phase = given_state(self.C, self.P, self.U[L.U_F_MESH])
        except np.linalg.LinAlgError:
            raise ModelError(
                f"no static start equilibrium under tau_in = {self.U[L.U_TAU_IN]:g}, tau_load1 "
                f"= {self.U[L.U_TAU_L1]:g}, tau_load2 = {self.U[L.U_TAU_L2]:g} N.m: a gear "
                "would be held by no mesh (every mesh of it separates); set torques that load "
                "the teeth before exitInitializationMode") from None
        self.S[L.S_Y:L.S_Y + L.N_Y] = y
        self.S[L.S_MODE:L.S_MODE + L.N_MESH] = modes
        self.S[L.S_PHASE] = phase
        if self.C[L.C_VARIATIONAL]:
            start_sensitivities(self.S, self.C, self.U)
        reset_statistics(self.S, self.C, self.U)
        self.initialized = True
        self._outputs_valid = False
        self._start_inputs = self.U.copy()

    def _derived_constants(self, P: np.ndarray) -> np.ndarray:
        """derive_constants(P) with this model's energy bookkeeping (ModelError on values
        that break a rule), computed again only when a parameter it reads has changed: a
        shooting method restarts with new start_* values thousands of times."""
        key = P[_CONSTANT_SLOTS].tobytes()
        if key != self._constants[0]:
            try:
                C = derive_constants(P)
            except ValueError as exc:
                raise ModelError(str(exc)) from None
            C[L.C_ENERGY_BOOKKEEPING] = 1.0 if self.energy_bookkeeping else 0.0
            self._constants = (key, C)
        return self._constants[1].copy()

    def inputs_changed_since_start(self) -> list[str]:
        """Inputs the start state depends on that differ now from their values at
        initialize(): the torques, and f_mesh for a quasi-static start with a prescribed
        phase. A master that sets them only after exitInitializationMode starts the train
        from the equilibrium of other torques, i.e. with an impact."""
        start = self._start_inputs
        if start is None:
            return []
        names = ["tau_in", "tau_load1", "tau_load2"]
        if self.P[L.P_START_STATE] == 1 and self.P[L.P_SOURCE] == 0:
            names.append("f_mesh")
        return [n for n in names if self.U[V.slot(n)] != start[V.slot(n)]]

    def reset_statistics(self) -> None:
        reset_statistics(self.S, self.C, self.U)
        self._outputs_valid = False

    def do_step(self, t: float, h: float) -> tuple[bool, str]:
        """Advance from t (the model's own time) by h. Returns (ok, message)."""
        if not self.initialized:
            return False, "do_step before initialization"
        now, t, h = float(self.S[L.S_T]), float(t), float(h)
        if not (h > 0.0 and math.isfinite(h)):
            return False, f"communication step size must be positive and finite, got {h!r}"
        if abs(t - now) > 1e-9 * max(1.0, abs(now)) + 1e-3 * h:
            return False, f"step starts at t = {t!r} but the model is at t = {now!r}"
        if self.U[L.U_RESET] != 0.0:
            reset_statistics(self.S, self.C, self.U)
        # to the master's t + h, not now + h: the model's time then follows the master's
        # communication points exactly, with no drift from accumulated round-off
        before = self.S.copy()
        status = advance(self.S, self.C, self.U, t + h)
        self._outputs_valid = False
        if status != 0:
            message = status_message(status, self.S)
            # back to the step's start: pythonfmu 0.7 reports the refused call's communication
            # point as fmi2LastSuccessfulTime, and this makes that true (and a master that
            # retries with a smaller step starts from a consistent state)
            self.S = before
            return False, message
        return True, ""

    def outputs(self) -> np.ndarray:
        """All outputs by slot, recomputed only when state or inputs changed."""
        if not self._outputs_valid:
            fill_outputs(self.S, self.C, self.U, self.O)
            self._outputs_valid = True
        return self.O

    # ---- state: one array, versioned data ----
    def get_state(self) -> dict:
        return self.snapshot().as_state()

    def snapshot(self) -> Snapshot:
        """The state now, in memory (restore() takes it back)."""
        return Snapshot(self.P.copy(), self.U.copy(), self.C.copy(), self.S.copy(),
                        self.initialized)

    def restore(self, snapshot: Snapshot) -> None:
        """Take back a snapshot() of a model of this process: its arrays came from a model
        that had checked them, so they are copied as they are (the energy bookkeeping stays
        this model's). Anything else goes through set_state()'s checks."""
        if not isinstance(snapshot, Snapshot):
            self.set_state(snapshot)
            return
        C = snapshot.C.copy()
        C[L.C_ENERGY_BOOKKEEPING] = 1.0 if self.energy_bookkeeping else 0.0
        self.P, self.U, self.C, self.S = (snapshot.P.copy(), snapshot.U.copy(), C,
                                          snapshot.S.copy())
        self.initialized = snapshot.initialized
        self._outputs_valid = False
        self._start_inputs = None     # a restored state is not a start

    def set_state(self, state: dict) -> None:
        """Restore a state of get_state(), every part of it checked first: its format and
        lengths, every parameter and input against its range, the model's rules (the
        constants are derived again from the parameters, never taken from the state), and
        the integrator state finite and inside the bounds the integrator keeps (phase in
        [0, 2 pi), modes -1/0/1, the rigid-body coordinate within a pitch). A state that
        fails raises ModelError and changes nothing."""
        if not isinstance(state, dict) or state.get("format") != STATE_FORMAT \
                or state.get("version") != L.STATE_VERSION:
            got = ((state.get("format"), state.get("version")) if isinstance(state, dict)
                   else type(state).__name__)
            raise ModelError(f"not a CrossGearTrain state of version {L.STATE_VERSION}: {got}")
        arrays = {}
        for key, n in (("P", V.N_PARAMETERS), ("U", V.N_INPUTS), ("C", L.N_C), ("S", L.N_S)):
            arrays[key] = _numbers(state.get(key), key, n)
        P, U, S = arrays["P"], arrays["U"], arrays["S"]
        for group, values in ((V.PARAMETER, P), (V.INPUT, U)):
            for var, value in zip(V.of(group), values):
                _check(var, bool(value) if var.type == "Boolean" and value in (0.0, 1.0)
                       else value)
        try:
            C = self._derived_constants(P)
        except ModelError as exc:
            raise ModelError(f"state: {exc}") from None
        initialized = state.get("initialized")
        if not isinstance(initialized, bool):
            raise ModelError(f"state field initialized is {initialized!r}, not true or false")
        if initialized:
            _check_integrator_state(S, C)
        self.P, self.U, self.C, self.S = P, U, C, S
        self.initialized = initialized
        self._outputs_valid = False
        self._start_inputs = None     # a restored state is not a start


def warm_up(report=None) -> float:
    """Run every compiled kernel once, so numba compiles (or loads its cache) now and not
    inside a master's first doStep, where a step timeout would fail. `report` gets a line
    before a first compile (20-50 s) and one at the end; returns the seconds it took."""
    say = report or (lambda message: None)
    cached = any(Path(__file__).parent.glob("__pycache__/*.nbi"))
    if not cached:
        say("compiling the numerical core (first use of this core on this machine: 20-50 s; "
            "numba caches it for every later run)")
    start = time.perf_counter()
    model = GearTrain()
    model.initialize()
    model.do_step(0.0, 1e-5)
    model.outputs()
    elapsed = time.perf_counter() - start
    say(f"numerical core ready in {elapsed:.1f} s ("
        f"{'from the numba cache' if cached else 'compiled now'})")
    return elapsed


def _numbers(values, key: str, n: int) -> np.ndarray:
    """A state field as n float64 values; ModelError if it is not a list of n numbers."""
    if not isinstance(values, list) or len(values) != n or \
            not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in values):
        got = f"{len(values)} values" if isinstance(values, list) else type(values).__name__
        raise ModelError(f"state field {key}: expected a list of {n} numbers, got {got}")
    return np.array(values, dtype=np.float64)


def _check_integrator_state(S: np.ndarray, C: np.ndarray) -> None:
    """The bounds advance() relies on: without them a restored state could make it loop for
    ever (a phase of 1e300 wraps one turn at a time) or step on NaN."""
    bad = np.flatnonzero(~np.isfinite(S))
    if bad.size:
        raise ModelError(f"state field S: {bad.size} values are not finite (first at {bad[0]})")
    if not 0.0 <= S[L.S_PHASE] < 2.0 * math.pi:
        raise ModelError(f"state: mesh phase {float(S[L.S_PHASE])!r} rad is outside [0, 2 pi)")
    modes = S[L.S_MODE:L.S_MODE + L.N_MESH]
    if not np.isin(modes, (-1.0, 0.0, 1.0)).all():
        raise ModelError(f"state: contact modes {modes.tolist()} are not -1, 0 or 1")
    pitch = C[L.C_PITCH]
    if abs(S[L.S_Y + L.B2]) > pitch * (1.0 + 1e-9):
        raise ModelError(f"state: pinion coordinate {float(S[L.S_Y + L.B2])!r} m is more than a "
                         f"pitch ({pitch:g} m) from the origin")
    if S[L.S_H] < 0.0 or S[L.S_ST_TIME] < 0.0:
        raise ModelError("state: a negative step size or statistics window")


def _variable(name: str, causality: str) -> V.Variable:
    var = V.BY_NAME.get(name)
    if var is None:
        raise ModelError(f"no FMU variable named {name!r}")
    if var.causality != causality:
        raise ModelError(f"{name} is an {var.causality}, not an {causality}")
    return var


def _check(var: V.Variable, value) -> None:
    try:
        var.check(value)
    except ValueError as exc:
        raise ModelError(str(exc)) from None
