"""What a set of periodic-orbit branches says about a frequency response: its landmarks.

Pure functions on the orbits experiment's typed result (experiments/orbits OrbitsResult,
read by attribute: analysis sits below the experiments; the frequency is the continuation
parameter) and the sweep jumps matched to it (analysis/floquet.py jump_explanations: a
jump's "bifurcations" index the result's bifurcations):

    marks = landmarks(result)     # grazing onset, folds, the multi-valued band, coexistence
    runs = stable_runs(result, 0)  # [(f_lo, f_hi, (kind_lo, kind_hi))] of branch 0
    jump_text(jump, result)       # "grazing 1739.78 Hz (meshes 1, 3), then fold 1748.88 Hz"

What is read: result.parameter.max_step (the grid step); result.branches, each with id,
period and points (f_mesh, stable); result.bifurcations, each with branch, kind, f_mesh,
mesh and test.

Stability changes only at a bifurcation (a multiplier crosses the unit circle) or where a
contact set changes (grazing: the map is not smooth there and a multiplier can jump across
the circle). So a stable stretch of a branch, which the branch's points give only to a grid
step, ends exactly at the bifurcation located between its last stable point and the first
unstable one (to 0.01 Hz, experiments/orbits/); stable_runs returns those located ends.

The multi-valued band of the period-1 branch lies between its lowest and its highest turning
fold (the branch is three-valued there; a fold found by the determinant test without the
branch turning is a symmetry-breaking branch point, not an end of the band). The stable
coexistence bands are where two or more stable stretches overlap, of any branches: where
a sweep's result depends on its history (the hysteresis the sweeps show, exactly).
"""
from __future__ import annotations

import math
from typing import Mapping, Optional, Sequence

BASE = 0                 # the period-1 branch every orbits run starts with


def branch(result, branch_id: int):
    return next(b for b in result.branches if b.id == branch_id)


def of_branch(result, branch_id: int, kinds: Sequence[str] = ()) -> list:
    """The bifurcations of one branch (of `kinds`, or all), in frequency order."""
    found = [f for f in result.bifurcations if f.branch == branch_id
             and (not kinds or f.kind in kinds)]
    return sorted(found, key=lambda f: float(f.f_mesh))


def turning_folds(result, branch_id: int = BASE) -> list[float]:
    """Frequencies where the branch turns (folds whose test is not the branch-point 'det')."""
    return [float(f.f_mesh) for f in of_branch(result, branch_id, ("fold",))
            if f.test != "det"]


def _between(result, branch_id: int, fa: float, fb: float):
    """The bifurcation of the branch where it loses stability between its points at fa
    (stable) and fb: one located in [fa, fb], else (a fold: the branch turns between the two
    points, so both lie on one side of it) the nearest within one step of fa; None if none."""
    lo, hi = sorted((fa, fb))
    pad = 1e-9 * max(1.0, hi)
    step = float(result.parameter.max_step)
    mine = [f for f in result.bifurcations if f.branch == branch_id]
    near = [f for f in mine if lo - pad <= float(f.f_mesh) <= hi + pad]
    if not near:
        near = [f for f in mine if f.kind == "fold"
                and abs(float(f.f_mesh) - fa) <= step + pad]
    if not near:
        return None
    return min(near, key=lambda f: abs(float(f.f_mesh) - fa))


def stable_runs(result, branch_id: int) -> list[tuple[float, float, tuple]]:
    """Stable stretches of a branch along its points: (f_lo, f_hi, (kind at f_lo, kind at
    f_hi)), each end the located bifurcation where stability is lost (kind "range" at the
    end of the branch's range, "grid" if no bifurcation was located between the points)."""
    points = branch(result, branch_id).points
    runs, start = [], None
    for k, p in enumerate(points):
        if p.stable and start is None:
            start = k
        last = k == len(points) - 1
        if start is not None and (not p.stable or last):
            end = k if p.stable else k - 1
            runs.append(_run(result, branch_id, points, start, end))
            start = None
    return runs


