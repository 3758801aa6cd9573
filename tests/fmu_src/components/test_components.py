"""The drivetrain's component FMUs (PIGovernor, FanLoad, WindowClock): tables, builds,
validation, physics against closed forms, FMU state, refusals.

The physics modules are pure Python and are tested in this process. Anything that runs an FMU
runs in a subprocess of its own (pythonfmu 0.7's teardown can corrupt the heap at exit), which
prints one JSON line of what it saw and ends with os._exit.
"""
from __future__ import annotations

import json
import math
import zipfile

import pytest
from fmpy.validation import validate_fmu
from hypothesis import HealthCheck, given, settings, strategies as st

from fmu_src.components import clock, fan, governor
from fmu_src.components import table as T
from fmu_src.components.exporter import ParameterError, export_component, start_values
from fmu_src.crossgear_core import variables as gear_variables
from harness.build import build_component
from tests.fmu_scripts import RAW_PRELUDE, model_description_xml, run_script
from tests.paths import ROOT

RPM = 2.0 * math.pi / 60.0
TIMEOUT = 180
MODELS = {"governor": governor, "fan": fan, "clock": clock}
NAMES = {"governor": "PIGovernor", "fan": "FanLoad", "clock": "WindowClock"}


@pytest.fixture(scope="module")
def fmus(tmp_path_factory) -> dict:
    out = tmp_path_factory.mktemp("components")
    # the pythonfmu builds (their slave and shipped physics are under test here; the compiled
    # builds, the default, are checked against these in test_components_compiled.py)
    return {name: build_component(name, out, implementation="python") for name in MODELS}


# ---- running FMUs in a subprocess -----------------------------------------------------------

# the raw-call prelude shared with the compiled components' and the gear's tests, and two
# helpers of these tests: an echo that drops messages and a call answered as text
PRELUDE = RAW_PRELUDE + '''
import time
def quiet(status, text):
    pass
def attempt(call, *args, **kw):
    try:
        call(*args, **kw)
        return "OK"
    except Exception as exc:
        return type(exc).__name__ + ": " + str(exc)
'''


def run_fmus(fmus: dict, body: str) -> dict:
    """Run `body` (which ends with done(...)) after PRELUDE in a fresh interpreter."""
    return run_script(PRELUDE, fmus, body, TIMEOUT)


_xml = model_description_xml


def _model(name: str, parameters=None, start_time: float = 0.0):
    p, u = start_values(name, parameters)
    model = MODELS[name].MODEL()
    model.initialize(p, u, start_time)
    return model, p, u


# ---- tables and builds ------------------------------------------------------------------------

@pytest.mark.parametrize("name", MODELS)
def test_every_variable_has_description_unit_range_and_start(name):
    table = MODELS[name].VARIABLES
    T.check_table(table)
    for v in table:
        assert v.description, v.name
        if v.type == "Real":
            assert v.unit in T.UNITS, v.name
            if v.unit == "rad/s":
                assert v.display_unit == "rpm", v.name
        if v.causality in (T.PARAMETER, T.INPUT):
            assert v.start is not None, v.name
            if v.type != "Boolean":
                assert v.min is not None and v.max is not None, v.name
                assert v.min <= v.start <= v.max, v.name


def test_units_shared_with_crossgeartrain_are_the_same():
    shared = set(T.UNITS) & set(gear_variables.UNITS)
    assert {"rad/s", "N.m", "s", "W", "kg.m2"} <= shared
    for unit in shared:
        exponents, displays = T.UNITS[unit]
        gear_exponents, gear_displays = gear_variables.UNITS[unit]
        assert exponents == gear_exponents, unit
        assert displays.keys() == gear_displays.keys(), unit
        for display in displays:
            assert displays[display] == pytest.approx(gear_displays[display], rel=1e-15)


def test_fmus_validate_with_no_problem(fmus):
    for name, path in fmus.items():
        assert path.name == f"{NAMES[name]}.fmu"
        assert validate_fmu(str(path)) == [], name


def test_model_descriptions_declare_units_ranges_and_dependencies(fmus):
    scripts = set()
    for name, path in fmus.items():
        module, root = MODELS[name], _xml(path)
        assert root.get("modelName") == module.NAME and root.get("description")
        cosim = root.find("CoSimulation")
        assert cosim.get("modelIdentifier") == module.NAME
        for flag in ("canHandleVariableCommunicationStepSize", "canGetAndSetFMUstate",
                     "canSerializeFMUstate"):
            assert cosim.get(flag) == "true", (name, flag)
        with zipfile.ZipFile(path) as z:
            scripts.add(z.read("resources/slavemodule.txt").decode())
            build = json.loads(z.read("resources/component_build.json"))
            shipped = {n for n in z.namelist() if n.startswith("resources/components/")}
        assert build["component"] == name
        assert shipped == {f"resources/components/{f}"
                           for f in ("__init__.py", "table.py", f"{name}.py")}
        units = {u.get("name"): u for u in root.find("UnitDefinitions")}
        assert set(units) == {v.unit for v in module.VARIABLES if v.unit}
        if "rad/s" in units:
            rpm = units["rad/s"].find("DisplayUnit")
            assert rpm.get("name") == "rpm" and float(rpm.get("factor")) == 60 / (2 * math.pi)
        scalars = root.find("ModelVariables")
        assert [sv.get("name") for sv in scalars] == [v.name for v in module.VARIABLES]
        for sv, var in zip(scalars, module.VARIABLES):
            typed = sv.find(var.type)
            assert sv.get("description") == var.description
            assert typed.get("unit") == var.unit and typed.get("displayUnit") == var.display_unit
            if var.min is not None:
                assert float(typed.get("min")) == var.min and float(typed.get("max")) == var.max
            if var.causality != T.OUTPUT:
                assert typed.get("start") is not None, var.name
        index = {v.name: str(i + 1) for i, v in enumerate(module.VARIABLES)}
        deps = {u.get("index"): u.get("dependencies") for u in root.find("ModelStructure/Outputs")}
        assert deps == {index[v.name]: " ".join(index[d] for d in v.depends_on)
                        for v in module.VARIABLES if v.causality == T.OUTPUT}
        assert len(root.find("ModelStructure/InitialUnknowns")) == len(deps)
    assert len(scripts) == 3          # three script module names: all load in one process
    by_index = {name: {v.name: str(i + 1) for i, v in enumerate(MODELS[name].VARIABLES)}
                for name in MODELS}
    gov = {u.get("index"): u.get("dependencies")
           for u in _xml(fmus["governor"]).find("ModelStructure/Outputs")}
    g = by_index["governor"]
    assert gov[g["tau"]] == g["w_meas"] and gov[g["w_error"]] == g["w_meas"]
    assert gov[g["w_set"]] == ""
    f = by_index["fan"]
    fan_deps = {u.get("index"): u.get("dependencies")
                for u in _xml(fmus["fan"]).find("ModelStructure/Outputs")}
    assert all(fan_deps[f[n]] == f["w"] for n in ("tau", "w_fan", "P"))   # exact for J = 0


