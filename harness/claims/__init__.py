"""The paper's claims as automated checks: loaded results in, claim records out (no FMU).

    results = load_results("out/reproduce")     # studies, powerflow, nonlinear, ... from disk
    for c in evaluate(results):
        print(c.id, c.verdict, c.measured)

Every claim of the paper (Tables 2, 3 and 4, §2.1-§2.5, §3.1, §3.2, conclusions 1-8) becomes
one Claim: the paper's words (quoted briefly), how we measure it (one sentence), the measured
numbers and a verdict, "holds", "partly", "does not hold" or "not measured" (the results the
rule needs are missing: a stage failed or its output predates a column). Verdicts come from
the numbers by the rules below; none is typed in. Conclusions and Table 3 restate the detailed
claims: their records combine the verdicts of the records they name (`derived_from`), by
`combine`.

What we took the paper's words to mean (the paper is qualitative):

* "onset frequency of nonlinearity": the first frequency of the forward sweep (a run-up) at
  which any mesh separates (sep_frac > 0). "Lower"/"higher" means by at least one grid step.
* "width of the jump (nonlinear) region": the frequencies at which the motion separates on
  either branch, counted in grid steps times df; the hysteresis band (forward and backward
  RMS of x1 differ) is reported beside it.
* "amplitude": the standard deviation of x_i = δ_i / b_c, the dynamic part. The paper's RMS
  includes the mean (≈ b/b_c + static deflection, docs/model.md §6), so it grows with b or the load
  whatever the vibration does; the RMS is shown beside the std, and a claim that only the
  RMS bears out is "partly". Two cases' amplitudes are compared point by point at the same
  frequency and branch, and the median of the ratios is taken over a region common to every
  case of the study: "outside the jump region" = frequencies where no case separates on any
  branch, "inside" = where every case separates on some branch, "overall" = every frequency.
  A median of pointwise ratios says how the curve moves at a typical frequency; a maximum
  would jump with a resonance peak entering or leaving a region.
* "periodic", "chaotic": the sweep rows' Poincaré period (1..8, 0 = no period found: quasi-
  periodic or chaotic) where the studies carry it, and the nonlinear classification of the
  operating points (harness/experiments/state_point.py: Poincaré period, Lyapunov exponent).
* "double-sided impacts": back-flank contact, back_frac > 0 (time share with δ < -b).
* "more severe impacts": a higher maximum dynamic load factor Kd over the sweep.

The parts: core.py (verdicts, thresholds, the rule registry), loading.py, features.py,
cites.py (the orbits cited beside the sweeps), studies.py (§2.1-§2.5, Table 2), powerflow.py
(§3, Table 4), combined.py (Table 3, conclusions), evaluation.py. The rules register
themselves in SPECS as their modules are imported, in this order.
"""
from .core import (ALL_DOFS, BASELINE_CASES, BRANCHES, Claim, DRAMATIC_FACTOR, EQUAL_TOL, FAILS,
                   HOLDS, KD_FACTOR, LARGE_FLUCTUATION, MESH_DOFS, MINOR_FRACTION, MODE_MIN_SHARE,
                   MODE_NAMES, Missing, N_MESH, N_U, PAPER_MODEL, PARTLY, PREDOMINANT, Rule,
                   SPECS, STUDIES,
                   Spec, TREND_EPS, TWIST_DOFS, UNMEASURED, VERDICTS, WILD_FLUCTUATION, combine,
                   rule)
from .loading import load_results
from .features import case_features, freq_trend, median_ratio, step_ratios, trend
from .cites import cite_1650, cite_jumps, cite_onsets, cite_separation, cite_width
from .studies import LOAD_HOMOGENEOUS, NO_BACK_FLANK
from . import powerflow  # noqa: F401  (its rules register themselves)
from .combined import DERIVED
from .evaluation import claims_of, evaluate, write_claims
from .ste import ERROR_MODEL, TWIN_SUFFIX
