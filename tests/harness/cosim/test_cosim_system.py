"""The drivetrain's system description (harness/cosim): the shipped file, its checks against the
FMUs, SSP 1.0 (schema, round trip, read by pyssp-standard and fmpy) and OSP (libcosimpy), and
what libcosim and ecos make of both files.

Building the five FMUs (four distinct files) takes a few seconds; anything that loads an FMU
into a master runs in a subprocess of its own (pythonfmu 0.7's teardown can corrupt the heap),
which prints one JSON line and ends with os._exit.
"""
from __future__ import annotations

import json
import math
import subprocess
import sys
import textwrap
import zipfile
from dataclasses import replace
from pathlib import Path

import pytest
from lxml import etree

from harness import cosim
from harness.cosim import Connection, FixedInput, Parameter, SystemDescriptionError
from harness.cosim import ssp as ssp_module
from tests.paths import ROOT

SYSTEM = ROOT / "models" / "drivetrain" / "system.toml"
BASELINE = ROOT / "models" / "baseline.toml"
RPM = 2.0 * math.pi / 60.0
TIMEOUT = 300
FILE_ORDER = ["governor.tau -> gear.tau_in", "gear.w_in -> governor.w_meas",
              "gear.w_out1 -> fan1.w", "fan1.tau -> gear.tau_load1", "gear.w_out2 -> fan2.w",
              "fan2.tau -> gear.tau_load2", "clock.reset -> gear.stats_reset"]


@pytest.fixture(scope="module")
def system():
    return cosim.load_system(SYSTEM)


@pytest.fixture(scope="module")
def fmus(system, tmp_path_factory):
    from harness import build
    if not hasattr(build, "build_component"):
        pytest.skip("harness.build.build_component (the component FMUs) is not in this tree")
    return cosim.build_system(system, tmp_path_factory.mktemp("fmus"))


@pytest.fixture(scope="module")
def descriptions(fmus):
    return cosim.read_model_descriptions(fmus)


@pytest.fixture(scope="module")
def checked(system, descriptions):
    return cosim.check_system(system, descriptions)


@pytest.fixture(scope="module")
def files(system, fmus, tmp_path_factory):
    out = tmp_path_factory.mktemp("files")
    return {"ssp": cosim.write_ssp(system, fmus, out / "drivetrain.ssp"),
            "osp": cosim.write_osp(system, fmus, out / "osp")}


# ---- the shipped file -------------------------------------------------------------------------

def test_shipped_system_loads(system):
    assert system.name == "drivetrain"
    assert (system.step, system.window) == (1e-4, 5e-3)
    assert system.scenario == "runup" and system.duration == 6.0 and system.steps == 60000
    assert system.scenarios == ("runup", "hold", "coastdown", "quick")
    assert [c.name for c in system.components] == ["gear", "governor", "fan1", "fan2", "clock"]
    assert [c.kind for c in system.components] == ["crossgeartrain", "governor", "fan", "fan",
                                                   "clock"]
    assert system.component("gear").fmu_spec == str(BASELINE.resolve())
    assert [str(c) for c in system.connections] == FILE_ORDER
    assert [c.unit for c in system.connections] == ["N.m", "rad/s", "rad/s", "N.m", "rad/s",
                                                    "N.m", None]
    assert system.fixed_inputs == (FixedInput("gear", "f_mesh", "Real", 0.0, "Hz"),)
    gear = system.component("gear").values()
    start = 2.0 * math.tanh(300 * RPM) + 5e-4 * (300 * RPM) ** 2      # each fan at 300 rpm
    assert gear == pytest.approx({"mesh_phase_source": 1, "w_in_start": 300 * RPM,
                                  "tau_in": 2 * start, "tau_load1": start,
                                  "tau_load2": start}, rel=1e-15)
    # connected inputs start at their sources' start values (ecos transfers once at init)
    assert system.component("governor").values()["w_meas"] == pytest.approx(300 * RPM)
    assert system.component("fan1").values()["w"] == pytest.approx(300 * RPM)
    governor = system.component("governor").values()
    assert governor["n_points"] == 4
    assert [governor[f"t_sched[{i}]"] for i in range(1, 5)] == [0.0, 0.5, 5.5, 6.0]
    assert [governor[f"w_sched[{i}]"] for i in range(1, 5)] == pytest.approx(
        [300 * RPM, 300 * RPM, 3000 * RPM, 3000 * RPM], rel=1e-15)
    assert "t_sched[5]" not in governor
    assert system.component("clock").parameters == (Parameter("window", "Real", 5e-3, "s"),)


