"""`crossgear export MODEL.toml -o DIR [--backend native|pythonfmu]`: build DIR/CrossGearTrain.fmu
from a model file (native by default: harness.build.build_fmu)."""
from __future__ import annotations

import argparse
import time

from harness.build import build_fmu
from harness.cli.common import Command, UsageError, add_backend


def configure(p: argparse.ArgumentParser) -> None:
    p.add_argument("model", metavar="MODEL_TOML", help="model file, e.g. models/baseline.toml")
    p.add_argument("-o", "--out", metavar="DIR", default="out",
                   help="output directory (default: out)")
    add_backend(p)
    p.add_argument("--require", metavar="DIST", action="append", default=[],
                   help="an extra requirement written into the FMU's requirements.txt "
                        "(--backend pythonfmu only: the native FMU needs nothing)")


def run(args: argparse.Namespace) -> int:
    started = time.perf_counter()
    if args.require and args.backend != "pythonfmu":
        raise UsageError(f"--require {args.require[0]}: only the pythonfmu FMU has a "
                         "requirements.txt; give --backend pythonfmu")
    path = build_fmu(args.model, args.out, extra_requirements=args.require,
                     backend=args.backend)
    print(f"{path}  ({path.stat().st_size / 1e6:.2f} MB, {time.perf_counter() - started:.1f} s)")
    return 0


COMMAND = Command("export", "build CrossGearTrain.fmu from a model file", configure, run)
