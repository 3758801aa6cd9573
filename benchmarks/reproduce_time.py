"""Where the time of `crossgear reproduce` goes, beside the default sweep, measured in one run.

Prints:
  1. the default sweep both ways (harness.sweep, 2 x 281 points, 200 + 100 mesh periods each,
     the two directions on two worker processes): wall and CPU seconds, the unit the rest is
     given in;
  2. `reproduce --workers 2` (or --quick) in a temporary folder: the run's wall and CPU seconds
     (this process and its workers), and per stage its span (first job's start to last job's
     end: stages overlap, so the spans add up to more than the run) and its core-seconds (its
     jobs' times on their cores), each also as a multiple of the default sweep;
  3. the orbits stage per study model: traced or derived from the baseline (homogeneity), its
     seconds, map evaluations and orbits;
  4. the shooting's monodromy from the FMU's variational equations against differences through
     the FMU (the check, OrbitSettings(monodromy="differences")) on the baseline's period-1
     branch over 1400-1800 Hz (grazing, fold, period doubling), side by side: seconds and map
     evaluations, and the ratio.

Run: python benchmarks/reproduce_time.py [--quick] [--keep DIR]
"""
from __future__ import annotations

import argparse
import json
import resource
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import harness                                    # noqa: E402
from harness import reproduction                  # noqa: E402
from harness.build import build_fmu               # noqa: E402
from harness.experiments import orbits as ob      # noqa: E402
from harness.protocol import DEFAULT_MODEL, protocol_set   # noqa: E402


def cpu_seconds() -> float:
    """CPU seconds of this process and of its children that have ended."""
    me = resource.getrusage(resource.RUSAGE_SELF)
    kids = resource.getrusage(resource.RUSAGE_CHILDREN)
    return me.ru_utime + me.ru_stime + kids.ru_utime + kids.ru_stime


def timed(fn):
    wall, cpu = time.perf_counter(), cpu_seconds()
    out = fn()
    return out, time.perf_counter() - wall, cpu_seconds() - cpu


def default_sweep(fmu: Path) -> tuple[float, float]:
    _, wall, cpu = timed(lambda: harness.sweep(fmu, direction="both", settings=protocol_set(),
                                               workers=2))
    return wall, cpu


def reproduce_run(out: Path, fmu: Path, quick: bool) -> tuple[dict, float, float]:
    record, wall, cpu = timed(lambda: reproduction.reproduce(
        out, quick=quick, workers=2, fmu_path=fmu, bars=False, progress=lambda text: None))
    return record, wall, cpu


def orbit_cases(out: Path) -> list[tuple]:
    rows = []
    for path in sorted((out / "orbits").glob("*/orbits.json")):
        doc = json.loads(path.read_text())
        timing = doc.get("timing", {})
        how = "derived" if doc.get("derived") else "traced"
        rows.append((path.parent.name, how, timing.get("seconds", 0.0),
                     timing.get("evaluations", 0), sum(len(b["points"])
                                                       for b in doc["branches"])))
    return rows


def monodromy_sides(fmu: Path) -> dict:
    out = {}
    par = ob.frequency_parameter(1400.0, 1800.0, 10.0)
    for mode in ("variational", "differences"):
        result, wall, _ = timed(lambda: ob.orbits(
            fmu, values=protocol_set(), parameter=par, max_period=1,
            settings=ob.OrbitSettings(monodromy=mode)))
        out[mode] = (wall, result.evaluations, len(result.branches[0].points),
                     sorted(round(b.f_mesh, 2) for b in result.bifurcations))
    return out


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--quick", action="store_true", help="reproduce --quick")
    p.add_argument("--keep", type=Path, help="write the reproduction here (default: a "
                   "temporary folder, removed)")
    args = p.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        root = args.keep or Path(tmp)
        fmu = build_fmu(DEFAULT_MODEL, root / "fmu")
        ob.orbits(fmu, values=protocol_set(), parameter=ob.frequency_parameter(550, 560),
                  max_period=1)                  # the core compiled (or its cache loaded)
        sweep_wall, sweep_cpu = default_sweep(fmu)
        print(f"default sweep both ways (2 processes): {sweep_wall:.1f} s wall, "
              f"{sweep_cpu:.1f} s CPU")
        record, wall, cpu = reproduce_run(root / "reproduce", fmu, args.quick)
        mode = "--quick" if args.quick else "full"
        print(f"\nreproduce {mode} --workers 2: {wall:.1f} s wall ({wall / sweep_wall:.1f} x "
              f"the sweep), {cpu:.1f} s CPU; {'every stage ran' if record['ok'] else 'FAILED'}")
        print(f"{'stage':<14} {'span s':>8} {'core-s':>8} {'span/sweep':>11} {'core/sweep':>11}")
        for st in record["stages"]:
            if st["status"] == "skipped":
                continue
            print(f"{st['name']:<14} {st['span']:8.1f} {st['seconds']:8.1f} "
                  f"{st['span'] / sweep_wall:11.2f} {st['seconds'] / sweep_cpu:11.2f}")
        print(f"\norbits per study model (the default sweep: {sweep_cpu:.1f} core-s)")
        print(f"{'case':<16} {'how':<8} {'seconds':>8} {'evaluations':>12} {'orbits':>7} "
              f"{'x sweep':>8}")
        for key, how, seconds, evaluations, points in orbit_cases(root / "reproduce"):
            print(f"{key:<16} {how:<8} {seconds:8.2f} {evaluations:12d} {points:7d} "
                  f"{seconds / sweep_cpu:8.2f}")
        sides = monodromy_sides(fmu)
        v, d = sides["variational"], sides["differences"]
        print("\nthe baseline's period-1 branch 1400-1800 Hz, monodromy from:")
        for name, (seconds, evaluations, points, bifs) in sides.items():
            print(f"  {name:<12} {seconds:6.2f} s  {evaluations:6d} evaluations  {points} "
                  f"orbits  bifurcations at {bifs} Hz")
        print(f"  differences / variational: {d[0] / v[0]:.2f} x the time, "
              f"{d[1] / v[1]:.2f} x the evaluations")
    return 0


if __name__ == "__main__":
    sys.exit(main())
