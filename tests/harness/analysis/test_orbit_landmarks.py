"""The landmarks of periodic-orbit branches (harness/analysis/orbit_landmarks.py) and the
study cases the orbits stage follows (harness/experiments/orbit_studies.py case_jobs), on
hand-made orbits results (the experiment's typed OrbitsResult) whose answers are known."""
from __future__ import annotations

import numpy as np
import pytest

from harness.analysis import orbit_landmarks as ol
from harness.experiments import homogeneity as hg
from harness.experiments import orbit_studies
from harness.experiments.orbits import (Bifurcation, Branch, OrbitPoint, OrbitSettings,
                                        OrbitsResult, frequency_parameter)
from harness.protocol import Grid, StudyPlan


def _point(f, stable):
    """An orbit at f [Hz]: only its frequency and stability matter to the landmarks."""
    zeros = np.zeros(10)
    return OrbitPoint(lam=f, f_mesh=f, period=1, x=zeros, state=zeros, multipliers=zeros,
                      stable=stable, stats={}, d_min=np.zeros(4), d_max=np.zeros(4),
                      backlash=np.zeros(4), true_period=1, distinct=0.0, iterations=0,
                      residual=0.0, residuals=())


def _bif(branch, kind, f, mesh=None, test=""):
    return Bifurcation(kind=kind, branch=branch, lam=f, f_mesh=f, multiplier=1.0,
                       point=_point(f, False), mesh=mesh, test=test)


@pytest.fixture
def orbits():
    """A period-1 branch stable from 200 Hz to a fold at 1748.9 Hz (after a grazing at
    1739.8), turning back (unstable) to a fold at 1342.5 and forward again, unstable, to a
    period doubling at 2400.2 from which it is stable; a period-2 branch stable from its fold
    at 1377.1 (both its neighbouring points lie above it: the branch turns there) to a
    Neimark-Sacker point at 1575.5. On a 10 Hz grid."""
    p1 = ([_point(f, True) for f in (200.0, 1000.0, 1730.0, 1740.0)]
          + [_point(f, False) for f in (1745.0, 1600.0, 1400.0, 1350.0, 1500.0, 2390.0)]
          + [_point(f, True) for f in (2410.0, 3000.0)])
    p2 = ([_point(f, False) for f in (1390.0,)] + [_point(f, True) for f in (1380.0, 1570.0)]
          + [_point(f, False) for f in (1580.0,)])
    return OrbitsResult(
        frequency_parameter(200.0, 3000.0, 10.0), OrbitSettings(),
        branches=[Branch(0, 1, "f_mesh", p1), Branch(1, 2, "f_mesh", p2)],
        bifurcations=[_bif(0, "grazing", 1739.8, 1, "drive"),
                      _bif(0, "grazing", 1739.8, 3, "drive"),
                      _bif(0, "fold", 1748.9, test="turn"),
                      _bif(0, "fold", 1342.5, test="turn"),
                      _bif(0, "fold", 1450.0, test="det"),     # a branch point
                      _bif(0, "period_doubling", 2400.2),
                      _bif(1, "fold", 1377.1, test="turn"),
                      _bif(1, "neimark_sacker", 1575.5)])


def test_stable_stretches_end_at_the_located_bifurcations(orbits):
    assert ol.stable_runs(orbits, 0) == [(200.0, 1748.9, ("range", "fold")),
                                      (2400.2, 3000.0, ("period_doubling", "range"))]
    # the fold of branch 1 lies below both its neighbours (the branch turns): still found
    assert ol.stable_runs(orbits, 1) == [(1377.1, 1575.5, ("fold", "neimark_sacker"))]


def test_landmarks_of_the_period_one_branch(orbits):
    m = ol.landmarks(orbits)
    assert m["first_grazing_hz"] == 1739.8 and m["first_grazing_meshes"] == [1, 3]
    assert (m["stability_lost_hz"], m["stability_lost_by"]) == (1748.9, "fold")
    assert m["folds_hz"] == [1342.5, 1748.9]          # the branch point is not a turn
    assert m["multivalued_hz"] == [1342.5, 1748.9]
    assert m["period_doublings_hz"] == [2400.2]
    assert m["coexistence_hz"] == [[1377.1, 1575.5]]


def _jump(direction, f_from, f_to, period, bifs, explained=True, **extra):
    return {"direction": direction, "f_from": f_from, "f_to": f_to, "from_period": period,
            "bifurcations": bifs, "explained": explained, **extra}


