"""Two versions of the compiled core side by side: speed per mesh period and agreement.

The machine is shared (2 cores, load often 3-5), so wall-clock times of one run mean little.
This script measures what a shared machine still shows reliably:
  - the deterministic counts (accepted and rejected steps, events, right-hand sides), which
    say whether a change altered the numerics at all;
  - the CPU time of this thread (time.thread_time: the time the thread was descheduled does
    not count), best of N repeats, the two cores interleaved in one process and their order
    swapped every repeat, so a busy moment hits both alike; reported with the spread of the
    per-repeat ratio;
  - every output of both cores on the same workload: identical bits, or the largest
    relative difference.

The workload is a slice of the baseline sweep of docs/model.md §6: prescribed mesh phase, f_mesh from
200 to 3000 Hz every 200 Hz, each point continued from the last, 200 mesh periods settled and
100 recorded (statistics reset in between), forward. Optionally (--rotation) also 0.05 s in
rotation mode from the default start, where the pinion's own angle drives the stiffness.

Both cores are loaded through fmu_src.core_loader (content-addressed, so the two versions
coexist in one process under different package names). The baseline is a directory, or a git
revision whose fmu_src/crossgear_core is read with `git archive` (read-only).

Run: python benchmarks/core_profile.py [--baseline-rev REV | --baseline DIR]
                                       [--candidate DIR] [--repeats N] [--rotation]
(defaults: baseline HEAD's core, candidate the working tree's, 15 repeats)
"""
from __future__ import annotations

import argparse
import importlib
import io
import math
import os
import subprocess
import sys
import tarfile
import tempfile
import time
from pathlib import Path

import numpy as np
from tqdm import tqdm

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from fmu_src.core_loader import load_core   # noqa: E402  (build tooling)

CORE = "fmu_src/crossgear_core"
SWEEP = np.arange(200.0, 3000.0 + 1e-9, 200.0)
SETTLE, RECORD = 200, 100
ROTATION_TIME = 0.5


class Core:
    """One loaded core version: its model and layout modules."""

    def __init__(self, source_dir):
        package = load_core(source_dir)
        self.name = package.__name__
        self.model = importlib.import_module(f"{package.__name__}.model")
        self.layout = importlib.import_module(f"{package.__name__}.layout")


def core_of_revision(rev: str, dest: Path) -> Path:
    """Extract the core package of git revision `rev` into dest (git archive: read-only)."""
    try:
        data = subprocess.run(["git", "-C", str(ROOT), "archive", "--format=tar", rev, CORE],
                              capture_output=True, check=True).stdout
    except subprocess.CalledProcessError as exc:
        raise SystemExit(f"--baseline-rev {rev}: git archive failed: "
                         f"{exc.stderr.decode().strip()}") from None
    with tarfile.open(fileobj=io.BytesIO(data)) as tar:
        tar.extractall(dest, filter="data")
    return dest / CORE


def sweep_slice(core: Core):
    """The workload: (model, outputs per point). Continuation as in docs/model.md §6."""
    model = core.model.GearTrain()
    model.set_parameter("mesh_phase_source", 0)
    model.set_input("f_mesh", float(SWEEP[0]))
    model.initialize()
    outputs = []
    for f in SWEEP:
        model.set_input("f_mesh", float(f))
        _step(model, SETTLE / f)
        model.reset_statistics()
        _step(model, RECORD / f)
        outputs.append(model.outputs().copy())
    return model, np.array(outputs)


def rotation_run(core: Core):
    model = core.model.GearTrain()
    model.initialize()
    _step(model, ROTATION_TIME / 2)
    model.reset_statistics()
    _step(model, ROTATION_TIME / 2)
    return model, model.outputs().copy()[None, :]


def _step(model, h):
    ok, message = model.do_step(model.S[0], h)
    if not ok:
        raise RuntimeError(f"doStep failed: {message}")


def counts(core: Core, model) -> dict:
    L = core.layout
    return {key: int(model.S[slot]) for key, slot in (
        ("steps", L.S_N_STEPS), ("rejected", L.S_N_REJECT), ("events", L.S_N_EVENTS),
        ("rhs", L.S_N_RHS))}


def cpu_seconds(workload, core: Core) -> float:
    start = time.thread_time()
    workload(core)
    return time.thread_time() - start


