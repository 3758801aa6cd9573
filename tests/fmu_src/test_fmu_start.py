"""The FMU as a drivetrain component: its start state, its mesh frequency and phase outputs,
truthful output dependencies, tooth counts that agree with the radii, and the advice a master
gets when it sets the torques too late."""
from __future__ import annotations

import math
import xml.etree.ElementTree as ET
import zipfile

import numpy as np
import pytest

from fmu_src.crossgear_core import variables as V
from fmu_src.model_file import ModelFileError, expand
from tests.core_helpers import core_module, new_model
from tests.fmu_src.test_conformance import run_case

RPM = 2.0 * math.pi / 60.0
WINDOW = 5e-3      # s, the drivetrain example's statistics window
H = 1e-4           # s, its communication step


def windows(model, n: int) -> list[np.ndarray]:
    """F_max[1..4] of n consecutive 5 ms windows (statistics reset at each window start)."""
    out, t = [], 0.0
    fmax = [V.slot(f"F_max[{i}]") for i in V.MESHES]
    for _ in range(n):
        model.reset_statistics()
        for _ in range(round(WINDOW / H)):
            ok, message = model.do_step(t, H)
            assert ok, message
            t += H
        out.append(model.outputs()[fmax].copy())
    return out


def holding(start_state: int, rpm: float = 300.0):
    model = new_model(mesh_phase_source=1, start_state=start_state, w_in_start=rpm * RPM)
    model.initialize()
    return model


def test_quasi_static_start_has_no_start_up_transient():
    """Holding 300 rpm with balanced torques: the first window's peak forces equal the
    settled ones to 1 % (the issue's criterion). The quasi-static start leaves only the
    dynamic part of the response, of order (275 Hz / 1678 Hz)^2 = 2.7 % of the stiffness
    modulation's 20 %, i.e. about 0.5 % of a force: measured 0.03 % and 0.25 %."""
    first, *_, settled = windows(holding(1), 8)
    assert np.abs(first / settled - 1.0).max() < 0.01
    # the paper's start (mean stiffness at a phase where the stiffness is 1.2 times that)
    # rings: this is the transient the new default removes
    first0, *_, settled0 = windows(holding(0), 8)
    assert np.abs(settled0 / settled - 1.0).max() < 1e-3
    assert (first0 / settled0 - 1.0).max() > 0.1


def test_quasi_static_start_in_prescribed_mode_too():
    model = new_model(mesh_phase_source=0, start_state=1)
    model.set_input("f_mesh", 275.0)
    model.initialize()
    first, *_, settled = windows(model, 8)
    assert np.abs(first / settled - 1.0).max() < 0.01


def test_start_state_0_is_the_mean_stiffness_equilibrium_at_rest():
    model = holding(0)
    v = model.S[1 + 6:1 + 12]
    rigid = np.array([1.0, 1.0, -1.0, -1.0, 1.0, 1.0])
    assert np.array_equal(v, -rigid * 300.0 * RPM * 0.1)      # no relative rate at all


def test_mesh_frequency_output_follows_the_speed_in_rotation_mode():
    """Constant speed, balanced torques: mesh_freq = z_b w_in / (2 pi) at every step, and the
    phase advances by 2 pi mesh_freq per second (wrapped)."""
    model = holding(1, rpm=1800.0)
    z_b = model.value("z_b")
    t, phases = 0.0, []
    for _ in range(50):
        ok, message = model.do_step(t, 1e-5)
        assert ok, message
        t += 1e-5
        w_in = model.value("w_in")
        # the speed oscillates by the mesh vibration; the relation holds at every instant
        assert model.value("mesh_freq") == pytest.approx(z_b * w_in / (2 * math.pi), rel=1e-12)
        phases.append(model.value("mesh_phase[2]"))
    f = z_b * 1800.0 * RPM / (2 * math.pi)                        # 1650 Hz
    advance = np.diff(np.unwrap(phases)) / 1e-5 / (2 * math.pi)
    assert advance.mean() == pytest.approx(f, rel=1e-4)
    assert all(0.0 <= p < 2 * math.pi for p in phases)


def test_mesh_frequency_output_is_the_input_in_prescribed_mode():
    model = new_model(mesh_phase_source=0)
    model.set_input("f_mesh", 812.5)
    model.initialize()
    model.do_step(0.0, 1e-3)
    assert model.value("mesh_freq") == 812.5
    expected = (2 * math.pi * 812.5 * 1e-3) % (2 * math.pi)
    assert model.value("mesh_phase[1]") == pytest.approx(expected, abs=1e-9)


@pytest.mark.parametrize("stepped", [False, True], ids=["empty window", "after steps"])
def test_declared_output_dependencies_are_the_true_ones(stepped):
    """Set each input without a step: exactly the outputs declared to depend on it change."""
    for source in (0, 1):
        model = new_model(mesh_phase_source=source)
        model.initialize()
        if stepped:
            for k in range(10):
                model.do_step(k * 1e-4, 1e-4)
        for var in V.of(V.INPUT):
            before = model.outputs().copy()
            old = model.value(var.name)
            if var.type == "Boolean":
                old = bool(old)
            new = (not old) if var.type == "Boolean" else old * 1.1 + 1.0
            model.set_input(var.name, new)
            after = model.outputs().copy()
            model.set_input(var.name, old)
            changed = {v.name for v in V.of(V.OUTPUT) if after[v.slot] != before[v.slot]}
            declared = {v.name for v in V.of(V.OUTPUT) if var.name in v.depends_on}
            assert changed <= declared, (source, var.name, changed - declared)
            if stepped and source == 1:
                # a declared dependency that never acts would be a lie the other way
                assert changed == declared - {"mesh_freq", "Kd[1]", "Kd[2]", "Kd[3]", "Kd[4]",
                                              "P_mean_in", "P_mean_out1", "P_mean_out2"}


