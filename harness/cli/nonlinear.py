"""`crossgear nonlinear`: the nonlinear state of operating points (time history, phase
portrait, Poincaré map, spectrum, largest Lyapunov exponent, classification)."""
from __future__ import annotations

import argparse
import time
from dataclasses import replace

from harness import engine
from harness.analysis.poincare import MIN_REPEATS, P_MAX
from harness.cli.common import (CONTINUATION_DRIVEN, Command, UsageError, add_model_options,
                                add_out_dir, fmu_with_settings, optional_path,
                                partial_written)
from harness.experiments import state_point as sp
from harness.output.nonlinear_files import write_nonlinear
from harness.protocol import F_MAX, F_MIN



def configure(p: argparse.ArgumentParser) -> None:
    add_model_options(p)
    p.add_argument("--freq", metavar="HZ", type=float, nargs="+", action="extend",
                   default=[], help="more operating points in Hz, on --branch")
    p.add_argument("--branch", choices=("forward", "backward", "both"), default="both",
                   help="the branch of the --freq points: reached from below (forward), from "
                        "above (backward) or both (default)")
    p.add_argument("--no-default-points", action="store_true",
                   help="leave out the default points (" + ", ".join(
                       f"{f:g} Hz {b}" for f, b in sp.POINTS) + ")")
    p.add_argument("--periods", metavar="N", type=int, default=sp.PERIODS,
                   help=f"mesh periods recorded at a point (default {sp.PERIODS}), "
                        f"{sp.SAMPLES} samples per period")
    p.add_argument("--intervals", metavar="N", type=int, default=sp.INTERVALS,
                   help=f"re-seeded intervals of the Lyapunov estimate (default "
                        f"{sp.INTERVALS})")
    p.add_argument("--no-figures", action="store_true", help="write the JSON only")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    add_out_dir(p)


def points_from_args(args: argparse.Namespace) -> list[tuple[float, str]]:
    branches = sp.BRANCHES if args.branch == "both" else (args.branch,)
    points = [] if args.no_default_points else list(sp.POINTS)
    for f in args.freq:
        if not F_MIN <= f <= F_MAX:
            raise UsageError(f"--freq {f:g}: must lie in [{F_MIN:g}, {F_MAX:g}] "
                             "Hz, the range of the continuation")
        points += [(float(f), b) for b in branches]
    unique = list(dict.fromkeys(points))
    if not unique:
        raise UsageError("no operating points: give --freq or drop --no-default-points")
    return unique


def _row(p: sp.StatePoint) -> str:
    kind = p.kind + (f" {p.period}" if p.kind == "periodic" else "")
    peaks = ", ".join(f"{h:.0f}" for h in p.spectrum_peaks_hz[:3])
    lam, err = p.lyapunov_per_s, p.lyapunov_spread
    return (f"{p.f_mesh:7g} Hz {p.branch:8s} {kind:15s} λ = {lam:8.2f} ± {err:5.2f} 1/s "
            f"({p.lyapunov_per_period:+.4f}/period)  Poincaré spread {p.poincare_spread:.2e}"
            f"  peaks [Hz] {peaks}")


def _check(args: argparse.Namespace) -> None:
    if args.periods < MIN_REPEATS * P_MAX + 1:
        raise UsageError(f"--periods {args.periods}: must be >= {MIN_REPEATS * P_MAX + 1} "
                         f"(period {P_MAX} seen {MIN_REPEATS} times)")
    if args.intervals < 2:
        raise UsageError(f"--intervals {args.intervals}: must be >= 2 (an error estimate "
                         "needs two)")


def run(args: argparse.Namespace) -> int:
    _check(args)
    points = points_from_args(args)
    started = time.perf_counter()
    with fmu_with_settings(args, CONTINUATION_DRIVEN) as (path, values):
        try:
            result = sp.state_points(path, points, periods=args.periods, start_values=values,
                                     lyapunov_options={"intervals": args.intervals},
                                     progress=not args.no_progress)
        except engine.PartialResult as exc:
            if exc.done:
                target = write_nonlinear(sp.NonlinearResult(tuple(exc.done)), args.out,
                                         figures=False)
                raise partial_written(exc, len(exc.done), target) from None
            raise
    settings = {"points": [list(p) for p in points], "periods": args.periods,
                "intervals": args.intervals, "start_values": values,
                "fmu": optional_path(args.fmu), "model": optional_path(args.model),
                "studies": args.studies}
    target = write_nonlinear(replace(result, settings=settings), args.out,
                             figures=not args.no_figures)
    for p in result.points:
        print(_row(p))
    print(f"{target}: {len(result.points)} points, wall time "
          f"{time.perf_counter() - started:.1f} s")
    return 0


COMMAND = Command("nonlinear", "nonlinear state of operating points: time history, phase "
                  "portrait, Poincaré map, spectrum, largest Lyapunov exponent, "
                  "classification", configure, run)
