"""The C core's start (fmu_src/native/c/constants.c, equilibrium.c) against the Python core's
(constants.py, equilibrium.py, variational.start_sensitivities), bit for bit: the constants
derived from the parameters (and each rule's refusal, word for word), the two equilibria
(start_state 0 and 1: the same assembly of the stiffness matrix, the same pivoted
elimination, every sum in the same order), the given start (start_state = 2) and the start
sensitivities, with the contact modes and the refusal where no equilibrium exists.
"""
from __future__ import annotations

import ctypes

import numpy as np
import pytest

from fmu_src.native.build import build_core
from tests.core_helpers import core_module

L = core_module("layout")
V = core_module("variables")
constants = core_module("constants")
equilibrium = core_module("equilibrium")
variational = core_module("variational")

PARAMETER_SETS = {
    "baseline": {},
    "prescribed, phases": {"mesh_phase_source": 0, "phi0[2]": 1.0, "phi0[4]": -2.0,
                           "kappa[1]": 0.3, "kappa[3]": 0.05, "psi[3]": 0.7},
    "unequal": {"J_a1": 0.05, "J_c2": 0.2, "k_mean[3]": 2e8, "k_twist[2]": 5e9, "b[2]": 0.0,
                "beta": 0.6, "zeta_mesh": 0.1, "rtol": 1e-10, "variational": True},
    "other pitch": {"z_a": 80, "r_a": 0.1 * 80 / 55, "z_c": 30, "r_c": 0.1 * 30 / 55},
    # the static transmission error (docs/model.md §2.9): its start phases in both sources
    "transmission error": {"mesh_phase_source": 0, "ste[1]": 2e-6, "ste[2]": 5e-7,
                           "ste_phase[2]": 1.2, "phi0[3]": 0.4, "kappa[1]": 0.3},
    "transmission error, rotation": {"mesh_phase_source": 1, "ste[1]": 2e-6, "ste[3]": 3e-7,
                                     "ste_phase[1]": -0.8, "kappa[1]": 0.3},
}
INPUTS = {
    "balanced": {},
    "unbalanced": {"tau_in": 300.0, "tau_load1": 20.0, "tau_load2": 80.0},
    "reversed": {"tau_in": -100.0, "tau_load1": -50.0, "tau_load2": -50.0},
    "one side": {"tau_in": 100.0, "tau_load1": 100.0, "tau_load2": 0.0},
}


@pytest.fixture(scope="module")
def core(tmp_path_factory):
    lib = ctypes.CDLL(str(build_core(tmp_path_factory.mktemp("native-start"))))
    array = np.ctypeslib.ndpointer(dtype=np.float64, flags="C_CONTIGUOUS")
    modes = np.ctypeslib.ndpointer(dtype=np.int64, flags="C_CONTIGUOUS")
    lib.derive_constants.argtypes = [array, array, ctypes.c_char_p, ctypes.c_size_t]
    lib.derive_constants.restype = ctypes.c_int
    lib.static_state.argtypes = [array, array, ctypes.c_double, array, modes]
    lib.static_state.restype = ctypes.c_int
    lib.quasi_static_state.argtypes = [array, array, ctypes.c_double, ctypes.c_double, array,
                                       modes]
    lib.quasi_static_state.restype = ctypes.c_int
    lib.given_state.argtypes = [array, array, ctypes.c_double, array, modes,
                                ctypes.POINTER(ctypes.c_double)]
    lib.given_state.restype = None
    lib.start_sensitivities.argtypes = [array, array, array]
    lib.start_sensitivities.restype = None
    return lib


def _parameters(values: dict) -> np.ndarray:
    P = np.array([float(v.start) for v in V.of(V.PARAMETER)])
    for name, value in values.items():
        P[V.slot(name)] = float(value)
    return P


def _inputs(values: dict) -> np.ndarray:
    U = np.array([float(v.start) for v in V.of(V.INPUT)])
    for name, value in values.items():
        U[V.slot(name)] = float(value)
    return U


def _c_constants(core, P):
    C, why = np.zeros(L.N_C), ctypes.create_string_buffer(1024)
    ok = core.derive_constants(P, C, why, len(why))
    return (C if ok else None), why.value.decode()


@pytest.mark.parametrize("name", list(PARAMETER_SETS))
def test_constants_are_the_pythons_bit_for_bit(core, name):
    P = _parameters(PARAMETER_SETS[name])
    C, why = _c_constants(core, P)
    assert C is not None, why
    assert np.array_equal(C, constants.derive_constants(P)), \
        np.flatnonzero(C != constants.derive_constants(P))


@pytest.mark.parametrize("values", [{"kappa[1]": 0.6, "kappa[2]": 0.4},
                                    {"z_a": 56}, {"r_c": 0.1001}])
def test_a_broken_rule_is_refused_in_the_pythons_words(core, values):
    P = _parameters(values)
    C, why = _c_constants(core, P)
    with pytest.raises(ValueError) as python:
        constants.derive_constants(P)
    assert C is None and why == str(python.value)


