"""`crossgear nonlinear`: the nonlinear state of operating points (issue 5).

    crossgear nonlinear -o out/nonlinear          # 550 Hz forward, 1650 Hz forward and backward
    crossgear nonlinear --freq 2000 --branch backward --periods 400 -o out/nonlinear
    crossgear nonlinear --no-default-points --freq 2730 --branch forward -o out

Exposes HELP, configure(parser) and run(args) -> exit code for harness/cli.py's COMMANDS
table. Writes DIR/nonlinear.json and four figures per point (harness/state_point.py
write_nonlinear). The FMU comes from --fmu or is built from --model (default
models/baseline.toml) by harness.cli.fmu_from_args; the FMU start values are the study
protocol's (models/studies.toml [protocol.set], read with fmu_src.model_file as `crossgear
study` reads it: file tooling in the CLI layer only) plus --set.
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path
from typing import Optional, Sequence

from harness import state_point as sp

ROOT = Path(__file__).resolve().parents[1]
DEFAULT_STUDIES = ROOT / "models" / "studies.toml"
DEFAULT_MODEL = ROOT / "models" / "baseline.toml"
DRIVEN = ("f_mesh", "stats_reset", "mesh_phase_source")   # set by the continuation
HELP = ("nonlinear state of operating points: time history, phase portrait, Poincaré map, "
        "spectrum, largest Lyapunov exponent, classification")


def add_source_options(p: argparse.ArgumentParser) -> None:
    """--fmu | --model, --studies, --set: shared with `crossgear bifurcation`."""
    from harness.cli import add_fmu_source
    add_fmu_source(p)
    p.add_argument("--studies", metavar="TOML", default=str(DEFAULT_STUDIES),
                   help="the studies file whose [protocol.set] gives the sweep's FMU values "
                        "(default models/studies.toml)")
    p.add_argument("--set", metavar="NAME=VALUE", action="append", default=[],
                   help="an FMU parameter or input start value in SI units (repeatable)")


def start_values(args: argparse.Namespace, fmu_path: Path) -> dict:
    """Protocol values, then --set (checked by the FMU's model description)."""
    from harness import fmu
    from harness.cli import UsageError, parse_assignments
    given = parse_assignments(args.set, fmu.model_description(fmu_path))
    driven = sorted(set(DRIVEN) & set(given))
    if driven:
        raise UsageError(f"--set {driven[0]}: is driven by the continuation and cannot be set")
    from harness.cli import protocol_values
    return {**protocol_values(args.studies, args.model), **given}


def configure(p: argparse.ArgumentParser) -> None:
    add_source_options(p)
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
    p.add_argument("-o", "--out", metavar="DIR", default="out",
                   help="output directory (default: out)")


def points_from_args(args: argparse.Namespace) -> list[tuple[float, str]]:
    from harness.cli import UsageError
    branches = sp.BRANCHES if args.branch == "both" else (args.branch,)
    points = [] if args.no_default_points else list(sp.POINTS)
    for f in args.freq:
        if not sp.pf.F_MIN <= f <= sp.pf.F_MAX:
            raise UsageError(f"--freq {f:g}: must lie in [{sp.pf.F_MIN:g}, {sp.pf.F_MAX:g}] "
                             "Hz, the range of the continuation")
        points += [(float(f), b) for b in branches]
    unique = list(dict.fromkeys(points))
    if not unique:
        raise UsageError("no operating points: give --freq or drop --no-default-points")
    return unique


def _row(p: dict) -> str:
    kind = p["kind"] + (f" {p['period']}" if p["kind"] == "periodic" else "")
    peaks = ", ".join(f"{h:.0f}" for h in p["spectrum_peaks_hz"][:3])
    lam, err = p["lyapunov_per_s"], p["lyapunov_spread"]
    return (f"{p['f_mesh']:7g} Hz {p['branch']:8s} {kind:15s} λ = {lam:8.2f} ± {err:5.2f} 1/s "
            f"({p['lyapunov_per_period']:+.4f}/period)  Poincaré spread {p['poincare_spread']:.2e}"
            f"  peaks [Hz] {peaks}")


def run(args: argparse.Namespace) -> int:
    import tempfile
    from harness.cli import UsageError, fmu_from_args
    if args.periods < sp.pc.MIN_REPEATS * sp.pc.P_MAX + 1:
        raise UsageError(f"--periods {args.periods}: must be >= "
                         f"{sp.pc.MIN_REPEATS * sp.pc.P_MAX + 1} (period {sp.pc.P_MAX} "
                         f"seen {sp.pc.MIN_REPEATS} times)")
    if args.intervals < 2:
        raise UsageError(f"--intervals {args.intervals}: must be >= 2 (an error estimate "
                         "needs two)")
    points = points_from_args(args)
    started = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="crossgear-nonlinear-") as tmp:
        path = fmu_from_args(args, tmp)
        values = start_values(args, path)
        try:
            result = sp.state_points(path, points, periods=args.periods, start_values=values,
                                     lyapunov_options={"intervals": args.intervals},
                                     progress=not args.no_progress)
        except sp.StatePointError as exc:
            if exc.points:
                sp.write_nonlinear(exc.points, args.out, figures=False)
                raise RuntimeError(f"{exc} ({len(exc.points)} points computed before the "
                                   f"failure written to {Path(args.out) / 'nonlinear.json'})"
                                   ) from None
            raise
    settings = {"points": [list(p) for p in points], "periods": args.periods,
                "intervals": args.intervals, "start_values": values,
                "fmu": str(args.fmu) if args.fmu else None,
                "model": str(args.model) if args.model else None, "studies": args.studies}
    target = sp.write_nonlinear(result, args.out, settings, figures=not args.no_figures)
    for p in result:
        print(_row(p))
    print(f"{target}: {len(result)} points, wall time {time.perf_counter() - started:.1f} s")
    return 0


def main(argv: Optional[Sequence[str]] = None) -> int:
    """`crossgear nonlinear ...` by itself (same errors and exit codes as the crossgear CLI)."""
    from harness.cli import main as crossgear
    return crossgear(["nonlinear", *(sys.argv[1:] if argv is None else argv)])


if __name__ == "__main__":
    sys.exit(main())
