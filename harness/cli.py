"""The `crossgear` command line: export the FMU, run it; colleagues add sweep/study/verify/...

Subcommands come from the COMMANDS table: a Command names the subcommand, its help line, a
function adding its arguments to an argparse parser, and a function run(args) -> exit code.
Add one by appending to COMMANDS (or calling register()) in this file.

Errors a user can cause (a bad model file, an unknown variable, a value out of range, an FMU
that fails) are printed as one line on stderr with exit code 2; --traceback shows the
traceback instead.
"""
from __future__ import annotations

import argparse
import importlib
import os
import math
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Optional, Sequence

RPM_PER_RAD_S = 60.0 / (2.0 * math.pi)


DEFAULT_MODEL = Path(__file__).resolve().parents[1] / "models" / "baseline.toml"
DEFAULT_STUDIES = DEFAULT_MODEL.parent / "studies.toml"


def fmu_from_args(args: argparse.Namespace, folder) -> Path:
    """The FMU a command works on: --fmu as given, else built from --model (default the
    baseline) into folder. Building is the one use of fmu_src the harness makes."""
    if getattr(args, "fmu", None) is not None:
        path = Path(args.fmu)
        if not path.is_file():
            raise UsageError(f"{path}: no such FMU file")
        return path
    from fmu_src.exporter import export
    return Path(export(getattr(args, "model", None) or DEFAULT_MODEL, folder))


def protocol_values(studies: str | Path = DEFAULT_STUDIES,
                    model: Optional[str | Path] = None) -> dict:
    """The FMU values every sweep uses (studies file [protocol.set]), checked over the model."""
    from fmu_src import model_file   # model-file tooling, CLI layer only
    try:
        base = model_file.load_model(model or DEFAULT_MODEL)
        protocol, _ = model_file.load_studies(studies, base=base)
    except model_file.ModelFileError as exc:
        raise UsageError(str(exc)) from None
    except OSError as exc:
        raise UsageError(f"{exc.filename}: {exc.strerror}") from None
    return dict(protocol.overrides)


class UsageError(ValueError):
    """A command-line value that cannot be used; the message says which and why."""


@dataclass(frozen=True)
class Command:
    name: str
    help: str
    configure: Callable[[argparse.ArgumentParser], None]
    run: Callable[[argparse.Namespace], int]


COMMANDS: list[Command] = []


def register(command: Command) -> Command:
    if any(c.name == command.name for c in COMMANDS):
        raise ValueError(f"subcommand {command.name!r} is registered twice")
    COMMANDS.append(command)
    return command


# ---- export -----------------------------------------------------------------------------

def _configure_export(p: argparse.ArgumentParser) -> None:
    p.add_argument("model", metavar="MODEL_TOML", help="model file, e.g. models/baseline.toml")
    p.add_argument("-o", "--out", metavar="DIR", default="out",
                   help="output directory (default: out)")
    p.add_argument("--require", metavar="DIST", action="append", default=[],
                   help="an extra requirement written into the FMU's requirements.txt")


def _run_export(args: argparse.Namespace) -> int:
    # build tooling: the one use of fmu_src from the CLI (the harness never imports it)
    from fmu_src.exporter import export
    started = time.perf_counter()
    path = export(args.model, args.out, extra_requirements=args.require)
    print(f"{path}  ({path.stat().st_size / 1e6:.2f} MB, {time.perf_counter() - started:.1f} s)")
    return 0


# ---- run --------------------------------------------------------------------------------

SUMMARY_SPEEDS = ("w_in", "w_out1", "w_out2")
SUMMARY_FORCES = tuple(f"F_mesh[{i}]" for i in range(1, 5))
SUMMARY_KD = tuple(f"Kd[{i}]" for i in range(1, 5))


def _configure_run(p: argparse.ArgumentParser) -> None:
    p.add_argument("fmu", metavar="FMU", help="the CrossGearTrain.fmu to simulate")
    p.add_argument("--stop-time", metavar="S", type=float, default=None,
                   help="stop time in s (default: the FMU's default experiment)")
    p.add_argument("--step", metavar="H", type=float, default=None,
                   help="communication step in s (default: the FMU's default experiment)")
    p.add_argument("--set", metavar="NAME=VALUE", action="append", default=[],
                   help="a parameter or input start value in SI units (repeatable)")


