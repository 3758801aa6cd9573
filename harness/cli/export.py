"""`crossgear export MODEL.toml -o DIR`: build DIR/CrossGearTrain.fmu from a model file."""
from __future__ import annotations

import argparse
import time

from harness.build import build_fmu
from harness.cli.common import Command


def configure(p: argparse.ArgumentParser) -> None:
    p.add_argument("model", metavar="MODEL_TOML", help="model file, e.g. models/baseline.toml")
    p.add_argument("-o", "--out", metavar="DIR", default="out",
                   help="output directory (default: out)")
    p.add_argument("--require", metavar="DIST", action="append", default=[],
                   help="an extra requirement written into the FMU's requirements.txt")


def run(args: argparse.Namespace) -> int:
    started = time.perf_counter()
    path = build_fmu(args.model, args.out, extra_requirements=args.require)
    print(f"{path}  ({path.stat().st_size / 1e6:.2f} MB, {time.perf_counter() - started:.1f} s)")
    return 0


COMMAND = Command("export", "build CrossGearTrain.fmu from a model file", configure, run)