@pytest.mark.parametrize("name, start_rpm, end_rpm, duration",
                         [("runup", 300, 3000, 6.0), ("hold", 1800, 1800, 1.0),
                          ("coastdown", 3000, 300, 6.0)])
def test_scenarios_start_at_steady_state(name, start_rpm, end_rpm, duration):
    from fmu_src.components import fan
    from fmu_src import model_file
    system = cosim.load_system(SYSTEM, scenario=name)
    assert (system.scenario, system.duration) == (name, duration)
    gear = {**model_file.load_model(BASELINE), **system.component("gear").values()}
    governor = system.component("governor").values()
    n = governor["n_points"]
    w_sched = [governor[f"w_sched[{i}]"] for i in range(1, n + 1)]
    t_sched = [governor[f"t_sched[{i}]"] for i in range(1, n + 1)]
    assert (w_sched[0], w_sched[-1]) == pytest.approx((start_rpm * RPM, end_rpm * RPM))
    assert t_sched[0] == 0.0 and t_sched[-1] == duration
    if start_rpm != end_rpm:          # ~0.5 s hold, ~5 s ramp, ~0.5 s hold
        assert t_sched == [0.0, 0.5, 5.5, 6.0] and w_sched[1] == w_sched[0]
    else:                             # 1800 rpm: mesh frequency z_b*n/60 = 1650 Hz
        assert gear["z_b"] * start_rpm / 60.0 == 1650.0
    w_in = gear["w_in_start"]
    assert w_in == w_sched[0]
    torque = 0.0
    for fan_name, z, r in (("fan1", "z_a", "r_a"), ("fan2", "z_c", "r_c")):
        fan_values = system.component(fan_name).values()
        w_out = w_in * gear["z_b"] / gear[z]
        assert fan_values["w_start"] == pytest.approx(w_out, rel=1e-15)
        torque += fan.drag(fan_values, w_out) * gear["r_b"] / gear[r]
    assert governor["tau_start"] == pytest.approx(torque, rel=1e-12)


def test_overrides_apply_over_the_scenario():
    system = cosim.load_system(SYSTEM, scenario="hold",
                               overrides={"gear.beta_deg": 20.0, "fan1.K": 1e-3})
    assert system.component("gear").values()["beta"] == pytest.approx(20 * math.pi / 180)
    assert system.component("fan1").values()["K"] == 1e-3
    assert system.component("fan2").values()["K"] == 5e-4
    system = cosim.load_system(SYSTEM, overrides=["governor.Kp=10", "gear.w_in_start_rpm=600"])
    assert system.component("governor").values()["Kp"] == 10
    assert system.component("gear").values()["w_in_start"] == pytest.approx(600 * RPM)


def test_step_and_window_given_replace_the_files():
    system = cosim.load_system(SYSTEM, "hold", step=2e-4, window=1e-2)
    assert (system.step, system.window, system.steps) == (2e-4, 1e-2, 5000)
    assert system.component("clock").values() == {"window": 1e-2}
    with pytest.raises(SystemDescriptionError, match="window = 0.005 s is not a whole number "
                                                      "of steps of 0.0003 s"):
        cosim.load_system(SYSTEM, step=3e-4)
    with pytest.raises(SystemDescriptionError, match="step: expected a positive number"):
        cosim.load_system(SYSTEM, step=0.0)


def _edited(tmp_path, old: str, new: str) -> Path:
    text = SYSTEM.read_text().replace('"../baseline.toml"', repr(str(BASELINE)))
    assert old in text, old
    path = tmp_path / "system.toml"
    path.write_text(text.replace(old, new, 1))
    return path


