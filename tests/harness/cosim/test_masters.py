"""libcosimpy and ecospy run the same FMU over the same fixed steps as fmpy: same outputs.

Measured: the masters differ from fmpy's k*h stepping by ~1e-11 relative, and the cause is the
communication points, not the FMU: the model integrates from the t it is given to t + h, and
each master computes t its own way. libcosim keeps integer nanoseconds and passes
t_k = k*h_ns/1e9 with h = t_(k+1) - t_k; ecospy accumulates t += h. Last-bit differences of t
change the adaptive integrator's final sub-steps, which shows at the integrator's tolerance
(rtol 1e-8), here ~1e-11. So each master is checked bit for bit against fmpy driven with that
master's own sequence of communication points, and against fmpy's k*h to 1e-9 relative.
"""
from __future__ import annotations

import math

import pytest

from harness import fmi

N, H = 50, 1e-3
REAL = ["w_in", "w_out1", "w_out2", "phi_in", "F_mesh[1]", "F_mesh[2]", "F_mesh[3]",
        "F_mesh[4]", "u[1]", "u[2]", "v[1]", "k_mesh[1]", "rms_u[1]", "F_max[1]", "Kd[1]",
        "Kd[2]", "P_mean_in", "stat_time"]
INTEGER = ["contact[1]", "contact[2]", "mode", "impacts[1]"]
REL = 1e-9            # against k*h stepping: the integrator's tolerance, not round-off
# rates of relative displacement are small differences of ~6 m/s base-circle speeds
ABS = {"u": 1e-16, "v": 1e-10}


def _quiet(status, text):
    pass


def _fmpy(fmu_path, points):
    """fmpy stepping through the communication points [(t, h), ...]."""
    with fmi.instance(fmu_path, echo=_quiet) as inst:
        for t, h in points:
            inst.time = t
            fmi.do_step(inst, h)
        return fmi.get_values(inst, REAL + INTEGER)


def libcosim_points():
    ns = int(round(H * 1e9))
    times = [k * ns / 1e9 for k in range(N + 1)]
    return [(times[k], times[k + 1] - times[k]) for k in range(N)]


def ecospy_points():
    t, points = 0.0, []
    for _ in range(N):
        points.append((t, H))
        t += H
    return points


@pytest.fixture(scope="module")
def fmpy_reference(fmu_path):
    return _fmpy(fmu_path, [(k * H, H) for k in range(N)])


def _compare(got: dict, reference: dict) -> None:
    for name, value in reference.items():
        if name in INTEGER:
            assert got[name] == value, name
        else:
            abs_tol = ABS.get(name.split("[")[0], 0.0)
            assert math.isclose(got[name], value, rel_tol=REL, abs_tol=abs_tol), \
                f"{name}: {got[name]!r} vs fmpy {value!r}"


def test_libcosimpy_matches_fmpy(fmu_path, fmpy_reference):
    libcosimpy = pytest.importorskip("libcosimpy")
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimObserver import CosimObserver
    from libcosimpy.CosimSlave import CosimLocalSlave

    md = fmi.model_description(fmu_path)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    execution = CosimExecution.from_step_size(step_size=int(round(H * 1e9)))   # nanoseconds
    slave = CosimLocalSlave(fmu_path=str(fmu_path), instance_name="gear")
    index = execution.add_local_slave(local_slave=slave)
    observer = CosimObserver.create_last_value()
    execution.add_observer(observer=observer)
    assert execution.step(step_count=N)
    reals = observer.last_real_values(slave_index=index,
                                      variable_references=[vr[n] for n in REAL])
    ints = observer.last_integer_values(slave_index=index,
                                        variable_references=[vr[n] for n in INTEGER])
    got = dict(zip(REAL, reals)) | dict(zip(INTEGER, ints))
    assert execution.status().current_time == int(round(N * H * 1e9))
    assert got == _fmpy(fmu_path, libcosim_points())      # bit for bit, same points
    _compare(got, fmpy_reference)


def test_ecospy_matches_fmpy(fmu_path, fmpy_reference):
    pytest.importorskip("ecospy")
    from ecospy import EcosSimulation, EcosSimulationStructure

    structure = EcosSimulationStructure()
    structure.add_model("gear", str(fmu_path))
    with EcosSimulation(structure=structure, step_size=H) as sim:
        sim.init()
        sim.step(N)          # exactly N steps (step_until accumulates floating-point error)
        got = {n: sim.get_real(f"gear::{n}") for n in REAL}
        got |= {n: sim.get_integer(f"gear::{n}") for n in INTEGER}
        assert sim.get_time() == pytest.approx(N * H, rel=1e-12)
        sim.terminate()
    assert got == _fmpy(fmu_path, ecospy_points())        # bit for bit, same points
    _compare(got, fmpy_reference)


# ---- a master that is not installed: named with its install command, before any work -------

def test_a_missing_master_is_named_with_its_install_command_before_any_work(
        tmp_path, monkeypatch, capsys):
    import importlib.util

    from harness.cli import main
    from harness.cosim import availability

    real_find_spec = importlib.util.find_spec
    monkeypatch.setattr(availability.importlib.util, "find_spec",
                        lambda name, *a: None if name == "libcosimpy" else
                        real_find_spec(name, *a))
    out = tmp_path / "cosim"
    assert main(["cosim", "--master", "libcosim", "--scenario", "quick", "-o", str(out)]) == 2
    err = capsys.readouterr().err
    assert "the libcosim master needs the Python package libcosimpy" in err
    assert "pip install -e '.[cosim]'" in err
    assert not out.exists()                          # refused before anything was built
    kit = tmp_path / "kit"
    assert main(["crosscheck", "-o", str(kit)]) == 2
    assert "libcosimpy" in capsys.readouterr().err and not kit.exists()


def test_ecos_without_libtbb_is_named_with_the_debian_package(tmp_path, monkeypatch, capsys):
    from harness.cli import main
    from harness.cosim import availability

    real_cdll = availability.ctypes.CDLL

    def no_tbb(name, *args, **kwargs):
        if name == availability.TBB:
            raise OSError(f"{name}: cannot open shared object file")
        return real_cdll(name, *args, **kwargs)
    monkeypatch.setattr(availability.ctypes, "CDLL", no_tbb)
    out = tmp_path / "cosim"
    assert main(["cosim", "--master", "ecos", "--scenario", "quick", "-o", str(out)]) == 2
    err = capsys.readouterr().err
    assert "apt-get install libtbb12" in err and not out.exists()
    assert availability.master_problem("fmpy") is None
