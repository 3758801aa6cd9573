"""`crossgear cosim`: the drivetrain co-simulation example under fmpy, libcosim or ecos.

One system file (default models/drivetrain/system.toml) is written as an SSP 1.0 package and an
OSP system structure into DIR/system/; the chosen master reads its file and runs each scenario.
DIR/cosim.csv has one row per scenario and statistics window; DIR/cosim.json the runs' wall
time per simulated second and separation bands; DIR/cosim_time.png and
DIR/cosim_envelope.png the figures; DIR/results.md the numbers docs/cosim.md cites
(harness/results_docs/cosim.py).
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from harness.build import DEFAULT_IMPLEMENTATION, IMPLEMENTATIONS
from harness.cli.common import Command, UsageError, add_backend
from harness.cosim import master_threads
from harness.cosim.availability import master_problem
from harness.cosim.recording import MASTERS
from harness.cosim.ssp import SspError
from harness.cosim.system import SystemDescriptionError
from harness.experiments.cosim import DEFAULT_SYSTEM, SCENARIOS, prepare, run_prepared
from harness import fmi
from harness.fmi import FMUError
from harness.output import cosim_files, cosim_plots
from harness.output.sweep_csv import read_csv as read_sweep_csv
from harness.progress import counter_bar
from harness.results_docs.cosim import write_cosim_results

DEFAULT_SCENARIOS = ("runup", "coastdown")


def configure(p: argparse.ArgumentParser) -> None:
    p.add_argument("system", nargs="?", default=str(DEFAULT_SYSTEM), metavar="SYSTEM",
                   help="system file (default models/drivetrain/system.toml)")
    p.add_argument("--master", choices=MASTERS, default="fmpy",
                   help="co-simulation master: our fmpy loop (reads the .ssp), libcosim "
                        "through libcosimpy (reads the OSP system structure), ecos through "
                        "ecospy (reads the .ssp); default fmpy")
    p.add_argument("--components", choices=IMPLEMENTATIONS, default=DEFAULT_IMPLEMENTATION,
                   help="the governor, fan and clock FMUs: compiled C (built with gcc) or "
                        "python (pythonfmu); the same model descriptions and numbers to "
                        f"rounding; default {DEFAULT_IMPLEMENTATION}")
    add_backend(p)
    p.add_argument("--master-threads", choices=master_threads.CHOICES,
                   default=master_threads.DEFAULT,
                   help="where libcosim and ecos call the FMUs: on the calling thread, or on "
                        "their worker pools (their own default; slower for FMUs this small, "
                        "see docs/cosim.md); default calling")
    p.add_argument("--scenario", action="append", metavar="NAME",
                   help=f"a scenario of the system file ({', '.join(SCENARIOS)} in the "
                        "drivetrain); repeatable; default: runup and coastdown")
    p.add_argument("--step", type=float, metavar="S",
                   help="communication step [s] (default: the system file's, 1e-4)")
    p.add_argument("--window", type=float, metavar="S",
                   help="statistics window [s], a whole number of steps (default: the "
                        "system file's, 5e-3)")
    p.add_argument("--set", action="append", default=[], metavar="COMPONENT.NAME=VALUE",
                   dest="settings",
                   help="a component value as in the system file's `set` "
                        "(governor.Kp=30, fan1.K=6e-4, gear.b_mm=0.08); repeatable")
    p.add_argument("--sweep", metavar="CSV",
                   help="a `crossgear sweep` CSV whose points (separation share of mesh 1, "
                        "forward and backward) are drawn over the envelope figure")
    p.add_argument("--no-figures", action="store_true", help="the CSV and JSON only")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("-o", "--out", metavar="DIR", required=True, help="output directory")


def gear_build(fmus: dict) -> str:
    """How the system's CrossGearTrain FMU was built: "native" (no execution tool needed) or
    "pythonfmu" (harness.build.build_fmu may fall back to it without gcc)."""
    for path in fmus.values():
        md = fmi.model_description(path)
        if md.modelName == "CrossGearTrain":
            return "pythonfmu" if md.coSimulation.needsExecutionTool else "native"
    return "no"


def run(args: argparse.Namespace) -> int:
    for name in ("step", "window"):
        value = getattr(args, name)
        if value is not None and not value > 0:
            raise UsageError(f"--{name} {value!r}: must be a positive number of seconds")
    try:                    # before any FMU is built
        master_threads.check_choice(args.master_threads, args.master)
    except ValueError as exc:
        raise UsageError(f"--master-threads: {exc}") from None
    problem = master_problem(args.master)
    if problem:
        raise UsageError(f"--master {args.master}: {problem}")
    sweep_rows = _sweep_rows(args.sweep) if args.sweep else None     # before the runs
    out = Path(args.out)
    results, failed = [], None
    for scenario in args.scenario or DEFAULT_SCENARIOS:
        try:
            prepared = prepare(args.system, scenario, out, args.settings, args.step,
                               args.window, fmus=prepared.fmus if results else None,
                               implementation=args.components, backend=args.backend)
        except (SystemDescriptionError, SspError, OSError) as exc:
            raise UsageError(str(exc)) from None
        system = prepared.system
        windows = system.steps // round(system.window / system.step)
        bar = counter_bar(not args.no_progress, f"{scenario} ({args.master})", windows)
        try:
            result = run_prepared(prepared, args.master,
                                  lambda done, total: bar.update(1), args.master_threads)
        except FMUError as exc:
            # a run that fails (an FMU refuses a diverging value, a step it cannot take) is
            # a failed result, not a usage error: what finished is still written
            failed = f"{scenario} under {args.master} failed: {' '.join(str(exc).split())}"
            break
        finally:
            bar.close()
        results.append(result)
        print(f"{scenario} ({args.master}, {gear_build(prepared.fmus)} gear, "
              f"{args.components} components): "
              f"{system.duration:g} s simulated in "
              f"{result.timing.total:.1f} s wall, {result.wall_per_simulated_second:.3f} s "
              f"per simulated second (step {system.step:g} s, {windows} windows; FMUs called "
              f"on {result.timing.threads})")
    if not results:
        print(f"crossgear cosim: {failed}", file=sys.stderr)
        return 1
    csv_path = cosim_files.write_csv(results, out / "cosim.csv")
    run_info = {"system_file": args.system, "master": args.master,
                "components": args.components, "gear": gear_build(prepared.fmus),
                "master_threads": args.master_threads, "ssp": str(prepared.ssp),
                "osp": str(prepared.osp)}
    cosim_files.write_json(results, out / "cosim.json", run_info)
    if not args.no_figures:
        cosim_plots.time_figure(results, out / "cosim_time.png")
        cosim_plots.envelope_figure(results, out / "cosim_envelope.png",
                                    _sweep_points(sweep_rows) if sweep_rows else None)
    doc = write_cosim_results(results, out, getattr(args, "argv", ["cosim"]), run_info,
                              sweep_rows, args.sweep)
    print(f"{csv_path}: {sum(r.rows.shape[0] for r in results)} windows; "
          f"{out / 'cosim.json'}, {doc}")
    if failed:
        print(f"crossgear cosim: {failed} (the scenarios before it are written)",
              file=sys.stderr)
        return 1
    return 0


def _sweep_rows(path: str) -> list:
    try:
        return read_sweep_csv(path)
    except (OSError, KeyError, ValueError) as exc:
        raise UsageError(f"--sweep {path}: not a readable sweep CSV ({exc})") from None


def _sweep_points(rows: list) -> dict:
    out = {}
    for direction in ("forward", "backward"):
        chosen = [r for r in rows if r["direction"] == direction]
        if chosen:
            out[direction] = {c: np.array([r[c] for r in chosen]) for c in ("f_mesh", "sep1")}
    return out


COMMAND = Command("cosim", "the drivetrain co-simulation example (governor, gearbox, two fans) "
                           "under fmpy, libcosim or ecos, from one system description",
                  configure, run)
