"""The atlas's maps and DIR/safe_region.json.

    atlas_figures(ds, "out/atlas")    # atlas.png (first varied quantity), atlas_<name>.png
                                      # per varied quantity, atlas_<a>_<b>.png per pair,
                                      # atlas_regimes_<name>.png per varied quantity
    write_safe_region(ds, "out/atlas")

A map over mesh frequency × one varied quantity shows the largest Kd1 of the two directions
(colour), the region where a mesh separates in either direction (outlined) and the region
where the two directions differ (hatched: hysteresis, the multi-valued response). When other
quantities vary too, each cell shows the worst case over them (largest Kd1, separation or
hysteresis at any of their values). A pair map shows the safe mesh frequency (the highest
below which no direction separates) over the two quantities, the lowest over the others.
atlas_regimes_<name>.png shows, per direction, where no impact, single-sided and
double-sided impacts lie over mesh frequency × each varied quantity (output/regimes.py).
"""
from __future__ import annotations

import itertools
import json
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import xarray as xr  # noqa: E402

from fmu_src.crossgear_core.variables import BY_NAME  # noqa: E402
from harness.analysis.atlas import (hysteresis, impact_regime, safe_frequency,  # noqa: E402
                                    separated)
from harness.output.regimes import regime_figure  # noqa: E402

DPI = 110
SAFE_NAME = "safe_region.json"


SUFFIX_UNITS = {"mm": "mm", "deg": "°", "rpm": "rpm", "um": "µm"}
NAMED = {"load": "load: input torque τ_in (N·m), outputs τ_in/2 each"}


def label(name: str) -> str:
    """An axis label for a varied quantity: its name and unit."""
    if name in NAMED:
        return NAMED[name]
    base, bracket, index = name.partition("[")        # ste_um[1]: the suffix before [1]
    stem, _, suffix = base.rpartition("_")
    if suffix in SUFFIX_UNITS:
        return f"{stem}{bracket}{index} ({SUFFIX_UNITS[suffix]})"
    unit = getattr(BY_NAME.get(name) or BY_NAME.get(f"{name}[1]"), "unit", "")
    return f"{name} ({unit})" if unit else name


def varied(ds: xr.Dataset) -> list[str]:
    return [d for d in ds["Kd1"].dims if d not in ("direction", "f_mesh")]


def _fields(ds: xr.Dataset):
    """(Kd1 max over directions, separates in any direction, hysteresis), dims varied+f."""
    kd = ds["Kd1"].max("direction", skipna=True)
    sep_all = np.stack([ds[f"sep{i}"].values for i in range(1, 5)])
    sep = xr.DataArray(separated(sep_all), dims=ds["sep1"].dims).any("direction")
    fw = ds["x_rms1"].sel(direction="forward") if "forward" in ds.direction else None
    bw = ds["x_rms1"].sel(direction="backward") if "backward" in ds.direction else None
    hyst = (xr.DataArray(hysteresis(fw.values, bw.values), dims=fw.dims)
            if fw is not None and bw is not None else xr.zeros_like(kd, dtype=bool))
    return kd, sep, hyst


def map_figure(ds: xr.Dataset, name: str, path: Path) -> Path:
    kd, sep, hyst = _fields(ds)
    others = [d for d in varied(ds) if d != name]
    if others:
        kd, sep, hyst = kd.max(others), sep.any(others), hyst.any(others)
    f, y = ds["f_mesh"].values, ds[name].values
    fig, ax = plt.subplots(figsize=(9, 4.5), layout="constrained")
    mesh = ax.pcolormesh(f, y, kd.transpose(name, "f_mesh").values, shading="nearest",
                         cmap="viridis")
    fig.colorbar(mesh, ax=ax, label="largest Kd1 of both directions")
    if len(y) > 1 and len(f) > 1:           # contours need a 2 x 2 grid at least
        ax.contour(f, y, sep.transpose(name, "f_mesh").values.astype(float), levels=[0.5],
                   colors="w", linewidths=1.5)
        ax.contourf(f, y, hyst.transpose(name, "f_mesh").values.astype(float),
                    levels=[0.5, 1.5], colors="none", hatches=["//"])
    ax.set_xlabel("mesh frequency f_mesh (Hz)")
    ax.set_ylabel(label(name))
    worst = f" (worst case over {', '.join(others)})" if others else ""
    ax.set_title(f"Kd1 (colour); inside the white line a mesh separates; hatched: forward and "
                 f"backward differ{worst}", fontsize=9)
    fig.savefig(path, dpi=DPI)
    plt.close(fig)
    return path


