"""`crossgear bifurcation`: Poincaré samples of x1 against f_mesh, forward and backward.

    crossgear bifurcation -o out/nonlinear                     # 200..3000 Hz, 10 Hz, 50 samples
    crossgear bifurcation --fmin 1300 --fmax 1700 --df 5 --samples 100 -o out

Exposes HELP, configure(parser) and run(args) -> exit code for harness/cli.py's COMMANDS
table (the second subcommand of issue 5; FMU source, protocol and --set as in
harness/nonlinear_cli.py). Writes DIR/bifurcation.json and DIR/bifurcation.png.
"""
from __future__ import annotations

import argparse
import sys
import time
from typing import Optional, Sequence

from harness import bifurcation as bf
from harness import nonlinear_cli
from harness import sweep as sw

HELP = "bifurcation diagram: Poincaré samples of x1 against f_mesh along both sweeps"


def configure(p: argparse.ArgumentParser) -> None:
    nonlinear_cli.add_source_options(p)
    p.add_argument("--samples", metavar="K", type=int, default=bf.SAMPLES,
                   help=f"Poincaré samples per point, one per mesh period (default "
                        f"{bf.SAMPLES})")
    p.add_argument("--settle", metavar="N", type=int, default=bf.SETTLE,
                   help=f"mesh periods settled at each point first (default {bf.SETTLE})")
    from harness.cli import add_frequency_grid
    add_frequency_grid(p)
    p.add_argument("--workers", metavar="N", type=int, default=2,
                   help="processes, one direction each (default 2)")
    p.add_argument("--no-figure", action="store_true", help="write the JSON only")
    p.add_argument("--no-progress", action="store_true", help="no progress bars")
    p.add_argument("-o", "--out", metavar="DIR", default="out",
                   help="output directory (default: out)")


def _summary(features: dict) -> list[str]:
    lines = []
    for d, feat in features.items():
        runs = ", ".join(f"{r['from_hz']:g}-{r['to_hz']:g} Hz: "
                         + (f"period {r['period']}" if r["period"] else "no period")
                         for r in feat["ranges"])
        end = feat["period1_ends_hz"]
        lines.append(f"{d:8s} period 1 lost at {'never' if end is None else f'{end:g} Hz'}; "
                     f"{runs}")
    return lines


def run(args: argparse.Namespace) -> int:
    import tempfile
    from harness.cli import UsageError, fmu_from_args
    for opt, value, lo in (("--samples", args.samples, 1), ("--settle", args.settle, 0),
                           ("--workers", args.workers, 1)):
        if value < lo:
            raise UsageError(f"{opt} {value}: must be >= {lo}")
    try:
        sw.frequencies(args.fmin, args.fmax, args.df)
    except ValueError as exc:
        raise UsageError(f"--fmin/--fmax/--df: {exc}") from None
    started = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="crossgear-bifurcation-") as tmp:
        path = fmu_from_args(args, tmp)
        values = nonlinear_cli.start_values(args, path)
        try:
            result = bf.bifurcation(path, args.df, args.samples, args.workers, values,
                                    progress=not args.no_progress, settle=args.settle,
                                    f_min=args.fmin, f_max=args.fmax)
        except sw.SweepError as exc:
            raise RuntimeError(f"{exc} (nothing written)") from None
    result["grid"].update({"fmu": str(args.fmu) if args.fmu else None,
                           "model": str(args.model) if args.model else None,
                           "studies": args.studies})
    target = bf.write_bifurcation(result, args.out, figure=not args.no_figure)
    for line in _summary(bf.features(result)):
        print(line)
    print(f"{target}: {sum(len(result[d]['f_mesh']) for d in bf.DIRECTIONS if d in result)} "
          f"points, wall time {time.perf_counter() - started:.1f} s")
    return 0


def main(argv: Optional[Sequence[str]] = None) -> int:
    """`crossgear bifurcation ...` by itself (same errors and exit codes as the CLI)."""
    from harness.cli import main as crossgear
    return crossgear(["bifurcation", *(sys.argv[1:] if argv is None else argv)])


if __name__ == "__main__":
    sys.exit(main())