@pytest.mark.parametrize("old, new, expected", [
    ('default_scenario = "runup"', 'default_scenario = "run-up"',
     "scenario 'run-up': not in the file (scenarios: runup, hold, coastdown, quick)"),
    ("[scenarios.hold.set]\n", "[scenarios.hold.set]\nfan3 = { K = 1.0 }\n",
     "scenarios.hold.set.fan3: no component 'fan3'"),
    ('"gear.w_in -> governor.w_meas" = "rad/s"', '"gear.w_in => governor.w_meas" = "rad/s"',
     "connection 'gear.w_in => governor.w_meas': expected \"source.output -> target.input\""),
    ("set = { mesh_phase_source = 1 }", "set = { mesh_phase_source = 1, beta_dg = 10 }",
     "components.gear.set: beta_dg: no FMU parameter or input of this name; did you mean"),
    ("set = { mesh_phase_source = 1 }", "set = { mesh_phase_source = 1, z_b = 2.5 }",
     "components.gear.set: z_b: expected an integer"),
    ('fmu = "clock"', 'fmu = "clock"\nset = { window = 1e-3 }',
     "components.clock: window = 0.001 s differs from the system's window = 0.005 s"),
    ("window = 5e-3", "window = 5.05e-3", "window = 0.00505 s is not a whole number of steps"),
    ('fmu = "fan"', 'fmu = "fans"', "components.fan1: fmu = 'fans': expected one of"),
    ('"gear.f_mesh" = { value = 0.0, unit = "Hz" }', '"gear.f_mesh" = "zero"',
     "fixed 'gear.f_mesh': expected a number or true/false"),
])
def test_load_refusals_name_the_place(tmp_path, old, new, expected):
    with pytest.raises(SystemDescriptionError) as error:
        cosim.load_system(_edited(tmp_path, old, new))
    assert expected in str(error.value)
    assert str(tmp_path / "system.toml") in str(error.value)


# ---- checked against the FMUs -----------------------------------------------------------------

def test_fmus_built_once_per_distinct_fmu(fmus):
    assert fmus["fan1"] == fmus["fan2"]
    assert [p.name for p in fmus.values()] == ["CrossGearTrain.fmu", "PIGovernor.fmu",
                                               "FanLoad.fmu", "FanLoad.fmu", "WindowClock.fmu"]
    assert len(set(fmus.values())) == 4


def test_check_passes_and_types_from_the_fmus(system, checked, descriptions):
    assert [str(c) for c in checked.connections] == FILE_ORDER
    assert [c.type for c in checked.connections] == ["Real"] * 6 + ["Boolean"]
    assert [c.unit for c in checked.connections] == [c.unit for c in system.connections]
    governor = {p.name: p for p in checked.component("governor").parameters}
    assert governor["Kp"] == Parameter("Kp", "Real", 20.0, "N.m.s/rad")
    assert governor["n_points"] == Parameter("n_points", "Integer", 4, None)
    assert governor["t_sched[2]"].unit == "s"
    fan = {p.name: p for p in checked.component("fan1").parameters}
    assert fan["K"].unit == "N.m.s2/rad2" and fan["w_start"].unit == "rad/s"
    assert checked.component("gear").parameters[0] == Parameter("mesh_phase_source", "Integer",
                                                                1, None)
    # checking a checked system changes nothing
    assert cosim.check_system(checked, descriptions) == checked


def _connections(system, drop=(), add=()):
    kept = [c for c in system.connections if str(c) not in drop]
    return replace(system, connections=tuple(kept) + tuple(add))


def _conn(text: str, unit=None) -> Connection:
    source, target = (s.strip() for s in text.split("->"))
    return Connection(*source.split("."), *target.split("."), unit=unit)


def _component_set(system, name, *parameters, drop=()):
    components = tuple(
        replace(c, parameters=tuple(p for p in c.parameters if p.name not in drop) + parameters)
        if c.name == name else c for c in system.components)
    return replace(system, components=components)


