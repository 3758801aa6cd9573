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
"""
from __future__ import annotations

import json
import math
import statistics
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Callable, Iterable, Mapping, Optional, Sequence

from harness.analysis import poincare
from harness.analysis.curves import split_directions
from harness.output.sweep_csv import read_csv
from harness.protocol import BACK_COLUMN, DIRECTIONS, SEP_COLUMN

HOLDS, PARTLY, FAILS, UNMEASURED = "holds", "partly", "does not hold", "not measured"
VERDICTS = (HOLDS, PARTLY, FAILS, UNMEASURED)
N_MESH, N_U = 4, 7
MESH_DOFS, TWIST_DOFS, ALL_DOFS = (1, 2, 3, 4), (5, 6, 7), tuple(range(1, N_U + 1))
MODE_NAMES = ("0", "I", "II", "III", "IV", "V")
BRANCHES = DIRECTIONS                  # a sweep direction is the branch it reaches
STUDIES = ("backlash", "kappa", "twist", "helix", "torque")

# ---- thresholds, each with its reason --------------------------------------------------------

# A trend ("increases", "reduces") must move the amplitude by more than 5% from one case to
# the next: about a line width at full scale on the paper's frequency-response plots, so a
# smaller change is not what a reader of those figures sees; the integrator's error on these
# statistics is ~1e-6 relative (verify: periodic), far below.
TREND_EPS = 0.05
# "Dramatically reduces" (k_u, quadrupled from 5e7 to 2e8 N/m across the study): at least a
# factor 2, half of what a static twist proportional to 1/k_u would give.
DRAMATIC_FACTOR = 2.0
# "Relatively minor" effect on the meshes: the change of the mesh amplitude, in log ratio, is
# less than half the change of the torsional amplitude over the same study (the paper
# contrasts the two effects as different in size).
MINOR_FRACTION = 0.5
# "Equal" (Kd1 = Kd3, P_out1 = P_out2, P1 = P3): within 1e-3 relative. The FMU's peak forces
# are accurate to ~3e-4 relative at its default tolerances (verify: peak_force), the A/C
# imperfection phi0[3] = 1e-9 rad shifts them by ~1e-7; 1e-3 is three times the numerical
# error and far below any design-relevant imbalance. "Unequal" (P1 != P2, Kd2 > Kd1) is the
# complement: a difference beyond that tolerance.
EQUAL_TOL = 1e-3
# §3.2: "the dynamic load factors ... increase significantly, often by a factor of 2 or more".
KD_FACTOR = 2.0
# A power-flow mode "occurs" when its time share is >= 1e-3: one mesh period in a window of
# 1000 (the full protocol), longer than a single glancing contact at a flank boundary.
MODE_MIN_SHARE = 1e-3
# "Fluctuates wildly" (power of the four paths): the standard deviation of a path's power is at
# least half its mean, i.e. the swings are of the order of the power transmitted itself.
WILD_FLUCTUATION = 0.5
# "Large fluctuations" of input/output power: a standard deviation of at least 10% of the mean
# power (a swing a drivetrain downstream would feel as a torque ripple of that order).
LARGE_FLUCTUATION = 0.1
# "Predominantly chaotic", "highly irregular": most (more than half) of the separated points
# have no Poincaré period.
PREDOMINANT = 0.5
# Studies whose case with this value is the baseline model (the paper's Table 1).
BASELINE_CASES = (("torque", 100.0), ("kappa", 0.2), ("helix", 15.0), ("twist", 1e8))


class Missing(LookupError):
    """The results a rule needs are not there; the message says which."""


@dataclass
class Claim:
    id: str
    source: str                 # paper section / table
    claim: str                  # the paper's words, briefly
    method: str                 # how we measure it, one sentence
    measured: dict = field(default_factory=dict)
    verdict: str = UNMEASURED
    note: str = ""
    derived_from: tuple = ()

    def as_dict(self) -> dict:
        return {**asdict(self), "derived_from": list(self.derived_from)}


# ---- loading (files only, no FMU) -----------------------------------------------------------

def _json(path: Path) -> Optional[dict]:
    return json.loads(path.read_text()) if path.is_file() else None


def load_results(out_dir: str | Path) -> dict:
    """The results under DIR as written by `crossgear reproduce` (any part may be missing):
    {"studies": {name: {"summary", "cases": [{"value", "rows"}]}}, "powerflow",
    "nonlinear", "bifurcation", "verify", "orbits", "reproduce"}."""
    out = Path(out_dir)
    studies = {}
    for folder in sorted((out / "studies").glob("*/summary.json")):
        summary = json.loads(folder.read_text())
        cases = []
        for case in summary["cases"]:
            csv = folder.parent / case["csv"]
            cases.append({"value": case["value"],
                          "rows": read_csv(csv) if csv.is_file() else []})
        studies[summary["study"]] = {"summary": summary, "cases": cases,
                                     "folder": str(folder.parent)}
    return {"studies": studies,
            "powerflow": _json(out / "powerflow" / "powerflow.json"),
            "nonlinear": _json(out / "nonlinear" / "nonlinear.json"),
            "bifurcation": _json(out / "bifurcation" / "bifurcation.json"),
            "verify": _json(out / "verify" / "verify.json"),
            "orbits": _json(out / "orbits" / "summary.json"),
            "reproduce": _json(out / "reproduce.json")}


# ---- study features ---------------------------------------------------------------------------

def _study(results: Mapping, name: str) -> dict:
    study = (results.get("studies") or {}).get(name)
    if not study or not study.get("cases") or not all(c["rows"] for c in study["cases"]):
        raise Missing(f"study {name!r} results (studies stage)")
    return study


def _df(study: Mapping) -> float:
    return float(study["summary"]["grid"]["df"])


def _separates(row: Mapping) -> bool:
    return any(float(row[SEP_COLUMN.format(i)]) > 0.0 for i in range(1, N_MESH + 1))


def _keyed(rows: Sequence[Mapping]) -> dict:
    return {(r["direction"], float(r["f_mesh"])): r for r in rows}


def _separated_freqs(rows: Sequence[Mapping]) -> set:
    return {float(r["f_mesh"]) for r in rows if _separates(r)}


def _region_keys(study: Mapping, region: str) -> list:
    """(direction, f) keys common to every case of the study, in `region`:
    "outside" (no case separates at f on any branch), "inside" (every case separates at f on
    some branch) or "overall"."""
    keyed = [_keyed(c["rows"]) for c in study["cases"]]
    keys = set(keyed[0])
    for k in keyed[1:]:
        keys &= set(k)
    seps = [_separated_freqs(c["rows"]) for c in study["cases"]]
    if region == "outside":
        keys = {k for k in keys if all(k[1] not in s for s in seps)}
    elif region == "inside":
        keys = {k for k in keys if all(k[1] in s for s in seps)}
    elif region != "overall":
        raise ValueError(f"region {region!r}: expected outside, inside or overall")
    return sorted(keys)


def median_ratio(rows_a: Sequence[Mapping], rows_b: Sequence[Mapping], dofs: Sequence[int],
                 keys: Sequence, column: str = "std_u") -> Optional[float]:
    """Median over keys and dofs of row_b[column i] / row_a[column i] (None if no pair)."""
    a, b = _keyed(rows_a), _keyed(rows_b)
    ratios = [float(b[k][f"{column}{i}"]) / float(a[k][f"{column}{i}"])
              for k in keys for i in dofs if float(a[k][f"{column}{i}"]) > 0.0]
    return statistics.median(ratios) if ratios else None


def step_ratios(study: Mapping, dofs: Sequence[int], region: str, column: str = "std_u"
                ) -> list[Optional[float]]:
    """Median amplitude ratio of each case to the previous one (cases in the study's order)."""
    keys = _region_keys(study, region)
    cases = study["cases"]
    return [median_ratio(cases[n - 1]["rows"], cases[n]["rows"], dofs, keys, column)
            for n in range(1, len(cases))]


def trend(ratios: Sequence[Optional[float]], sense: int, eps: float = TREND_EPS) -> str:
    """Verdict for "rises" (sense +1) or "falls" (sense -1) from successive ratios: every step
    moves by more than eps that way -> holds; the product does and no step goes the other way
    by more than eps -> partly; else does not hold. A missing ratio (empty region): not
    measured."""
    if not ratios or any(r is None for r in ratios):
        return UNMEASURED
    logs = [sense * math.log(r) for r in ratios]
    step = math.log1p(eps)
    if all(v > step for v in logs):
        return HOLDS
    if sum(logs) > step and all(v > -step for v in logs):
        return PARTLY
    return FAILS


def freq_trend(values: Sequence[Optional[float]], sense: int, df: float) -> str:
    """As trend() for frequencies: every step moves by at least one grid step df. None (a
    case that never separates) stands for a frequency above the sweep's range."""
    if not values:
        return UNMEASURED

    def step(a, b):
        if a is None and b is None:
            return 0.0
        return sense * ((math.inf if b is None else b) - (math.inf if a is None else a))
    steps = [step(a, b) for a, b in zip(values, values[1:])]
    tol = 0.5 * df
    if all(s > tol for s in steps):
        return HOLDS
    if sum(steps) > tol and all(s > -tol for s in steps):
        return PARTLY
    return FAILS


def case_features(study: Mapping) -> list[dict]:
    """Per case: onsets, separated range and width, hysteresis width, Kd max, impacts, period
    shares (if the rows carry a `period` column), back-flank share (if they carry it)."""
    df = _df(study)
    out = []
    for case, summ in zip(study["cases"], study["summary"]["cases"]):
        rows = case["rows"]
        sep = sorted(_separated_freqs(rows))
        curves = summ["curves"]
        hyst = curves["hysteresis"]["x_rms1"]
        sep_rows = [r for r in rows if _separates(r)]
        feat = {
            "value": case["value"],
            "onset_forward": curves["forward"]["onset"],
            "onset_backward": curves["backward"]["onset"],
            "lowest_separated": sep[0] if sep else None,
            "separated_range": [sep[0], sep[-1]] if sep else None,
            "separated_width_hz": len(sep) * df,
            "hysteresis_width_hz": sum(hi - lo + df for lo, hi in hyst),
            "Kd_max": max(float(r[f"Kd{i}"]) for r in rows for i in range(1, N_MESH + 1)),
            "impacts": int(sum(int(r[f"impacts{i}"]) for r in rows
                               for i in range(1, N_MESH + 1))),
            "x_std1_max": max(float(r["std_u1"]) for r in rows) / _b_c(study),
            "x_rms1_max": max(float(r["x_rms1"]) for r in rows),
            "separated_points": len(sep_rows),
        }
        if sep_rows and "period" in sep_rows[0]:
            periods = [int(round(float(r["period"]))) for r in sep_rows]
            feat["share_not_periodic"] = sum(p == 0 for p in periods) / len(periods)
            feat["share_subharmonic"] = sum(p >= 2 for p in periods) / len(periods)
            feat["share_period1"] = sum(p == 1 for p in periods) / len(periods)
        if rows and BACK_COLUMN.format(1) in rows[0]:
            feat["back_frac_max"] = max(float(r[BACK_COLUMN.format(i)]) for r in rows
                                        for i in range(1, N_MESH + 1))
        out.append(feat)
    return out


def _b_c(study: Mapping) -> float:
    return float(study["summary"]["grid"]["b_c"])


def _rounded(x, digits: int = 4):
    if isinstance(x, float):
        return float(f"{x:.{digits}g}") if math.isfinite(x) else None
    if isinstance(x, (list, tuple)):
        return [_rounded(v, digits) for v in x]
    if isinstance(x, dict):
        return {k: _rounded(v, digits) for k, v in x.items()}
    return x


def _per_case(feats: Sequence[Mapping], key: str) -> dict:
    return {f"{f['value']:g}": f.get(key) for f in feats}


# ---- the rules ------------------------------------------------------------------------------

Rule = Callable[[Mapping], tuple[dict, str, str]]   # results -> (measured, verdict, note)


@dataclass(frozen=True)
class Spec:
    id: str
    source: str
    claim: str
    method: str
    rule: Rule


SPECS: list[Spec] = []


def rule(id: str, source: str, claim: str, method: str):
    def add(func: Rule) -> Rule:
        SPECS.append(Spec(id, source, claim, method, func))
        return func
    return add


def _baseline(results: Mapping) -> tuple[str, dict, int]:
    """(study name, study, case index) of a study case that is the baseline model."""
    for name, value in BASELINE_CASES:
        study = (results.get("studies") or {}).get(name)
        if not study:
            continue
        for n, case in enumerate(study["cases"]):
            if case["value"] is not None and math.isclose(case["value"], value) and case["rows"]:
                return name, study, n
    raise Missing("a baseline study case (studies stage)")


# -- §2.1 and Table 2: backlash --------------------------------------------------------------

@rule("S2.1.jump", "§2.1",
      "beyond a mesh frequency threshold: amplitude jump and hysteresis (multi-valued response)",
      "baseline sweep: a jump of the RMS of x1 by the rule of harness/analysis/curves.py on either "
      "branch, and a hysteresis band (forward and backward RMS of x1 differ)")
def _jump(results):
    name, study, n = _baseline(results)
    curves = study["summary"]["cases"][n]["curves"]
    cols = {d: curves[d]["columns"]["x_rms1"] for d in BRANCHES}
    jumps = {d: cols[d]["jumps"] for d in BRANCHES}
    bands = curves["hysteresis"]["x_rms1"]
    df = _df(study)
    width = sum(hi - lo + df for lo, hi in bands)
    measured = {"baseline": f"{name} case {n + 1}",
                "forward_jumps": [[j["f_from"], j["f_to"], j["delta"]] for j in jumps["forward"]],
                "backward_jumps": [[j["f_from"], j["f_to"], j["delta"]]
                                   for j in jumps["backward"]],
                "hysteresis_width_hz": width, "hysteresis_bands": bands[:6]}
    has_jump = bool(jumps["forward"] or jumps["backward"])
    verdict = HOLDS if has_jump and width > 0 else (PARTLY if has_jump or width > 0 else FAILS)
    return measured, verdict, ""


@rule("S2.1.separation", "§2.1",
      "the jump corresponds to the onset of tooth separation and subsequent impacts",
      "baseline: a detected RMS jump of x1 within one grid step of the forward onset of "
      "separation and one within one grid step of where the backward sweep regains contact "
      "(both ends of the hysteresis loop), and impacts in the separated points; partly if "
      "one end")
def _jump_is_separation(results):
    name, study, n = _baseline(results)
    curves = study["summary"]["cases"][n]["curves"]
    df = _df(study)
    fw, bw = split_directions(study["cases"][n]["rows"])
    ends = {"forward": curves["forward"]["onset"],
            "backward": min(_separated_freqs(bw)) if _separated_freqs(bw) else None}
    impacts = sum(int(r[f"impacts{i}"]) for r in fw + bw if _separates(r) for i in range(1, 5))
    measured = {"forward_onset_hz": ends["forward"], "backward_contact_regained_below_hz":
                ends["backward"], "impacts_in_separated_points": impacts}
    found = 0
    for d in BRANCHES:
        f0 = ends[d]
        near = [j for j in curves[d]["columns"]["x_rms1"]["jumps"]
                if f0 is not None and min(abs(j["f_from"] - f0), abs(j["f_to"] - f0)) <= df + 1e-9]
        measured[f"{d}_jump_there"] = ([near[0]["f_from"], near[0]["f_to"], near[0]["delta"]]
                                       if near else None)
        found += bool(near)
    if found == 2 and impacts > 0:
        return measured, HOLDS, ""
    return measured, PARTLY if found else FAILS, ("" if found else
                                                  "no jump where separation starts or ends")


@rule("S2.1.rms_lower", "§2.1",
      "the RMS amplitude in the jump region can be lower than in the adjacent linear region",
      "baseline: median RMS of x1 over the separated points of a branch against the RMS of x1 "
      "at the last contact point just before them on the same branch")
def _rms_lower(results):
    name, study, n = _baseline(results)
    rows = study["cases"][n]["rows"]
    measured = {}
    lower = []
    for d, part in zip(BRANCHES, split_directions(rows)):
        first = next((k for k, r in enumerate(part) if _separates(r)), None)
        if not first:
            continue
        inside = [float(r["x_rms1"]) for r in part if _separates(r)]
        before = float(part[first - 1]["x_rms1"])
        measured[d] = {"x_rms1_before": before, "x_rms1_median_inside": statistics.median(inside),
                       "f_before": float(part[first - 1]["f_mesh"])}
        lower.append(statistics.median(inside) < before)
    if not lower:
        return measured, FAILS, "no separated points"
    return measured, HOLDS if all(lower) else (PARTLY if any(lower) else FAILS), ""


def _bifurcation_periods(results: Mapping) -> dict:
    """Per branch: (f, Poincaré period of the x1 samples) along the bifurcation diagram."""
    bif = results.get("bifurcation")
    if not bif:
        raise Missing("bifurcation.json (bifurcation stage)")
    out = {}
    for d in BRANCHES:
        part = bif.get(d) or {}
        out[d] = [(float(f), poincare.period(x)) for f, x in zip(part.get("f_mesh", []),
                                                                   part.get("x1", []))]
    return out


@rule("S2.1.chaos", "§2.1",
      "within the jump region the motion transitions from simple periodic to complex periodic "
      "or even chaotic",
      "Poincaré periods of the separated points: baseline sweep rows (period column) and the "
      "bifurcation diagram's x1 samples; holds if some separated point has no period, partly "
      "if only sub-harmonics (period >= 2) occur")
def _chaos(results):
    measured, shares = {}, []
    try:
        name, study, n = _baseline(results)
        feat = case_features(study)[n]
        if "share_not_periodic" in feat:
            measured["sweep"] = {k: feat[k] for k in ("share_period1", "share_subharmonic",
                                                      "share_not_periodic",
                                                      "separated_points")}
            shares.append((feat["share_subharmonic"], feat["share_not_periodic"]))
    except Missing:
        pass
    try:
        periods = _bifurcation_periods(results)
        sep = _bifurcation_separated(results, periods)
        for d in BRANCHES:
            ps = [p for f, p in periods[d] if f in sep[d]]
            if ps:
                sub = sum(p >= 2 for p in ps) / len(ps)
                non = sum(p == 0 for p in ps) / len(ps)
                measured[f"bifurcation_{d}"] = {"points": len(ps), "share_subharmonic": sub,
                                                "share_not_periodic": non}
                shares.append((sub, non))
    except Missing:
        pass
    if not shares:
        raise Missing("Poincaré periods (a `period` column in the study rows or bifurcation.json)")
    if any(non > 0 for _, non in shares):
        return measured, HOLDS, ""
    if any(sub > 0 for sub, _ in shares):
        return measured, PARTLY, "sub-harmonic motions only, no point without a period"
    return measured, FAILS, "every separated point is period-1"


def _bifurcation_separated(results: Mapping, periods: Mapping) -> dict:
    """Frequencies of the bifurcation grid where the baseline sweep separates, per branch
    (every frequency whose Poincaré samples are not a fixed point if no study is there)."""
    try:
        _, study, n = _baseline(results)
        fw, bw = split_directions(study["cases"][n]["rows"])
        sep = {"forward": _separated_freqs(fw), "backward": _separated_freqs(bw)}
        df = _df(study)
        # the bifurcation grid may be finer than the study's: a point counts as separated
        # when it lies within half a study step of a separated study point
        return {d: {f for f, _ in periods[d] if any(abs(f - g) <= 0.5 * df for g in sep[d])}
                for d in BRANCHES}
    except Missing:
        return {d: {f for f, p in periods[d] if p != 1} for d in BRANCHES}


def _backlash(results):
    study = _study(results, "backlash")
    return study, case_features(study)


def _back_flank_in_last_case(feats):
    """Double-sided impacts: back-flank contact (back_frac > 0) in the study's last case."""
    if "back_frac_max" not in feats[-1]:
        raise Missing("the back-flank share of the study sweep rows (no back_frac column)")
    measured = {"back_frac_max": _per_case(feats, "back_frac_max")}
    return measured, HOLDS if feats[-1]["back_frac_max"] > 0 else FAILS, ""


# Why the backlash claims can fail in this model: on the drive flank the force law is
# k (delta - b) and in the gap it is 0, so while no mesh reaches its back flank the equations
# of delta_i - b_i contain no b at all: the motion relative to the drive flank, its onset,
# band and impacts are the same for every b. b enters only through back-flank contact.
NO_BACK_FLANK = ("no mesh reaches its back flank in any case (back_frac = 0): then the "
                 "equations of delta - b contain no b (force k(delta - b) on the drive "
                 "flank, 0 in the gap), so the motion relative to the drive flank is the same "
                 "for every b (up to round-off, which the chaotic band amplifies into "
                 "differences of a few per cent in its maxima); b matters only once "
                 "back-flank contact occurs")


def _backlash_note(feats, verdict: str, note: str = "") -> str:
    """`note`, plus NO_BACK_FLANK when the claim fails and no case has back-flank contact."""
    if verdict == HOLDS or any(f.get("back_frac_max", 0.0) > 0 for f in feats):
        return note
    return f"{note}; {NO_BACK_FLANK}" if note else NO_BACK_FLANK


@rule("T2.onset", "Table 2",
      "onset frequency of nonlinearity: higher (b = 0.04 mm), medium (0.08), lower (0.12)",
      "forward-sweep onset (first frequency where a mesh separates) falls with b by at least "
      "one grid step per case; the lowest separated frequency of either branch is shown beside")
def _t2_onset(results):
    study, feats = _backlash(results)
    onsets = [f["onset_forward"] for f in feats]
    measured = {"onset_forward_hz": _per_case(feats, "onset_forward"),
                "lowest_separated_hz": _per_case(feats, "lowest_separated"),
                "df_hz": _df(study)}
    verdict = freq_trend(onsets, -1, _df(study))
    return measured, verdict, _backlash_note(feats, verdict)


@rule("T2.width", "Table 2",
      "width of the jump region: narrow (0.04 mm), medium (0.08), wide (0.12)",
      "frequencies where the motion separates on either branch (grid points x df) rise with b "
      "by at least one grid step per case; the hysteresis band width of x1 is shown beside")
def _t2_width(results):
    study, feats = _backlash(results)
    widths = [f["separated_width_hz"] for f in feats]
    measured = {"separated_width_hz": _per_case(feats, "separated_width_hz"),
                "separated_range_hz": _per_case(feats, "separated_range"),
                "hysteresis_width_hz": _per_case(feats, "hysteresis_width_hz")}
    verdict = freq_trend(widths, +1, _df(study))
    return measured, verdict, _backlash_note(feats, verdict)


@rule("T2.amplitude", "Table 2",
      "maximum RMS amplitude: moderate (0.04 mm), higher (0.08), highest in the linear "
      "region (0.12)",
      "outside the jump region: median ratio of the std of x1..x4 case to case rises (holds); "
      "if only the RMS including the mean rises, partly (that rise is the offset b/b_c)")
def _t2_amplitude(results):
    study, feats = _backlash(results)
    std = step_ratios(study, MESH_DOFS, "outside")
    rms = step_ratios(study, MESH_DOFS, "outside", column="x_rms")
    measured = {"std_ratio_step": std, "rms_ratio_step": rms,
                "x_std1_max": _per_case(feats, "x_std1_max"),
                "x_rms1_max": _per_case(feats, "x_rms1_max")}
    v_std, v_rms = trend(std, +1), trend(rms, +1)
    if v_std == HOLDS:
        return measured, HOLDS, ""
    if v_rms in (HOLDS, PARTLY):
        return measured, PARTLY, ("only the RMS including the mean rises (by the static "
                                  "offset b/b_c); the dynamic part (std) " +
                                  ("rises partly" if v_std == PARTLY else "does not change"))
    return measured, FAILS, ""


def _rises(a: Mapping, b: Mapping, key: str = "share_not_periodic") -> bool:
    """b's share exceeds a's by more than one separated point of the smaller sample: a
    difference of a single point is what a grid shift of one point produces."""
    n = min(a["separated_points"], b["separated_points"])
    return n > 0 and b[key] - a[key] > 1.0 / n


@rule("T2.state", "Table 2",
      "observed dynamic state: periodic, mild impacts (0.04 mm); periodic/chaotic (0.08); "
      "predominantly chaotic, severe double-sided impacts (0.12)",
      "share of the separated sweep points without a Poincaré period: rises with b (by more "
      "than one point) at every step and is more than half at 0.12 mm (holds); rises from "
      "the first to the last case only, or stays below half (partly)")
def _t2_state(results):
    study, feats = _backlash(results)
    if any("share_not_periodic" not in f for f in feats):
        raise Missing("the Poincaré period of the study sweep rows (`period` column)")
    measured = {"share_not_periodic": _per_case(feats, "share_not_periodic"),
                "share_subharmonic": _per_case(feats, "share_subharmonic"),
                "separated_points": _per_case(feats, "separated_points")}
    every = all(_rises(a, b) for a, b in zip(feats, feats[1:]))
    if every and feats[-1]["share_not_periodic"] > PREDOMINANT:
        return measured, HOLDS, ""
    if _rises(feats[0], feats[-1]):
        return measured, PARTLY, ""
    return measured, FAILS, _backlash_note(
        feats, FAILS, "the share does not depend on b" if feats[-1]["share_not_periodic"]
        > PREDOMINANT else "")


@rule("T2.impacts", "Table 2 / Table 3",
      "impacts: mild (0.04 mm), clear (0.08), severe (0.12); more severe impacts with larger b",
      "the maximum dynamic load factor Kd over both sweeps rises with b by more than 5% per "
      "case; the number of impacts is shown beside")
def _t2_impacts(results):
    study, feats = _backlash(results)
    kd = [f["Kd_max"] for f in feats]
    measured = {"Kd_max": _per_case(feats, "Kd_max"), "impacts": _per_case(feats, "impacts")}
    verdict = trend([b / a for a, b in zip(kd, kd[1:])], +1)
    return measured, verdict, _backlash_note(feats, verdict)


@rule("T2.double_sided", "Table 2",
      "large backlash (0.12 mm): severe double-sided impacts",
      "back-flank contact anywhere in the b = 0.12 mm sweeps (back_frac > 0)")
def _t2_double(results):
    study, feats = _backlash(results)
    return _back_flank_in_last_case(feats)


# -- §2.2 kappa ---------------------------------------------------------------------------------

@rule("S2.2.onset", "§2.2",
      "a higher κ lowers the threshold mesh frequency of the nonlinear jump",
      "forward-sweep onset falls with κ (0.1, 0.2, 0.3) by at least one grid step per case")
def _kappa_onset(results):
    study = _study(results, "kappa")
    feats = case_features(study)
    measured = {"onset_forward_hz": _per_case(feats, "onset_forward"),
                "lowest_separated_hz": _per_case(feats, "lowest_separated")}
    return measured, freq_trend([f["onset_forward"] for f in feats], -1, _df(study)), ""


@rule("S2.2.amplitude", "§2.2",
      "the amplitude of the response, both inside and outside the jump region, increases "
      "with κ",
      "median ratio of the std of x1..x4 case to case, outside and inside the jump region; "
      "holds if both rise, partly if one does")
def _kappa_amplitude(results):
    study = _study(results, "kappa")
    out_r = step_ratios(study, MESH_DOFS, "outside")
    in_r = step_ratios(study, MESH_DOFS, "inside")
    measured = {"std_ratio_step_outside": out_r, "std_ratio_step_inside": in_r,
                "x_std1_max": _per_case(case_features(study), "x_std1_max")}
    return measured, combine([trend(out_r, +1), trend(in_r, +1)]), ""


@rule("S2.2.irregular", "§2.2",
      "for large κ (0.3) the response in the nonlinear region becomes highly irregular "
      "(strong chaotic tendency)",
      "share of the separated sweep points without a Poincaré period at κ = 0.3: more than "
      "half and not below that of κ = 0.2 by more than one point (holds); more than half but "
      "below κ = 0.2 (partly: irregular, but not more so with κ)")
def _kappa_irregular(results):
    study = _study(results, "kappa")
    feats = case_features(study)
    if any("share_not_periodic" not in f for f in feats):
        raise Missing("the Poincaré period of the study sweep rows (`period` column)")
    measured = {"share_not_periodic": _per_case(feats, "share_not_periodic"),
                "share_subharmonic": _per_case(feats, "share_subharmonic")}
    top, mid = feats[-1], feats[len(feats) // 2]
    if top["share_not_periodic"] <= PREDOMINANT:
        return measured, FAILS, ""
    if _rises(top, mid):
        return measured, PARTLY, (f"κ = {mid['value']:g} is more irregular "
                                  f"({mid['share_not_periodic']:.2f} of its separated points "
                                  f"have no period)")
    return measured, HOLDS, ""


# -- §2.3 torsional stiffness ---------------------------------------------------------------------

def _extreme_ratio(study: Mapping, dofs, region: str, column: str = "std_u"
                   ) -> Optional[float]:
    """Median amplitude ratio of the study's last case to its first."""
    keys = _region_keys(study, region)
    cases = study["cases"]
    return median_ratio(cases[0]["rows"], cases[-1]["rows"], dofs, keys, column)


@rule("S2.3.torsional", "§2.3",
      "increasing k_u dramatically reduces the torsional vibrations u5, u6, u7 between the "
      "gear halves",
      "median ratio of the std of x5..x7 over every frequency: falls case to case (trend) and "
      "by at least a factor 2 from the softest to the stiffest coupling")
def _twist_torsional(results):
    study = _study(results, "twist")
    steps = step_ratios(study, TWIST_DOFS, "overall")
    total = _extreme_ratio(study, TWIST_DOFS, "overall")
    outside = _extreme_ratio(study, TWIST_DOFS, "outside")
    measured = {"std_ratio_step": steps, "std_ratio_stiffest_to_softest": total,
                "std_ratio_stiffest_to_softest_outside_jump": outside,
                "rms_ratio_stiffest_to_softest": _extreme_ratio(study, TWIST_DOFS, "overall",
                                                                "x_rms")}
    v = trend(steps, -1)
    dramatic = total is not None and total <= 1.0 / DRAMATIC_FACTOR
    if v == HOLDS and dramatic:
        return measured, HOLDS, ""
    if v in (HOLDS, PARTLY) or dramatic:
        return measured, PARTLY, "reduced, but " + ("not monotonically" if dramatic else
                                                    f"by less than a factor {DRAMATIC_FACTOR:g}")
    return measured, FAILS, ""


@rule("S2.3.mesh_minor", "§2.3",
      "its effect on the four mesh vibrations u1..u4 is relatively minor",
      "softest to stiffest coupling: |log ratio| of the std of x1..x4 below half the |log "
      "ratio| of x5..x7 (median ratios over every frequency)")
def _twist_mesh(results):
    study = _study(results, "twist")
    mesh = _extreme_ratio(study, MESH_DOFS, "overall")
    twist = _extreme_ratio(study, TWIST_DOFS, "overall")
    if mesh is None or twist is None:
        raise Missing("common frequencies of the twist study")
    frac = abs(math.log(mesh)) / abs(math.log(twist)) if twist != 1.0 else math.inf
    measured = {"mesh_std_ratio": mesh, "twist_std_ratio": twist,
                "log_change_mesh_over_twist": frac}
    return measured, HOLDS if frac < MINOR_FRACTION else FAILS, ""


# -- §2.4 helix angle -----------------------------------------------------------------------------

@rule("S2.4.mesh_up", "§2.4",
      "increasing β amplifies the vibration amplitudes in the mesh paths",
      "median ratio of the std of x1..x4 over every frequency rises case to case "
      "(β = 10, 15, 20, 25°)")
def _helix_mesh(results):
    study = _study(results, "helix")
    steps = step_ratios(study, MESH_DOFS, "overall")
    outside = step_ratios(study, MESH_DOFS, "outside")
    rms = step_ratios(study, MESH_DOFS, "overall", column="x_rms")
    return ({"std_ratio_step": steps, "std_ratio_step_outside_jump": outside,
             "rms_ratio_step": rms}, trend(steps, +1), "")


@rule("S2.4.twist_down", "§2.4",
      "a larger β reduces the torsional vibration amplitudes between gear halves",
      "median ratio of the std of x5..x7 over every frequency falls case to case")
def _helix_twist(results):
    study = _study(results, "helix")
    steps = step_ratios(study, TWIST_DOFS, "overall")
    outside = step_ratios(study, TWIST_DOFS, "outside")
    rms = step_ratios(study, TWIST_DOFS, "overall", column="x_rms")
    return ({"std_ratio_step": steps, "std_ratio_step_outside_jump": outside,
             "rms_ratio_step": rms}, trend(steps, -1), "")


# -- §2.5 load torque ------------------------------------------------------------------------------

@rule("S2.5.suppress", "§2.5",
      "higher load ... can suppress tooth separation at lower frequencies (linearized response)",
      "the lowest frequency where either branch separates rises with τ_in (50..400 N·m) by "
      "at least one grid step per case; the forward onset is shown beside")
def _load_suppress(results):
    study = _study(results, "torque")
    feats = case_features(study)
    measured = {"lowest_separated_hz": _per_case(feats, "lowest_separated"),
                "onset_forward_hz": _per_case(feats, "onset_forward")}
    verdict = freq_trend([f["lowest_separated"] for f in feats], +1, _df(study))
    if verdict != HOLDS and not any(f.get("back_frac_max", 0.0) > 0 for f in feats):
        return measured, verdict, LOAD_HOMOGENEOUS
    return measured, verdict, ""


# Why load cannot move the separation here: with y = delta - b the drive-flank force is k y,
# the gap force 0, damping and the stiffness variation are linear in y, and the static
# deflection is proportional to the torques. Until a back flank (y = -2b) is reached, y(t) for
# torques s*tau is exactly s times y(t) for tau: the same frequencies separate at every load,
# and only the back flank (reached once s * the excursion exceeds 2b) breaks the scaling.
LOAD_HOMOGENEOUS = ("no back-flank contact at any load: without it the equations of "
                    "delta - b are homogeneous of degree 1 in the torques (drive-flank force "
                    "k(delta - b), 0 in the gap, the static deflection proportional to the "
                    "load), so the whole motion scales with tau_in and separation begins at "
                    "the same frequencies for every load")


@rule("S2.5.high_freq", "§2.5",
      "at higher frequencies, even under heavy load, the system can still enter a nonlinear "
      "regime",
      "the heaviest load case separates somewhere in its sweeps")
def _load_high(results):
    study = _study(results, "torque")
    feats = case_features(study)
    top = feats[-1]
    measured = {"separated_range_hz": _per_case(feats, "separated_range"),
                "separated_points": _per_case(feats, "separated_points")}
    return measured, HOLDS if top["separated_points"] > 0 else FAILS, ""


@rule("S2.5.double_sided", "§2.5 / Fig. 10",
      "severe double-sided impacts at high speed and heavy load",
      "back-flank contact (back_frac > 0) in the heaviest load case's sweeps")
def _load_double(results):
    study = _study(results, "torque")
    feats = case_features(study)
    return _back_flank_in_last_case(feats)


@rule("S2.5.amplitude", "§2.5",
      "heavy load increases the overall amplitude of vibration across all degrees of freedom",
      "median ratio of the std of x_i over every frequency rises case to case for each of "
      "x1..x7; the exponent of std against τ_in is shown (1 = proportional)")
def _load_amplitude(results):
    study = _study(results, "torque")
    per_dof = {f"x{i}": step_ratios(study, (i,), "overall") for i in ALL_DOFS}
    values = [c["value"] for c in study["cases"]]
    total = _extreme_ratio(study, ALL_DOFS, "overall")
    exponent = (math.log(total) / math.log(values[-1] / values[0])
                if total and values[0] and values[-1] != values[0] else None)
    measured = {"std_ratio_step": per_dof, "std_exponent_vs_load": exponent}
    return measured, combine([trend(r, +1) for r in per_dof.values()]), ""


# -- §3.1 periodic regime (550 Hz) -----------------------------------------------------------------

def _pf_point(results: Mapping, f: float, branch: str) -> dict:
    pf = results.get("powerflow")
    if not pf:
        raise Missing("powerflow.json (power flow stage)")
    for p in pf["points"]:
        if math.isclose(p["f_mesh"], f) and p["branch"] == branch:
            return p
    raise Missing(f"the power flow point {f:g} Hz {branch}")


def _nl_point(results: Mapping, f: float, branch: str) -> dict:
    nl = results.get("nonlinear")
    if not nl:
        raise Missing("nonlinear.json (nonlinear states stage)")
    for p in nl["points"]:
        if math.isclose(p["f_mesh"], f) and p["branch"] == branch:
            return p
    raise Missing(f"the nonlinear state {f:g} Hz {branch}")


def _rel(a: float, b: float) -> float:
    return abs(a - b) / max(abs(a), abs(b), 1e-300)


@rule("S3.1.periodic", "§3.1",
      "below the nonlinear threshold (600 rpm, 550 Hz) the system exhibits steady periodic "
      "vibration",
      "nonlinear classification of 550 Hz (forward branch): periodic; the power flow point is "
      "in contact throughout (no separation)")
def _periodic(results):
    nl = _nl_point(results, 550.0, "forward")
    measured = {"kind": nl["kind"], "period": nl.get("period"),
                "lyapunov_per_period": nl.get("lyapunov_per_period")}
    try:
        p = _pf_point(results, 550.0, "forward")
        measured["sep_frac"] = p["sep_frac"]
    except Missing:
        pass
    return measured, HOLDS if nl["kind"] == "periodic" else FAILS, ""


@rule("S3.1.Kd_equal", "§3.1",
      "the dynamic load factors of meshes 1 and 3 are equal, and of meshes 2 and 4",
      "Kd at 550 Hz, both branches: |Kd1 - Kd3| and |Kd2 - Kd4| within 1e-3 relative")
def _kd_equal(results):
    measured, ok = {}, []
    for b in BRANCHES:
        kd = _pf_point(results, 550.0, b)["Kd"]
        r13, r24 = _rel(kd[0], kd[2]), _rel(kd[1], kd[3])
        measured[b] = {"Kd": kd, "rel_diff_13": r13, "rel_diff_24": r24}
        ok.append(r13 <= EQUAL_TOL and r24 <= EQUAL_TOL)
    return measured, HOLDS if all(ok) else (PARTLY if any(ok) else FAILS), ""


@rule("S3.1.Kd2_gt_Kd1", "§3.1",
      "the input pinion's halves do not share equally: K_d,2 > K_d,1",
      "Kd at 550 Hz, both branches: Kd2 / Kd1 > 1 + 1e-3")
def _kd_unequal(results):
    measured, ok = {}, []
    for b in BRANCHES:
        kd = _pf_point(results, 550.0, b)["Kd"]
        measured[b] = {"Kd2_over_Kd1": kd[1] / kd[0], "Kd4_over_Kd3": kd[3] / kd[2]}
        ok.append(kd[1] / kd[0] > 1 + EQUAL_TOL)
    return measured, HOLDS if all(ok) else (PARTLY if any(ok) else FAILS), ""


@rule("S3.1.P_out_equal", "§3.1",
      "the input power is split evenly between the two outputs: P_o1 ≈ P_o2",
      "mean output powers over the window at 550 Hz, both branches: within 1e-3 relative")
def _pout_equal(results):
    measured, ok = {}, []
    for b in BRANCHES:
        p = _pf_point(results, 550.0, b)["P_mean"]
        r = _rel(p["out1"], p["out2"])
        measured[b] = {"P_out1_W": p["out1"], "P_out2_W": p["out2"], "rel_diff": r}
        ok.append(r <= EQUAL_TOL)
    return measured, HOLDS if all(ok) else (PARTLY if any(ok) else FAILS), ""


@rule("S3.1.path_power", "§3.1",
      "P1 ≈ P3 and P2 ≈ P4, but P1 ≠ P2",
      "mean path powers at 550 Hz (forward): P1, P3 and P2, P4 within 1e-3 relative, P1 and "
      "P2 apart by more than that")
def _path_power(results):
    p = _pf_point(results, 550.0, "forward")["P"]["mesh"]["mean"]
    r13, r24, r12 = _rel(p[0], p[2]), _rel(p[1], p[3]), _rel(p[0], p[1])
    measured = {"P_mesh_mean_W": p, "rel_diff_13": r13, "rel_diff_24": r24,
                "P2_over_P1": p[1] / p[0]}
    parts = [r13 <= EQUAL_TOL, r24 <= EQUAL_TOL, r12 > EQUAL_TOL]
    return measured, HOLDS if all(parts) else (PARTLY if any(parts) else FAILS), ""


# -- §3.2 nonlinear regime (1650 Hz) ---------------------------------------------------------------

def _branches_1650(results: Mapping) -> tuple[list[str], dict]:
    """Branches whose 1650 Hz motion separates (the paper's "jump region"); all if none."""
    seps = {b: max(_pf_point(results, 1650.0, b)["sep_frac"]) for b in BRANCHES}
    chosen = [b for b in BRANCHES if seps[b] > 0.0]
    return (chosen or list(BRANCHES)), seps


@rule("S3.2.in_jump_region", "§3.2",
      "1800 rpm (1650 Hz) lies within the jump region",
      "power flow at 1650 Hz on each branch: some mesh separates (sep_frac > 0); holds on "
      "both branches, partly on one")
def _in_jump(results):
    _, seps = _branches_1650(results)
    n = sum(v > 0 for v in seps.values())
    note = ", ".join(f"{b}: {'separates' if seps[b] > 0 else 'in contact throughout'}"
                     for b in BRANCHES)
    return {"max_sep_frac": seps}, (HOLDS if n == 2 else PARTLY if n == 1 else FAILS), note


@rule("S3.2.Kd_rise", "§3.2",
      "the dynamic load factors for all meshes increase significantly, often by a factor of 2 "
      "or more compared to the periodic regime",
      "Kd at 1650 Hz over Kd at 550 Hz per mesh, on the branches that separate at 1650 Hz: "
      "every ratio >= 2 (holds), every ratio > 1 and one >= 2 (partly)")
def _kd_rise(results):
    base = _pf_point(results, 550.0, "forward")["Kd"]
    chosen, _ = _branches_1650(results)
    measured, verdicts = {}, []
    for b in BRANCHES:
        kd = _pf_point(results, 1650.0, b)["Kd"]
        ratios = [k / k0 for k, k0 in zip(kd, base)]
        measured[b] = {"Kd": kd, "ratio_to_550": ratios}
        if b in chosen:
            verdicts.append(HOLDS if min(ratios) >= KD_FACTOR else
                            PARTLY if min(ratios) > 1 + EQUAL_TOL and max(ratios) >= KD_FACTOR
                            else FAILS)
    measured["Kd_550"] = base
    return measured, combine(verdicts), f"judged on: {', '.join(chosen)}"


@rule("S3.2.time_variant", "§3.2",
      "the power flow becomes unstable and time-variant: the power through each of the four "
      "paths fluctuates wildly",
      "std / mean of each path's power P_mesh at 1650 Hz on the separating branches: at "
      "least 0.5 for every path (holds), for some (partly)")
def _time_variant(results):
    chosen, _ = _branches_1650(results)
    measured, verdicts = {}, []
    base = _pf_point(results, 550.0, "forward")["P"]["mesh"]
    measured["550_forward"] = [s / abs(m) for s, m in zip(base["std"], base["mean"])]
    for b in BRANCHES:
        p = _pf_point(results, 1650.0, b)["P"]["mesh"]
        rel = [s / abs(m) for s, m in zip(p["std"], p["mean"])]
        measured[b] = rel
        if b in chosen:
            n = sum(r >= WILD_FLUCTUATION for r in rel)
            verdicts.append(HOLDS if n == N_MESH else PARTLY if n else FAILS)
    return measured, combine(verdicts), f"judged on: {', '.join(chosen)}"


@rule("T4.modes", "Table 4 / §3.2",
      "five predominant transient power-flow modes: I single mesh, II single-side dual mesh, "
      "III dual-side single mesh, IV three meshes, V all four",
      "time shares of modes I..V (FMU mode_frac) at 1650 Hz on the separating branches: each "
      "at least 1e-3 (holds), at least two of I..IV besides V (partly)")
def _modes(results):
    chosen, _ = _branches_1650(results)
    measured, verdicts = {}, []
    for b in BRANCHES:
        frac = _pf_point(results, 1650.0, b)["mode_frac"]
        measured[b] = dict(zip(MODE_NAMES, frac))
        if b in chosen:
            seen = [frac[m] >= MODE_MIN_SHARE for m in range(1, 6)]
            verdicts.append(HOLDS if all(seen) else PARTLY if sum(seen[:4]) >= 2 else FAILS)
    return measured, combine(verdicts), f"judged on: {', '.join(chosen)}"


@rule("S3.2.chaotic", "§3.2",
      "the system chaotically switches between these modes",
      "nonlinear classification at 1650 Hz on the separating branches: chaotic (holds), "
      "quasi-periodic or periodic with period >= 2 (partly), period-1 (does not hold); and "
      "more than one mode occurs")
def _chaotic(results):
    chosen, _ = _branches_1650(results)
    measured, verdicts = {}, []
    for b in BRANCHES:
        nl = _nl_point(results, 1650.0, b)
        frac = _pf_point(results, 1650.0, b)["mode_frac"]
        modes = sum(f >= MODE_MIN_SHARE for f in frac)
        measured[b] = {"kind": nl["kind"], "period": nl.get("period"),
                       "lyapunov_per_s": nl.get("lyapunov_per_s"),
                       "lyapunov_spread": nl.get("lyapunov_spread"), "modes_seen": modes}
        if b in chosen:
            if nl["kind"] == "chaotic" and modes > 1:
                verdicts.append(HOLDS)
            elif nl["kind"] != "periodic" or (nl.get("period") or 1) >= 2 or modes > 1:
                verdicts.append(PARTLY)
            else:
                verdicts.append(FAILS)
    return measured, combine(verdicts), f"judged on: {', '.join(chosen)}"


@rule("S3.2.unsteady_power", "§3.2",
      "unsteady input and output power: the instantaneous input and output torques exhibit "
      "large fluctuations",
      "largest std / mean of P_in, P_out1, P_out2 at 1650 Hz on the separating branches: at "
      "least 0.1 (holds); its growth over 550 Hz is shown beside")
def _unsteady(results):
    chosen, _ = _branches_1650(results)

    def rel(p):
        return max(p["P"][k]["std"] / abs(p["P"][k]["mean"]) for k in ("in", "out1", "out2"))
    base = rel(_pf_point(results, 550.0, "forward"))
    measured, verdicts = {"550_forward": base}, []
    for b in BRANCHES:
        r = rel(_pf_point(results, 1650.0, b))
        measured[b] = r
        measured[f"{b}_over_550"] = r / base if base > 0 else None
        if b in chosen:
            verdicts.append(HOLDS if r >= LARGE_FLUCTUATION else FAILS)
    return (measured, combine(verdicts),
            "the torques are the FMU's inputs (held constant in these runs); the port powers "
            "vary only with the shaft speeds, which the shaft inertias smooth")


# ---- combined records: Table 3 and the conclusions -----------------------------------------------

def combine(verdicts: Iterable[str]) -> str:
    """One verdict from parts: all hold -> holds; none holds or partly (and one is measured)
    -> does not hold; none measured -> not measured; anything else -> partly (including
    every measured part holding while another is not measured)."""
    vs = list(verdicts)
    if not vs or all(v == UNMEASURED for v in vs):
        return UNMEASURED
    if all(v == HOLDS for v in vs):
        return HOLDS
    if not any(v in (HOLDS, PARTLY) for v in vs):
        return FAILS
    return PARTLY


DERIVED: tuple[tuple[str, str, str, tuple[str, ...]], ...] = (
    ("T3.backlash", "Table 3", "backlash b up: lower onset frequency, wider jump region, more "
     "severe impacts", ("T2.onset", "T2.width", "T2.impacts")),
    ("T3.kappa", "Table 3", "κ up: lower onset frequency, higher response amplitude",
     ("S2.2.onset", "S2.2.amplitude")),
    ("T3.twist", "Table 3", "k_u up: greatly reduced internal torsional vibration, minor effect "
     "on mesh nonlinearity", ("S2.3.torsional", "S2.3.mesh_minor")),
    ("T3.helix", "Table 3", "β up: increased mesh vibration, decreased torsional vibration",
     ("S2.4.mesh_up", "S2.4.twist_down")),
    ("T3.load", "Table 3", "τ_in up: increased overall amplitude, possible suppression or "
     "induction of severe impacts, double-sided impacting at high speed and load",
     ("S2.5.amplitude", "S2.5.suppress", "S2.5.double_sided")),
    ("C1", "Conclusion 1", "strong nonlinear behaviour (jumps, hysteresis, chaotic vibration) "
     "beyond a critical mesh frequency", ("S2.1.jump", "S2.1.chaos", "S3.2.chaotic")),
    ("C2", "Conclusion 2", "backlash dominates onset and severity; larger backlash promotes "
     "separation, severe impacting and more complex states",
     ("T2.onset", "T2.width", "T2.impacts", "T2.state", "T2.double_sided")),
    ("C3", "Conclusion 3", "κ lowers the speed threshold for nonlinear behaviour and raises "
     "vibration amplitudes", ("S2.2.onset", "S2.2.amplitude")),
    ("C4", "Conclusion 4", "the torsional stiffness between the halves controls internal "
     "vibration but has less direct impact on the mesh dynamics",
     ("S2.3.torsional", "S2.3.mesh_minor")),
    ("C5", "Conclusion 5", "the helix angle trades higher dynamic mesh forces for lower "
     "internal torsional oscillation", ("S2.4.mesh_up", "S2.4.twist_down")),
    ("C6", "Conclusion 6", "high load can suppress separation at lower speeds, raises overall "
     "vibration and, at high speed, leads to double-sided impacting",
     ("S2.5.suppress", "S2.5.amplitude", "S2.5.high_freq", "S2.5.double_sided")),
    ("C7", "Conclusion 7", "in the periodic regime power splits evenly to the two outputs, but "
     "the two meshes of the input pinion do not share the load equally",
     ("S3.1.periodic", "S3.1.P_out_equal", "S3.1.Kd_equal", "S3.1.Kd2_gt_Kd1",
      "S3.1.path_power")),
    ("C8", "Conclusion 8", "in the nonlinear regime Kd rises dramatically and the power flow "
     "switches chaotically between modes, with unsteady input/output power",
     ("S3.2.Kd_rise", "S3.2.time_variant", "T4.modes", "S3.2.chaotic", "S3.2.unsteady_power")),
)


# ---- the bifurcations behind jumps and hysteresis (the orbits stage) --------------------------
# A sweep finds a jump to a grid step; the periodic-orbit branches say which bifurcation it is
# and where it lies to 0.01 Hz (experiments/orbit_studies.py). The claims about jumps,
# hysteresis and onsets cite them beside the sweep's numbers, under keys "orbits_*"; the
# verdicts stay those of the sweeps, the paper's own method, so that both can be read.

def _orbit_cases(results: Mapping, study: str) -> list:
    orbits = results.get("orbits") or {}
    return ((orbits.get("studies") or {}).get(study) or {}).get("cases") or []


def _orbit_baseline(results: Mapping) -> Optional[Mapping]:
    for study in STUDIES:
        for case in _orbit_cases(results, study):
            if case["key"] == "baseline":
                return case
    return None


def _hz(x):
    return None if x is None else round(float(x), 2)


def _cite_jumps(results: Mapping) -> dict:
    base = _orbit_baseline(results)
    if base is None:
        return {}
    hyst = base["hysteresis"] or {}
    return {"orbits_jumps": [[j["direction"], j["f_from"], j["f_to"], j["text"]]
                             for j in base["jumps"]],
            "orbits_hysteresis_hz": [_hz(f) for f in hyst.get("band_hz") or []] or None,
            "orbits_multivalued_hz": [_hz(f) for f in base["landmarks"]["multivalued_hz"] or []]
            or None}


def _cite_separation(results: Mapping) -> dict:
    base = _orbit_baseline(results)
    if base is None:
        return {}
    marks, hyst = base["landmarks"], base["hysteresis"] or {}
    return {"orbits_grazing_hz": _hz(marks["first_grazing_hz"]),
            "orbits_grazing_meshes": marks["first_grazing_meshes"],
            "orbits_contact_branch_ends": [marks["stability_lost_by"],
                                           _hz(marks["stability_lost_hz"])],
            "orbits_backward_returns_hz": _hz(hyst.get("backward_returns_hz"))}


def _cite_onsets(study: str) -> Callable[[Mapping], dict]:
    def cite(results: Mapping) -> dict:
        cases = _orbit_cases(results, study)
        if not cases:
            return {}
        return {"orbits_grazing_hz": {str(c["value"]): _hz(c["landmarks"]["first_grazing_hz"])
                                      for c in cases},
                "orbits_contact_branch_ends_hz": {
                    str(c["value"]): _hz(c["landmarks"]["stability_lost_hz"]) for c in cases}}
    return cite


def _cite_width(results: Mapping) -> dict:
    cases = _orbit_cases(results, "backlash")
    if not cases:
        return {}
    return {"orbits_multivalued_hz": {str(c["value"]): [_hz(f) for f in
                                                        c["landmarks"]["multivalued_hz"] or []]
                                      for c in cases}}


def _cite_1650(results: Mapping) -> dict:
    base = _orbit_baseline(results)
    if base is None:
        return {}
    band = (base["hysteresis"] or {}).get("band_hz")
    return {"orbits_hysteresis_hz": [_hz(f) for f in band] if band else None,
            "orbits_1650_in_band": bool(band and band[0] <= 1650.0 <= band[1])}


CITES: dict[str, Callable[[Mapping], dict]] = {
    "S2.1.jump": _cite_jumps,
    "S2.1.separation": _cite_separation,
    "T2.onset": _cite_onsets("backlash"),
    "T2.width": _cite_width,
    "S2.2.onset": _cite_onsets("kappa"),
    "S3.2.in_jump_region": _cite_1650,
}


def evaluate(results: Mapping) -> list[Claim]:
    """Every claim record: the detailed ones (SPECS order), then Table 3 and conclusions."""
    claims: list[Claim] = []
    for spec in SPECS:
        c = Claim(spec.id, spec.source, spec.claim, spec.method)
        try:
            measured, c.verdict, c.note = spec.rule(results)
            c.measured = _rounded(measured)
            cite = CITES.get(spec.id)
            if cite is not None:           # already to 0.01 Hz (_hz): not to 4 digits
                c.measured.update(cite(results))
        except Missing as exc:
            c.verdict, c.note = UNMEASURED, f"missing: {exc}"
        claims.append(c)
    by_id = {c.id: c for c in claims}
    for cid, source, text, parts in DERIVED:
        verdicts = {p: by_id[p].verdict for p in parts}
        claims.append(Claim(cid, source, text, "combines " + ", ".join(parts),
                            {"parts": verdicts}, combine(verdicts.values()), "", tuple(parts)))
    return claims


def write_claims(claims: Sequence[Claim], path: str | Path) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    counts = {v: sum(c.verdict == v for c in claims) for v in VERDICTS}
    doc = {"claims": [c.as_dict() for c in claims], "counts": counts,
           "thresholds": {k: globals()[k] for k in (
               "TREND_EPS", "DRAMATIC_FACTOR", "MINOR_FRACTION", "EQUAL_TOL", "KD_FACTOR",
               "MODE_MIN_SHARE", "WILD_FLUCTUATION", "LARGE_FLUCTUATION", "PREDOMINANT")}}
    path.write_text(json.dumps(doc, indent=1, allow_nan=False) + "\n")
    return path
