"""How reproducible are the window statistics of a chaotic point? (FMU only, a few seconds.)

The numbers behind verify --full's chaotic rules (harness/verification/full.py: CHAOTIC_BLOCK,
N_CHAOTIC_RUNS, forward_chaotic_point): sweep the FMU to a point (default protocol,
settle 200 + record 100 per point), then run it R times from that state, run k perturbed by
a tau_load1 pulse of 1e-6 x k, for W periods in blocks of 20, and print per window length the
spread (max - min) / mean across the runs of Kd as the window maximum and as the mean of
100-period values, and sep_frac[1] per run.

    python benchmarks/chaotic_statistics.py --case backlash:3 --direction forward --freq 1750
"""
from __future__ import annotations

import argparse
import os

import numpy as np

from harness import engine, fmi
from harness.protocol import RECORD, SETTLE, frequencies, protocol_set, study_case
from harness.verification import fmu_runs
from harness.verification.problem import make_problem

BLOCK = 20          # periods per statistics block; 100-period values are maxima of 5 blocks


def runs(path: str, values: dict, direction: str, f_point: float, window: int, burn: int,
         n_runs: int) -> np.ndarray:
    """(runs, blocks, 5): Kd[1..4] and sep_frac[1] of each block of each run."""
    with fmi.extracted(path) as folder:
        md = fmi.model_description(folder)
        pb = make_problem(folder, md, values)
        grid = frequencies()
        fs = ([f for f in grid if f <= f_point + 1e-9] if direction == "forward"
              else [f for f in reversed(grid) if f >= f_point - 1e-9])
        with fmi.instance(folder, pb.start({"f_mesh": fs[0]}), model_description_=md,
                          echo=None) as inst:
            for _ in fmu_runs.points(inst, fs, SETTLE, RECORD):
                pass
            saved = engine.save_state(inst)
        names = [f"Kd[{i}]" for i in range(1, 5)] + ["sep_frac[1]"]
        out = []
        for k in range(n_runs):
            with fmu_runs.restored(pb, f_point, saved) as inst:
                if k:
                    fmu_runs.pulse(pb, inst, f_point, k)
                if burn:
                    fmi.do_step(inst, burn / f_point)
                blocks = []
                for _ in range(window // BLOCK):
                    fmi.set_values(inst, {"stats_reset": True})
                    fmi.do_step(inst, BLOCK / f_point)
                    blocks.append(list(fmi.get_values(inst, names).values()))
                out.append(blocks)
    return np.asarray(out)


def spread(x: np.ndarray) -> np.ndarray:
    """(max - min) / mean over axis 0."""
    return (x.max(axis=0) - x.min(axis=0)) / x.mean(axis=0)


def report(a: np.ndarray) -> None:
    n_runs = a.shape[0]
    for w in (2000, 5000, 10000, 20000):
        nb = w // BLOCK
        if nb > a.shape[1]:
            break
        kd = a[:, :nb, :4]
        window_max = kd.max(axis=1)
        mean_100 = kd.reshape(n_runs, nb // 5, 5, 4).max(axis=2).mean(axis=1)
        sep = a[:, :nb, 4].mean(axis=1)
        print(f"W = {w:5d}: Kd spread, window maximum "
              + " ".join(f"{s:.3f}" for s in spread(window_max))
              + "; mean of 100-period values " + " ".join(f"{s:.3f}" for s in spread(mean_100))
              + "; sep_frac[1] per run " + " ".join(f"{s:.3f}" for s in sep))


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--fmu", default="build/CrossGearTrain.fmu")
    p.add_argument("--case", help="STUDY:N of models/studies.toml (default: the baseline)")
    p.add_argument("--direction", choices=("forward", "backward"), default="backward")
    p.add_argument("--freq", type=float, default=1650.0)
    p.add_argument("--window", type=int, default=10000, help="periods (default 10000)")
    p.add_argument("--burn", type=int, default=0, help="periods run before the window")
    p.add_argument("--runs", type=int, default=8)
    args = p.parse_args()
    values = {**protocol_set(), **(study_case(args.case) if args.case else {})}
    a = runs(args.fmu, values, args.direction, args.freq, args.window, args.burn, args.runs)
    print(f"{args.case or 'baseline'}, {args.direction} sweep to {args.freq:g} Hz, "
          f"{args.runs} runs 1e-6 apart, burn-in {args.burn} periods:")
    report(a)


if __name__ == "__main__":
    main()
    os._exit(0)     # pythonfmu leaves the heap damaged at exit (tests/conftest.py)