def _run(result, branch_id, points, start, end) -> tuple[float, float, tuple]:
    ends = []
    for k, outward in ((start, start - 1), (end, end + 1)):
        f = float(points[k].f_mesh)
        if not 0 <= outward < len(points):
            ends.append((f, "range"))
            continue
        bif = _between(result, branch_id, f, float(points[outward].f_mesh))
        ends.append((float(bif.f_mesh), bif.kind) if bif else (f, "grid"))
    (fa, ka), (fb, kb) = ends
    if fa <= fb:
        return fa, fb, (ka, kb)
    return fb, fa, (kb, ka)


def coexistence(result, tol: float = 1e-6) -> list[list[float]]:
    """Frequency bands where at least two stable stretches (of any branches) overlap,
    merged: [[f_lo, f_hi], ...] in Hz."""
    runs = [(lo, hi) for b in result.branches for lo, hi, _ in stable_runs(result, b.id)]
    overlaps = []
    for i, (a0, a1) in enumerate(runs):
        for b0, b1 in runs[i + 1:]:
            lo, hi = max(a0, b0), min(a1, b1)
            if hi - lo > tol:
                overlaps.append([lo, hi])
    merged: list[list[float]] = []
    for lo, hi in sorted(overlaps):
        if merged and lo <= merged[-1][1] + tol:
            merged[-1][1] = max(merged[-1][1], hi)
        else:
            merged.append([lo, hi])
    return merged


def landmarks(result) -> dict:
    """The period-1 branch's grazing onset, turning folds, multi-valued band, period
    doublings and Neimark-Sacker points, and the stable coexistence bands of all branches
    (frequencies in Hz, None when there is none)."""
    grazings = of_branch(result, BASE, ("grazing",))
    folds = turning_folds(result)
    runs = stable_runs(result, BASE)
    first_loss = next(((hi, k[1]) for lo, hi, k in runs if k[1] not in ("range", "grid")),
                      (None, None))
    return {
        "first_grazing_hz": float(grazings[0].f_mesh) if grazings else None,
        "first_grazing_meshes": sorted({int(g.mesh) for g in grazings
                                        if math.isclose(float(g.f_mesh),
                                                        float(grazings[0].f_mesh))}
                                       ) if grazings else [],
        "stability_lost_hz": first_loss[0],
        "stability_lost_by": first_loss[1],
        "folds_hz": folds,
        "multivalued_hz": [min(folds), max(folds)] if len(folds) >= 2 else None,
        "period_doublings_hz": [float(f.f_mesh)
                                for f in of_branch(result, BASE, ("period_doubling",))],
        "neimark_sacker_hz": [float(f.f_mesh)
                              for f in of_branch(result, BASE, ("neimark_sacker",))],
        "stable_runs_hz": [[lo, hi] for lo, hi, _ in runs],
        "coexistence_hz": coexistence(result),
        "branches": {b.id: b.period for b in result.branches},
    }


def _describe(bif) -> str:
    kind = bif.kind.replace("_", " ")
    return f"{kind} {float(bif.f_mesh):.2f} Hz"


def left_run(result, jump: Mapping) -> Optional[dict]:
    """The stable stretch a sweep jump leaves: of the branches with the period the sweep had
    before it, the stable stretch that holds the jump's start and ends (in the sweep's
    direction) within one grid step of the jump; {"branch", "period", "end_hz", "kind"},
    None if there is none (the sweep was on an unstable orbit, on another orbit of that
    period, or on a branch not traced)."""
    period = int(jump.get("from_period") or 0)
    f = float(jump["f_from"])
    forward = jump["direction"] == "forward"
    pad = 1e-6 * max(1.0, f)
    step = float(result.parameter.max_step)
    reach = sorted((f, float(jump["f_to"])))
    for b in result.branches:
        if b.period != period:
            continue
        for lo, hi, kinds in stable_runs(result, b.id):
            if lo - pad <= f <= hi + pad:
                end, kind = (hi, kinds[1]) if forward else (lo, kinds[0])
                # only an end the sweep reached, within one grid step of its jump; a
                # stretch that goes on past the jump was not the orbit the sweep was on
                if reach[0] - step - pad <= end <= reach[1] + step + pad:
                    return {"branch": b.id, "period": period, "end_hz": end,
                            "kind": kind}
    return None