def parse_assignments(items: Sequence[str], md) -> dict:
    """NAME=VALUE strings -> {name: value} typed and range-checked by the model description."""
    from harness import fmu
    variables = fmu.variables_by_name(md)
    values = {}
    for item in items:
        name, sep, text = item.partition("=")
        name, text = name.strip(), text.strip()
        if not sep or not name or not text:
            raise UsageError(f"--set {item!r}: expected NAME=VALUE")
        var = fmu.lookup(variables, name)
        if not fmu.settable(var):
            raise UsageError(f"--set {name}: is an {var.causality}; only parameters and inputs "
                             "can be set")
        values[name] = fmu.check_value(var, text)
    return values


def _run_run(args: argparse.Namespace) -> int:
    import fmpy
    from harness import fmu
    path = Path(args.fmu)
    if not path.is_file():
        raise UsageError(f"{path}: no such FMU file")
    md = fmu.model_description(path)
    start_values = parse_assignments(args.set, md)
    experiment = md.defaultExperiment
    start = float(experiment.startTime) if experiment and experiment.startTime else 0.0
    stop = args.stop_time if args.stop_time is not None else (
        float(experiment.stopTime) if experiment and experiment.stopTime else start + 1.0)
    step = args.step if args.step is not None else (
        float(experiment.stepSize) if experiment and experiment.stepSize else None)
    if step is not None and not step > 0:
        raise UsageError(f"--step {step:g}: must be positive")
    if not stop > start:
        raise UsageError(f"--stop-time {stop:g}: must be after the start time {start:g} s")
    names = SUMMARY_SPEEDS + SUMMARY_FORCES + SUMMARY_KD
    logged: list = []

    def logger(component, instance, status, category, message):
        text = message.decode("utf-8", "replace") if message else ""
        logged.append((status, text))
        if status >= fmu.WARNING:
            print(f"[{fmu.STATUS[min(status, len(fmu.STATUS) - 1)]}] {text}", file=sys.stderr)

    started = time.perf_counter()
    try:
        result = fmpy.simulate_fmu(str(path), validate=True, start_time=start, stop_time=stop,
                                   step_size=step, output_interval=step,
                                   start_values=start_values, output=list(names),
                                   debug_logging=True, logger=logger, model_description=md)
    except Exception as exc:
        problems = [t for s, t in logged if s >= fmu.WARNING]
        detail = f" (FMU: {problems[-1].splitlines()[-1]})" if problems else ""
        raise RuntimeError(f"{path}: simulation failed: {exc}{detail}") from None
    wall = time.perf_counter() - started
    final = result[-1]
    steps = len(result) - 1
    print(f"{path.name}: t = {start:g} .. {float(final['time']):g} s, {steps} steps of "
          f"{step if step is not None else 'default'} s, wall time {wall:.2f} s")
    print("speeds [rpm]:  " + "  ".join(f"{n} {final[n] * RPM_PER_RAD_S:.3f}"
                                        for n in SUMMARY_SPEEDS))
    print("mesh forces [N]:  " + "  ".join(f"{n} {final[n]:.2f}" for n in SUMMARY_FORCES))
    print("Kd:  " + "  ".join(f"{n} {final[n]:.4f}" for n in SUMMARY_KD))
    return 0


register(Command("export", "build CrossGearTrain.fmu from a model file", _configure_export,
                 _run_export))
register(Command("run", "simulate an FMU with fmpy and print a short summary", _configure_run,
                 _run_run))


# ---- sweep ------------------------------------------------------------------------------

def add_fmu_source(p: argparse.ArgumentParser) -> None:
    """--fmu PATH | --model TOML (default the baseline): what fmu_from_args reads."""
    src = p.add_mutually_exclusive_group()
    src.add_argument("--fmu", metavar="PATH", help="the CrossGearTrain.fmu to run")
    src.add_argument("--model", metavar="TOML",
                     help="a model file: the FMU is built from it into a temporary folder "
                          "(default models/baseline.toml)")


def add_frequency_grid(p: argparse.ArgumentParser) -> None:
    """--fmin, --fmax, --df: the sweep grid of SPEC §6 (`sweep`, `bifurcation`)."""
    from harness import sweep as sw
    p.add_argument("--fmin", metavar="HZ", type=float, default=sw.F_MIN,
                   help=f"lowest mesh frequency (default {sw.F_MIN:g})")
    p.add_argument("--fmax", metavar="HZ", type=float, default=sw.F_MAX,
                   help=f"highest mesh frequency (default {sw.F_MAX:g})")
    p.add_argument("--df", metavar="HZ", type=float, default=sw.DF,
                   help=f"frequency step (default {sw.DF:g})")


