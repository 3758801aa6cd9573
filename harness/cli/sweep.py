"""`crossgear sweep`: the quasi-static frequency sweep (docs/model.md §6) into a CSV."""
from __future__ import annotations

import argparse
import time

from harness import engine, fmi
from harness.cli.common import (Command, UsageError, add_fmu_source, add_frequency_grid,
                                add_settings, at_least, fmu_with_settings, grid_from_args,
                                partial_written)
from harness.experiments.sweep import sweep_directions
from harness.output.sweep_csv import write_csv
from harness.protocol import DIRECTIONS, DRIVEN, RECORD, SETTLE


def configure(p: argparse.ArgumentParser) -> None:
    add_fmu_source(p)
    add_settings(p)
    add_frequency_grid(p)
    p.add_argument("--settle", metavar="N", type=int, default=SETTLE,
                   help=f"mesh periods settled at each point (default {SETTLE})")
    p.add_argument("--record", metavar="N", type=int, default=RECORD,
                   help=f"mesh periods recorded at each point (default {RECORD})")
    p.add_argument("--direction", choices=("forward", "backward", "both"), default="both",
                   help="forward (ascending), backward (descending) or both (default)")
    p.add_argument("--workers", metavar="N", type=int, default=1,
                   help="processes, one direction each (default 1: serial)")
    p.add_argument("--no-progress", action="store_true", help="no progress bars")
    p.add_argument("-o", "--out", metavar="CSV", required=True, help="the CSV file to write")


def run(args: argparse.Namespace) -> int:
    at_least("--settle", args.settle, 0)
    at_least("--record", args.record, 1)
    at_least("--workers", args.workers, 1)
    freqs = grid_from_args(args)
    directions = list(DIRECTIONS) if args.direction == "both" else [args.direction]
    with fmu_with_settings(args, DRIVEN) as (path, start_values):
        f_var = fmi.lookup(fmi.variables_by_name(fmi.model_description(path)), "f_mesh")
        for f in (freqs[0], freqs[-1]):
            try:
                fmi.check_value(f_var, f)
            except fmi.FMUError as exc:
                raise UsageError(f"--fmin/--fmax: {exc}") from None
        started = time.perf_counter()
        try:
            rows = sweep_directions(path, directions, freqs, args.settle, args.record,
                                    start_values, workers=args.workers,
                                    bar=not args.no_progress)
        except engine.PartialResult as exc:
            if exc.done:
                write_csv(exc.done, args.out)
                raise partial_written(exc, len(exc.done), args.out) from None
            raise
    write_csv(rows, args.out)
    print(f"{args.out}: {len(rows)} points ({', '.join(directions)}, {freqs[0]:g}..{freqs[-1]:g}"
          f" Hz), wall time {time.perf_counter() - started:.1f} s")
    return 0


COMMAND = Command("sweep", "sweep the mesh frequency forward and/or backward into a CSV",
                  configure, run)