CASES = {
    "unknown component": (
        lambda s: _connections(s, drop=[FILE_ORDER[0]], add=[_conn("gov.tau -> gear.tau_in",
                                                                   "N.m")]),
        "connection gov.tau -> gear.tau_in: no component 'gov'"),
    "unknown variable": (
        lambda s: _connections(s, drop=[FILE_ORDER[0]],
                               add=[_conn("governor.torque -> gear.tau_in", "N.m")]),
        "connection governor.torque -> gear.tau_in: governor has no variable 'torque'"),
    "source not an output": (
        lambda s: _connections(s, drop=[FILE_ORDER[1]],
                               add=[_conn("gear.tau_in -> governor.w_meas", "N.m")]),
        "connection gear.tau_in -> governor.w_meas: the source gear.tau_in is an input "
        "(Real, N.m); a connection starts at an output"),
    "target not an input": (
        lambda s: _connections(s, add=[_conn("governor.w_set -> fan1.w_fan", "rad/s")]),
        "connection governor.w_set -> fan1.w_fan: the target fan1.w_fan is an output "
        "(Real, rad/s); a connection ends at an input"),
    "type mismatch": (
        lambda s: _connections(s, drop=[FILE_ORDER[6]],
                               add=[_conn("clock.window_index -> gear.stats_reset")]),
        "connection clock.window_index -> gear.stats_reset: type mismatch: "
        "clock.window_index is Integer, gear.stats_reset is Boolean"),
    "unit mismatch": (
        lambda s: _connections(s, drop=[FILE_ORDER[3]],
                               add=[_conn("gear.w_out1 -> gear.tau_load1", "N.m")]),
        "connection gear.w_out1 -> gear.tau_load1: unit mismatch: gear.w_out1 is in rad/s, "
        "gear.tau_load1 in N.m"),
    "declared unit": (
        lambda s: _connections(s, drop=[FILE_ORDER[0]],
                               add=[_conn("governor.tau -> gear.tau_in", "rad/s")]),
        "connection governor.tau -> gear.tau_in: the connection is declared in rad/s, but "
        "governor.tau and gear.tau_in are in N.m"),
    "connected twice": (
        lambda s: _connections(s, add=[_conn("fan2.tau -> gear.tau_load1", "N.m")]),
        "connection fan2.tau -> gear.tau_load1: gear.tau_load1 is connected twice (connection "
        "fan1.tau -> gear.tau_load1 and fan2.tau -> gear.tau_load1)"),
    "missing connection": (
        lambda s: _connections(s, drop=[FILE_ORDER[5]]),
        "input gear.tau_load2 (an input (Real, N.m)): neither connected nor given a fixed "
        "value"),
    "missing fixed value": (
        lambda s: replace(s, fixed_inputs=()),
        "input gear.f_mesh (an input (Real, Hz)): neither connected nor given a fixed value"),
    "fixed and connected": (
        lambda s: replace(s, fixed_inputs=s.fixed_inputs + (
            FixedInput("gear", "tau_in", "Real", 1.0),)),
        "fixed input gear.tau_in: also fed by connection governor.tau -> gear.tau_in"),
    "fixed not an input": (
        lambda s: replace(s, fixed_inputs=s.fixed_inputs + (
            FixedInput("fan1", "J", "Real", 1.0),)),
        "fixed input fan1.J: is a parameter (Real, kg.m2); [fixed] gives inputs a value"),
    "fixed unit": (
        lambda s: replace(s, fixed_inputs=(FixedInput("gear", "f_mesh", "Real", 0.0,
                                                      "rad/s"),)),
        "fixed input gear.f_mesh: given in rad/s, but gear.f_mesh is in Hz"),
    "unknown parameter": (
        lambda s: _component_set(s, "governor", Parameter("Kd", "Real", 1.0)),
        "parameter governor.Kd: governor has no variable 'Kd'"),
    "parameter type": (
        lambda s: _component_set(s, "governor", Parameter("n_points", "Real", 2.5),
                                 drop=("n_points",)),
        "parameter governor.n_points: type mismatch: the value 2.5 is Real, the variable is "
        "Integer"),
    "parameter suffix unit": (
        lambda s: _component_set(s, "fan1", Parameter("K", "Real", 1.0, "rad/s"),
                                 drop=("K",)),
        "parameter fan1.K: the value was given in rad/s (a unit suffix), but the variable is "
        "in N.m.s2/rad2"),
    # a start value is for a connected input only (it holds it until the first transfer)
    "start value of a fixed input": (
        lambda s: _component_set(s, "gear", Parameter("f_mesh", "Real", 10.0)),
        "start value gear.f_mesh: gear.f_mesh is an input fed by fixed input gear.f_mesh; a "
        "start value is for a connected input"),
}