def test_build_bakes_in_given_start_values(tmp_path):
    path = export_component("fan", tmp_path, {"J": 0.05, "w_start": 100.0})
    scalars = {sv.get("name"): sv.find("Real") for sv in _xml(path).find("ModelVariables")}
    assert float(scalars["J"].get("start")) == 0.05
    assert float(scalars["w"].get("start")) == 100.0          # the input follows w_start
    assert validate_fmu(str(path)) == []
    p, u = start_values("governor", {"w_sched[1]": 50.0})
    assert u["w_meas"] == 50.0
    p, u = start_values("governor", {"w_sched[1]": 50.0, "w_meas": 10.0})
    assert u["w_meas"] == 10.0


@pytest.mark.parametrize("name, parameters, expected", [
    ("governor", {"Kp": -1.0}, r"PIGovernor: Kp = -1\.0 N\.m\.s/rad is out of range: allowed "
                               r"\[0, 1e\+06\] N\.m\.s/rad"),
    ("governor", {"n_points": 9}, r"n_points = 9 is out of range: allowed \[1, 8\]"),
    ("governor", {"n_points": 2.5}, r"n_points = 2\.5: expected an integer in \[1, 8\]"),
    ("governor", {"n_points": 3, "t_sched[2]": 2.0, "t_sched[3]": 1.5},
     r"t_sched\[3\] = 1\.5 s is before t_sched\[2\] = 2\.0 s"),
    ("governor", {"tau_max": 0.5}, r"tau_start = 1\.0 N\.m is outside \[tau_min, tau_max\]"),
    ("governor", {"tau_min": 10.0, "tau_max": 5.0}, r"tau_min = 10\.0 N\.m is above tau_max"),
    ("governor", {"w_sched[1]": 2e4}, r"w_sched\[1\] = 20000\.0 rad/s is out of range: "
                                      r"allowed \[-10000, 10000\] rad/s"),
    ("fan", {"w_eps": 0.0}, r"FanLoad: w_eps = 0\.0 rad/s is out of range: allowed "
                            r"\[1e-06, 10000\] rad/s"),
    ("fan", {"K": math.nan}, r"K = nan: expected a finite number in \[0, 1000\]"),
    ("fan", {"J": "heavy"}, r"J: expected a number, got 'heavy'"),
    ("clock", {"window": 0.0}, r"WindowClock: window = 0\.0 s is out of range: allowed "
                               r"\[1e-09, 1e\+09\] s"),
    ("clock", {"reset": True}, r"reset is an output"),
    ("clock", {"windw": 1.0}, r"WindowClock has no parameter or input named 'windw' "
                              r"\(it has window\)"),
    ("gearbox", {}, r"no component named 'gearbox': the components are governor, fan, clock"),
])
def test_a_bad_start_value_is_refused_naming_it_and_its_range(tmp_path, name, parameters,
                                                               expected):
    with pytest.raises(ParameterError, match=expected):
        build_component(name, tmp_path, parameters)
    assert not list(tmp_path.iterdir())            # refused before anything is built


# ---- governor physics -----------------------------------------------------------------------

def test_schedule_interpolates_holds_outside_and_integrates_exactly():
    s = governor.Schedule([1.0, 2.0, 2.0, 4.0], [10.0, 30.0, 50.0, 10.0])
    assert s(0.0) == 10.0 and s(1.0) == 10.0 and s(1.5) == 20.0
    assert s(2.0) == 50.0                            # the later of two points at one time
    assert s(3.0) == 30.0 and s(4.0) == 10.0 and s(9.0) == 10.0
    # piecewise areas: [0,1] 10, [1,2] 20, [2,4] 60, [4,5] 10
    assert s.integral(0.0, 5.0) == pytest.approx(100.0, rel=1e-15)
    assert s.integral(1.25, 1.75) == pytest.approx(0.5 * 20.0, rel=1e-15)
    assert s.integral(1.5, 3.0) == pytest.approx(12.5 + 40.0, rel=1e-15)


def _closed_loop(parameters, inertia, load, t_end, h=1e-3, model=None):
    """The governor on a shaft J*dw/dt = tau - load (explicit Euler, zero-order hold), its
    speed measured without filter (T_filter = 0): the PI law itself is under test."""
    p, u = start_values("governor", {"T_filter": 0.0, **parameters})
    gov = model or governor.MODEL()
    gov.initialize(p, u, 0.0)
    w, rows = u["w_meas"], []
    for k in range(round(t_end / h)):
        t = k * h
        gov.set_inputs({"w_meas": w})
        out = gov.outputs()
        rows.append((t, w, out["tau"], out["w_set"], out["w_error"]))
        ok, message = gov.do_step(t, h, {"w_meas": w})
        assert ok, message
        w += h * (out["tau"] - load) / inertia
    return rows, p


