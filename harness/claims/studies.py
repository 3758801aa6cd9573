"""The claims of §2.1-§2.5 and Table 2: backlash, stiffness variation, torsional stiffness, helix
angle, load.
"""
from __future__ import annotations

import math
import statistics
from typing import Mapping, Optional

from harness.analysis.curves import split_directions

from .core import (ALL_DOFS, BRANCHES, DRAMATIC_FACTOR, FAILS, HOLDS, MESH_DOFS, MINOR_FRACTION,
                   Missing, PARTLY, PREDOMINANT, TWIST_DOFS, combine, rule)
from .features import (_baseline, _df, _has_transmission_error, _per_case, _region_keys,
                       _separated_freqs, _separates, _study, case_features, freq_trend,
                       median_ratio, step_ratios, trend)
from .cites import cite_jumps, cite_onsets, cite_separation, cite_width
from .lines import cases, num, pct, seq, yes


# -- §2.1 and Table 2: backlash --------------------------------------------------------------

@rule("S2.1.jump", "§2.1",
      "beyond a mesh frequency threshold: amplitude jump and hysteresis (multi-valued response)",
      "baseline sweep: a jump of the RMS of x1 by the rule of harness/analysis/curves.py on either "
      "branch, and a hysteresis band (forward and backward RMS of x1 differ)",
      cite=cite_jumps,
      decides=lambda m: (
          f"hysteresis band {num(m['hysteresis_width_hz'])} Hz wide; jumps: "
          f"{len(m['forward_jumps'])} forward, {len(m['backward_jumps'])} backward"))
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
      "one end",
      cite=cite_separation,
      decides=lambda m: (
          f"separation from {num(m['forward_onset_hz'])} Hz forward (jump there: "
          f"{yes(m['forward_jump_there'])}), contact regained below "
          f"{num(m['backward_contact_regained_below_hz'])} Hz backward (jump there: "
          f"{yes(m['backward_jump_there'])}); {num(m['impacts_in_separated_points'])} impacts"))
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
      "at the last contact point just before them on the same branch",
      decides=lambda m: "; ".join(
          f"{d}: median RMS x1 {num(v['x_rms1_median_inside'])} inside vs "
          f"{num(v['x_rms1_before'])} before" for d, v in m.items()))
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
    """Per branch: (f, Poincaré period) along the bifurcation diagram, as the bifurcation
    experiment classified each point (from all seven coordinates; the one definition)."""
    bif = results.get("bifurcation")
    if not bif:
        raise Missing("bifurcation.json (bifurcation stage)")
    out = {}
    for d in BRANCHES:
        part = bif.branch(d)
        out[d] = ([] if part is None else
                  [(float(f), int(p)) for f, p in zip(part.f_mesh, part.period)])
    return out


@rule("S2.1.chaos", "§2.1",
      "within the jump region the motion transitions from simple periodic to complex periodic "
      "or even chaotic",
      "Poincaré periods of the separated points: baseline sweep rows (period column) and the "
      "bifurcation diagram's points (their period, from u[1..7] on the section); holds if "
      "some separated point has no period, partly if only sub-harmonics (period >= 2) occur",
      decides=lambda m: "; ".join(
          f"{part.replace('_', ' ')}: {pct(v['share_not_periodic'])} of "
          f"{v.get('separated_points', v.get('points'))} separated points without a period, "
          f"{pct(v['share_subharmonic'])} sub-harmonic" for part, v in m.items()))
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
      "one grid step per case; the lowest separated frequency of either branch is shown beside",
      cite=cite_onsets("backlash"),
      decides=lambda m: f"forward onsets {cases(m['onset_forward_hz'], ' Hz')}")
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
      "by at least one grid step per case; the hysteresis band width of x1 is shown beside",
      cite=cite_width,
      decides=lambda m: f"separated widths {cases(m['separated_width_hz'], ' Hz')}")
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
      "if only the RMS including the mean rises, partly (that rise is the offset b/b_c)",
      decides=lambda m: (
          f"max std x1 {cases(m['x_std1_max'])}; max RMS x1 {cases(m['x_rms1_max'])}"))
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
      "the first to the last case only, or stays below half (partly)",
      decides=lambda m: f"share without a period {cases(m['share_not_periodic'])}")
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
      "case; the number of impacts is shown beside",
      decides=lambda m: f"impacts {cases(m['impacts'])}; max Kd {cases(m['Kd_max'])}")
def _t2_impacts(results):
    study, feats = _backlash(results)
    kd = [f["Kd_max"] for f in feats]
    measured = {"Kd_max": _per_case(feats, "Kd_max"), "impacts": _per_case(feats, "impacts")}
    verdict = trend([b / a for a, b in zip(kd, kd[1:])], +1)
    return measured, verdict, _backlash_note(feats, verdict)


@rule("T2.double_sided", "Table 2",
      "large backlash (0.12 mm): severe double-sided impacts",
      "back-flank contact anywhere in the b = 0.12 mm sweeps (back_frac > 0)",
      decides=lambda m: f"max back-flank share {cases(m['back_frac_max'])}")