@pytest.mark.parametrize("case", list(CASES))
def test_check_refusals_name_the_connection(case, system, descriptions):
    edit, expected = CASES[case]
    with pytest.raises(SystemDescriptionError) as error:
        cosim.check_system(edit(system), descriptions)
    assert expected in str(error.value)


def test_writers_check_first(system, fmus, tmp_path):
    broken = _connections(system, drop=[FILE_ORDER[5]])
    for write, target in ((cosim.write_ssp, tmp_path / "x.ssp"), (cosim.write_osp, tmp_path)):
        with pytest.raises(SystemDescriptionError, match="gear.tau_load2"):
            write(broken, fmus, target)
    assert not (tmp_path / "x.ssp").exists() and not (tmp_path / cosim.OSP_FILE).exists()


# ---- SSP --------------------------------------------------------------------------------------

def test_ssp_is_valid_and_round_trips(files, checked):
    path = files["ssp"]
    with zipfile.ZipFile(path) as z:
        names = z.namelist()
        xml = z.read(cosim.SSD_FILE)
    assert names == [cosim.SSD_FILE, "resources/CrossGearTrain.fmu", "resources/PIGovernor.fmu",
                     "resources/FanLoad.fmu", "resources/WindowClock.fmu"]
    cosim.validate_ssd(xml)
    assert cosim.read_ssp(path) == checked
    root = etree.fromstring(xml)
    ns = ssp_module.NS
    assert [u.get("name") for u in root.findall("ssd:Units/ssc:Unit", ns)] == sorted(
        {"Hz", "N.m", "N.m.s/rad", "N.m.s2/rad2", "N.m/rad", "kg.m2", "rad/s", "s"})
    fan2 = root.find("ssd:System/ssd:Elements/ssd:Component[@name='fan2']", ns)
    assert fan2.get("source") == "resources/FanLoad.fmu"
    pset = fan2.find("ssd:ParameterBindings/ssd:ParameterBinding/ssd:ParameterValues/"
                     "ssv:ParameterSet", ns)
    assert pset.get("name") == "runup"
    k = pset.find("ssv:Parameters/ssv:Parameter[@name='K']/ssv:Real", ns)
    assert (k.get("value"), k.get("unit")) == ("0.0005", "N.m.s2/rad2")
    kinds = {c.get("name"): c.get("kind") for c in root.findall(
        "ssd:System/ssd:Elements/ssd:Component[@name='gear']/ssd:Connectors/ssd:Connector", ns)}
    assert kinds == {"mesh_phase_source": "parameter", "w_in_start": "parameter",
                     "tau_in": "input", "tau_load1": "input", "tau_load2": "input",
                     "stats_reset": "input", "f_mesh": "input", "w_in": "output",
                     "w_out1": "output", "w_out2": "output"}
    experiment = root.find("ssd:DefaultExperiment", ns)
    assert (experiment.get("startTime"), experiment.get("stopTime")) == ("0.0", "6.0")


def test_the_schema_check_refuses_an_invalid_ssd(files):
    with zipfile.ZipFile(files["ssp"]) as z:
        root = etree.fromstring(z.read(cosim.SSD_FILE))
    ns = ssp_module.NS
    units = root.find("ssd:Units", ns)
    root.remove(units)
    root.append(units)                  # Units after DefaultExperiment: not SSP 1.0
    with pytest.raises(cosim.SspError, match="Units"):
        cosim.validate_ssd(root)


