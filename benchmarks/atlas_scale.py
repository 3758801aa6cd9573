"""Scale figures of `crossgear atlas`, measured side by side in one run.

Prints:
  1. the cost of one task (one sweep of the default protocol, 281 points x 200 + 100 mesh
     periods, one direction) in this process;
  2. tasks per second of the same atlas (--vary load=50:400:N, both directions) on a local
     Dask cluster of 1 and of 2 workers, the store written as tasks finish, and the parallel
     efficiency (speed-up on 2 workers / 2);
  3. a projection, on paper, of a large atlas (100 values of each of 3 quantities, both
     directions) on a 64-worker cluster from the measured ingredients: per-task cost, and the
     per-task overhead of the cluster (store write, scheduling) measured in 2.

Run: python benchmarks/atlas_scale.py [--values N] [--df HZ]   (defaults 4 load values, 10 Hz)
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

from dask.distributed import LocalCluster                               # noqa: E402

from harness.build import build_fmu                                   # noqa: E402
from harness.experiments.atlas import plan_atlas, run_task             # noqa: E402
from harness.output.atlas_store import build_atlas                    # noqa: E402
from harness.protocol import Grid, model_values, protocol_set          # noqa: E402


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--values", type=int, default=4, help="load values (default 4)")
    parser.add_argument("--df", type=float, default=10.0, help="grid step in Hz (default 10)")
    args = parser.parse_args(argv)
    grid = Grid(df=args.df)
    plan = plan_atlas([f"load=50:400:{args.values}"], model_values(), protocol_set(), grid)
    tasks = plan.tasks()
    with tempfile.TemporaryDirectory() as tmp:
        fmu = build_fmu(out_dir=tmp)
        run_task(fmu, tasks[0], grid)                       # compile cache filled or loaded
        t0 = time.perf_counter()
        one = run_task(fmu, tasks[0], grid)
        t_task = time.perf_counter() - t0
        print(f"one task: {len(one.rows)} points x {grid.settle}+{grid.record} mesh periods, "
              f"{t_task:.2f} s in this process (instantiation included)")
        walls = {}
        for workers in (1, 2):
            t0 = time.perf_counter()
            with LocalCluster(n_workers=workers, threads_per_worker=1,
                              dashboard_address=None) as cluster:
                t_start = time.perf_counter() - t0
                started = time.perf_counter()
                outcome = build_atlas(plan, fmu, Path(tmp) / f"w{workers}",
                                      scheduler=cluster.scheduler_address)
                walls[workers] = time.perf_counter() - started
            busy = sum(outcome["seconds"])
            print(f"{workers} worker{'s' if workers > 1 else ' '}: {len(tasks)} tasks in "
                  f"{walls[workers]:6.1f} s ({len(tasks) / walls[workers]:.2f} tasks/s; "
                  f"FMU shipped and compile cache warmed included, cluster start "
                  f"{t_start:.1f} s apart), {busy:.1f} s in sweeps")
    speedup = walls[1] / walls[2]
    efficiency = speedup / 2
    overhead = max(walls[1] - len(tasks) * t_task, 0.0) / len(tasks)
    print(f"speed-up on 2 workers {speedup:.2f}, parallel efficiency {efficiency:.0%} "
          f"(goal >= 90 %); overhead on the cluster {overhead:.2f} s per task (shipping, "
          "warming, scheduling, store writes)")
    n_tasks = 100 ** 3 * 2
    hours = n_tasks * (t_task + overhead) / (64 * min(efficiency, 1.0)) / 3600
    print(f"projection: 100 values of each of 3 quantities = 1e6 combinations x 2 directions "
          f"= {n_tasks:.0e} tasks of {t_task:.2f} + {overhead:.2f} s on 64 workers at "
          f"{min(efficiency, 1.0):.0%} efficiency: {hours:,.0f} h ({hours / 24:,.1f} days); "
          f"store {n_tasks * len(one.rows) * 47 * 8 / 1e9:,.0f} GB before compression")
    minutes = 200 * (t_task + overhead) / (64 * min(efficiency, 1.0)) / 60
    print(f"  for comparison, one quantity at 100 values (200 tasks): {minutes:.1f} min")


if __name__ == "__main__":
    main()
    os._exit(0)     # pythonfmu leaves the heap damaged at exit (README: known problem)