def test_jumps_are_the_ends_of_the_stable_stretches_they_leave(orbits):
    up = _jump("forward", 1740.0, 1750.0, 1, [0, 1, 2])
    down = _jump("backward", 1380.0, 1370.0, 2, [6])
    assert ol.jump_text(up, orbits) == ("grazing 1739.80 Hz (meshes 1, 3), then the end of the "
                                     "stable period-1 stretch (branch 0): fold 1748.90 Hz")
    assert ol.jump_text(down, orbits) == ("the end of the stable period-2 stretch (branch 1): "
                                       "fold 1377.10 Hz")
    ends = ol.hysteresis_ends(orbits, [up, down])
    assert ends == {"forward_leaves_hz": 1748.9, "backward_returns_hz": 1377.1,
                    "band_hz": [1377.1, 1748.9]}


def test_jumps_without_a_branch_to_explain_them_say_so(orbits):
    chaos = _jump("backward", 1750.0, 1740.0, 0, [], explained=None,
                  last_periodic={"f_mesh": 2350.0, "period": 1})
    assert ol.jump_text(chaos, orbits).startswith("starts from a motion without a period")
    assert "2350 Hz, period 1" in ol.jump_text(chaos, orbits)
    untraced = _jump("backward", 1380.0, 1370.0, 4, [], explained=False)
    assert ol.jump_text(untraced, orbits) == ("from a period-4 motion: no period-4 branch was "
                                           "traced for this case")
    delayed = _jump("forward", 2700.0, 2710.0, 0, [], explained=None,
                    delayed={"bifurcations": [5], "unstable_from": 2670.0,
                             "log10_growth": 3.3})
    text = ol.jump_text(delayed, orbits)
    assert text.startswith("period doubling 2400.20 Hz") and "delayed loss" in text
    assert ol.hysteresis_ends(orbits, []) is None               # no sweep jumps: no band


def test_cases_of_one_model_are_followed_once(fmu_path):
    protocol = {"mesh_phase_source": 0, "phi0[3]": 1e-9}
    plans = [StudyPlan("kappa", "kappa", (0.1, 0.2), ({**protocol, "kappa[1]": 0.1},
                                                       {**protocol, "kappa[1]": 0.2})),
             StudyPlan("helix", "helix", (15.0, 20.0),
                       ({**protocol, "beta": 0.2617993877991494},
                        {**protocol, "beta": 0.3490658503988659})),
             StudyPlan("torque", "torque", (200.0,),
                       ({**protocol, "tau_in": 200.0, "tau_load1": 100.0,
                         "tau_load2": 100.0},)),
             StudyPlan("backlash", "b", (0.08, 0.1),
                       ({**protocol, **{f"b[{i}]": 8e-5 for i in range(1, 5)}},
                        {**protocol, "b[1]": 1e-4}))]
    jobs = orbit_studies.case_jobs(plans, Grid(), fmu_path, protocol)
    assert [j.key for j in jobs] == ["baseline", "kappa_case1", "helix_case2", "torque_case1",
                                     "backlash_case1", "backlash_case2"]
    base = jobs[0]
    assert base.baseline and base.max_period == orbit_studies.BASELINE_PERIOD
    assert [(m.study, m.case) for m in base.members] == [("kappa", 2), ("helix", 1)]
    assert jobs[1].changed == {"kappa[1]": 0.1}
    assert jobs[1].max_period == orbit_studies.CASE_PERIOD and jobs[1].scaling is None
    # the load and the uniform backlash cases are the baseline's by homogeneity; a backlash
    # on one mesh only is not (the twists would move)
    assert jobs[3].scaling == hg.Scaling(0.0, 2.0, 5e-5)
    assert jobs[4].scaling.shift == pytest.approx(3e-5) and jobs[4].scaling.factor == 1.0
    assert jobs[5].scaling is None
    assert jobs[3].max_period == orbit_studies.BASELINE_PERIOD     # the baseline's branches


def test_a_stretch_that_goes_on_past_the_jump_is_not_the_one_left(orbits):
    # the period-2 stretch 1377.1-1575.5 holds 1500 Hz, but a sweep jumping at 1500 -> 1490
    # did not reach its end: it was on another orbit, and the text says only what is near
    away = _jump("backward", 1500.0, 1490.0, 2, [7])
    assert ol.left_run(orbits, away) is None
    assert ol.jump_text(away, orbits) == "within one grid step: neimark sacker 1575.50 Hz"