def jump_text(jump: Mapping, result) -> str:
    """One line on what a sweep jump (an entry of orbits.json's sweep_jumps) is."""
    bifs = result.bifurcations
    delayed = jump.get("delayed")
    if delayed and delayed.get("bifurcations"):
        # the sweep stayed on the orbit past its loss of stability until the deviation grew
        # (through a short unsettled stretch, if the jump starts from one)
        lost = [bifs[k] for k in delayed["bifurcations"]]
        return (", ".join(_describe(b) for b in lost) + f": the branch is unstable from "
                f"{delayed['unstable_from']:g} Hz and the sweep stays on it (growth "
                f"10^{delayed['log10_growth']:.1f} over those points), a delayed loss of "
                "stability")
    if jump.get("explained") is None:
        last = jump.get("last_periodic")
        where = (f"; the last settled point before it: {last['f_mesh']:g} Hz, period "
                 f"{last['period']}" if last else "")
        return f"starts from a motion without a period (chaotic or quasi-periodic){where}"
    period = int(jump.get("from_period") or 0)
    if not any(b.period == period for b in result.branches):
        return (f"from a period-{period} motion: no period-{period} branch was traced for this "
                "case")
    run = left_run(result, jump)
    if run is not None and run["kind"] not in ("range", "grid"):
        f_end = run["end_hz"]
        sense = 1.0 if jump["direction"] == "forward" else -1.0
        # the grazings near the jump (within its grid step) that come before the end
        grazings = [bifs[k] for k in jump["bifurcations"] if bifs[k].kind == "grazing"
                    and bifs[k].branch == run["branch"]
                    and sense * (f_end - float(bifs[k].f_mesh)) >= 0.0]
        text = (f"the end of the stable period-{run['period']} stretch (branch "
                f"{run['branch']}): {run['kind'].replace('_', ' ')} {f_end:.2f} Hz")
        return text if not grazings else _listed(grazings) + ", then " + text
    chosen = [bifs[k] for k in jump["bifurcations"]]
    if not chosen:
        return "no bifurcation of the branch within one grid step"
    return "within one grid step: " + _listed(chosen)


def _listed(bifs: Sequence) -> str:
    """Grazings of several meshes at one frequency named once, the rest in order."""
    parts, seen = [], set()
    for b in sorted(bifs, key=lambda f: float(f.f_mesh)):
        key = (b.kind, round(float(b.f_mesh), 6))
        if key in seen:
            continue
        seen.add(key)
        if b.kind == "grazing":
            meshes = sorted(int(g.mesh) for g in bifs if g.kind == "grazing"
                            and round(float(g.f_mesh), 6) == key[1])
            parts.append(f"grazing {key[1]:.2f} Hz (mesh{'es' if len(meshes) > 1 else ''} "
                         f"{', '.join(map(str, meshes))})")
        else:
            parts.append(_describe(b))
    return ", then ".join(parts)


def hysteresis_ends(result, jumps: Sequence[Mapping]) -> Optional[dict]:
    """Where the sweeps' hysteresis loop begins and ends exactly: where the stable stretch
    ends that the forward sweep's first explained jump leaves (the contact branch, upwards)
    and the one the backward sweep's last explained jump leaves (downwards); None without
    sweep jumps."""
    if not jumps:
        return None
    forward = sorted((j for j in jumps if j["direction"] == "forward" and j["explained"]),
                     key=lambda j: float(j["f_from"]))
    backward = sorted((j for j in jumps if j["direction"] == "backward" and j["explained"]),
                      key=lambda j: float(j["f_to"]))
    ends = [left_run(result, j[0]) if j else None for j in (forward, backward)]
    up, down = [e["end_hz"] if e and e["kind"] not in ("range", "grid") else None
                for e in ends]
    return {"forward_leaves_hz": up, "backward_returns_hz": down,
            "band_hz": [down, up] if up is not None and down is not None and down < up
            else None}