@pytest.mark.parametrize("inputs", list(INPUTS))
@pytest.mark.parametrize("name", list(PARAMETER_SETS))
def test_equilibria_are_the_pythons_bit_for_bit(core, name, inputs):
    P, U = _parameters(PARAMETER_SETS[name]), _inputs(INPUTS[inputs])
    C = constants.derive_constants(P)
    w = P[L.P_W_START]
    for start in ("static", "quasi-static"):
        y, modes = np.zeros(L.N_Y), np.zeros(L.N_MESH, dtype=np.int64)
        if start == "static":
            ok = core.static_state(C, U, w, y, modes)
            y_py, modes_py = equilibrium.static_state(C, U, w)
        else:
            ok = core.quasi_static_state(C, U, w, U[L.U_F_MESH], y, modes)
            y_py, modes_py = equilibrium.quasi_static_state(C, U, w, U[L.U_F_MESH])
        assert ok, (name, inputs, start)
        assert np.array_equal(modes, modes_py), (name, inputs, start)
        assert np.array_equal(y, y_py), (name, inputs, start, np.flatnonzero(y != y_py))


def test_no_equilibrium_is_refused_where_the_python_refuses(core):
    # found by the conformance suite's fuzzing: a small negative tau_in against the loads
    # leaves a gear held by no mesh (every mesh of it on neither flank): a singular system
    P = _parameters({})
    C = constants.derive_constants(P)
    U = _inputs({"tau_in": -39.0625})
    w = P[L.P_W_START]
    y, modes = np.zeros(L.N_Y), np.zeros(L.N_MESH, dtype=np.int64)
    with pytest.raises(np.linalg.LinAlgError):
        equilibrium.static_state(C, U, w)
    assert core.static_state(C, U, w, y, modes) == 0
    with pytest.raises(np.linalg.LinAlgError):
        equilibrium.quasi_static_state(C, U, w, U[L.U_F_MESH])
    assert core.quasi_static_state(C, U, w, U[L.U_F_MESH], y, modes) == 0


@pytest.mark.parametrize("ste", [0.0, 2e-6])
@pytest.mark.parametrize("source", [0, 1])
def test_the_given_start_and_its_sensitivities_are_the_pythons_bit_for_bit(core, source, ste):
    values = {"mesh_phase_source": source, "start_state": 2, "ste[1]": ste, "ste[2]": ste / 4,
              "ste_phase[2]": 0.9, "start_mesh[1]": 3e-5,
              "start_mesh[2]": -1e-5, "start_mesh[3]": 7e-5, "start_mesh[4]": 2e-6,
              "start_twist": 1e-6, "start_mesh_rate[1]": 0.01, "start_mesh_rate[3]": -0.02,
              "start_twist_rate": 0.003, "start_phase": 5.0, "w_in_start": 80.0,
              "variational": True}
    P = _parameters(values)
    C = constants.derive_constants(P)
    y, modes, phase = np.zeros(L.N_Y), np.zeros(L.N_MESH, dtype=np.int64), ctypes.c_double()
    U = _inputs({"f_mesh": 900.0})
    core.given_state(C, P, U[L.U_F_MESH], y, modes, ctypes.byref(phase))
    y_py, modes_py, phase_py = equilibrium.given_state(C, P, U[L.U_F_MESH])
    assert np.array_equal(y, y_py) and np.array_equal(modes, modes_py)
    assert phase.value == phase_py
    S, S_py = np.zeros(L.N_S), np.zeros(L.N_S)
    for state in (S, S_py):                 # the error's start terms read the state
        state[L.S_Y:L.S_Y + L.N_Y] = y_py
        state[L.S_MODE:L.S_MODE + L.N_MESH] = modes_py
        state[L.S_PHASE] = phase_py
    core.start_sensitivities(S, C, U)
    variational.start_sensitivities(S_py, C, U)
    assert np.array_equal(S, S_py) and S.any()


@pytest.mark.parametrize("ste", [0.0, 2e-6])
def test_teeth_given_exactly_touching_start_in_contact_in_both_cores(core, ste):
    """docs/model.md §4.1: separated only strictly inside the backlash; at d = b the drive
    flank, at d = -b the back flank, and an undeflected mesh without backlash on the drive
    flank (the modal check's free vibration starts so)."""
    b = 5e-5
    inside = b * (1.0 - 1e-12)
    values = {"start_state": 2, "ste[1]": ste, "b[1]": b, "b[2]": b, "b[3]": b, "b[4]": 0.0,
              "start_mesh[1]": b, "start_mesh[2]": -b, "start_mesh[3]": inside,
              "start_mesh[4]": 0.0}
    P = _parameters(values)
    C = constants.derive_constants(P)
    y, modes, phase = np.zeros(L.N_Y), np.zeros(L.N_MESH, dtype=np.int64), ctypes.c_double()
    core.given_state(C, P, 900.0, y, modes, ctypes.byref(phase))
    _, modes_py, _ = equilibrium.given_state(C, P, 900.0)
    assert modes.tolist() == modes_py.tolist() == [1, -1, 0, 1]
