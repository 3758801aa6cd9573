"""The claims of §3.1, §3.2 and Table 4: periodic and nonlinear power flow, load sharing, Kd,
modes.
"""
from __future__ import annotations

from typing import Mapping

from harness.experiments.powerflow import PowerflowPoint
from harness.experiments.state_point import StatePoint

from .core import (BRANCHES, EQUAL_TOL, FAILS, HOLDS, KD_FACTOR, LARGE_FLUCTUATION,
                   MODE_MIN_SHARE, MODE_NAMES, Missing, N_MESH, PARTLY, WILD_FLUCTUATION, combine,
                   rule)
from .cites import cite_1650
from .lines import num, pct, slashed


# -- §3.1 periodic regime (550 Hz) -----------------------------------------------------------------

def _pf_point(results: Mapping, f: float, branch: str) -> PowerflowPoint:
    pf = results.get("powerflow")
    if not pf:
        raise Missing("powerflow.json (power flow stage)")
    point = pf.point(f, branch)
    if point is None:
        raise Missing(f"the power flow point {f:g} Hz {branch}")
    return point


def _nl_point(results: Mapping, f: float, branch: str) -> StatePoint:
    nl = results.get("nonlinear")
    if not nl:
        raise Missing("nonlinear.json (nonlinear states stage)")
    point = nl.point(f, branch)
    if point is None:
        raise Missing(f"the nonlinear state {f:g} Hz {branch}")
    return point


def _rel(a: float, b: float) -> float:
    return abs(a - b) / max(abs(a), abs(b), 1e-300)


@rule("S3.1.periodic", "§3.1",
      "below the nonlinear threshold (600 rpm, 550 Hz) the system exhibits steady periodic "
      "vibration",
      "nonlinear classification of 550 Hz (forward branch): periodic; the power flow point is "
      "in contact throughout (no separation)",
      decides=lambda m: (
          f"{m['kind']}, period {m['period']}, Lyapunov exponent "
          f"{num(m['lyapunov_per_period'])} per period"
          + (f", max sep_frac {num(max(m['sep_frac']))}" if "sep_frac" in m else
             " (no power-flow point)")))
def _periodic(results):
    nl = _nl_point(results, 550.0, "forward")
    measured = {"kind": nl.kind, "period": nl.period,
                "lyapunov_per_period": nl.lyapunov_per_period}
    try:
        measured["sep_frac"] = _pf_point(results, 550.0, "forward").sep_frac
    except Missing:
        pass
    return measured, HOLDS if nl.kind == "periodic" else FAILS, ""


@rule("S3.1.Kd_equal", "§3.1",
      "the dynamic load factors of meshes 1 and 3 are equal, and of meshes 2 and 4",
      "Kd at 550 Hz, both branches: |Kd1 - Kd3| and |Kd2 - Kd4| within 1e-3 relative",
      decides=lambda m: "; ".join(
          f"{d}: Kd {slashed(v['Kd'])}, 1 vs 3 to {num(v['rel_diff_13'])}, 2 vs 4 to "
          f"{num(v['rel_diff_24'])}" for d, v in m.items()))
def _kd_equal(results):
    measured, ok = {}, []
    for b in BRANCHES:
        kd = _pf_point(results, 550.0, b).Kd
        r13, r24 = _rel(kd[0], kd[2]), _rel(kd[1], kd[3])
        measured[b] = {"Kd": kd, "rel_diff_13": r13, "rel_diff_24": r24}
        ok.append(r13 <= EQUAL_TOL and r24 <= EQUAL_TOL)
    return measured, HOLDS if all(ok) else (PARTLY if any(ok) else FAILS), ""


@rule("S3.1.Kd2_gt_Kd1", "§3.1",
      "the input pinion's halves do not share equally: K_d,2 > K_d,1",
      "Kd at 550 Hz, both branches: Kd2 / Kd1 > 1 + 1e-3",
      decides=lambda m: "; ".join(
          f"{d}: Kd2/Kd1 = {num(v['Kd2_over_Kd1'])}" for d, v in m.items()))
