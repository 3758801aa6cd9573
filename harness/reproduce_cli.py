"""`crossgear reproduce [--quick] [--workers N] [-o DIR]`: the paper in one run, into report.html.

    crossgear reproduce -o out/reproduce            # full protocol (about 10 minutes, 2 cores)
    crossgear reproduce --quick -o out/quick        # coarse grid, short windows (under a minute)

Exposes HELP, configure(parser) and run(args) -> exit code for harness/cli.py. Runs
harness.reproduce.reproduce: studies, power flow, nonlinear states, bifurcation diagrams,
verification, claims, then DIR/report.html (opens from disk). Exit code 0 if every stage ran,
1 if a stage failed (the report shows which and why), 2 for usage errors.
"""
from __future__ import annotations

import argparse
from pathlib import Path

from harness.reproduce import STAGES

HELP = "run every study and analysis of the paper and write DIR/report.html with the claims"


def configure(p: argparse.ArgumentParser) -> None:
    p.add_argument("--quick", action="store_true",
                   help="coarse grid (50 Hz, settle 100, record 50), short windows, quick "
                        "verification: a check in under a minute")
    p.add_argument("--workers", metavar="N", type=int, default=2,
                   help="worker processes for the studies and the bifurcation (default 2)")
    p.add_argument("--fmu", metavar="PATH", default=None,
                   help="use this CrossGearTrain.fmu (built from models/baseline.toml) instead "
                        "of exporting DIR/CrossGearTrain.fmu")
    p.add_argument("--verify", metavar="LEVEL", choices=("quick", "full"), default=None,
                   help="verification level (default: full, quick with --quick)")
    p.add_argument("--stage", metavar="NAME", action="append", default=None,
                   choices=STAGES,
                   help="run only this stage (repeatable); the report uses what DIR holds")
    p.add_argument("--no-progress", action="store_true", help="no progress bars")
    p.add_argument("-o", "--out", metavar="DIR", default="out/reproduce",
                   help="output directory (default out/reproduce)")


def run(args: argparse.Namespace) -> int:
    from harness import reproduce as rp
    from harness.cli import UsageError
    if args.workers < 1:
        raise UsageError(f"--workers {args.workers}: must be >= 1")
    if args.fmu is not None and not Path(args.fmu).is_file():
        raise UsageError(f"--fmu {args.fmu}: no such FMU file")
    record = rp.reproduce(args.out, quick=args.quick, workers=args.workers, fmu_path=args.fmu,
                          verify_level=args.verify, bars=not args.no_progress,
                          stages=set(args.stage) if args.stage else None)
    print(record["report"])
    return 0 if record["ok"] else 1


def main(argv=None) -> int:
    """`crossgear reproduce ...` by itself (same errors and exit codes as the crossgear CLI)."""
    import sys
    from harness.cli import main as crossgear
    return crossgear(["reproduce", *(sys.argv[1:] if argv is None else argv)])


if __name__ == "__main__":
    raise SystemExit(main())