def test_ssp_read_by_pyssp_standard(files, checked):
    pyssp = pytest.importorskip("pyssp_standard.ssp")
    with pyssp.SSP(files["ssp"], mode="r") as archive:
        ssd = archive.system_structure
        ssd.check_compliance(ssd.schemas["ssd"], ssd.namespaces)       # XSD 1.0 (xmlschema)
        ssd.check_compliance(ssd.schemas["ssd11"], ssd.namespaces)     # XSD 1.1 (xmlschema)
        assert ssd.version == "1.0"
        assert [e.name for e in ssd.system.elements] == [c.name for c in checked.components]
        assert [(c.start_element, c.start_connector, c.end_element, c.end_connector)
                for c in ssd.connections()] == [
            (c.source_component, c.source_variable, c.target_component, c.target_variable)
            for c in checked.connections]
        assert ssd.check_connections() == []
        governor = ssd.system.elements[1]
        values = {p["name"]: p["type_value"].parameter for p in
                  governor.parameter_bindings[0].ssv.parameters}
        assert values["n_points"] == {"value": "4"}
        assert values["Kp"] == {"value": "20.0", "unit": "N.m.s/rad"}
        assert float(ssd.default_experiment.stop_time) == checked.duration
        assert sorted(ssd.units.units) == sorted({"Hz", "N.m", "N.m.s/rad", "N.m.s2/rad2",
                                                  "N.m/rad", "kg.m2", "rad/s", "s"})


def test_ssp_read_by_fmpy(files, checked):
    from fmpy.ssp.ssd import read_ssd
    ssd = read_ssd(str(files["ssp"]), validate=True)
    assert [e.name for e in ssd.system.elements] == [c.name for c in checked.components]
    assert [(c.startElement, c.startConnector, c.endElement, c.endConnector)
            for c in ssd.system.connections] == [
        (c.source_component, c.source_variable, c.target_component, c.target_variable)
        for c in checked.connections]
    gear = ssd.system.elements[0]
    values = {p.name: p.value for b in gear.parameterBindings for s in b.parameterValues
              for p in s.parameters}
    start = 2.0 * math.tanh(300 * RPM) + 5e-4 * (300 * RPM) ** 2      # each fan at 300 rpm
    assert values == {"mesh_phase_source": "1", "w_in_start": repr(300 * RPM),
                      "tau_in": repr(2 * start), "tau_load1": repr(start),
                      "tau_load2": repr(start), "f_mesh": "0.0"}


# ---- OSP, and the masters ---------------------------------------------------------------------

def test_osp_file(files, checked):
    path = files["osp"]
    assert sorted(p.name for p in path.parent.iterdir()) == [
        "CrossGearTrain.fmu", "FanLoad.fmu", cosim.OSP_FILE, "PIGovernor.fmu",
        "WindowClock.fmu"]
    root = etree.parse(str(path)).getroot()
    ns = {"osp": "http://opensimulationplatform.com/MSMI/OSPSystemStructure"}
    assert root.findtext("osp:BaseStepSize", namespaces=ns) == "0.0001"
    assert root.findtext("osp:EndTime", namespaces=ns) == "6.0"
    simulators = root.findall("osp:Simulators/osp:Simulator", ns)
    assert [(s.get("name"), s.get("source")) for s in simulators] == [
        ("gear", "CrossGearTrain.fmu"), ("governor", "PIGovernor.fmu"),
        ("fan1", "FanLoad.fmu"), ("fan2", "FanLoad.fmu"), ("clock", "WindowClock.fmu")]
    gear = {iv.get("variable"): (etree.QName(iv[0]).localname, iv[0].get("value"))
            for iv in simulators[0].findall("osp:InitialValues/osp:InitialValue", ns)}
    start = 2.0 * math.tanh(300 * RPM) + 5e-4 * (300 * RPM) ** 2      # each fan at 300 rpm
    assert gear == {"mesh_phase_source": ("Integer", "1"),
                    "w_in_start": ("Real", repr(300 * RPM)),
                    "tau_in": ("Real", repr(2 * start)), "tau_load1": ("Real", repr(start)),
                    "tau_load2": ("Real", repr(start)), "f_mesh": ("Real", "0.0")}
    pairs = [[f"{v.get('simulator')}.{v.get('name')}" for v in vc.findall("osp:Variable", ns)]
             for vc in root.findall("osp:Connections/osp:VariableConnection", ns)]
    assert [" -> ".join(p) for p in pairs] == FILE_ORDER


