"""The built FMU under fmpy: validation, simulation, units, state, instances, cache, refusals."""
from __future__ import annotations

import math
import re
import zipfile
import xml.etree.ElementTree as ET
from pathlib import Path

import fmpy
import pytest
from fmpy.validation import validate_fmu

from fmu_src.crossgear_core import variables as V
from harness import fmi
from tests.paths import ROOT

RPM = 2.0 * math.pi / 60.0
H = 1e-3
WATCH = ["w_in", "w_out1", "w_out2", "F_mesh[1]", "F_mesh[2]", "F_mesh[3]", "F_mesh[4]",
         "u[1]", "v[1]", "contact[1]", "mode", "rms_u[1]", "F_max[1]", "Kd[1]", "impacts[1]"]


def _quiet(status, text):
    pass


def _xml(fmu_path: Path) -> ET.Element:
    with zipfile.ZipFile(fmu_path) as z:
        return ET.fromstring(z.read("modelDescription.xml"))


def test_validate_fmu_reports_no_problem(fmu_path):
    assert validate_fmu(str(fmu_path)) == []


def test_default_experiment_runs_with_validation(fmu_path):
    result = fmpy.simulate_fmu(str(fmu_path), validate=True,
                               output=["w_in", "w_out1", "w_out2", "F_mesh[1]", "Kd[1]"])
    assert result["time"][-1] == pytest.approx(0.1)
    for name in result.dtype.names:
        assert all(math.isfinite(x) for x in result[name]), name
    assert result["w_in"][-1] == pytest.approx(600 * RPM, rel=1e-3)


def test_units_ranges_and_structure_as_declared(fmu_path):
    root = _xml(fmu_path)
    units = {u.get("name"): u for u in root.find("UnitDefinitions")}
    assert set(units) == set(V.UNITS)
    assert units["rad/s"].find("DisplayUnit").get("name") == "rpm"
    scalars = {sv.get("name"): sv for sv in root.find("ModelVariables")}
    assert list(scalars) == [v.name for v in V.VARIABLES]
    for var in V.VARIABLES:
        sv = scalars[var.name]
        typed = sv.find(var.type)
        assert sv.get("description") == var.description
        assert sv.get("causality") == var.causality and sv.get("variability") == var.variability
        assert typed.get("unit") == (var.unit if var.type == "Real" else None), var.name
        assert typed.get("displayUnit") == (var.display_unit if var.type == "Real" else None)
        if var.causality in ("parameter", "input") and var.type != "Boolean":
            assert float(typed.get("min")) == var.min and float(typed.get("max")) == var.max
    assert scalars["beta"].find("Real").get("displayUnit") == "deg"
    assert scalars["w_in"].find("Real").get("displayUnit") == "rpm"
    assert float(scalars["beta"].find("Real").get("start")) == 15 * math.pi / 180
    index = {v.name: i + 1 for i, v in enumerate(V.VARIABLES)}
    outputs = root.find("ModelStructure/Outputs")
    deps = {int(u.get("index")): u.get("dependencies") for u in outputs}
    assert deps[index["P_in"]] == str(index["tau_in"]) and deps[index["w_in"]] == ""
    assert len(root.find("ModelStructure/InitialUnknowns")) == len(V.of(V.OUTPUT))
    cosim = root.find("CoSimulation")
    for flag in ("canHandleVariableCommunicationStepSize", "canGetAndSetFMUstate",
                 "canSerializeFMUstate"):
        assert cosim.get(flag) == "true"
    experiment = root.find("DefaultExperiment")
    assert float(experiment.get("stopTime")) == 0.1 and float(experiment.get("stepSize")) == H


def test_state_get_set_and_serialize_continue_bit_for_bit(fmu_path):
    with fmi.instance(fmu_path, echo=_quiet) as inst:
        fmi.do_steps(inst, 20, H)
        state = fmi.get_state(inst)
        data = fmi.serialize_state(inst, state)
        fmi.do_steps(inst, 30, H)
        reference = fmi.get_values(inst, WATCH)

        fmi.set_state(inst, state)
        fmi.do_steps(inst, 30, H)
        assert fmi.get_values(inst, WATCH) == reference

        restored = fmi.deserialize_state(inst, data, time=20 * H)
        fmi.set_state(inst, restored)
        fmi.do_steps(inst, 30, H)
        assert fmi.get_values(inst, WATCH) == reference
        fmi.free_state(inst, state)
        fmi.free_state(inst, restored)


def test_serialized_state_restores_in_another_instance(fmu_path):
    with fmi.extracted(fmu_path) as folder:
        with fmi.instance(folder, {"tau_in": 140.0}, echo=_quiet) as a:
            fmi.do_steps(a, 15, H)
            data = fmi.serialize_state(a, fmi.get_state(a))
            fmi.do_steps(a, 10, H)
            reference = fmi.get_values(a, WATCH)
        with fmi.instance(folder, echo=_quiet) as b:
            fmi.set_state(b, fmi.deserialize_state(b, data, time=15 * H))
            fmi.do_steps(b, 10, H)
            assert fmi.get_values(b, WATCH) == reference


def _run(folder, start_values, n):
    with fmi.instance(folder, start_values, echo=_quiet) as inst:
        fmi.do_steps(inst, n, H)
        return fmi.get_values(inst, WATCH)