def pair_figure(ds: xr.Dataset, a: str, b: str, path: Path) -> Path:
    f_safe = safe_region_array(ds)
    others = [d for d in varied(ds) if d not in (a, b)]
    if others:
        f_safe = f_safe.min(others)
    fig, ax = plt.subplots(figsize=(6.5, 5), layout="constrained")
    mesh = ax.pcolormesh(ds[a].values, ds[b].values, f_safe.transpose(b, a).values,
                         shading="nearest", cmap="magma")
    fig.colorbar(mesh, ax=ax, label="safe mesh frequency (Hz): no separation below it")
    ax.set_xlabel(label(a))
    ax.set_ylabel(label(b))
    fig.savefig(path, dpi=DPI)
    plt.close(fig)
    return path


def regimes_array(ds: xr.Dataset) -> xr.DataArray:
    """The impact regime (analysis/atlas.py impact_regime) per point, dims as sep1's."""
    sep = np.stack([ds[f"sep{i}"].values for i in range(1, 5)])
    back = np.stack([ds[f"back{i}"].values for i in range(1, 5)])
    return xr.DataArray(impact_regime(sep, back), dims=ds["sep1"].dims)


def regimes_figure(ds: xr.Dataset, name: str, path: Path) -> Path:
    """Where no impact, single- and double-sided impacts lie over f_mesh x `name`, each
    direction (the worst over the other varied quantities)."""
    regimes = regimes_array(ds)
    others = [d for d in varied(ds) if d != name]
    if others:
        regimes = regimes.max(others)
    grid = regimes.transpose("direction", name, "f_mesh")
    worst = f" (worst over {', '.join(others)})" if others else ""
    return regime_figure(ds[name].values, ds["f_mesh"].values, grid.values,
                         label(name), f"atlas{worst}", path,
                         directions=[str(d) for d in ds["direction"].values])


def atlas_figures(ds: xr.Dataset, folder: str | Path) -> list[Path]:
    folder = Path(folder)
    names = varied(ds)
    written = [map_figure(ds, names[0], folder / "atlas.png")]
    written += [regimes_figure(ds, n, folder / f"atlas_regimes_{_slug(n)}.png") for n in names]
    if len(names) > 1:
        written += [map_figure(ds, n, folder / f"atlas_{_slug(n)}.png") for n in names]
        written += [pair_figure(ds, a, b, folder / f"atlas_{_slug(a)}_{_slug(b)}.png")
                    for a, b in itertools.combinations(names, 2)]
    return written


def _slug(name: str) -> str:
    return "".join(c if c.isalnum() or c == "_" else "_" for c in name).strip("_")


def safe_region_array(ds: xr.Dataset) -> xr.DataArray:
    """The safe mesh frequency [Hz] per combination (NaN where a task is missing)."""
    sep_all = np.stack([ds[f"sep{i}"].values for i in range(1, 5)])
    sep = separated(sep_all).any(axis=ds["sep1"].dims.index("direction"))
    dims = [d for d in ds["sep1"].dims if d != "direction"]
    f_safe = safe_frequency(sep, ds["f_mesh"].values)
    complete = ds["done"].values.all(axis=-1)
    return xr.DataArray(np.where(complete, f_safe, np.nan), dims=dims[:-1],
                        coords={d: ds[d] for d in dims[:-1]})


def write_safe_region(ds: xr.Dataset, folder: str | Path) -> Path:
    """DIR/safe_region.json: per combination of the varied values, the highest mesh
    frequency below which no direction separates (null where a task is missing)."""
    f_safe = safe_region_array(ds)
    names = list(f_safe.dims)
    rows = []
    for index in itertools.product(*(range(ds.sizes[n]) for n in names)):
        value = float(f_safe.values[index])
        rows.append({**{n: float(ds[n].values[i]) for n, i in zip(names, index)},
                     "f_safe_hz": None if np.isnan(value) else value})
    doc = {"definition": "the highest grid mesh frequency f such that no point at or below f "
                         "separates (any mesh, either direction); the top of the grid if none "
                         "does, null if even the lowest does or the combination is missing",
           "varied": names, "combinations": rows}
    target = Path(folder) / SAFE_NAME
    target.write_text(json.dumps(doc, indent=1) + "\n")
    return target
