"""The `crossgear` command line: one module per subcommand, listed in COMMANDS.

Each module of this package defines COMMAND = Command(name, help, configure, run) and imports
the experiment, output and verification layers it presents; nothing outside this package
imports it. Errors a user can cause (a bad model file, an unknown variable, a value out of
range, an FMU that fails) are printed as one line on stderr with exit code 2; --traceback
shows the traceback instead. A failed verification exits 1.
"""
from __future__ import annotations

import argparse
import os
import sys
from typing import Optional, Sequence

from harness.cli import (atlas, bifurcation, export, nonlinear, powerflow, reproduce, run,
                         study, sweep, verify)

COMMANDS = [m.COMMAND for m in (export, run, sweep, study, powerflow, nonlinear, bifurcation,
                                 verify, reproduce, atlas)]


# ---- entry point ------------------------------------------------------------------------

def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="crossgear", description="CrossGearTrain: build, run and study the gear-train FMU")
    parser.add_argument("--traceback", action="store_true",
                        help="show the full traceback of an error")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for command in COMMANDS:
        p = sub.add_parser(command.name, help=command.help, description=command.help)
        command.configure(p)
        p.set_defaults(_run=command.run)
    return parser


def main(argv: Optional[Sequence[str]] = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args._run(args) or 0)
    except KeyboardInterrupt:
        print("crossgear: interrupted", file=sys.stderr)
        return 130
    except Exception as exc:
        if args.traceback:
            raise
        text = " ".join(str(exc).split()) or type(exc).__name__
        print(f"crossgear {args.command}: error: {text}", file=sys.stderr)
        return 2


def entry() -> None:
    """The console script: main(), then leave without the interpreter's teardown.

    pythonfmu 0.7 can leave the heap damaged once FMU instances have run in this process
    (fmu_src/slave_template.py, _ALIVE); the damage then aborts the process at exit, after
    all results are written, with exit code 134. Every result is on disk and every stream
    flushed when main() returns, so the process ends there with main()'s exit code.
    """
    code = main()
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(code)