def test_two_instances_do_not_share_state(fmu_path):
    low, high = {"tau_in": 80.0}, {"tau_in": 160.0, "tau_load1": 80.0, "tau_load2": 80.0}
    with fmi.extracted(fmu_path) as folder:
        separate_low, separate_high = _run(folder, low, 20), _run(folder, high, 20)
        assert separate_low != separate_high
        with fmi.instance(folder, low, instance_name="low", echo=_quiet) as a, \
                fmi.instance(folder, high, instance_name="high", echo=_quiet) as b:
            for k in range(20):   # the same communication points as do_steps: k*H
                for inst in (a, b):
                    inst.time = k * H
                    fmi.do_step(inst, H)
            assert fmi.get_values(a, WATCH) == separate_low
            assert fmi.get_values(b, WATCH) == separate_high


def test_two_separately_built_fmus_run_in_one_process(fmu_path, tmp_path):
    from fmu_src.exporter import export
    other = export(ROOT / "models" / "baseline.toml", tmp_path)
    ids = []
    for path in (fmu_path, other):
        with zipfile.ZipFile(path) as z:
            ids.append(z.read("resources/slavemodule.txt").decode().strip())
    assert ids[0] != ids[1]
    with fmi.instance(fmu_path, echo=_quiet) as a, fmi.instance(other, echo=_quiet) as b:
        for k in range(10):
            for inst in (a, b):
                inst.time = k * H
                fmi.do_step(inst, H)
        assert fmi.get_values(a, WATCH) == fmi.get_values(b, WATCH)


def test_missing_requirement_fails_instantiation_naming_it(tmp_path, capsys):
    from fmu_src.exporter import export
    path = export(ROOT / "models" / "baseline.toml", tmp_path,
                  extra_requirements=("crossgear-no-such-package",))
    with pytest.raises(fmi.FMUError, match="crossgear-no-such-package") as info:
        with fmi.instance(path, echo=_quiet):
            pass
    assert "instantiation failed" in str(info.value)
    assert "crossgear-no-such-package" in capsys.readouterr().err   # the slave's stderr line


def test_core_runs_from_the_stable_cache_with_a_numba_index(fmu_path):
    with fmi.extracted(fmu_path) as folder:
        with fmi.instance(folder, echo=_quiet) as inst:
            fmi.do_steps(inst, 2, H)
            loaded = [t for s, t in inst.messages if t.startswith("core ")]
        assert loaded, inst.messages
        core_dir = Path(re.search(r"loaded from ([^;\s]+)", loaded[-1]).group(1))
        assert folder not in core_dir.parents
    assert core_dir.name.startswith("crossgear_core_") and core_dir.is_dir()
    assert list((core_dir / "__pycache__").glob("*.nbi")), "no numba cache index"


def test_parameter_out_of_range_is_refused_with_its_name(fmu_path):
    with fmi.extracted(fmu_path) as folder:
        # the harness checks the declared range itself...
        with pytest.raises(fmi.FMUError, match=r"k_mean\[1\].*out of range"):
            with fmi.instance(folder, {"k_mean[1]": 1.0}, echo=_quiet):
                pass
        # ...and the FMU refuses it too when a master does not: an fmi2Error log, and the
        # instance will not initialize or step (no exception: see slave_template's doc)
        with fmi.instance(folder, echo=_quiet, initialize=False) as inst:
            vr = inst.variables["b[2]"].valueReference
            inst.slave.setReal([vr], [0.5])
            refused = [t for s, t in inst.messages if s == 3]
            assert refused and "b[2]" in refused[0] and "allowed [0, 0.001]" in refused[0]
            inst.slave.exitInitializationMode()
            with pytest.raises(fmpy.fmi1.FMICallException) as call:
                inst.slave.doStep(currentCommunicationPoint=0.0, communicationStepSize=H)
            assert call.value.status == 2                    # fmi2Discard
            assert any("doStep not taken" in t and "b[2]" in t for s, t in inst.messages)


def test_unknown_variable_lists_close_names(fmu_path):
    with pytest.raises(fmi.UnknownVariable, match=r"k_mean\[1\]"):
        with fmi.instance(fmu_path, {"k_mean1": 5e8}, echo=_quiet):
            pass


@pytest.mark.parametrize("name, value, words", [
    ("ste[1]", -1e-6, "allowed [0, 0.0001] m"),
    ("ste[4]", float("inf"), "finite"),
    ("ste_phase[2]", -7.0, "allowed [-6.28319, 6.28319] rad"),
])
def test_a_bad_transmission_error_is_refused_by_the_pythonfmu_slave(fmu_path, name, value,
                                                                    words):
    """docs/model.md §2.9: amplitude in [0, 1e-4] m, phase in [-2 pi, 2 pi], finite."""
    with fmi.extracted(fmu_path) as folder:
        with fmi.instance(folder, echo=_quiet, initialize=False) as inst:
            inst.slave.setReal([inst.variables[name].valueReference], [value])
            refused = [t for s, t in inst.messages if s == 3]
            assert refused and name in refused[0] and words in refused[0], inst.messages


def test_a_state_with_a_transmission_error_restores_it_in_another_instance(fmu_path):
    """The state carries the parameters: an instance made without an error continues one's
    run with it, bit for bit (the error's output included)."""
    watch = [*WATCH, "ste_mesh[1]", "ste_mesh[4]"]
    with fmi.extracted(fmu_path) as folder:
        with fmi.instance(folder, {"ste[1]": 1e-6, "ste_phase[1]": 0.5}, echo=_quiet) as a:
            fmi.do_steps(a, 15, H)
            data = fmi.serialize_state(a, fmi.get_state(a))
            fmi.do_steps(a, 10, H)
            reference = fmi.get_values(a, watch)
        assert reference["ste_mesh[1]"] != 0.0
        with fmi.instance(folder, echo=_quiet) as b:
            fmi.set_state(b, fmi.deserialize_state(b, data, time=15 * H))
            fmi.do_steps(b, 10, H)
            assert fmi.get_values(b, watch) == reference
