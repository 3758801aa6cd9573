"""`crossgear run FMU`: simulate with fmpy (validation on) and print speeds, forces and Kd."""
from __future__ import annotations

import argparse
import math
import sys
import tempfile
import time
from pathlib import Path

import fmpy

from harness import fmi
from harness.cli.common import (Command, UsageError, add_backend, add_settings, fmu_from_args,
                                settings_from_args)

RPM_PER_RAD_S = 60.0 / (2.0 * math.pi)

SUMMARY_SPEEDS = ("w_in", "w_out1", "w_out2")
SUMMARY_FORCES = tuple(f"F_mesh[{i}]" for i in range(1, 5))
SUMMARY_KD = tuple(f"Kd[{i}]" for i in range(1, 5))


def configure(p: argparse.ArgumentParser) -> None:
    p.add_argument("fmu", metavar="FMU", nargs="?", default=None,
                   help="the CrossGearTrain.fmu to simulate (default: built from --model)")
    p.add_argument("--model", metavar="TOML", default=None,
                   help="without FMU: the model file to build it from (default "
                        "models/baseline.toml)")
    add_backend(p)
    p.add_argument("--stop-time", metavar="S", type=float, default=None,
                   help="stop time in s (default: the FMU's default experiment)")
    p.add_argument("--step", metavar="H", type=float, default=None,
                   help="communication step in s (default: the FMU's default experiment)")
    add_settings(p)


def run(args: argparse.Namespace) -> int:
    if args.fmu is not None and args.model is not None:
        raise UsageError("give an FMU or --model, not both")
    with tempfile.TemporaryDirectory(prefix="crossgear-run-") as tmp:
        return _simulate(args, fmu_from_args(args, tmp))


def _simulate(args: argparse.Namespace, path: Path) -> int:
    md = fmi.model_description(path)
    start_values = settings_from_args(args, path)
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
        if status >= fmi.WARNING:
            print(f"[{fmi.STATUS[min(status, len(fmi.STATUS) - 1)]}] {text}", file=sys.stderr)

    started = time.perf_counter()
    try:
        result = fmpy.simulate_fmu(str(path), validate=True, start_time=start, stop_time=stop,
                                   step_size=step, output_interval=step,
                                   start_values=start_values, output=list(names),
                                   debug_logging=True, logger=logger, model_description=md)
    except Exception as exc:
        problems = [t for s, t in logged if s >= fmi.WARNING]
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


COMMAND = Command("run", "simulate an FMU with fmpy and print a short summary", configure,
                  run)
