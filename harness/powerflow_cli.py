"""`crossgear powerflow`: power flow at operating points on both branches (SPEC §7).

    crossgear powerflow -o out                              # 550 and 1650 Hz, 1000 periods
    crossgear powerflow --freq 1650 --periods 200 --fmu build/CrossGearTrain.fmu -o out

Exposes HELP, configure(parser) and run(args) -> exit code for harness/cli.py's COMMANDS
table. Writes DIR/powerflow.json and three figures per point and branch
(DIR/powerflow_<f>Hz_<branch>_{forces,power,modes}.png). The FMU comes from --fmu or is built
from --model (default models/baseline.toml) by harness.cli.fmu_from_args.
"""
from __future__ import annotations

import argparse
import time
from pathlib import Path

from harness import powerflow as pf

HELP = "power flow (Kd, contact modes, path powers) at operating points on both branches"


def configure(p: argparse.ArgumentParser) -> None:
    from harness.cli import add_fmu_source
    add_fmu_source(p)
    p.add_argument("--freq", metavar="HZ", type=float, nargs="+", action="extend",
                   default=None, help="operating points in Hz (default: "
                   + " ".join(f"{f:g}" for f in pf.FREQS) + ")")
    p.add_argument("--periods", metavar="N", type=int, default=pf.PERIODS,
                   help=f"mesh periods recorded at a point (default {pf.PERIODS}), sampled "
                        f"{pf.SAMPLES_PER_PERIOD} times per mesh period")
    p.add_argument("--settle", metavar="N", type=int, default=pf.SETTLE,
                   help=f"mesh periods settled at every continuation point and before the "
                        f"window (default {pf.SETTLE})")
    p.add_argument("--df", metavar="HZ", type=float, default=pf.DF,
                   help=f"continuation step of both branches (default {pf.DF:g})")
    p.add_argument("--coarse-df", metavar="HZ", type=float, default=None,
                   help="forward branch only: a larger continuation step below the lowest "
                        "point (default: --df)")
    p.add_argument("--set", metavar="NAME=VALUE", action="append", default=[],
                   help="an FMU parameter or input start value in SI units (repeatable)")
    p.add_argument("--no-figures", action="store_true", help="write the JSON only")
    p.add_argument("-o", "--out", metavar="DIR", default="out",
                   help="output directory (default: out)")


def _fmt(value) -> str:
    return "n/a" if value is None else f"{value:.4f}"


def run(args: argparse.Namespace) -> int:
    import tempfile
    from harness import fmu
    from harness.cli import UsageError, fmu_from_args, parse_assignments, protocol_values
    freqs = args.freq if args.freq else list(pf.FREQS)
    if args.periods < 1:
        raise UsageError(f"--periods {args.periods}: must be >= 1")
    if args.settle < 0:
        raise UsageError(f"--settle {args.settle}: must be >= 0")
    for opt, step in (("--df", args.df), ("--coarse-df", args.coarse_df)):
        if step is not None and not step > 0:
            raise UsageError(f"{opt} {step:g}: must be positive")
    for f in freqs:
        if not pf.F_MIN <= f <= pf.F_MAX:
            raise UsageError(f"--freq {f:g}: must lie in [{pf.F_MIN:g}, {pf.F_MAX:g}] Hz, "
                             "the range of the continuation")
    out = Path(args.out)
    started = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="crossgear-powerflow-") as tmp:
        path = fmu_from_args(args, tmp)
        md = fmu.model_description(path)
        given = parse_assignments(args.set, md)
        driven = sorted({"f_mesh", "stats_reset", "mesh_phase_source"} & set(given))
        if driven:
            raise UsageError(f"--set {driven[0]}: is driven by the continuation and cannot "
                             "be set")
        # the study protocol (prescribed mesh phase, symmetry-breaking imperfection) first
        start_values = {**protocol_values(model=args.model), **given}
        try:
            points = pf.powerflow(path, freqs, args.periods, args.settle, args.df,
                                  args.coarse_df, start_values)
        except pf.PowerFlowError as exc:
            if exc.points:
                pf.write_json(exc.points, out / "powerflow.json")
                raise RuntimeError(f"{exc} ({len(exc.points)} points computed before the "
                                   f"failure written to {out / 'powerflow.json'})") from None
            raise
    if not args.no_figures:
        pf.figures(points, out)
    settings = {"freqs": sorted(set(freqs)), "periods": args.periods, "settle": args.settle,
                "df": args.df, "coarse_df": args.coarse_df, "f_start_forward": pf.F_MIN,
                "f_start_backward": pf.F_MAX, "samples_per_period": pf.SAMPLES_PER_PERIOD,
                "set": start_values, "fmu": str(args.fmu) if args.fmu else None,
                "model": str(args.model) if args.model else None}
    target = pf.write_json(points, out / "powerflow.json", settings)
    for p in points:
        kd = " ".join(f"{k:.3f}" for k in p["Kd"])
        modes = " ".join(f"{m:.3f}" for m in p["mode_frac"])
        print(f"{p['f_mesh']:7g} Hz {p['branch']:8s} Kd {kd}  mode_frac {modes}  "
              f"Pout1/Pout2 {_fmt(p['power_balance']['out1_over_out2'])}")
    print(f"{target}: {len(points)} points, wall time {time.perf_counter() - started:.1f} s")
    return 0


def main(argv=None) -> int:
    """Run the subcommand on its own (tests, `python -m harness.powerflow_cli`)."""
    import sys
    parser = argparse.ArgumentParser(prog="crossgear powerflow", description=HELP)
    parser.add_argument("--traceback", action="store_true")
    configure(parser)
    args = parser.parse_args(argv)
    try:
        return run(args)
    except Exception as exc:
        if args.traceback:
            raise
        print(f"crossgear powerflow: error: {' '.join(str(exc).split())}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    raise SystemExit(main())