def compare(baseline: Core, candidate: Core, workload, repeats: int, label: str) -> dict:
    """Counts, best CPU times, the per-repeat time ratio and the output agreement."""
    for core in (baseline, candidate):          # compile or load from the cache first
        workload(core)
    best = [math.inf, math.inf]
    ratios = []
    for k in tqdm(range(repeats), desc=label, unit="pair", leave=False):
        seconds = [0.0, 0.0]
        for which in ((0, 1) if k % 2 == 0 else (1, 0)):
            seconds[which] = cpu_seconds(workload, (baseline, candidate)[which])
            best[which] = min(best[which], seconds[which])
        ratios.append(seconds[0] / seconds[1])
    model_a, out_a = workload(baseline)
    model_b, out_b = workload(candidate)
    scale = np.maximum(np.abs(out_a), np.abs(out_b))
    diff = np.abs(out_a - out_b)
    relative = np.where(scale > 0.0, diff / np.where(scale > 0.0, scale, 1.0), 0.0)
    return {"counts": (counts(baseline, model_a), counts(candidate, model_b)),
            "best": best, "ratios": np.array(ratios),
            "identical": bool(np.array_equal(out_a, out_b, equal_nan=True)
                              and np.array_equal(model_a.S, model_b.S, equal_nan=True)),
            "max_relative_difference": float(relative.max())}


def report(label: str, periods: float | None, result: dict) -> None:
    ratios = result["ratios"]
    print(f"\n{label}")
    for name, c, t in zip(("baseline ", "candidate"), result["counts"], result["best"]):
        per_period = f"{t / periods * 1e6:7.2f} us/mesh period, " if periods else ""
        print(f"  {name}: {t:7.3f} s CPU (best)  {per_period}{t / c['steps'] * 1e9:6.0f} ns/step"
              f"   steps {c['steps']}  rejected {c['rejected']}  events {c['events']}"
              f"  rhs {c['rhs']}")
    print(f"  speed-up baseline/candidate: {result['best'][0] / result['best'][1]:.3f} "
          f"(best of each); per repeat median {np.median(ratios):.3f}, "
          f"range {ratios.min():.3f}..{ratios.max():.3f} ({len(ratios)} repeats)")
    if result["identical"]:
        print("  outputs and final states: bit for bit identical")
    else:
        print(f"  outputs differ: largest relative difference "
              f"{result['max_relative_difference']:.2e}")


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    source = parser.add_mutually_exclusive_group()
    source.add_argument("--baseline-rev", default="HEAD",
                        help="git revision whose core is the baseline (default HEAD)")
    source.add_argument("--baseline", type=Path, help="baseline core directory")
    parser.add_argument("--candidate", type=Path, default=ROOT / CORE,
                        help="candidate core directory (default: the working tree's)")
    parser.add_argument("--repeats", type=int, default=15,
                        help="interleaved repeats per workload (default 15, at least 3)")
    parser.add_argument("--rotation", action="store_true",
                        help="also time a run in rotation mode (mesh_phase_source = 1)")
    args = parser.parse_args(argv)
    if args.repeats < 3:
        parser.error(f"--repeats {args.repeats}: at least 3 (a best of fewer is noise)")
    with tempfile.TemporaryDirectory() as tmp:
        baseline_dir = args.baseline or core_of_revision(args.baseline_rev, Path(tmp))
        for path in (baseline_dir, args.candidate):
            if not (Path(path) / "__init__.py").is_file():
                parser.error(f"{path}: not a core package directory (no __init__.py)")
        print("loading (a core not in the compile cache compiles now, ~1 min each)")
        baseline, candidate = Core(baseline_dir), Core(args.candidate)
        print(f"baseline  {baseline_dir} ({baseline.name})\ncandidate {args.candidate} "
              f"({candidate.name})\nload average {os.getloadavg()[0]:.1f}")
        periods = len(SWEEP) * (SETTLE + RECORD)
        report(f"sweep slice: prescribed phase, {len(SWEEP)} points "
               f"{SWEEP[0]:.0f}..{SWEEP[-1]:.0f} Hz, {SETTLE}+{RECORD} periods each",
               periods, compare(baseline, candidate, sweep_slice, args.repeats, "sweep"))
        if args.rotation:
            report(f"rotation mode, {ROTATION_TIME} s from the default start", None,
                   compare(baseline, candidate, rotation_run, args.repeats, "rotation"))


if __name__ == "__main__":
    main()
