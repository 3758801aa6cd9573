"""The load and backlash claims judged twice: on the paper's model, and again on the model
with a static transmission error (docs/model.md §2.9), the studies torque_ste and
backlash_ste (the same cases at 1 um of first-harmonic error).

Without the error the equations of delta - b are homogeneous in the torques and contain no b
until a back flank is reached (docs/model.md §6.4), so load and backlash cannot move the
separation band and those claims mostly fail for a reason of the model, not of the paper.
With it the ratio of the static deflection to the error decides the regime, as the paper's
discussion assumes. Each twin runs its claim's own rule on the results with the studies
swapped (and their periodic orbits), so both verdicts come from one rule. A load rule gives
its homogeneity note only for a study without an error (features._has_transmission_error);
the backlash note holds with one too: the error shifts d = delta - e, and the equations of
d - b still contain no b until a back flank is reached.
"""
from __future__ import annotations

from typing import Mapping

from .core import PAPER_MODEL, Missing, Spec  # noqa: F401  (PAPER_MODEL: the other model)

# the studied quantity's study without, and with, the error
WITH_ERROR = {"torque": "torque_ste", "backlash": "backlash_ste"}
TWIN_SUFFIX = "+ste"
ERROR_MODEL = "STE ε₁ = 1 µm"
# the detailed claims whose rules read the load or the backlash study, and the records of
# Table 3 and the conclusions that combine them
TWINNED = ("T2.onset", "T2.width", "T2.amplitude", "T2.state", "T2.impacts",
           "T2.double_sided", "S2.5.suppress", "S2.5.high_freq", "S2.5.double_sided",
           "S2.5.amplitude")
DERIVED_TWINNED = ("T3.backlash", "T3.load", "C2", "C6")


def twin_id(claim_id: str) -> str:
    return claim_id + TWIN_SUFFIX


def with_error(results: Mapping) -> dict:
    """`results` with the load and backlash studies (and their orbits) those with the error;
    Missing if the run has no such study."""
    studies = dict(results.get("studies") or {})
    for plain, errored in WITH_ERROR.items():
        if errored not in studies:
            raise Missing(f"study {errored!r} results (studies stage)")
        studies[plain] = studies[errored]
    view = {**results, "studies": studies}
    orbits = results.get("orbits")
    if orbits and orbits.get("studies"):
        traced = dict(orbits["studies"])
        for plain, errored in WITH_ERROR.items():
            traced[plain] = traced.get(errored) or {}
        view["orbits"] = {**orbits, "studies": traced}
    return view


def twin_rule(spec: Spec):
    """spec's rule on the results with the error."""
    return lambda results: spec.rule(with_error(results))


def twin_cite(spec: Spec):
    if spec.cite is None:
        return None
    return lambda results: spec.cite(with_error(results))