def test_governor_reaches_the_set_point_with_zero_error_under_a_constant_load():
    # default schedule: 300 rpm at t = 0 ramping to 3000 rpm at 1 s; 150 N.m load on 0.5 kg.m2
    rows, p = _closed_loop({}, inertia=0.5, load=150.0, t_end=6.0)
    t, w, tau, w_set, error = rows[-1]
    assert w_set == 3000 * RPM
    assert abs(error) < 1e-9 and abs(w - w_set) < 1e-9
    assert tau == pytest.approx(150.0, abs=1e-9)
    assert all(p["tau_min"] <= r[2] <= p["tau_max"] for r in rows)


def test_a_start_at_steady_state_has_no_transient():
    rows, _ = _closed_loop({"n_points": 1, "tau_start": 150.0}, inertia=0.5, load=150.0,
                           t_end=0.5)
    assert {r[2] for r in rows} == {150.0} and {r[4] for r in rows} == {0.0}
    assert {r[1] for r in rows} == {300 * RPM}


class _WindingGovernor(governor.Governor):
    """The same PI without anti-windup: it integrates whatever the output does."""

    def do_step(self, t, h, inputs):
        self.set_inputs(inputs)
        self.I += self.p["Ki"] * (self.schedule.integral(t, t + h) - self.w_meas * h)
        self.t = t + h
        return True, ""


@pytest.mark.parametrize("direction", ["up", "down"])
def test_torque_limits_hold_and_the_output_leaves_a_limit_promptly(direction):
    # a ramp the limits cannot follow: up, 715 N.m needed against tau_max = 500; down, the
    # motor cannot brake (tau_min = 0) and only the load decelerates the shaft (75 rad/s2:
    # the set point is reached after about 4.3 s)
    if direction == "up":
        schedule = {"tau_start": 150.0}
        limit = "tau_max"
    else:
        schedule = {"tau_start": 150.0, "n_points": 3, "t_sched[2]": 0.5, "t_sched[3]": 1.0,
                    "w_sched[1]": 3000 * RPM, "w_sched[2]": 3000 * RPM, "w_sched[3]": 300 * RPM}
        limit = "tau_min"
    rows, p = _closed_loop(schedule, inertia=2.0, load=150.0, t_end=9.0)
    taus = [r[2] for r in rows]
    assert all(p["tau_min"] <= x <= p["tau_max"] for x in taus)
    assert p[limit] in taus                                     # the ramp saturated it
    last_on_limit = max(k for k, x in enumerate(taus) if x == p[limit])
    sign = 1.0 if direction == "up" else -1.0
    saturated_from = taus.index(p[limit])
    turn = next(k for k in range(saturated_from, len(rows)) if sign * rows[k][4] < 0.0)
    # conditional integration: off the limit before the error even changes sign
    assert last_on_limit < turn
    overshoot = max(-sign * r[4] for r in rows[turn:])
    wound, _ = _closed_loop(schedule, inertia=2.0, load=150.0, t_end=9.0,
                            model=_WindingGovernor())
    wound_turn = next(k for k in range(saturated_from, len(wound)) if sign * wound[k][4] < 0.0)
    wound_overshoot = max(-sign * r[4] for r in wound[wound_turn:])
    assert overshoot < 0.2 * wound_overshoot, (overshoot, wound_overshoot)
    assert abs(rows[-1][4]) < 1e-6                              # and it settles


def test_anti_windup_holds_the_integrator_while_saturated():
    gov, p, u = _model("governor", {"n_points": 1, "w_sched[1]": 200.0, "T_filter": 0.0})
    low = {"w_meas": 100.0}                         # e = +100 rad/s: Kp*e = 2000 > tau_max
    for k in range(1000):
        gov.set_inputs(low)
        assert gov.outputs()["tau"] == p["tau_max"]
        assert gov.do_step(k * 1e-3, 1e-3, low)[0]
    assert gov.I == p["tau_start"]                  # held: not 1 + 200*100*1 = 20001 N.m
    gov.set_inputs({"w_meas": 201.0})               # e = -1 rad/s: off the limit at once
    assert gov.outputs()["tau"] == max(p["tau_min"], -p["Kp"] + p["tau_start"])


def test_governor_output_is_the_direct_feedthrough_of_the_input():
    gov, p, u = _model("governor", {"n_points": 1, "T_filter": 0.0})
    w_set = p["w_sched[1]"]
    for w in (w_set, w_set - 1.0, w_set - 10.0, w_set + 0.01):
        gov.set_inputs({"w_meas": w})
        out = gov.outputs()
        assert out["w_error"] == w_set - w and out["w_set"] == w_set
        assert out["tau"] == min(max(p["Kp"] * (w_set - w) + p["tau_start"], 0.0), 500.0)


