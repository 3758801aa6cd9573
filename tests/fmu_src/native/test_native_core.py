"""The C core (fmu_src/native/c) equals the numba core (fmu_src/crossgear_core) bit for bit.

Each case starts a model of the Python core, then at every communication step hands the C
core the same state, constants and inputs and compares the whole state S after its advance()
(every statistic, counter, contact state, step size and sensitivity) and the whole output
array, with == on the bits. The cases cover what the integrator can do: in contact, across
contact events (separating and chaotic motions: hundreds of located events), rotation mode,
unbalanced torques (the rigid mode accelerating, the rebase by pitches), two stiffness
harmonics with the energy bookkeeping, the variational equations in both phase sources, and
a step the integrator refuses (its result code).
"""
from __future__ import annotations

import ctypes

import numpy as np
import pytest

from fmu_src.native.build import build_core
from tests.core_helpers import core_module

GearTrain = core_module("model").GearTrain
L = core_module("layout")
integrator = core_module("integrator")

CASES = {
    "550 Hz in contact": ({"mesh_phase_source": 0, "start_state": 0}, {"f_mesh": 550.0},
                          50, 2e-3),
    "1650 Hz separating": ({"mesh_phase_source": 0, "start_state": 0}, {"f_mesh": 1650.0},
                           50, 2e-3),
    "1900 Hz chaotic": ({"mesh_phase_source": 0, "start_state": 0}, {"f_mesh": 1900.0},
                        50, 2e-3),
    "rotation mode": ({"mesh_phase_source": 1, "start_state": 1}, {}, 50, 1e-3),
    "unbalanced, rotation": ({"mesh_phase_source": 1, "start_state": 1},
                             {"tau_in": 300.0, "tau_load1": 20.0, "tau_load2": 20.0}, 40,
                             2e-3),
    "two harmonics, energy": ({"mesh_phase_source": 0, "start_state": 0, "kappa[2]": 0.1,
                               "psi[2]": 0.5}, {"f_mesh": 1200.0}, 30, 2e-3),
    "variational, prescribed": ({"mesh_phase_source": 0, "start_state": 1,
                                 "variational": True, "rtol": 1e-10, "atol": 1e-15},
                                {"f_mesh": 1700.0}, 20, 1e-3),
    "variational, rotation": ({"mesh_phase_source": 1, "start_state": 1,
                               "variational": True},
                              {"tau_in": -50.0, "tau_load1": 20.0, "tau_load2": 20.0}, 20,
                              1e-3),
    # the static transmission error (docs/model.md §2.9): in the forces, the events, the
    # statistics' interpolant, the energy bookkeeping and the variational equations
    "error, separating, energy": ({"mesh_phase_source": 0, "start_state": 0, "ste[1]": 3e-6,
                                   "ste[2]": 1e-6, "ste_phase[2]": 0.7},
                                  {"f_mesh": 1650.0}, 40, 2e-3),
    "error, rotation": ({"mesh_phase_source": 1, "start_state": 1, "ste[1]": 2e-6,
                         "ste_phase[1]": 1.1}, {"tau_in": 300.0, "tau_load1": 20.0,
                                                "tau_load2": 20.0}, 30, 2e-3),
    "error, variational, prescribed": ({"mesh_phase_source": 0, "start_state": 1,
                                        "variational": True, "ste[1]": 1e-6},
                                       {"f_mesh": 1200.0}, 20, 1e-3),
    "error, variational, rotation": ({"mesh_phase_source": 1, "start_state": 2,
                                      "variational": True, "ste[1]": 1e-6, "ste[3]": 2e-7,
                                      "start_mesh[1]": 2e-5, "start_mesh[2]": 2e-5,
                                      "start_mesh[3]": 2e-5, "start_mesh[4]": 2e-5},
                                     {}, 20, 1e-3),
}


@pytest.fixture(scope="module")
def core(tmp_path_factory):
    lib = ctypes.CDLL(str(build_core(tmp_path_factory.mktemp("native-core"))))
    array = np.ctypeslib.ndpointer(dtype=np.float64, flags="C_CONTIGUOUS")
    lib.advance.argtypes = [array, array, array, ctypes.c_double]
    lib.advance.restype = ctypes.c_int
    lib.fill_outputs.argtypes = [array, array, array, array]
    lib.fill_outputs.restype = None
    return lib


@pytest.mark.parametrize("name", list(CASES))
def test_every_step_and_output_is_the_numba_cores_bit_for_bit(core, name):
    parameters, inputs, steps, h = CASES[name]
    model = GearTrain(parameters, inputs, energy_bookkeeping="energy" in name)
    model.initialize()
    for k in range(steps):
        before, t = model.S.copy(), float(model.S[L.S_T])
        ok, message = model.do_step(t, h)
        assert ok, message
        mine = before.copy()
        assert core.advance(mine, model.C, model.U, t + h) == integrator.OK
        assert np.array_equal(mine, model.S), (name, k, np.flatnonzero(mine != model.S)[:8])
        outputs = np.zeros_like(model.O)
        core.fill_outputs(model.S, model.C, model.U, outputs)
        assert np.array_equal(outputs, model.outputs()), (name, k)
    if "separating" in name or "chaotic" in name:
        assert model.S[L.S_N_EVENTS] > 5          # the events were exercised


def test_a_refused_step_gives_the_same_result_code(core):
    model = GearTrain({"mesh_phase_source": 0}, {"f_mesh": 550.0})
    model.initialize()
    U = model.U.copy()
    U[L.U_TAU_IN] = np.nan
    S = model.S.copy()
    assert core.advance(S, model.C, U, 1e-3) == integrator.BAD_INPUT
    assert integrator.advance(model.S.copy(), model.C, U, 1e-3) == integrator.BAD_INPUT
    tight = GearTrain({"mesh_phase_source": 0, "rtol": 1e-13, "atol": 1e-18},
                      {"f_mesh": 550.0, "tau_in": 1e6, "tau_load1": 5e5, "tau_load2": 5e5})
    tight.initialize()
    S_py, S_c = tight.S.copy(), tight.S.copy()
    want = integrator.advance(S_py, tight.C, tight.U, 1e-4)
    assert core.advance(S_c, tight.C, tight.U, 1e-4) == want
    assert np.array_equal(S_c, S_py)
