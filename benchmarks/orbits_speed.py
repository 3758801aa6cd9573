"""Speed of the periodic-orbit continuation (harness/experiments/orbits.py), beside the sweep.

Prints, measured in one run on one core:
  1. the default sweep both ways (harness.sweep: 2 x 281 points, 200 + 100 mesh periods each,
     one worker), wall and CPU seconds;
  2. the whole period-1 branch from 200 to 3000 Hz with its multipliers and bifurcations
     located (harness.orbits, max_period 1), wall and CPU seconds, map evaluations by purpose
     and per point, against the target of 30 s;
  3. one map evaluation (restart, one mesh period, read) by the two restarts: fmi2SetFMUstate
     of the initialization-mode state (the default) and fmi2Reset, and the resident memory
     each leaves per evaluation.

Run: python benchmarks/orbits_speed.py [--quick]   (--quick: 1400-1800 Hz only)
"""
from __future__ import annotations

import argparse
import os
import resource
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from fmu_src.exporter import export          # noqa: E402  (build tooling)
import harness                               # noqa: E402
from harness.experiments import orbits as ob  # noqa: E402

TARGET = 30.0        # s, the period-1 branch 200-3000 Hz: the orbits stage's aim


def rss_mib() -> float:
    with open("/proc/self/statm") as statm:
        return int(statm.read().split()[1]) * resource.getpagesize() / 2**20


def timed(fn):
    wall, cpu = time.perf_counter(), time.process_time()
    out = fn()
    return out, time.perf_counter() - wall, time.process_time() - cpu


def restart_cost(path, protocol, restart: str, n: int) -> tuple[float, float]:
    """(ms per evaluation, KiB of resident memory kept per evaluation)."""
    par = ob.frequency_parameter(1500.0, 1500.0)
    with ob.shooting_map(path, protocol, par, ob.OrbitSettings(restart=restart)) as smap:
        x = smap.settled(1500.0, 200)
        for _ in range(5):
            smap.run(x, 1500.0, 1)
        before = rss_mib()
        t0 = time.perf_counter()
        for _ in range(n):
            smap.run(x, 1500.0, 1)
        ms = (time.perf_counter() - t0) / n * 1e3
        kib = (rss_mib() - before) / n * 1024
    return ms, kib


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="1400-1800 Hz only")
    args = parser.parse_args()
    fmin, fmax = (1400.0, 1800.0) if args.quick else (200.0, 3000.0)
    protocol = harness.protocol_set()
    with tempfile.TemporaryDirectory() as tmp:
        path = export(ROOT / "models" / "baseline.toml", tmp)
        harness.sweep(path, direction="forward", fmin=500, fmax=510, settings=protocol)  # warm
        rows, sweep_wall, sweep_cpu = timed(lambda: harness.sweep(
            path, direction="both", fmin=fmin, fmax=fmax, settings=protocol))
        print(f"default sweep both ways, {len(rows)} points ({fmin:g}-{fmax:g} Hz, 200 + 100 "
              f"periods, one worker): {sweep_wall:.1f} s wall, {sweep_cpu:.1f} s CPU")
        result, wall, cpu = timed(lambda: ob.orbits(
            path, values=protocol, parameter=ob.frequency_parameter(fmin, fmax), max_period=1))
        branch = result.branches[0]
        kinds = sorted({b.kind for b in result.bifurcations})
        print(f"period-1 branch {fmin:g}-{fmax:g} Hz: {len(branch.points)} points, "
              f"{len(result.bifurcations)} bifurcations ({', '.join(kinds)}): {wall:.1f} s "
              f"wall, {cpu:.1f} s CPU (target {TARGET:g} s; {wall / sweep_wall:.1f} x the "
              "sweep)")
        by = ", ".join(f"{k} {v}" for k, v in result.counts.items())
        print(f"  {result.evaluations} map evaluations ({by}), "
              f"{result.evaluations / len(branch.points):.1f} per point, "
              f"{cpu / result.evaluations * 1e3:.2f} ms CPU each")
        for restart, n in (("state", 400), ("reset", 100)):
            ms, kib = restart_cost(path, protocol, restart, n)
            name = "fmi2SetFMUstate" if restart == "state" else "fmi2Reset"
            print(f"one evaluation with {name}: {ms:.2f} ms, {kib:.0f} KiB kept each")
    sys.stdout.flush()
    os._exit(0)        # pythonfmu 0.7 teardown (docs/fmi.md, "Known problem")


if __name__ == "__main__":
    main()
