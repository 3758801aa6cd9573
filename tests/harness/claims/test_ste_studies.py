"""The static transmission error's studies and the claims judged twice (docs/model.md §2.9,
harness/claims/ste.py), on the session's `reproduce --quick` (conftest.quick_reproduction)
and on hand-made results.

The issue's result: with 1 um of first-harmonic error the load moves the separation, so a
forward sweep at 50 N.m (loads balanced) starts to separate at a lower mesh frequency than one
at 400 N.m; without the error the equations of delta - b are homogeneous in the torques and
every load separates at the same frequencies (docs/model.md §6.4).
"""
from __future__ import annotations

import json

import pytest

from harness import claims as cl
from harness.claims import ste

pytestmark = [pytest.mark.xdist_group("quick_reproduction")]


@pytest.fixture(scope="module")
def quick(quick_reproduction):
    code, out = quick_reproduction
    assert code == 0
    return out, cl.load_results(out), json.loads((out / "claims.json").read_text())["claims"]


@pytest.mark.slow
def test_the_load_moves_the_onset_of_separation_only_with_the_error(quick):
    _, results, _ = quick
    with_error = cl.case_features(results["studies"]["torque_ste"])
    without = cl.case_features(results["studies"]["torque"])
    loads = [c["value"] for c in results["studies"]["torque_ste"]["cases"]]
    assert loads == [50.0, 100.0, 200.0, 400.0]
    onsets = [f["onset_forward"] for f in with_error]
    assert onsets[0] is not None and onsets[-1] is not None
    assert onsets[0] < onsets[-1]                            # 50 N.m separates first
    assert len({f["onset_forward"] for f in without}) == 1   # homogeneous: one onset


@pytest.mark.slow
def test_the_error_study_separates_earlier_the_larger_the_error(quick):
    _, results, _ = quick
    feats = cl.case_features(results["studies"]["ste"])
    assert [c["value"] for c in results["studies"]["ste"]["cases"]] == [0.0, 0.5, 1.0, 2.0]
    onsets = [f["onset_forward"] for f in feats]
    assert all(a > b for a, b in zip(onsets, onsets[1:])), onsets


@pytest.mark.slow
def test_every_load_and_backlash_claim_carries_both_verdicts(quick):
    out, _, claims = quick
    by_id = {c["id"]: c for c in claims}
    for cid in ste.TWINNED + ste.DERIVED_TWINNED:
        plain, twin = by_id[cid], by_id[ste.twin_id(cid)]
        assert plain["model"] == cl.PAPER_MODEL and twin["model"] == cl.ERROR_MODEL
        assert twin["claim"] == plain["claim"]
        assert twin["verdict"] != cl.UNMEASURED, twin
    assert by_id["S2.5.suppress+ste"]["measured"] != by_id["S2.5.suppress"]["measured"]
    assert "homogeneous" not in by_id["S2.5.suppress+ste"]["note"]
    assert all(c["model"] == cl.PAPER_MODEL for c in claims if "+" not in c["id"])
    assert cl.ERROR_MODEL in (out / "report.html").read_text()


def test_a_twin_without_its_study_is_not_measured():
    with pytest.raises(cl.Missing, match="torque_ste"):
        ste.with_error({"studies": {"torque": {}, "backlash": {}, "backlash_ste": {}}})
    claims = {c.id: c for c in cl.evaluate({"studies": {}})}
    assert claims["S2.5.suppress+ste"].verdict == cl.UNMEASURED
    assert "torque_ste" in claims["S2.5.suppress+ste"].note


def test_the_twin_reads_the_error_studies_and_their_orbits():
    a, b = {"summary": "plain"}, {"summary": "error"}
    view = ste.with_error({"studies": {"torque": a, "torque_ste": b, "backlash": a,
                                       "backlash_ste": b},
                           "orbits": {"studies": {"torque": 1, "torque_ste": 2}}})
    assert view["studies"]["torque"] is b and view["studies"]["backlash"] is b
    assert view["orbits"]["studies"]["torque"] == 2
    assert view["orbits"]["studies"]["backlash"] == {}
