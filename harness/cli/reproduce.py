"""`crossgear reproduce`: every study and analysis of the paper into DIR/report.html."""
from __future__ import annotations

import argparse
from pathlib import Path

from harness.cli.common import Command, UsageError, add_backend, at_least
from harness.reproduction import STAGES, reproduce


def configure(p: argparse.ArgumentParser) -> None:
    p.add_argument("--quick", action="store_true",
                   help="coarse grid (50 Hz, settle 100, record 50), short windows, quick "
                        "verification: a check of the whole pipeline in about 30 s")
    p.add_argument("--workers", metavar="N", type=int, default=2,
                   help="worker processes for the studies and the bifurcation (default 2)")
    p.add_argument("--fmu", metavar="PATH", default=None,
                   help="use this CrossGearTrain.fmu (built from models/baseline.toml) instead "
                        "of exporting DIR/CrossGearTrain.fmu")
    add_backend(p)
    p.add_argument("--verify", metavar="LEVEL", choices=("quick", "full"), default=None,
                   help="verification level (default: quick; `crossgear verify --full` runs "
                        "the full level apart and its reports appear in the report)")
    p.add_argument("--stage", metavar="NAME", action="append", default=None,
                   choices=STAGES,
                   help="run only this stage (repeatable); the report uses what DIR holds")
    p.add_argument("--no-progress", action="store_true", help="no progress bars")
    p.add_argument("-o", "--out", metavar="DIR", default="out/reproduce",
                   help="output directory (default out/reproduce)")


def run(args: argparse.Namespace) -> int:
    at_least("--workers", args.workers, 1)
    if args.fmu is not None and not Path(args.fmu).is_file():
        raise UsageError(f"--fmu {args.fmu}: no such FMU file")
    if args.fmu is not None and args.backend is not None:
        raise UsageError(f"--backend {args.backend}: the FMU is given (--fmu {args.fmu}), not "
                         "built")
    record = reproduce(args.out, quick=args.quick, workers=args.workers, fmu_path=args.fmu,
                       verify_level=args.verify, bars=not args.no_progress,
                       stages=set(args.stage) if args.stage else None, backend=args.backend)
    print(record["report"])
    return 0 if record["ok"] else 1


COMMAND = Command("reproduce", "run every study and analysis of the paper and write "
                  "DIR/report.html with the claims", configure, run)
