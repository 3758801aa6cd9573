"""The core's variational equations and window extremes (docs/model.md §5.5-5.6), driven
directly (no FMI in between).

The state transition matrix against central differences of the state itself, in contact, on a
separating orbit (contact events inside the period: the saltation matrix is the identity), in
rotation mode (the stiffness follows the pinion angle) and for a linear train at rest (its
steps must not grow past what the sensitivities allow). The f_mesh derivative at the same
elapsed mesh phase against differences of runs over n / f_mesh. The window's u_min / u_max
against a dense sampling of the same run.
"""
import numpy as np
import pytest

from tests.core_helpers import core_module

L = core_module("layout")
GearTrain = core_module("model").GearTrain

X = ("u[1]", "u[2]", "u[3]", "u[4]", "u[6]", "v[1]", "v[2]", "v[3]", "v[4]", "v[6]")
STARTS = (tuple(f"start_mesh[{i}]" for i in range(1, 5)) + ("start_twist",)
          + tuple(f"start_mesh_rate[{i}]" for i in range(1, 5)) + ("start_twist_rate",))
TIGHT = {"rtol": 1e-12, "atol": 1e-17}
B_C, W_N = 5e-5, 1.054e4
SCALE = np.array([B_C] * 5 + [B_C * W_N] * 5)     # x = state / SCALE is O(1)


def _settled(f, source=0, **values):
    model = GearTrain({"mesh_phase_source": source, "start_state": 1, **values},
                      {"f_mesh": f})
    model.initialize()
    ok, msg = model.do_step(0.0, 200 / f)
    assert ok, msg
    return np.array([model.value(n) for n in X])


def _run(x, f, periods, variational, source=0, **values):
    model = GearTrain({"mesh_phase_source": source, "start_state": 2,
                       "variational": variational, **TIGHT, **values,
                       **dict(zip(STARTS, x))}, {"f_mesh": f})
    model.initialize()
    ok, msg = model.do_step(0.0, periods / f)
    assert ok, msg
    end = np.array([model.value(n) for n in X])
    m = np.array([[model.value(f"transition[{r},{c}]") for c in range(1, 11)]
                  for r in range(1, 11)])
    p = np.array([model.value(f"transition_f_mesh[{r}]") for r in range(1, 11)])
    return end, m, p, model


def _differences(x, f, periods, h, source=0, **values):
    """Central differences of the end state, step h of each x component's SCALE."""
    m = np.empty((10, 10))
    for j in range(10):
        up, down = x.copy(), x.copy()
        up[j] += h * SCALE[j]
        down[j] -= h * SCALE[j]
        m[:, j] = (_run(up, f, periods, False, source, **values)[0]
                   - _run(down, f, periods, False, source, **values)[0]) / (2 * h * SCALE[j])
    return m


def _scaled(m):
    return m * SCALE[None, :] / SCALE[:, None]


# In one contact set the map is affine: no truncation error, the difference step 1e-4 of x
# may be large and the error is the noise (atol 1e-17 m, ~2e-13 of x) over it: ~1e-8. Across
# contact boundaries the map is smooth only within the orbit's distance to them, so the step
# is 1e-6: noise over it ~2e-7, truncation ~1e-12 / 1e-6 ... ~1e-6 near a boundary.
# With a static transmission error (docs/model.md §2.9) the map gains the error's terms: its
# rate in the damper, and in rotation mode its dependence on the pinion angle (the start
# sensitivities too: d = delta - e with e moving with delta_6). 2e-8 m of error keeps the
# contact cases in contact; 1 um separates at 1000 Hz (single-sided impacts).
STE = {"ste[1]": 2e-8, "ste[2]": 1e-8, "ste_phase[2]": 0.6}
STE_SEPARATING = {"ste[1]": 1e-6}


@pytest.mark.parametrize("case, f, source, h, tol, values", [
    ("contact", 550.0, 0, 1e-4, 3e-8, {}),
    ("separating", 1900.0, 0, 1e-6, 2e-6, {}),
    ("rotation", 550.0, 1, 1e-4, 3e-8, {}),
    ("contact, error", 550.0, 0, 1e-4, 3e-8, STE),
    ("rotation, error", 550.0, 1, 1e-4, 3e-8, STE),
    ("separating, error", 1000.0, 0, 1e-6, 2e-6, STE_SEPARATING),
    ("separating, rotation, error", 1000.0, 1, 1e-6, 2e-6,     # the speed of 1000 Hz
     {**STE_SEPARATING, "w_in_start": 2 * np.pi * 1000.0 / 55}),
])
def test_transition_matrix_is_the_derivative_of_the_flow(case, f, source, h, tol, values):
    x = _settled(f, source, **values)
    end, m, p, model = _run(x, f, 1, True, source, **values)
    if case.startswith("separating"):
        assert model.S[L.S_N_EVENTS] > 0              # contact events inside the period
    fd = _differences(x, f, 1, h, source, **values)
    assert np.abs(_scaled(m - fd)).max() < tol
    if source == 1:                                   # no f_mesh in rotation mode
        assert np.all(p == 0.0)


