"""Figures of the periodic orbits (matplotlib, Agg backend), drawn from the orbits.json data.

* response_figure: Kd1 and the RMS of x1 against the continuation parameter, one colour per
  period, stable stretches solid and unstable ones dashed, the bifurcations marked by kind,
  and (for a frequency branch) the forward and backward sweep points overlaid;
* multiplier_figure: a branch's multipliers in the complex plane with the unit circle,
  coloured by the parameter, the bifurcations' critical multipliers marked.
"""
from __future__ import annotations

from pathlib import Path
from typing import Mapping, Sequence

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from harness.analysis.curves import split_directions  # noqa: E402

MARKERS = {"fold": ("o", "fold"), "period_doubling": ("s", "period doubling"),
           "neimark_sacker": ("D", "Neimark-Sacker"), "grazing": ("^", "grazing")}
PERIOD_COLOURS = {1: "tab:blue", 2: "tab:orange", 4: "tab:green", 8: "tab:red"}


def _segments(points: Sequence[Mapping], key: str, value):
    """Runs of consecutive points of equal stability: [(stable, xs, ys)], neighbouring runs
    sharing their end point so the curve is unbroken."""
    runs = []
    for p in points:
        y = value(p)
        if runs and runs[-1][0] == p["stable"]:
            runs[-1][1].append(p[key])
            runs[-1][2].append(y)
        else:
            if runs:
                runs[-1][1].append(p[key])
                runs[-1][2].append(y)
            runs.append((p["stable"], [p[key]], [y]))
    return runs


def response_figure(doc: Mapping, sweep_rows: Sequence[Mapping], path: str | Path) -> Path:
    name = doc["parameter"]["name"]
    unit = doc["parameter"].get("unit")
    panels = (("Kd1", lambda p: p["Kd"][0]), ("RMS of x1 = δ1/b_c", lambda p: p["x_rms"][0]))
    fig, axes = plt.subplots(2, 1, figsize=(9.0, 7.5), sharex=True, layout="constrained")
    try:
        for ax, (label, value) in zip(axes, panels):
            seen = set()
            for branch in doc["branches"]:
                colour = PERIOD_COLOURS.get(branch["period"], "tab:purple")
                for stable, xs, ys in _segments(branch["points"], name, value):
                    tag = f"period {branch['period']}, {'stable' if stable else 'unstable'}"
                    ax.plot(xs, ys, "-" if stable else "--", color=colour,
                            lw=2.0 if stable else 1.1, zorder=3,
                            label=None if tag in seen else tag)
                    seen.add(tag)
            for kind, (marker, text) in MARKERS.items():
                found = [b for b in doc["bifurcations"] if b["kind"] == kind]
                if found:
                    ax.plot([b.get(name, b["f_mesh"]) for b in found],
                            [value(b) for b in found], marker, ms=7, mfc="none",
                            mec="black", mew=1.2, ls="none", label=text, zorder=4)
            if name == "f_mesh" and sweep_rows:
                fw, bw = split_directions(sweep_rows)
                column = "Kd1" if label == "Kd1" else "x_rms1"
                for rows, marker, text in ((fw, "+", "forward sweep"),
                                           (bw, "x", "backward sweep")):
                    if rows:
                        ax.plot([float(r["f_mesh"]) for r in rows],
                                [float(r[column]) for r in rows], marker, color="0.55",
                                ms=3.5, alpha=0.6, ls="none", label=text, zorder=1)
            ax.set_ylabel(label)
            ax.grid(alpha=0.3)
        axes[0].legend(fontsize=7, ncol=3, loc="upper left")
        axes[-1].set_xlabel(f"{name} [{unit}]" if unit else name)
        axes[0].set_title("Periodic orbits: solid stable, dashed unstable")
        fig.savefig(path, dpi=110)
    finally:
        plt.close(fig)
    return Path(path)


def multiplier_figure(doc: Mapping, branch_id: int, path: str | Path) -> Path:
    name = doc["parameter"]["name"]
    branch = next(b for b in doc["branches"] if b["id"] == branch_id)
    fig, ax = plt.subplots(figsize=(7.4, 5.6), layout="constrained")
    try:
        theta = np.linspace(0, 2 * np.pi, 361)
        ax.plot(np.cos(theta), np.sin(theta), color="0.3", lw=1.0)
        values = [p[name] for p in branch["points"]]
        if values:
            re = [m[0] for p in branch["points"] for m in p["multipliers"]]
            im = [m[1] for p in branch["points"] for m in p["multipliers"]]
            c = [p[name] for p in branch["points"] for _ in p["multipliers"]]
            sc = ax.scatter(re, im, c=c, s=5, cmap="viridis")
            fig.colorbar(sc, ax=ax, label=name, shrink=0.8)
        for b in doc["bifurcations"]:
            if b["branch"] == branch_id and b["kind"] != "grazing":
                marker, text = MARKERS[b["kind"]]
                ax.plot(*b["multiplier"], marker, ms=8, mfc="none", mec="red", mew=1.3)
        ax.set_aspect("equal")
        ax.set_xlabel("Re μ")
        ax.set_ylabel("Im μ")
        ax.set_title(f"Floquet multipliers, branch {branch_id} (period {branch['period']})")
        ax.grid(alpha=0.3)
        fig.savefig(path, dpi=110)
    finally:
        plt.close(fig)
    return Path(path)


STUDY_ORDER = ("backlash", "kappa", "twist", "helix", "torque")


def landmarks_figure(summary: Mapping, path: str | Path) -> Path:
    """How the bifurcations move across the studies (experiments/orbit_studies.py summary):
    one panel per study, against the studied value, the period-1 branch's grazing onset and
    the fold where its stable stretch ends, the multi-valued band between its outer folds,
    and the hysteresis band the sweeps' jumps bound (where traced)."""
    studies = [s for s in STUDY_ORDER if s in summary["studies"]]
    studies += sorted(set(summary["studies"]) - set(studies))
    fig, axes = plt.subplots(1, max(1, len(studies)), figsize=(3.2 * max(1, len(studies)), 3.6),
                             sharey=True, squeeze=False)
    for ax, name in zip(axes[0], studies):
        study = summary["studies"][name]
        cases = [c for c in study["cases"] if c["value"] is not None]
        xs = np.arange(len(cases))
        marks = [c["landmarks"] for c in cases]
        band = [m["multivalued_hz"] or [np.nan, np.nan] for m in marks]
        ax.vlines(xs - 0.08, [b[0] for b in band], [b[1] for b in band], colors="0.7", lw=6,
                  label="period-1 multi-valued (outer folds)")
        hyst = [(c["hysteresis"] or {}).get("band_hz") or [np.nan, np.nan] for c in cases]
        ax.vlines(xs + 0.08, [h[0] for h in hyst], [h[1] for h in hyst], colors="tab:purple",
                  lw=3, label="sweep hysteresis (bifurcation ends)")
        ax.plot(xs, [m["first_grazing_hz"] or np.nan for m in marks], "^", color="tab:green",
                label="grazing onset")
        ax.plot(xs, [m["stability_lost_hz"] or np.nan for m in marks], "o", mfc="none",
                color="tab:red", label="stable contact branch ends")
        ax.set_xticks(xs, [f"{c['value']:g}" for c in cases])
        ax.set_xlabel(study.get("label", name))
        ax.set_title(name)
        ax.grid(True, alpha=0.3)
    axes[0][0].set_ylabel("mesh frequency (Hz)")
    handles, labels = axes[0][0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", ncol=4, fontsize=8, frameon=False)
    fig.tight_layout(rect=(0, 0.08, 1, 1))
    path = Path(path)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