def _configure_sweep(p: argparse.ArgumentParser) -> None:
    from harness import sweep as sw
    src = p.add_mutually_exclusive_group(required=True)
    src.add_argument("--fmu", metavar="PATH", help="the CrossGearTrain.fmu to sweep")
    src.add_argument("--model", metavar="TOML",
                     help="a model file: the FMU is built from it into a temporary folder")
    p.add_argument("--set", metavar="NAME=VALUE", action="append", default=[],
                   help="an FMU parameter or input start value in SI units (repeatable)")
    add_frequency_grid(p)
    p.add_argument("--settle", metavar="N", type=int, default=sw.SETTLE,
                   help=f"mesh periods settled at each point (default {sw.SETTLE})")
    p.add_argument("--record", metavar="N", type=int, default=sw.RECORD,
                   help=f"mesh periods recorded at each point (default {sw.RECORD})")
    p.add_argument("--direction", choices=("forward", "backward", "both"), default="both",
                   help="forward (ascending), backward (descending) or both (default)")
    p.add_argument("--workers", metavar="N", type=int, default=1,
                   help="processes, one direction each (default 1: serial)")
    p.add_argument("--no-progress", action="store_true", help="no progress bars")
    p.add_argument("-o", "--out", metavar="CSV", required=True, help="the CSV file to write")


def _run_sweep(args: argparse.Namespace) -> int:
    import tempfile
    from harness import fmu
    from harness import sweep as sw
    if args.settle < 0:
        raise UsageError(f"--settle {args.settle}: must be >= 0")
    if args.record < 1:
        raise UsageError(f"--record {args.record}: must be >= 1")
    if args.workers < 1:
        raise UsageError(f"--workers {args.workers}: must be >= 1")
    try:
        freqs = sw.frequencies(args.fmin, args.fmax, args.df)
    except ValueError as exc:
        raise UsageError(f"--fmin/--fmax/--df: {exc}") from None
    directions = list(sw.DIRECTIONS) if args.direction == "both" else [args.direction]
    with tempfile.TemporaryDirectory(prefix="crossgear-sweep-") as tmp:
        path = fmu_from_args(args, tmp)
        md = fmu.model_description(path)
        given = parse_assignments(args.set, md)
        swept = sorted({"f_mesh", "stats_reset"} & set(given))
        if swept:
            raise UsageError(f"--set {swept[0]}: is driven by the sweep and cannot be set")
        # the study protocol (models/studies.toml [protocol.set]) under the --set values
        start_values = {**protocol_values(model=getattr(args, "model", None)), **given}
        f_var = fmu.lookup(fmu.variables_by_name(md), "f_mesh")
        for f in (freqs[0], freqs[-1]):
            try:
                fmu.check_value(f_var, f)
            except fmu.FMUError as exc:
                raise UsageError(f"--fmin/--fmax: {exc}") from None
        started = time.perf_counter()
        try:
            rows = sw.sweep_directions(path, directions, freqs, args.settle, args.record,
                                       start_values, workers=args.workers,
                                       bar=not args.no_progress)
        except sw.SweepError as exc:
            if exc.rows:
                sw.write_csv(exc.rows, args.out)
                raise RuntimeError(f"{exc} ({len(exc.rows)} rows computed before the failure "
                                   f"written to {args.out})") from None
            raise
    sw.write_csv(rows, args.out)
    print(f"{args.out}: {len(rows)} points ({', '.join(directions)}, {freqs[0]:g}..{freqs[-1]:g}"
          f" Hz), wall time {time.perf_counter() - started:.1f} s")
    return 0


register(Command("sweep", "sweep the mesh frequency forward and/or backward into a CSV",
                 _configure_sweep, _run_sweep))


# ---- subcommands that live in their own modules --------------------------------------------

def _register_module(name: str, module_name: str) -> None:
    """A subcommand whose module exposes HELP, configure(parser) and run(args)."""
    module = importlib.import_module(module_name)
    register(Command(name, module.HELP, module.configure, module.run))


_register_module("verify", "harness.verify_cli")
_register_module("study", "harness.study_cli")
_register_module("powerflow", "harness.powerflow_cli")
_register_module("nonlinear", "harness.nonlinear_cli")
_register_module("bifurcation", "harness.bifurcation_cli")
_register_module("reproduce", "harness.reproduce_cli")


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


if __name__ == "__main__":
    entry()