@pytest.mark.parametrize("values", [{}, STE_SEPARATING], ids=["", "error"])
def test_the_f_mesh_derivative_is_at_the_same_elapsed_mesh_phase(values):
    """d(state after n mesh periods) / d f_mesh, the horizon n / f_mesh moving with f: central
    differences of 1e-4 f (truncation ~(1e-4)^2 relative, noise 2e-13 of x over 0.19 Hz) to
    1e-5 of it. With an error its rate carries f_mesh too (the explicit -c e' 2 pi term)."""
    f, n = (1900.0, 2) if not values else (1000.0, 2)
    x = _settled(f, **values)
    _, _, p, _ = _run(x, f, n, True, **values)
    df = 1e-4 * f
    fd = (_run(x, f + df, n, False, **values)[0]
          - _run(x, f - df, n, False, **values)[0]) / (2 * df)
    assert np.abs((p - fd) / SCALE).max() < 1e-5 * np.abs(fd / SCALE).max()


def test_a_linear_train_at_rest_keeps_its_sensitivities_accurate():
    """kappa = 0 in contact: the start is the static equilibrium and the state does not move,
    so its own error estimate is zero and would let the steps grow without bound; the
    sensitivities take part in the error control and stay those of the linear system
    (differences: the map is affine, step 1e-4, noise ~1e-8)."""
    values = {"kappa[1]": 0.0, "rtol": 1e-10, "atol": 1e-15}
    x = _settled(550.0, **values)
    _, m, _, model = _run(x, 550.0, 1, True, **values)
    _, _, _, still = _run(x, 550.0, 1, False, **values)
    assert model.S[L.S_N_STEPS] > 10 * still.S[L.S_N_STEPS]
    fd = _differences(x, 550.0, 1, 1e-4, **values)
    assert np.abs(_scaled(m - fd)).max() < 2e-6


def test_off_the_outputs_are_zero_and_on_the_state_carries_them():
    x = _settled(1900.0)
    _, m, p, _ = _run(x, 1900.0, 1, False)
    assert not m.any() and not p.any()
    _, _, _, on = _run(x, 1900.0, 1, True)
    saved = on.get_state()
    assert on.S[L.S_PHI:L.S_PHI + L.N_SENS * L.N_Y].any()
    on.do_step(on.S[L.S_T], 1 / 1900.0)
    twin = GearTrain()
    twin.set_state(saved)                             # through the checked, plain-data form
    twin.do_step(twin.S[L.S_T], 1 / 1900.0)
    assert np.array_equal(twin.outputs(), on.outputs())


def test_a_chaotic_run_does_not_stall_on_its_growing_sensitivities():
    """Over 300 periods of the separated motion at 1900 Hz the sensitivities grow by many
    orders (a positive Lyapunov exponent); beyond variational.CONTROL_LIMIT they no longer
    control the step, and the state's run costs about what it costs without them."""
    x = _settled(1900.0)
    _, _, _, on = _run(x, 1900.0, 300, True, rtol=1e-8, atol=1e-12)
    _, _, _, off = _run(x, 1900.0, 300, False, rtol=1e-8, atol=1e-12)
    assert on.S[L.S_N_STEPS] < 1.5 * off.S[L.S_N_STEPS]
    assert on.S[L.S_N_REJECT] < 0.1 * on.S[L.S_N_STEPS]


@pytest.mark.parametrize("f", [550.0, 1900.0])
def test_window_extremes_bound_a_dense_sampling_of_the_same_run(f):
    """u_min / u_max over one period against 4000 samples of the period: never inside the
    sampled range, and within what the sampling misses, (pi / 4000)^2 / 2 of the amplitude."""
    model = GearTrain({"mesh_phase_source": 0, "start_state": 1}, {"f_mesh": f})
    model.initialize()
    model.do_step(0.0, 200 / f)
    model.reset_statistics()
    n, t0 = 4000, model.S[L.S_T]
    samples = np.empty((n, 4))
    for k in range(n):
        model.do_step(t0 + k / (n * f), 1 / (n * f))
        samples[k] = [model.value(f"u[{i}]") for i in range(1, 5)]
    lo, hi = samples.min(axis=0), samples.max(axis=0)
    u_min = np.array([model.value(f"u_min[{i}]") for i in range(1, 5)])
    u_max = np.array([model.value(f"u_max[{i}]") for i in range(1, 5)])
    span = hi - lo
    missed = (np.pi / n) ** 2 / 2 * span
    assert np.all(u_min <= lo) and np.all(u_max >= hi)
    assert np.all(lo - u_min <= missed + 1e-16) and np.all(u_max - hi <= missed + 1e-16)