def test_model_description_carries_the_dependencies(fmu_path):
    with zipfile.ZipFile(fmu_path) as z:
        root = ET.fromstring(z.read("modelDescription.xml"))
    index = {sv.get("name"): str(i + 1) for i, sv in enumerate(root.iter("ScalarVariable"))}
    deps = {u.get("index"): u.get("dependencies")
            for u in root.find("ModelStructure/Outputs")}
    assert deps[index["P_in"]] == index["tau_in"]
    assert deps[index["Kd[1]"]] == index["tau_in"]
    assert deps[index["mesh_freq"]] == index["f_mesh"]
    assert deps[index["F_mesh[1]"]] == ""


def test_tooth_counts_must_agree_with_the_radii():
    with pytest.raises(ModelFileError, match=r"z_a = 110 teeth on r_a = 0.1 m does not mesh.*"
                                             r"give r_a = 0.2 m or z_a = 55"):
        expand({"z_a": 110})
    assert expand({"z_a": 110, "r_a": 0.2})["z_a"] == 110               # consistent: accepted
    model = new_model(z_c=54)
    with pytest.raises(core_module("model").ModelError, match="z_c = 54 teeth"):
        model.initialize()


def test_a_speed_in_rpm_typed_as_rad_per_s_is_refused_with_the_conversion():
    with pytest.raises(ModelFileError, match=r"w_in_start = 3000.0 rad/s is out of range: allowed "
                                             r"\[-2000, 2000\] rad/s \(the unit is rad/s; if "
                                             r"3000.0 was meant in rpm, give 314.159 rad/s\)"):
        expand({"w_in_start": 3000})
    assert expand({"w_in_start_rpm": 3000})["w_in_start"] == pytest.approx(3000 * RPM)


def test_torques_set_after_initialization_are_reported(fmu_path):
    """A plain loop that sets the torques only at its first step starts from the equilibrium
    of the start values: the FMU says so once, naming the inputs (with logging off too)."""
    out = run_case(("pythonfmu", fmu_path), '''
        s = make()
        s.setupExperiment(startTime=0.0)
        s.enterInitializationMode()
        s.exitInitializationMode()
        s.setReal([vr["tau_in"], vr["tau_load1"]], [10.0, 5.0])
        a = step(s, 0.0, 1e-4)
        b = step(s, 1e-4, 1e-4)
        done(a=a, b=b, warnings=[m for st, m in logged if st == 1])
    ''', logging_on=False)
    assert out["a"] == out["b"] == "ok"
    assert out["stderr"].count("tau_in, tau_load1 changed between exitInitializationMode and "
                               "the first doStep") == 1
    assert "set these inputs before exitInitializationMode" in out["stderr"]


def test_the_core_is_compiled_at_instantiation_not_in_the_first_step(fmu_path):
    out = run_case(("pythonfmu", fmu_path), '''
        import time
        t0 = time.perf_counter(); s = make(); t1 = time.perf_counter()
        ready(s); t2 = time.perf_counter()
        step(s, 0.0, 1e-4); t3 = time.perf_counter()
        done(first_step=t3 - t2, messages=[m for st, m in logged])
    ''')
    assert out["first_step"] < 1.0          # a compile takes 20-50 s; a cached load ~1 s
    assert any("numerical core ready in" in m for m in out["messages"])


def test_a_given_start_state_is_the_state_the_outputs_show():
    """start_state = 2 starts from the start_* parameters: the outputs u, v at the start are
    those values (u[5], u[7] follow from them), the contact states those of the positions,
    and the mesh phase is start_phase, in both phase modes."""
    given = {"start_mesh[1]": 5.3e-5, "start_mesh[2]": 4.9e-5, "start_mesh[3]": -5.2e-5,
             "start_mesh[4]": 1e-5, "start_twist": 2e-7, "start_mesh_rate[1]": 1e-3,
             "start_mesh_rate[2]": -2e-3, "start_mesh_rate[3]": 3e-4, "start_mesh_rate[4]": 0.0,
             "start_twist_rate": -5e-4, "start_phase": 1.25}
    for source in (0, 1):
        model = new_model(mesh_phase_source=source, start_state=2, **given)
        model.initialize()
        for i in (1, 2, 3, 4):
            # in rotation mode u sits on a rigid offset of up to a pitch (7 mm): the
            # relative coordinates then carry its round-off, ~eps * pitch = 2e-18 m
            assert model.value(f"u[{i}]") == pytest.approx(given[f"start_mesh[{i}]"],
                                                           rel=1e-14, abs=1e-17)
            assert model.value(f"v[{i}]") == pytest.approx(given[f"start_mesh_rate[{i}]"],
                                                           rel=1e-10, abs=1e-13)
        assert model.value("u[6]") == pytest.approx(2e-7, rel=1e-12)
        assert model.value("v[6]") == pytest.approx(-5e-4, rel=1e-10)
        assert [model.value(f"contact[{i}]") for i in (1, 2, 3, 4)] == [1, 0, -1, 0]
        assert model.value("mesh_phase[2]") == pytest.approx(1.25, abs=1e-12)
        assert model.value("w_in") == pytest.approx(600 * RPM, rel=1e-12)
