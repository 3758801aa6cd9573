"""The static transmission error's verification cases (docs/model.md §2.9).

    case_ste_linear(pb, 1000.0)       # the linear regime against the exact response
    case_ste_separating(pb, 1000.0)   # an impacting periodic point against the reference run

The linear case needs no time run of the reference: with kappa = 0 and every tooth on its
drive flank the train is linear, and the reference computes its steady response to the error
exactly from its own reduced matrices (harness/reference/linear.py). The separating case is a
periodic point whose teeth leave the flank (single-sided impacts), compared like every
periodic point (cases.case_periodic) with the reference's event-driven run.
"""
from __future__ import annotations

import dataclasses

from harness.protocol import N_MESH
from harness.reference.linear import linear_response
from harness.verification.cases import case_periodic
from harness.verification.fmu_runs import fmu_sweep
from harness.verification.problem import Problem
from harness.verification.tolerances import Check, check, rel

# the linear case: 5e-8 m of first-harmonic error, a constant stiffness
LINEAR = {**{f"kappa[{j}]": 0.0 for j in range(1, 6)}, "ste[1]": 5e-8}
# 1 um of first-harmonic error at the baseline load: meshes 1 and 3 leave their flank for
# ~15 % of a period at 1000 Hz (the reference, 100 periods after 200), a periodic motion
SEPARATING = {"ste[1]": 1e-6}
LINEAR_SETTLE, LINEAR_RECORD = 200, 50     # mesh periods: see TOLERANCES["ste_linear"]


def with_values(pb: Problem, values: dict) -> Problem:
    """pb with `values` applied to the FMU and the reference alike (as model_values are)."""
    return dataclasses.replace(pb, params={**pb.params, **values},
                               model_values={**pb.model_values, **values})


def case_ste_linear(pb: Problem, f: float) -> list[Check]:
    """The dynamic part of F_max (F_max less the static mesh force) against the exact linear
    response, each mesh; the FMU's run must stay in contact, as the response assumes."""
    pb = with_values(pb, LINEAR)
    exact = linear_response(pb.params, pb.inputs, f)
    (got,) = fmu_sweep(pb, [f], LINEAR_SETTLE, LINEAR_RECORD)
    sep = max(got[f"sep_frac[{i}]"] for i in range(1, N_MESH + 1))
    name = f"ste_linear {f:g} Hz"
    checks = [check(name, "sep_frac (max)", sep, 0.0, "abs",
                    "the linear response holds only in contact")]
    for i in range(1, N_MESH + 1):
        dynamic = got[f"F_max[{i}]"] - exact.static_force[i - 1]
        checks.append(check(name, f"F_max[{i}] - F_static[{i}]",
                            rel(dynamic, exact.dynamic_force_max[i - 1]),
                            pb.tol["ste_linear"].value, "rel",
                            f"ste[1] = {LINEAR['ste[1]']:g} m, kappa = 0; exact "
                            f"{exact.dynamic_force_max[i - 1]:.6g} N"))
    return checks


def case_ste_separating(pb: Problem, f: float) -> list[Check]:
    """case_periodic() with 1 um of error: the events at |delta - e| = b, the statistics of
    d = delta - e and the error's share of the force against the reference's run."""
    return case_periodic(with_values(pb, SEPARATING), f, label="ste_periodic")