def test_the_speed_filter_follows_its_exponential_and_damps_mesh_frequency_ripple():
    """T_filter = 2 ms: after a step of w_meas the filtered speed is the exact exponential, and
    a 1 kHz ripple of the measured speed reaches the torque attenuated by the first-order
    filter's gain 1/sqrt(1 + (omega T)^2) = 0.0793 (12.6 times), where without the filter it
    would pass at Kp."""
    gov, p, u = _model("governor", {"n_points": 1, "Ki": 0.0, "T_filter": 2e-3})
    w_set = p["w_sched[1]"]
    h = 1e-4
    for k in range(50):                                 # 5 ms after a 10 rad/s drop
        assert gov.do_step(k * h, h, {"w_meas": w_set - 10.0})[0]
    expected = w_set - 10.0 * (1.0 - math.exp(-50 * h / 2e-3))
    assert gov.w_f == pytest.approx(expected, rel=1e-13)
    assert gov.outputs()["w_error"] == pytest.approx(w_set - expected, rel=1e-12)
    amplitude = {}
    for T in (0.0, 2e-3):
        gov, p, u = _model("governor", {"n_points": 1, "Ki": 0.0, "T_filter": T,
                                        "tau_start": 100.0})   # off the limits
        h, f = 1e-6, 1000.0
        taus = []
        for k in range(20000):                          # 20 ms: 20 ripple periods
            w = w_set + math.sin(2 * math.pi * f * k * h)
            gov.set_inputs({"w_meas": w})
            taus.append(gov.outputs()["tau"])
            assert gov.do_step(k * h, h, {"w_meas": w})[0]
        late = taus[10000:]                             # the filter's transient gone
        amplitude[T] = (max(late) - min(late)) / 2.0
    assert amplitude[0.0] == pytest.approx(p["Kp"], rel=1e-3)
    gain = 1.0 / math.sqrt(1.0 + (2 * math.pi * 1000.0 * 2e-3) ** 2)
    assert amplitude[2e-3] == pytest.approx(p["Kp"] * gain, rel=1e-2)


# ---- fan physics ----------------------------------------------------------------------------

def test_fan_without_inertia_is_the_closed_form():
    for parameters in ({}, {"tau_0": 3.0, "w_eps": 2.0}):
        model, p, _ = _model("fan", parameters)
        for w in (-300.0, -1.0, 0.0, 0.5, 100.0, 3000 * RPM):
            model.set_inputs({"w": w})
            out = model.outputs()
            expected = p["tau_0"] * math.tanh(w / p["w_eps"]) + p["K"] * w * abs(w)
            assert out["tau"] == pytest.approx(expected, rel=1e-15, abs=1e-300)
            assert out["w_fan"] == w and out["P"] == out["tau"] * w
    model, p, _ = _model("fan")
    model.set_inputs({"w": 3000 * RPM})
    assert model.outputs()["tau"] == pytest.approx(197.392088, rel=1e-8)   # 2e-3*314.16^2


def test_fan_with_inertia_starts_steady_and_settles_to_k_w_squared():
    model, p, u = _model("fan", {"J": 0.05, "tau_0": 2.0})
    start = model.outputs()
    assert start["w_fan"] == p["w_start"] == u["w"]
    assert start["tau"] == pytest.approx(fan.drag(p, p["w_start"]), rel=1e-15)
    w = 3000 * RPM
    h = 1e-3
    for k in range(3000):
        assert model.do_step(k * h, h, {"w": w})[0]
    out = model.outputs()
    assert out["w_fan"] == pytest.approx(w, rel=1e-12)
    assert out["tau"] == pytest.approx(2.0 * math.tanh(w) + p["K"] * w * w, rel=1e-10)
    assert out["P"] == out["tau"] * w


def test_fan_shaft_oscillation_matches_the_closed_form():
    # no drag and no damping: w_fan = w - (w - w_start)*cos(omega t), tau = k*theta with
    # theta = (w - w_start)/omega*sin(omega t), omega = sqrt(k/J) = 100 rad/s. One RK4 substep
    # per step (omega*h = 0.1, under 1/20 of the period): RK4's phase error on an oscillator is
    # (omega*h)^5/120 per step, 1000 steps give 8.3e-5 of the amplitude (10 rad/s, and 100 N.m
    # for tau); the error must shrink 2^4 = 16-fold when the step halves (fourth order).
    errors = []
    for h in (1e-3, 5e-4):
        model, p, _ = _model("fan", {"K": 0.0, "c_shaft": 0.0, "J": 0.1, "k_shaft": 1e3,
                                     "w_start": 10.0, "w": 20.0})
        omega = 100.0
        assert model.substeps(h) == 1
        n = round(1.0 / h)
        for k in range(n):
            assert model.do_step(k * h, h, {"w": 20.0})[0]
        t = n * h
        out = model.outputs()
        bound = n * (omega * h) ** 5 / 120.0
        err_w = abs(out["w_fan"] - (20.0 - 10.0 * math.cos(omega * t)))
        err_tau = abs(out["tau"] - 1e3 * 10.0 / omega * math.sin(omega * t))
        assert err_w < 2.0 * bound * 10.0 and err_tau < 2.0 * bound * 100.0
        errors.append(err_w)
    assert 12.0 < errors[0] / errors[1] < 20.0


def test_fan_substeps_follow_the_natural_period_and_a_huge_count_is_refused():
    model, p, _ = _model("fan", {"J": 1e-3, "k_shaft": 1e6, "c_shaft": 0.0, "K": 0.0})
    omega = math.sqrt(1e6 / 1e-3)
    h = 1e-3
    assert model.substeps(h) == math.ceil(20 * h * omega / (2 * math.pi))
    assert model.substeps(1e-7) == 1            # at least one substep, no more needed
    stiff, _, _ = _model("fan", {"J": 1e-6, "k_shaft": 1e12})
    before = stiff.get_state()
    ok, message = stiff.do_step(0.0, 1e-3, {"w": stiff.w})
    assert not ok and "more than 1000000" in message and "smaller communication step" in message
    assert stiff.get_state() == before
    assert stiff.do_step(0.0, 1e-6, {"w": stiff.w})[0]        # a small step is taken


# ---- clock ----------------------------------------------------------------------------------

def _clock_run(points, window=5e-3, start_time=0.0):
    model, _, _ = _model("clock", {"window": window}, start_time)
    assert model.outputs() == {"reset": False, "window_index": 0}
    seen = []
    for t, h in points:
        assert model.do_step(t, h, {})[0]
        seen.append((model.outputs()["reset"], model.outputs()["window_index"]))
    return seen, model


