"""harness/engine.py: the continuation engine every experiment walks the FMU with."""
from __future__ import annotations

import math
import pickle

import numpy as np
import pytest

from harness import engine, fmi
from harness.protocol import U_NAMES

PROTOCOL = {"mesh_phase_source": 0}


def _instance(fmu_path, f0=600.0, **values):
    return fmi.instance(fmu_path, {**PROTOCOL, "f_mesh": f0, **values}, echo=None)


def test_poincare_window_samples_the_last_periods_on_the_section(fmu_path):
    window = engine.Window(record=10, sampling=engine.Poincare(4))
    with _instance(fmu_path) as inst:
        (point,) = engine.walk(inst, engine.frequency_path([600.0]), 20, window)
    assert point.recorded and point.samples.shape == (4, 7) and point.poincare is point.samples
    # one sample at the end of each of the last 4 of the 30 mesh periods run
    assert point.times == pytest.approx(np.arange(27, 31) / 600.0, rel=1e-12)
    assert point.t_start == pytest.approx(20 / 600.0) and point.t_end == pytest.approx(30 / 600.0)
    assert set(point.stats) == set(engine.SWEEP_STATS)
    assert point.stats["rms_u[1]"] > 0.0


def test_history_window_steps_at_t0_plus_k_h_and_can_keep_the_statistics(fmu_path):
    names = ("u[1]", "F_mesh[1]")
    window = engine.Window(2, ("stat_time",), engine.History(5, names), reset_stats=False)
    with _instance(fmu_path) as inst:
        (point,) = engine.walk(inst, engine.frequency_path([500.0]), 3, window)
    h = 1.0 / (500.0 * 5)
    assert point.samples.shape == (10, 2) and point.sample_names == names
    assert list(point.times) == [3 / 500.0 + (k + 1) * h for k in range(10)]
    # not reset: the statistics cover the settling too (3 + 2 mesh periods)
    assert point.stats["stat_time"] == pytest.approx(5 / 500.0, rel=1e-9)


def test_a_stop_that_passes_through_records_nothing(fmu_path):
    stops = engine.frequency_path([500.0, 510.0, 520.0], targets=[520.0])
    with _instance(fmu_path, 500.0) as inst:
        points = list(engine.walk(inst, stops, 5, engine.Window(record=5)))
    assert [p.recorded for p in points] == [False, False, True]
    assert points[0].stats == {} and points[0].samples.size == 0
    assert points[2].t_end == pytest.approx(5 / 500.0 + 5 / 510.0 + 10 / 520.0, rel=1e-12)


def test_parameter_path_sets_its_value_at_each_stop(fmu_path):
    stops = engine.parameter_path("tau_in", [100.0, 300.0], f_mesh=600.0)
    window = engine.Window(record=20, stats=("rms_u[2]",), sampling=engine.Poincare(0))
    with _instance(fmu_path) as inst:
        low, high = engine.walk(inst, stops, 100, window)
        assert fmi.get_value(inst, "tau_in") == 300.0
    assert low.values == {"tau_in": 100.0} and high.values == {"tau_in": 300.0}
    assert high.stats["rms_u[2]"] > low.stats["rms_u[2]"]   # more torque, more deflection


def test_a_saved_state_continues_bit_for_bit_in_another_instance(fmu_path):
    window = engine.Window(record=10, sampling=engine.Poincare(10))
    with fmi.extracted(fmu_path) as folder:
        with fmi.instance(folder, {**PROTOCOL, "f_mesh": 1650.0}, echo=None) as a:
            first, again = engine.walk(a, engine.frequency_path([1650.0, 1650.0]), 50, window,
                                       keep_state=True, keep_end=True)
        with fmi.instance(folder, {**PROTOCOL, "f_mesh": 1650.0}, echo=None) as b:
            engine.restore_state(b, first.final)
            (resumed,) = engine.walk(b, engine.frequency_path([1650.0]), 50, window)
    assert np.array_equal(resumed.samples, again.samples)
    assert resumed.stats == again.stats
    assert np.array_equal(first.end.u, first.samples[-1])       # the end is the last sample
    assert first.end.v.shape == (7,) and first.end.time == first.t_end


def test_a_failing_stop_names_its_frequency(fmu_path):
    with _instance(fmu_path) as inst:
        walked = engine.walk(inst, engine.frequency_path([600.0, 2.0e5]), 5,
                             engine.Window(record=5))
        next(walked)
        with pytest.raises(engine.StopFailed) as info:
            next(walked)
    assert info.value.f_mesh == 2.0e5 and info.value.index == 1
    assert engine.failed_at(info.value, 1.0) == 2.0e5
    assert engine.failed_at(fmi.FMUError("before the walk"), 600.0) == 600.0


@pytest.mark.parametrize("make, message", [
    (lambda: engine.Window(record=0), "record = 0"),
    (lambda: engine.Window(record=5, sampling=engine.Poincare(6)), "poincare = 6"),
    (lambda: engine.Window(record=5, sampling=engine.History(0)), "samples per period = 0"),
])
def test_window_refuses_bad_settings(make, message):
    with pytest.raises(ValueError, match=message):
        make()


def test_walk_refuses_a_bad_settle_or_frequency(fmu_path):
    with _instance(fmu_path) as inst:
        with pytest.raises(ValueError, match="settle = -1"):
            list(engine.walk(inst, engine.frequency_path([600.0]), -1))
        with pytest.raises(ValueError, match="f_mesh = nan"):
            list(engine.walk(inst, [engine.Stop(math.nan)], 5))


def test_partial_result_survives_pickling():
    exc = engine.PartialResult("forward sweep failed", [{"f_mesh": 600.0}],
                               {"direction": "forward", "f_mesh": 610.0})
    back = pickle.loads(pickle.dumps(exc))
    assert str(back) == str(exc) and back.done == exc.done and back.where == exc.where
    stop = pickle.loads(pickle.dumps(engine.StopFailed("refused", 610.0, 1)))
    assert (stop.f_mesh, stop.index, str(stop)) == (610.0, 1, "refused")


def test_sampled_names_default_to_the_deltas():
    assert engine.Poincare().names == tuple(U_NAMES) == engine.History().names