MASTERS = '''
import json, os, sys
osp_dir, ssp_path, steps, scenario = sys.argv[1], sys.argv[2], int(sys.argv[3]), sys.argv[4]
READ = {"gear": ["w_in", "w_out1", "w_out2", "tau_in", "tau_load1", "tau_load2"],
        "governor": ["tau", "w_set"], "fan1": ["tau"]}
result = {}

def libcosim(execution):
    from libcosimpy.CosimObserver import CosimObserver
    infos = {i.name.decode(): i.index for i in execution.slave_infos()}
    out = {"slaves": sorted(infos)}
    if steps:
        observer = CosimObserver.create_last_value()
        execution.add_observer(observer=observer)
        out["stepped"] = bool(execution.step(step_count=steps))
        for name, variables in READ.items():
            refs = {v.name.decode(): v.reference
                    for v in execution.slave_variables(infos[name])}
            values = observer.last_real_values(infos[name], [refs[v] for v in variables])
            out.update({f"{name}.{v}": x for v, x in zip(variables, values)})
    return out

try:
    from libcosimpy.CosimExecution import CosimExecution
    result["libcosim_osp"] = libcosim(CosimExecution.from_osp_config_file(osp_dir))
    result["libcosim_ssp"] = libcosim(CosimExecution.from_ssp_file(ssp_path))
    from ecospy import EcosSimulation
    simulation = EcosSimulation(step_size=float(sys.argv[5]), ssp_path=ssp_path)
    out = {}
    if steps:
        simulation.init(parameter_set=scenario)
        simulation.step(steps)
        out = {f"{n}.{v}": simulation.get_real(f"{n}::{v}") for n, vs in READ.items()
               for v in vs}
        simulation.terminate()
    result["ecos"] = out
except BaseException as exc:
    result["error"] = f"{type(exc).__name__}: {exc}"
print("RESULT " + json.dumps(result), flush=True)
os._exit(0)
'''


def _run_masters(files, system, steps: int) -> dict:
    done = subprocess.run([sys.executable, "-c", textwrap.dedent(MASTERS),
                           str(files["osp"].parent), str(files["ssp"]), str(steps),
                           system.scenario, repr(system.step)],
                          capture_output=True, text=True, timeout=TIMEOUT, cwd=ROOT)
    lines = [line for line in done.stdout.splitlines() if line.startswith("RESULT ")]
    assert lines, f"exit {done.returncode}:\n{done.stderr[-3000:]}"
    result = json.loads(lines[-1][len("RESULT "):])
    assert "error" not in result, result["error"]
    return result


def test_libcosim_loads_the_osp_and_the_ssp_and_ecos_the_ssp(files, system):
    pytest.importorskip("libcosimpy")
    pytest.importorskip("ecospy")
    result = _run_masters(files, system, steps=0)
    names = sorted(c.name for c in system.components)
    assert result["libcosim_osp"]["slaves"] == names
    assert result["libcosim_ssp"]["slaves"] == names
    assert result["ecos"] == {}


@pytest.mark.slow
def test_masters_apply_the_values_and_start_at_steady_state(files, system):
    """One statistics window (50 steps) in libcosim (from the OSP and from the SSP) and ecos:
    the scenario's values are applied (the gear at 300 rpm, not the model file's 600) and the
    system starts at steady state (speed and torques stay where they started)."""
    pytest.importorskip("libcosimpy")
    pytest.importorskip("ecospy")
    steps = int(round(system.window / system.step))
    result = _run_masters(files, system, steps=steps)
    assert result["libcosim_osp"] == result["libcosim_ssp"]     # the same system, bit for bit
    governor = system.component("governor").values()
    w0, tau0 = system.component("gear").values()["w_in_start"], governor["tau_start"]
    for master in ("libcosim_osp", "ecos"):
        values = result[master]
        for shaft in ("w_in", "w_out1", "w_out2"):
            assert values[f"gear.{shaft}"] == pytest.approx(w0, rel=1e-5), (master, shaft)
        assert values["governor.w_set"] == pytest.approx(w0, rel=1e-12)
        assert values["gear.tau_in"] == pytest.approx(tau0, rel=1e-3), master
        assert values["gear.tau_load1"] == pytest.approx(tau0 / 2, rel=1e-3), master