def _kd_unequal(results):
    measured, ok = {}, []
    for b in BRANCHES:
        kd = _pf_point(results, 550.0, b).Kd
        measured[b] = {"Kd2_over_Kd1": kd[1] / kd[0], "Kd4_over_Kd3": kd[3] / kd[2]}
        ok.append(kd[1] / kd[0] > 1 + EQUAL_TOL)
    return measured, HOLDS if all(ok) else (PARTLY if any(ok) else FAILS), ""


@rule("S3.1.P_out_equal", "§3.1",
      "the input power is split evenly between the two outputs: P_o1 ≈ P_o2",
      "mean output powers over the window at 550 Hz, both branches: within 1e-3 relative",
      decides=lambda m: "; ".join(
          f"{d}: P_out {num(v['P_out1_W'])} / {num(v['P_out2_W'])} W, to {num(v['rel_diff'])}"
          for d, v in m.items()))
def _pout_equal(results):
    measured, ok = {}, []
    for b in BRANCHES:
        p = _pf_point(results, 550.0, b).P_mean
        r = _rel(p["out1"], p["out2"])
        measured[b] = {"P_out1_W": p["out1"], "P_out2_W": p["out2"], "rel_diff": r}
        ok.append(r <= EQUAL_TOL)
    return measured, HOLDS if all(ok) else (PARTLY if any(ok) else FAILS), ""


@rule("S3.1.path_power", "§3.1",
      "P1 ≈ P3 and P2 ≈ P4, but P1 ≠ P2",
      "mean path powers at 550 Hz (forward): P1, P3 and P2, P4 within 1e-3 relative, P1 and "
      "P2 apart by more than that",
      decides=lambda m: (
          f"P2/P1 = {num(m['P2_over_P1'])}; P1 vs P3 to {num(m['rel_diff_13'])}, P2 vs P4 "
          f"to {num(m['rel_diff_24'])}"))
def _path_power(results):
    p = _pf_point(results, 550.0, "forward").P["mesh"]["mean"]
    r13, r24, r12 = _rel(p[0], p[2]), _rel(p[1], p[3]), _rel(p[0], p[1])
    measured = {"P_mesh_mean_W": p, "rel_diff_13": r13, "rel_diff_24": r24,
                "P2_over_P1": p[1] / p[0]}
    parts = [r13 <= EQUAL_TOL, r24 <= EQUAL_TOL, r12 > EQUAL_TOL]
    return measured, HOLDS if all(parts) else (PARTLY if any(parts) else FAILS), ""


# -- §3.2 nonlinear regime (1650 Hz) ---------------------------------------------------------------

def _branches_1650(results: Mapping) -> tuple[list[str], dict]:
    """Branches whose 1650 Hz motion separates (the paper's "jump region"); all if none."""
    seps = {b: max(_pf_point(results, 1650.0, b).sep_frac) for b in BRANCHES}
    chosen = [b for b in BRANCHES if seps[b] > 0.0]
    return (chosen or list(BRANCHES)), seps


@rule("S3.2.in_jump_region", "§3.2",
      "1800 rpm (1650 Hz) lies within the jump region",
      "power flow at 1650 Hz on each branch: some mesh separates (sep_frac > 0); holds on "
      "both branches, partly on one",
      cite=cite_1650,
      decides=lambda m: "max sep_frac at 1650 Hz " + ", ".join(
          f"{num(v)} {d}" for d, v in m['max_sep_frac'].items()))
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
      "every ratio >= 2 (holds), every ratio > 1 and one >= 2 (partly)",
      decides=lambda m: "Kd over its 550 Hz value " + "; ".join(
          f"{slashed(m[d]['ratio_to_550'])} {d}" for d in BRANCHES if d in m))