def _t2_double(results):
    study, feats = _backlash(results)
    return _back_flank_in_last_case(feats)


# -- §2.2 kappa ---------------------------------------------------------------------------------

@rule("S2.2.onset", "§2.2",
      "a higher κ lowers the threshold mesh frequency of the nonlinear jump",
      "forward-sweep onset falls with κ (0.1, 0.2, 0.3) by at least one grid step per case",
      cite=cite_onsets("kappa"),
      decides=lambda m: f"forward onsets {cases(m['onset_forward_hz'], ' Hz')}")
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
      "holds if both rise, partly if one does",
      decides=lambda m: (
          f"std x1 ratio case to case {seq(m['std_ratio_step_outside'])} outside the jump "
          f"region, {seq(m['std_ratio_step_inside'])} inside"))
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
      "below κ = 0.2 (partly: irregular, but not more so with κ)",
      decides=lambda m: f"share without a period {cases(m['share_not_periodic'])}")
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
      "by at least a factor 2 from the softest to the stiffest coupling",
      decides=lambda m: (
          f"twists' std stiffest / softest {num(m['std_ratio_stiffest_to_softest'])} "
          f"(dramatic: below 1/{num(DRAMATIC_FACTOR)}); case to case "
          f"{seq(m['std_ratio_step'])}"))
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
      "ratio| of x5..x7 (median ratios over every frequency)",
      decides=lambda m: (
          f"log change of the mesh std {num(m['log_change_mesh_over_twist'])} of the "
          f"twists' (minor: below {num(MINOR_FRACTION)})"))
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
      "(β = 10, 15, 20, 25°)",
      decides=lambda m: f"mesh std ratio case to case {seq(m['std_ratio_step'])}")
def _helix_mesh(results):
    study = _study(results, "helix")
    steps = step_ratios(study, MESH_DOFS, "overall")
    outside = step_ratios(study, MESH_DOFS, "outside")
    rms = step_ratios(study, MESH_DOFS, "overall", column="x_rms")
    return ({"std_ratio_step": steps, "std_ratio_step_outside_jump": outside,
             "rms_ratio_step": rms}, trend(steps, +1), "")


@rule("S2.4.twist_down", "§2.4",
      "a larger β reduces the torsional vibration amplitudes between gear halves",
      "median ratio of the std of x5..x7 over every frequency falls case to case",
      decides=lambda m: f"twists' std ratio case to case {seq(m['std_ratio_step'])}")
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
      "at least one grid step per case; the forward onset is shown beside",
      decides=lambda m: (
          f"forward onsets {cases(m['onset_forward_hz'], ' Hz')}; lowest separated "
          f"{cases(m['lowest_separated_hz'], ' Hz')}"))
def _load_suppress(results):
    study = _study(results, "torque")
    feats = case_features(study)
    measured = {"lowest_separated_hz": _per_case(feats, "lowest_separated"),
                "onset_forward_hz": _per_case(feats, "onset_forward")}
    verdict = freq_trend([f["lowest_separated"] for f in feats], +1, _df(study))
    if verdict != HOLDS and not any(f.get("back_frac_max", 0.0) > 0 for f in feats) \
            and not _has_transmission_error(study):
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
      "the heaviest load case separates somewhere in its sweeps",
      decides=lambda m: f"separated points {cases(m['separated_points'])}")
def _load_high(results):
    study = _study(results, "torque")
    feats = case_features(study)
    top = feats[-1]
    measured = {"separated_range_hz": _per_case(feats, "separated_range"),
                "separated_points": _per_case(feats, "separated_points")}
    return measured, HOLDS if top["separated_points"] > 0 else FAILS, ""


@rule("S2.5.double_sided", "§2.5 / Fig. 10",
      "severe double-sided impacts at high speed and heavy load",
      "back-flank contact (back_frac > 0) in the heaviest load case's sweeps",
      decides=lambda m: f"max back-flank share {cases(m['back_frac_max'])}")
def _load_double(results):
    study = _study(results, "torque")
    feats = case_features(study)
    return _back_flank_in_last_case(feats)


@rule("S2.5.amplitude", "§2.5",
      "heavy load increases the overall amplitude of vibration across all degrees of freedom",
      "median ratio of the std of x_i over every frequency rises case to case for each of "
      "x1..x7; the exponent of std against τ_in is shown (1 = proportional)",
      decides=lambda m: f"std grows as load^{num(m['std_exponent_vs_load'])}")
def _load_amplitude(results):
    study = _study(results, "torque")
    per_dof = {f"x{i}": step_ratios(study, (i,), "overall") for i in ALL_DOFS}
    values = [c["value"] for c in study["cases"]]
    total = _extreme_ratio(study, ALL_DOFS, "overall")
    exponent = (math.log(total) / math.log(values[-1] / values[0])
                if total and values[0] and values[-1] != values[0] else None)
    measured = {"std_ratio_step": per_dof, "std_exponent_vs_load": exponent}
    return measured, combine([trend(r, +1) for r in per_dof.values()]), ""
