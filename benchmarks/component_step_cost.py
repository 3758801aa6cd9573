"""Cost of the component FMUs (PIGovernor, FanLoad, WindowClock) under fmpy.

Builds the three FMUs (timing each build), then per FMU, through fmpy's FMU2Slave directly:
  - a bare doStep,
  - setReal of the input + doStep + getReal of the outputs (what a co-simulation loop does),
and the same for FanLoad with fan inertia (J = 0.05: RK4 substeps inside each step).

Run: python benchmarks/component_step_cost.py [--steps N] [--components python|compiled]
(default 20000 steps of 1e-4 s, the pythonfmu builds; fmpy's Python wrapper around each call
is then most of what a compiled build's numbers measure)
Ends with os._exit: pythonfmu 0.7's teardown can corrupt the heap at exit.
"""
from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from fmpy import extract, read_model_description                     # noqa: E402
from fmpy.fmi2 import FMU2Slave                                      # noqa: E402

from harness.build import build_component                           # noqa: E402

H = 1e-4
CASES = [("governor", {}, "w_meas", ["tau", "w_set", "w_error"]),
         ("fan", {}, "w", ["tau", "w_fan", "P"]),
         ("fan", {"J": 0.05}, "w", ["tau", "w_fan", "P"]),
         ("clock", {}, None, [])]


def slave_of(path: Path, start: dict):
    md = read_model_description(str(path))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    slave = FMU2Slave(guid=md.guid, unzipDirectory=extract(str(path)),
                      modelIdentifier=md.coSimulation.modelIdentifier, instanceName="bench")
    slave.instantiate(loggingOn=False)
    slave.setupExperiment(startTime=0.0)
    for name, value in start.items():
        slave.setReal([vr[name]], [value])
    slave.enterInitializationMode()
    slave.exitInitializationMode()
    return slave, vr


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=20000)
    parser.add_argument("--components", choices=("python", "compiled"), default="python")
    args = parser.parse_args()
    n = args.steps
    with tempfile.TemporaryDirectory() as tmp:
        built = {}
        for name in ("governor", "fan", "clock"):
            t0 = time.perf_counter()
            built[name] = build_component(name, Path(tmp) / name,
                                          implementation=args.components)
            print(f"build {built[name].name}: {time.perf_counter() - t0:.2f} s")
        for name, start, input_, outputs in CASES:
            label = built[name].stem + (f" {start}" if start else "")
            slave, vr = slave_of(built[name], start)
            t0 = time.perf_counter()
            for k in range(n):
                slave.doStep(k * H, H)
            bare = (time.perf_counter() - t0) / n
            out_vrs = [vr[o] for o in outputs]
            slave2, _ = slave_of(built[name], start)
            clock_vrs = [vr["reset"]] if name == "clock" else []
            t0 = time.perf_counter()
            for k in range(n):
                if input_:
                    slave2.setReal([vr[input_]], [30.0 + 1e-3 * k])
                slave2.doStep(k * H, H)
                if out_vrs:
                    slave2.getReal(out_vrs)
                if clock_vrs:
                    slave2.getBoolean(clock_vrs)
            loop = (time.perf_counter() - t0) / n
            print(f"{label}: doStep {bare * 1e6:.1f} us, set + doStep + get {loop * 1e6:.1f} us")
    sys.stdout.flush()
    os._exit(0)


if __name__ == "__main__":
    main()
