"""The `crossgear` command line: one module per subcommand, listed in COMMANDS.

Each module of this package defines COMMAND = Command(name, help, configure, run) and imports
the experiment, output and verification layers it presents; nothing outside this package
imports it. Only the module of the command given is imported: each pulls in its own stack
(xarray and Dask for atlas, scipy.signal for nonlinear, matplotlib for the figures), and
loading all of them would add a second to every command's start.

Errors a user can cause (a bad model file, an unknown variable, a value out of range, an FMU
that fails) are printed as one line on stderr with exit code 2; --traceback shows the
traceback instead. A failed verification exits 1.
"""
from __future__ import annotations

import argparse
import os
import sys
from importlib import import_module
from typing import Optional, Sequence

from harness.cli.common import Command

# command -> (its module, the help line `crossgear --help` lists); a test checks each line
# against the module's own COMMAND
COMMANDS = {
    "export": ("harness.cli.export", "build CrossGearTrain.fmu from a model file"),
    "run": ("harness.cli.run", "simulate an FMU with fmpy and print a short summary"),
    "sweep": ("harness.cli.sweep", "sweep the mesh frequency forward and/or backward into a CSV"),
    "study": ("harness.cli.study", "run the paper's parameter studies (sweeps both ways per "
                                   "case), summaries and figures"),
    "powerflow": ("harness.cli.powerflow", "power flow (Kd, contact modes, path powers) at "
                                           "operating points on both branches"),
    "nonlinear": ("harness.cli.nonlinear", "nonlinear state of operating points: time "
                                           "history, phase portrait, Poincaré map, spectrum, "
                                           "largest Lyapunov exponent, classification"),
    "bifurcation": ("harness.cli.bifurcation", "bifurcation diagram: Poincaré samples of x1 "
                                               "against f_mesh along both sweeps"),
    "verify": ("harness.cli.verify", "run the FMU and the reference solver on the same cases "
                                     "and compare"),
    "reproduce": ("harness.cli.reproduce", "run every study and analysis of the paper and "
                                           "write DIR/report.html with the claims"),
    "cosim": ("harness.cli.cosim", "the drivetrain co-simulation example (governor, gearbox, "
                                   "two fans) under fmpy, libcosim or ecos, from one system "
                                   "description"),
    "orbits": ("harness.cli.orbits", "periodic orbits by shooting through the FMU: Floquet "
                                     "multipliers, stability and bifurcations along "
                                     "arclength branches"),
    "crosscheck": ("harness.cli.crosscheck", "the FMI Cross-Check kit: test FMUs with "
                                             "references, run under fmpy, libcosim and ecos, "
                                             "validated"),
    "atlas": ("harness.cli.atlas", "maps over mesh frequency and design parameters: the sweep "
                                   "both ways per combination, into a resumable Zarr store "
                                   "(Dask for clusters)"),
}


def command(name: str) -> Command:
    """The Command of `name`, its module imported now (see the module's docstring)."""
    return import_module(COMMANDS[name][0]).COMMAND


# ---- entry point ------------------------------------------------------------------------

def build_parser(chosen: Optional[str] = None) -> argparse.ArgumentParser:
    """The parser: every command listed, the options of `chosen` (or of all, if None)."""
    parser = argparse.ArgumentParser(
        prog="crossgear", description="CrossGearTrain: build, run and study the gear-train FMU")
    parser.add_argument("--traceback", action="store_true",
                        help="show the full traceback of an error")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for name, (_, text) in COMMANDS.items():
        p = sub.add_parser(name, help=text, description=text)
        if chosen is None or name == chosen:
            cmd = command(name)
            cmd.configure(p)
            p.set_defaults(_run=cmd.run)
    return parser


def _chosen(argv: Sequence[str]) -> Optional[str]:
    names = [a for a in argv if not a.startswith("-")]
    return names[0] if names and names[0] in COMMANDS else None


def main(argv: Optional[Sequence[str]] = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    parser = build_parser(_chosen(argv) or "")
    args = parser.parse_args(argv)
    args.argv = argv                  # the command line as given: the results documents' record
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