def _kd_rise(results):
    base = _pf_point(results, 550.0, "forward").Kd
    chosen, _ = _branches_1650(results)
    measured, verdicts = {}, []
    for b in BRANCHES:
        kd = _pf_point(results, 1650.0, b).Kd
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
      "least 0.5 for every path (holds), for some (partly)",
      decides=lambda m: "path powers' std / mean " + "; ".join(
          f"{slashed(m[d])} {d}" for d in BRANCHES if d in m) + (
          f" (wild: {num(WILD_FLUCTUATION)})"))
def _time_variant(results):
    chosen, _ = _branches_1650(results)
    measured, verdicts = {}, []
    base = _pf_point(results, 550.0, "forward").P["mesh"]
    measured["550_forward"] = [s / abs(m) for s, m in zip(base["std"], base["mean"])]
    for b in BRANCHES:
        p = _pf_point(results, 1650.0, b).P["mesh"]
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
      "at least 1e-3 (holds), at least two of I..IV besides V (partly)",
      decides=lambda m: "; ".join(
          d + ": " + (", ".join(f"{k} {pct(v)}" for k, v in m[d].items()
                              if k != "0" and v >= MODE_MIN_SHARE) or "no mode")
          for d in BRANCHES if d in m))
def _modes(results):
    chosen, _ = _branches_1650(results)
    measured, verdicts = {}, []
    for b in BRANCHES:
        frac = _pf_point(results, 1650.0, b).mode_frac
        measured[b] = dict(zip(MODE_NAMES, frac))
        if b in chosen:
            seen = [frac[m] >= MODE_MIN_SHARE for m in range(1, 6)]
            verdicts.append(HOLDS if all(seen) else PARTLY if sum(seen[:4]) >= 2 else FAILS)
    return measured, combine(verdicts), f"judged on: {', '.join(chosen)}"


@rule("S3.2.chaotic", "§3.2",
      "the system chaotically switches between these modes",
      "nonlinear classification at 1650 Hz on the separating branches: chaotic (holds), "
      "quasi-periodic or periodic with period >= 2 (partly), period-1 (does not hold); and "
      "more than one mode occurs",
      decides=lambda m: "; ".join(
          f"{d}: {v['kind']}, Lyapunov {num(v['lyapunov_per_s'])}/s, modes seen: "
          f"{v['modes_seen']}" for d, v in m.items()))
def _chaotic(results):
    chosen, _ = _branches_1650(results)
    measured, verdicts = {}, []
    for b in BRANCHES:
        nl = _nl_point(results, 1650.0, b)
        frac = _pf_point(results, 1650.0, b).mode_frac
        modes = sum(f >= MODE_MIN_SHARE for f in frac)
        measured[b] = {"kind": nl.kind, "period": nl.period,
                       "lyapunov_per_s": nl.lyapunov_per_s,
                       "lyapunov_spread": nl.lyapunov_spread, "modes_seen": modes}
        if b in chosen:
            if nl.kind == "chaotic" and modes > 1:
                verdicts.append(HOLDS)
            elif nl.kind != "periodic" or (nl.period or 1) >= 2 or modes > 1:
                verdicts.append(PARTLY)
            else:
                verdicts.append(FAILS)
    return measured, combine(verdicts), f"judged on: {', '.join(chosen)}"


@rule("S3.2.unsteady_power", "§3.2",
      "unsteady input and output power: the instantaneous input and output torques exhibit "
      "large fluctuations",
      "largest std / mean of P_in, P_out1, P_out2 at 1650 Hz on the separating branches: at "
      "least 0.1 (holds); its growth over 550 Hz is shown beside",
      decides=lambda m: "port powers' largest std / mean " + ", ".join(
          f"{num(m[d])} {d}" for d in BRANCHES if d in m) + (
          f" (large: {num(LARGE_FLUCTUATION)})"))
def _unsteady(results):
    chosen, _ = _branches_1650(results)

    def rel(p):
        return max(p.P[k]["std"] / abs(p.P[k]["mean"]) for k in ("in", "out1", "out2"))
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
