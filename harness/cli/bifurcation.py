"""`crossgear bifurcation`: Poincaré samples of x1 against f_mesh along both sweeps."""
from __future__ import annotations

import argparse
import time
from dataclasses import replace

from harness import engine
from harness.analysis.bifurcation import features
from harness.cli.common import (CONTINUATION_DRIVEN, Command, add_frequency_grid,
                                add_model_options, add_out_dir, at_least, fmu_with_settings,
                                grid_from_args, optional_path)
from harness.experiments import bifurcation as bf
from harness.output.bifurcation_files import write_bifurcation
from harness.protocol import SETTLE



def configure(p: argparse.ArgumentParser) -> None:
    add_model_options(p)
    p.add_argument("--samples", metavar="K", type=int, default=bf.SAMPLES,
                   help=f"Poincaré samples per point, one per mesh period (default "
                        f"{bf.SAMPLES})")
    p.add_argument("--settle", metavar="N", type=int, default=SETTLE,
                   help=f"mesh periods settled at each point first (default {SETTLE})")
    add_frequency_grid(p)
    p.add_argument("--workers", metavar="N", type=int, default=2,
                   help="processes, one direction each (default 2)")
    p.add_argument("--no-figure", action="store_true", help="write the JSON only")
    p.add_argument("--no-progress", action="store_true", help="no progress bars")
    add_out_dir(p)


def _summary(found: dict) -> list[str]:
    lines = []
    for d, feat in found.items():
        runs = ", ".join(f"{r['from_hz']:g}-{r['to_hz']:g} Hz: "
                         + (f"period {r['period']}" if r["period"] else "no period")
                         for r in feat["ranges"])
        end = feat["period1_ends_hz"]
        lines.append(f"{d:8s} period 1 lost at {'never' if end is None else f'{end:g} Hz'}; "
                     f"{runs}")
    return lines


def run(args: argparse.Namespace) -> int:
    at_least("--samples", args.samples, 1)
    at_least("--settle", args.settle, 0)
    at_least("--workers", args.workers, 1)
    grid_from_args(args)
    started = time.perf_counter()
    with fmu_with_settings(args, CONTINUATION_DRIVEN) as (path, values):
        try:
            result = bf.bifurcation(path, args.df, args.samples, args.workers, values,
                                    progress=not args.no_progress, settle=args.settle,
                                    f_min=args.fmin, f_max=args.fmax)
        except engine.PartialResult as exc:
            raise RuntimeError(f"{exc} (nothing written)") from None
    result = replace(result, grid={**result.grid, "fmu": optional_path(args.fmu),
                                   "model": optional_path(args.model),
                                   "studies": args.studies})
    target = write_bifurcation(result, args.out, figure=not args.no_figure)
    for line in _summary(features(result)):
        print(line)
    print(f"{target}: {sum(len(b.f_mesh) for b in result.branches)} "
          f"points, wall time {time.perf_counter() - started:.1f} s")
    return 0


COMMAND = Command("bifurcation", "bifurcation diagram: Poincaré samples of x1 against f_mesh "
                  "along both sweeps", configure, run)
