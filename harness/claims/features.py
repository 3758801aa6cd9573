"""What the claims compare in a study: separation, ratios of amplitudes over regions, trends, per-
case features, and the baseline among the study cases.
"""
from __future__ import annotations

import math
import statistics
from typing import Mapping, Optional, Sequence

from harness.protocol import BACK_COLUMN, SEP_COLUMN

from .core import BASELINE_CASES, FAILS, HOLDS, Missing, N_MESH, PARTLY, TREND_EPS, UNMEASURED


def _study(results: Mapping, name: str) -> dict:
    study = (results.get("studies") or {}).get(name)
    if not study or not study.get("cases") or not all(c["rows"] for c in study["cases"]):
        raise Missing(f"study {name!r} results (studies stage)")
    return study


def _has_transmission_error(study: Mapping) -> bool:
    """A case of the study sets a static transmission error (docs/model.md §2.9): then the
    equations are no longer homogeneous in the torques."""
    return any(float(v) != 0.0 for case in study["summary"].get("cases", [])
               for k, v in (case.get("start_values") or {}).items() if k.startswith("ste["))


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