@pytest.mark.parametrize("master", ["k*h", "t += h", "nanoseconds"])
def test_clock_resets_exactly_at_each_window_boundary(master):
    h, n = 1e-4, 5000                                  # 0.5 s: 100 windows of 5 ms
    if master == "k*h":
        times = [k * h for k in range(n + 1)]
    elif master == "t += h":
        times = [0.0]
        for _ in range(n):
            times.append(times[-1] + h)
    else:
        times = [k * 100_000 / 1e9 for k in range(n + 1)]
    seen, _ = _clock_run([(a, b - a) for a, b in zip(times, times[1:])])
    resets = [k for k, (reset, _) in enumerate(seen) if reset]
    assert resets == [50 * j - 1 for j in range(1, 101)]
    assert [index for _, index in seen] == [(k + 1) // 50 for k in range(n)]


def test_clock_counts_from_the_start_time_and_warns_once_when_a_step_passes_a_boundary():
    seen, _ = _clock_run([(0.37 + k * 1e-3, 1e-3) for k in range(12)], start_time=0.37)
    assert [k for k, (reset, _) in enumerate(seen) if reset] == [4, 9]
    seen, model = _clock_run([(k * 3e-3, 3e-3) for k in range(5)])     # ends 3, 6, ... 15 ms
    assert seen == [(False, 0), (False, 1), (False, 1), (False, 2), (True, 3)]
    assert len(model.warnings) == 1 and "without ending on it" in model.warnings[0]


# ---- state as plain data ----------------------------------------------------------------------

@pytest.mark.parametrize("name, parameters, inputs", [
    ("governor", {}, {"w_meas": 40.0}),
    ("fan", {"J": 0.05, "tau_0": 1.0}, {"w": 250.0}),
    ("clock", {"window": 2e-3}, {}),
])
def test_physics_state_round_trips_through_json_bit_for_bit(name, parameters, inputs):
    model, p, u = _model(name, parameters)
    h = 1e-3
    for k in range(37):
        assert model.do_step(k * h, h, inputs)[0]
    state = json.loads(json.dumps(model.get_state()))

    def go_on(m):
        outs = []
        for k in range(37, 60):
            assert m.do_step(k * h, h, inputs)[0]
            outs.append(m.outputs())
        return outs

    reference = go_on(model)
    again = MODELS[name].MODEL()
    again.initialize(p, {**u, **inputs}, 0.0)
    again.set_state(state)
    assert go_on(again) == reference
    bad = dict(state, t=math.nan)
    with pytest.raises(T.ModelError, match="state field t = nan"):
        again.set_state(bad)
    with pytest.raises(T.ModelError,
                       match=f"not a .* state of version {MODELS[name].STATE_VERSION}"):
        again.set_state(dict(state, version=99))


# ---- the FMUs under fmpy (each in a subprocess) ----------------------------------------------

def test_each_fmu_simulates_alone_with_fmpy_and_matches_the_closed_forms(fmus):
    for name in MODELS:
        out = run_fmus(fmus, f'''
            import fmpy
            r = fmpy.simulate_fmu(FMU[{name!r}], validate=True)
            done(names=list(r.dtype.names), rows=[[float(x) for x in row] for row in r])
        ''')
        rows = [dict(zip(out["names"], row)) for row in out["rows"]]
        assert rows[-1]["time"] == pytest.approx(float(MODELS[name].DEFAULT_EXPERIMENT
                                                       ["stopTime"]))
        if name == "governor":
            # w_meas held at 300 rpm: the set point ramps to 3000 rpm at 1 s, the torque
            # rises to tau_max and stays there, the integrator held
            s = governor.Schedule([0.0, 1.0], [300 * RPM, 3000 * RPM])
            for row in rows:
                assert row["w_set"] == pytest.approx(s(row["time"]), rel=1e-12)
                assert row["w_error"] == pytest.approx(row["w_set"] - 300 * RPM, abs=1e-9)
                assert 0.0 <= row["tau"] <= 500.0
            assert rows[0]["tau"] == 1.0 and rows[-1]["tau"] == 500.0
        elif name == "fan":
            w = 300 * RPM
            assert all(row["tau"] == pytest.approx(2e-3 * w * w, rel=1e-15) for row in rows)
            assert all(row["P"] == pytest.approx(row["tau"] * w, rel=1e-15) for row in rows)
        else:
            for row in rows:
                k = round(row["time"] / 5e-3)
                on_boundary = k >= 1 and abs(row["time"] - k * 5e-3) < 1e-12
                assert bool(row["reset"]) == on_boundary, row
                assert row["window_index"] == math.floor(row["time"] / 5e-3 + 1e-9)
            assert rows[-1]["window_index"] == 20


def test_fmu_state_get_set_and_serialize_are_bit_exact(fmus):
    out = run_fmus(fmus, '''
        cases = {"governor": ("w_meas", 60.0, {}), "fan": ("w", 200.0, {"J": 0.05}),
                 "clock": (None, None, {"window": 2e-3})}
        result = {}
        for name, (input_, value, start) in cases.items():
            outputs = [v.name for v in fmi.model_description(FMU[name]).modelVariables
                       if v.causality == "output"]
            with fmi.instance(FMU[name], start, echo=quiet) as a, \\
                    fmi.instance(FMU[name], start, echo=quiet, instance_name="b") as b:
                def run(inst, n):
                    seen = []
                    for _ in range(n):
                        if input_:
                            fmi.set_value(inst, input_, value + inst.time)
                        fmi.do_step(inst, 1e-3)
                        seen.append(fmi.get_values(inst, outputs))
                    return seen
                run(a, 25)
                state = fmi.get_state(a)
                data = fmi.serialize_state(a, state)
                first = run(a, 20)
                fmi.set_state(a, state)
                again = run(a, 20)
                copy = fmi.deserialize_state(b, data, state.time)
                fmi.set_state(b, copy)          # another instance of the same build
                other = run(b, 20)
                result[name] = [first == again, first == other, len(first), first[-1]]
        done(result=result)
    ''')
    for name, (same, same_other, n, last) in out["result"].items():
        assert same and same_other and n == 20, name
    assert not [m for s, m in out["logged"] if s >= 2]


def test_outputs_in_initialization_mode_and_direct_feedthrough(fmus):
    out = run_fmus(fmus, '''
        seen = {}
        with fmi.instance(FMU["governor"], {"tau_start": 5.0, "T_filter": 0.0}, echo=quiet,
                          initialize=False) as inst:
            seen["gov_init"] = fmi.get_values(inst, ["tau", "w_set", "w_error", "w_meas"])
            fmi.set_value(inst, "w_meas", 30.0)
            seen["gov_init_set"] = fmi.get_values(inst, ["tau", "w_error"])
            fmi.exit_initialization(inst)
            fmi.set_value(inst, "w_meas", 31.0)
            seen["gov_after"] = fmi.get_values(inst, ["tau", "w_error"])
        for J in (0.0, 0.05):
            with fmi.instance(FMU["fan"], {"J": J}, echo=quiet) as inst:
                before = fmi.get_value(inst, "tau")
                fmi.set_value(inst, "w", 100.0)
                seen[f"fan_{J}"] = [before, fmi.get_values(inst, ["tau", "w_fan", "P"])]
        with fmi.instance(FMU["clock"], echo=quiet, initialize=False) as inst:
            seen["clock_init"] = fmi.get_values(inst, ["reset", "window_index"])
        done(seen=seen)
    ''')
    seen = out["seen"]
    w0 = 300 * RPM
    assert seen["gov_init"] == {"tau": 5.0, "w_set": w0, "w_error": 0.0, "w_meas": w0}
    assert seen["gov_init_set"] == {"tau": pytest.approx(20.0 * (w0 - 30.0) + 5.0),
                                    "w_error": pytest.approx(w0 - 30.0)}
    assert seen["gov_after"] == {"tau": pytest.approx(20.0 * (w0 - 31.0) + 5.0),
                                 "w_error": pytest.approx(w0 - 31.0)}
    before, after = seen["fan_0.0"]
    assert before == pytest.approx(2e-3 * w0 * w0) and after == pytest.approx(
        {"tau": 2e-3 * 1e4, "w_fan": 100.0, "P": 2e-3 * 1e6})
    before, after = seen["fan_0.05"]                 # through the shaft damping c = 5 only
    assert after["tau"] == pytest.approx(before + 5.0 * (100.0 - w0), rel=1e-12)
    assert after["w_fan"] == w0 and after["P"] == pytest.approx(after["tau"] * 100.0)
    assert seen["clock_init"] == {"reset": False, "window_index": 0}


def test_all_components_in_one_process_drive_a_shaft_to_the_set_point(fmus):
    # governor -> shaft (J = 1 kg.m2, integrated here) <- two FanLoad instances (one with
    # fan inertia, set at instantiation) and the clock: at the end tau_governor = 2*K*w^2
    out = run_fmus(fmus, '''
        h, n = 1e-3, 5000
        w = 300 * math.pi / 30
        gov_start = {"tau_start": 2 * 2e-3 * w * w}
        with fmi.instance(FMU["governor"], gov_start, echo=keep) as gov, \\
                fmi.instance(FMU["fan"], {"w": w}, echo=keep, instance_name="fan1") as fan1, \\
                fmi.instance(FMU["fan"], {"w": w, "J": 0.05}, echo=keep,
                             instance_name="fan2") as fan2, \\
                fmi.instance(FMU["clock"], echo=keep) as clock:
            resets = 0
            t0 = time.perf_counter()
            for k in range(n):
                fmi.set_value(gov, "w_meas", w)
                fmi.set_value(fan1, "w", w)
                fmi.set_value(fan2, "w", w)
                tau = fmi.get_value(gov, "tau")
                load = fmi.get_value(fan1, "tau") + fmi.get_value(fan2, "tau")
                for inst in (gov, fan1, fan2, clock):
                    inst.time = k * h
                    fmi.do_step(inst, h)
                resets += fmi.get_value(clock, "reset")
                w += h * (tau - load) / 1.0
            seconds = time.perf_counter() - t0
            fmi.set_value(gov, "w_meas", w)
            fmi.set_value(fan1, "w", w)
            fmi.set_value(fan2, "w", w)
            end = {"w": w, "gov": fmi.get_values(gov, ["tau", "w_set", "w_error"]),
                   "fan1": fmi.get_value(fan1, "tau"), "fan2": fmi.get_value(fan2, "tau"),
                   "index": fmi.get_value(clock, "window_index"), "resets": resets,
                   "seconds": seconds}
        done(**end)
    ''')
    w_set = 3000 * RPM
    assert out["gov"]["w_set"] == w_set
    assert abs(out["gov"]["w_error"]) < 1e-6 and out["w"] == pytest.approx(w_set, rel=1e-9)
    assert out["fan1"] == pytest.approx(2e-3 * w_set ** 2, rel=1e-9)
    assert out["fan2"] == pytest.approx(2e-3 * w_set ** 2, rel=1e-6)
    assert out["gov"]["tau"] == pytest.approx(out["fan1"] + out["fan2"], rel=1e-6)
    assert out["index"] == 1000 and out["resets"] == 1000
    assert not [m for s, m in out["logged"] if s >= 1]


# ---- wrong calls: logged, never fatal ----------------------------------------------------------

def test_wrong_calls_are_refused_with_a_message_and_never_fatal(fmus, tmp_path):
    other = export_component("fan", tmp_path)          # another build of FanLoad (its uid)
    out = run_fmus({**fmus, "other_fan": other}, '''
        r = {}
        s = raw(FMU["fan"], logging_on=False)
        s.setupExperiment(startTime=0.0, stopTime=0.01)
        s.setReal([s.vr["K"]], [-1.0])              # out of range: refused, named
        s.enterInitializationMode()
        s.exitInitializationMode()
        r["step_refused"] = attempt(s.doStep, 0.0, 1e-3)
        r["bad_vr"] = s.getReal([9999])[0]
        s.reset()                                    # a fresh instance: start values again
        r["K_after_reset"] = s.getReal([s.vr["K"]])[0]
        s.setupExperiment(startTime=0.0)
        s.enterInitializationMode()
        s.exitInitializationMode()
        r["step_after_reset"] = attempt(s.doStep, 0.0, 1e-3)
        good = raw(FMU["fan"], "good", logging_on=True)
        good.setupExperiment(startTime=0.0, stopTime=0.01)
        good.enterInitializationMode()
        good.exitInitializationMode()
        r["second_exit"] = attempt(good.exitInitializationMode)
        fixed = raw(FMU["fan"], "fixed", logging_on=True)
        fixed.setupExperiment(startTime=0.0)
        fixed.enterInitializationMode()
        fixed.exitInitializationMode()
        r["fixed_after_init"] = attempt(fixed.setReal, [fixed.vr["J"]], [1.0])
        r["fixed_then_step"] = attempt(fixed.doStep, 0.0, 1e-3)
        g2 = raw(FMU["governor"], "gov", logging_on=True)
        g2.setupExperiment(startTime=0.0, stopTime=0.003)
        g2.enterInitializationMode()
        g2.exitInitializationMode()
        state = g2.getFMUstate()
        r["steps"] = [attempt(g2.doStep, k * 1e-3, 1e-3) for k in range(3)]
        r["past_stop"] = attempt(g2.doStep, 3e-3, 1e-3)
        r["wrong_time"] = attempt(g2.doStep, 0.5, 1e-3)
        r["zero_step"] = attempt(g2.doStep, 3e-3, 0.0)
        g2.terminate()
        r["after_terminate"] = attempt(g2.doStep, 3e-3, 1e-3)
        g2.setFMUstate(state)                        # a valid state revives the instance
        r["revived"] = attempt(g2.doStep, 0.0, 1e-3)
        r["garbage_state"] = attempt(
            lambda: g2.setFMUstate(g2.deSerializeFMUstate(b"not json at all")))
        r["still_steps"] = attempt(g2.doStep, 1e-3, 1e-3)
        foreign = raw(FMU["other_fan"], "foreign", logging_on=True)
        foreign.setupExperiment(startTime=0.0)
        foreign.enterInitializationMode()
        foreign.exitInitializationMode()
        data = foreign.serializeFMUstate(foreign.getFMUstate())
        r["foreign_state"] = attempt(lambda: good.setFMUstate(good.deSerializeFMUstate(data)))
        r["good_steps"] = attempt(good.doStep, 0.0, 1e-3)
        done(r=r, errors=[m for st, m in LOGGED if st >= 3])
    ''')
    r, errors, stderr = out["r"], out["errors"], out["stderr"]
    assert "K = -1.0 N.m.s2/rad2 is out of range: allowed [0, 1000] N.m.s2/rad2" in stderr
    assert "discard" in r["step_refused"].lower() or "status 2" in r["step_refused"]
    assert "doStep not taken: refused: K = -1.0" in stderr          # the reason repeated
    assert r["bad_vr"] == 0.0 and "value reference 9999 is no variable" in stderr
    assert r["K_after_reset"] == 2e-3 and r["step_after_reset"] == "OK"
    assert r["second_exit"] == "OK" and any("exitInitializationMode called again" in m
                                            for m in errors)
    assert any("J is a fixed parameter" in m for m in errors)
    assert r["fixed_after_init"] == "OK" and r["fixed_then_step"] != "OK"
    assert r["steps"] == ["OK"] * 3
    assert r["past_stop"] != "OK" and any("passes the stopTime" in m for m in errors)
    assert r["wrong_time"] != "OK" and "but the model is at" in stderr
    assert r["zero_step"] != "OK" and "must be positive and finite" in stderr
    assert r["after_terminate"] != "OK" and any("after fmi2Terminate" in m for m in errors)
    assert r["revived"] == "OK" and r["still_steps"] == "OK"
    assert any("not a PIGovernor FMU state of version 1" in m for m in errors)
    assert any("taken from another FMU or build" in m for m in errors)
    assert r["good_steps"] == "OK"
    assert "fatal" not in json.dumps(r).lower()


# ---- the other masters of the drivetrain --------------------------------------------------------

def test_libcosimpy_and_ecospy_run_the_components_as_fmpy_does(fmus):
    # all three components and a second FanLoad instance in one execution of each master;
    # communication points differ in the last bits (libcosim: integer nanoseconds, ecospy:
    # t += h), so the governor agrees to round-off and the clock exactly
    out = run_fmus(fmus, '''
        N, H = 50, 1e-3
        got = {}
        vr = {n: {v.name: v.valueReference for v in fmi.model_description(FMU[n]).modelVariables}
              for n in FMU}
        try:
            from libcosimpy.CosimExecution import CosimExecution
            from libcosimpy.CosimObserver import CosimObserver
            from libcosimpy.CosimSlave import CosimLocalSlave
        except ImportError:
            got["libcosim"] = None
        else:
            ex = CosimExecution.from_step_size(step_size=int(round(H * 1e9)))
            idx = {n: ex.add_local_slave(local_slave=CosimLocalSlave(fmu_path=FMU[k],
                                                                      instance_name=n))
                   for n, k in (("governor", "governor"), ("fan1", "fan"), ("fan2", "fan"),
                                ("clock", "clock"))}
            obs = CosimObserver.create_last_value()
            ex.add_observer(observer=obs)
            assert ex.step(step_count=N)
            g, f, c = vr["governor"], vr["fan"], vr["clock"]
            got["libcosim"] = {
                "tau": obs.last_real_values(slave_index=idx["governor"],
                                            variable_references=[g["tau"]])[0],
                "w_set": obs.last_real_values(slave_index=idx["governor"],
                                              variable_references=[g["w_set"]])[0],
                "fan": [obs.last_real_values(slave_index=idx[n], variable_references=[f["tau"]])[0]
                        for n in ("fan1", "fan2")],
                "reset": obs.last_boolean_values(slave_index=idx["clock"],
                                                 variable_references=[c["reset"]])[0],
                "index": obs.last_integer_values(slave_index=idx["clock"],
                                                 variable_references=[c["window_index"]])[0]}
        try:
            from ecospy import EcosSimulation, EcosSimulationStructure
        except ImportError:
            got["ecos"] = None
        else:
            s = EcosSimulationStructure()
            for n, k in (("governor", "governor"), ("fan1", "fan"), ("fan2", "fan"),
                         ("clock", "clock")):
                s.add_model(n, FMU[k])
            with EcosSimulation(structure=s, step_size=H) as sim:
                sim.init()
                sim.step(N)
                got["ecos"] = {"tau": sim.get_real("governor::tau"),
                               "w_set": sim.get_real("governor::w_set"),
                               "fan": [sim.get_real(f"{n}::tau") for n in ("fan1", "fan2")],
                               "reset": sim.get_bool("clock::reset"),
                               "index": sim.get_integer("clock::window_index")}
                sim.terminate()
        with fmi.instance(FMU["governor"], echo=quiet) as gov, \\
                fmi.instance(FMU["fan"], echo=quiet) as fan, \\
                fmi.instance(FMU["clock"], echo=quiet) as clock:
            for inst in (gov, fan, clock):
                fmi.do_steps(inst, N, H)
            got["fmpy"] = {**fmi.get_values(gov, ["tau", "w_set"]),
                           "fan": [fmi.get_value(fan, "tau")] * 2,
                           "reset": fmi.get_value(clock, "reset"),
                           "index": fmi.get_value(clock, "window_index")}
        done(got=got)
    ''')
    got = out["got"]
    reference = got["fmpy"]
    assert reference["reset"] is True and reference["index"] == 10
    masters = [m for m in ("libcosim", "ecos") if got[m] is not None]
    if not masters:
        pytest.skip("neither libcosimpy nor ecospy is installed")
    for master in masters:
        value = got[master]
        assert value["reset"] == reference["reset"] and value["index"] == reference["index"]
        assert value["fan"] == reference["fan"], master
        for name in ("tau", "w_set"):
            assert value[name] == pytest.approx(reference[name], rel=1e-12), (master, name)


# ---- any call sequence --------------------------------------------------------------------------

CALLS = st.sampled_from(["setup", "enter", "exit", "step", "step_bad", "get_state",
                         "set_state", "serialize", "terminate", "reset", "set_input",
                         "set_parameter", "get"])


@pytest.mark.slow
@settings(max_examples=20, deadline=None, suppress_health_check=list(HealthCheck))
@given(st.lists(st.tuples(CALLS, st.one_of(st.floats(-1e5, 1e5), st.just(math.nan),
                                           st.just(math.inf))), min_size=1, max_size=25))
def test_any_call_sequence_never_crashes_hangs_or_goes_fatal(fmus, calls):
    # the same sequence on all three FMUs in one process; values good and bad (NaN included)
    out = run_fmus(fmus, f'''
        calls = json.loads({json.dumps(calls)!r})
        seen = []
        for name, input_, parameter in (("governor", "w_meas", "Kp"), ("fan", "w", "J"),
                                        ("clock", None, "window")):
            s = raw(FMU[name], name, logging_on=True)
            t, states = 0.0, []
            for call, x in calls:
                try:
                    if call == "setup":
                        s.setupExperiment(startTime=0.0)
                    elif call == "enter":
                        s.enterInitializationMode()
                    elif call == "exit":
                        s.exitInitializationMode()
                    elif call == "step":
                        s.doStep(currentCommunicationPoint=t, communicationStepSize=1e-3)
                        t += 1e-3
                    elif call == "step_bad":
                        s.doStep(currentCommunicationPoint=t + x, communicationStepSize=x * 1e-3)
                    elif call == "get_state":
                        states.append(s.getFMUstate())
                    elif call == "set_state" and states:
                        s.setFMUstate(states[-1])
                    elif call == "serialize" and states:
                        s.setFMUstate(s.deSerializeFMUstate(s.serializeFMUstate(states[-1])))
                    elif call == "terminate":
                        s.terminate()
                    elif call == "reset":
                        s.reset()
                        t = 0.0
                    elif call == "set_input" and input_:
                        s.setReal([s.vr[input_]], [x])
                    elif call == "set_parameter":
                        s.setReal([s.vr[parameter]], [x])
                    elif call == "get":
                        s.getReal([v for v in s.vr.values()][:3])
                    seen.append(call + ": OK")
                except Exception as exc:
                    seen.append(call + ": " + type(exc).__name__ + " " + str(exc)[:80])
        done(seen=seen)
    ''')
    assert len(out["seen"]) == 3 * len(calls)
    assert not any("fatal" in s.lower() for s in out["seen"]), out["seen"]
    assert not [m for s, m in out["logged"] if s >= 4]
