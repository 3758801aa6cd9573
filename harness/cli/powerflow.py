"""`crossgear powerflow`: Kd, contact modes, mesh forces and path powers at operating points
(docs/model.md §7), each reached from below (forward branch) and from above (backward)."""
from __future__ import annotations

import argparse
import time
from dataclasses import replace
from pathlib import Path

from harness import engine
from harness.cli.common import (CONTINUATION_DRIVEN, Command, UsageError, add_fmu_source,
                                add_out_dir, add_settings, at_least, fmu_with_settings,
                                optional_path, partial_written)
from harness.experiments import powerflow as pf
from harness.output import powerflow_files
from harness.protocol import DF, F_MAX, F_MIN, SETTLE



def configure(p: argparse.ArgumentParser) -> None:
    add_fmu_source(p)
    p.add_argument("--freq", metavar="HZ", type=float, nargs="+", action="extend",
                   default=None, help="operating points in Hz (default: "
                   + " ".join(f"{f:g}" for f in pf.FREQS) + ")")
    p.add_argument("--periods", metavar="N", type=int, default=pf.PERIODS,
                   help=f"mesh periods recorded at a point (default {pf.PERIODS}), sampled "
                        f"{pf.SAMPLES_PER_PERIOD} times per mesh period")
    p.add_argument("--settle", metavar="N", type=int, default=SETTLE,
                   help=f"mesh periods settled at every continuation point and before the "
                        f"window (default {SETTLE})")
    p.add_argument("--df", metavar="HZ", type=float, default=DF,
                   help=f"continuation step of both branches (default {DF:g})")
    p.add_argument("--coarse-df", metavar="HZ", type=float, default=None,
                   help="forward branch only: a larger continuation step below the lowest "
                        "point (default: --df)")
    add_settings(p)
    p.add_argument("--no-figures", action="store_true", help="write the JSON only")
    add_out_dir(p)


def _fmt(value) -> str:
    return "n/a" if value is None else f"{value:.4f}"


def _check(args: argparse.Namespace, freqs) -> None:
    at_least("--periods", args.periods, 1)
    at_least("--settle", args.settle, 0)
    for opt, step in (("--df", args.df), ("--coarse-df", args.coarse_df)):
        if step is not None and not step > 0:
            raise UsageError(f"{opt} {step:g}: must be positive")
    for f in freqs:
        if not F_MIN <= f <= F_MAX:
            raise UsageError(f"--freq {f:g}: must lie in [{F_MIN:g}, {F_MAX:g}] Hz, "
                             "the range of the continuation")


def run(args: argparse.Namespace) -> int:
    freqs = args.freq if args.freq else list(pf.FREQS)
    _check(args, freqs)
    out = Path(args.out)
    started = time.perf_counter()
    with fmu_with_settings(args, CONTINUATION_DRIVEN) as (path, start_values):
        try:
            result = pf.powerflow(path, freqs, args.periods, args.settle, args.df,
                                  args.coarse_df, start_values)
        except engine.PartialResult as exc:
            if exc.done:
                powerflow_files.write_json(pf.PowerflowResult(tuple(exc.done)),
                                           out / "powerflow.json")
                raise partial_written(exc, len(exc.done), out / "powerflow.json") from None
            raise
    if not args.no_figures:
        result = powerflow_files.with_figures(result, out)
    settings = {"freqs": sorted(set(freqs)), "periods": args.periods, "settle": args.settle,
                "df": args.df, "coarse_df": args.coarse_df, "f_start_forward": F_MIN,
                "f_start_backward": F_MAX, "samples_per_period": pf.SAMPLES_PER_PERIOD,
                "set": start_values, "fmu": optional_path(args.fmu),
                "model": optional_path(args.model)}
    target = powerflow_files.write_json(replace(result, settings=settings),
                                        out / "powerflow.json")
    for p in result.points:
        kd = " ".join(f"{k:.3f}" for k in p.Kd)
        modes = " ".join(f"{m:.3f}" for m in p.mode_frac)
        print(f"{p.f_mesh:7g} Hz {p.branch:8s} Kd {kd}  mode_frac {modes}  "
              f"Pout1/Pout2 {_fmt(p.power_balance['out1_over_out2'])}")
    print(f"{target}: {len(result.points)} points, wall time "
          f"{time.perf_counter() - started:.1f} s")
    return 0


COMMAND = Command("powerflow", "power flow (Kd, contact modes, path powers) at operating "
                  "points on both branches", configure, run)
