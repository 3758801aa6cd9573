"""`crossgear atlas`: the sweep both ways at every combination of varied design parameters,
into DIR/atlas.zarr, with maps, DIR/safe_region.json and DIR/results.md (the numbers
docs/atlas.md cites, harness/results_docs/atlas.py). Resumable: the same command again
runs only what is missing."""
from __future__ import annotations

import argparse
import sys
import tempfile
import time

from harness.cli.common import (Command, UsageError, add_fmu_source, add_protocol_grid,
                                add_where, at_least, fmu_from_args, grid_over,
                                protocol_values)
from harness.experiments.atlas import COMBINATIONS, AtlasError, plan_atlas
from harness.output import atlas_plots, atlas_store
from harness.progress import counter_bar
from harness.results_docs.atlas import write_atlas_results
from harness.protocol import (DEFAULT_MODEL, DIRECTIONS, Grid, ProtocolError, load_protocol,
                              model_values)


def configure(p: argparse.ArgumentParser) -> None:
    add_fmu_source(p)
    p.add_argument("--vary", metavar="NAME=START:STOP:N", action="append", default=[],
                   required=True,
                   help="a varied quantity, N values from START to STOP: a parameter or input "
                        "as in a model file (b_mm, beta_deg, kappa[1], k_twist, tau_in, ...) "
                        "or a combination: " + "; ".join(f"{k}: {v}"
                                                          for k, v in COMBINATIONS.items())
                        + " (repeatable)")
    add_protocol_grid(p)
    p.add_argument("--direction", choices=("forward", "backward", "both"), default="both")
    add_where(p, "1: in this process; N > 1: a local Dask cluster of N processes")
    p.add_argument("--no-figures", action="store_true", help="the store and JSON only")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("-o", "--out", metavar="DIR", required=True,
                   help="output directory: DIR/atlas.zarr, DIR/atlas.png, DIR/safe_region.json, "
                        "DIR/results.md")


def _grid(args: argparse.Namespace) -> Grid:
    try:
        grid, _, _ = load_protocol(model=args.model or DEFAULT_MODEL, names=[])
    except ProtocolError as exc:
        raise UsageError(str(exc)) from None
    return grid_over(grid, args)


def plan_from_args(args: argparse.Namespace):
    directions = DIRECTIONS if args.direction == "both" else (args.direction,)
    try:
        model = model_values(args.model or DEFAULT_MODEL)
        return plan_atlas(args.vary, model, protocol_values(args), _grid(args), directions)
    except (AtlasError, ProtocolError) as exc:
        raise UsageError(str(exc)) from None


def run(args: argparse.Namespace) -> int:
    at_least("--workers", args.workers, 1)
    plan = plan_from_args(args)
    started = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="crossgear-atlas-") as tmp:
        path = fmu_from_args(args, tmp)
        try:
            outcome = _build(args, plan, path)
        except atlas_store.StoreMismatch as exc:
            raise UsageError(str(exc)) from None
    ds = atlas_store.load(args.out)
    target = atlas_plots.write_safe_region(ds, args.out)
    wall = time.perf_counter() - started
    results = write_atlas_results(ds, args.out, getattr(args, "argv", ["atlas"]),
                                  {**outcome, "wall": wall})
    if not args.no_figures:
        atlas_plots.atlas_figures(ds, args.out)
    busy = sum(outcome["seconds"])
    print(f"{outcome['store']}: {outcome['tasks']} tasks ({outcome['skipped']} already done), "
          f"{len(outcome['failed'])} failed; wall {wall:.1f} s, "
          f"{busy:.1f} s in sweeps; {target}, {results}")
    for text in outcome["failed"]:
        print(f"crossgear atlas: task failed: {' '.join(text.split())}", file=sys.stderr)
    return 1 if outcome["failed"] else 0


def _build(args, plan, path) -> dict:
    bar = counter_bar(not args.no_progress, "atlas", len(plan.tasks()))

    def progress(task, result, n, total):
        bar.total = total                 # the tasks left to run (the rest is in the store)
        bar.set_postfix_str(task.label + (" FAILED" if result.error else ""), refresh=False)
        bar.update(1)
    try:
        return atlas_store.build_atlas(plan, path, args.out, args.workers, args.scheduler,
                                       progress)
    except KeyboardInterrupt:
        print(f"\ncrossgear atlas: interrupted; the tasks finished are in {args.out}/"
              f"{atlas_store.STORE_NAME}: the same command again runs the rest",
              file=sys.stderr)
        raise
    finally:
        bar.close()


COMMAND = Command("atlas", "maps over mesh frequency and design parameters: the sweep both "
                  "ways per combination, into a resumable Zarr store (Dask for clusters)",
                  configure, run)
