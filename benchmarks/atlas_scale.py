"""Scale figures of `crossgear atlas`, measured side by side in one run.

Prints, for the atlas --vary load=50:400:N (both directions, the default protocol: a task is
one sweep of 281 points x 200 + 100 mesh periods), its store written as tasks finish:
  1. the whole atlas in this process (no Dask): the cost of a task;
  2. the same on a local Dask cluster of 1 and of 2 workers: tasks per second, Dask's cost
     beside 1, and the parallel efficiency (speed-up from 1 to 2 workers, / 2);
  3. a projection, on paper, of a large atlas (100 values of each of 3 quantities, both
     directions) on a 64-worker cluster from these measured ingredients.

Run: python benchmarks/atlas_scale.py [--values N] [--df HZ]   (defaults 8 load values, 10 Hz)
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

import dask                                                            # noqa: E402
from dask.distributed import LocalCluster                               # noqa: E402

from harness.build import build_fmu                                   # noqa: E402
from harness.experiments.atlas import plan_atlas, run_task             # noqa: E402
from harness.output.atlas_store import build_atlas                    # noqa: E402
from harness.protocol import Grid, model_values, protocol_set          # noqa: E402


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--values", type=int, default=8, help="load values (default 8)")
    parser.add_argument("--df", type=float, default=10.0, help="grid step in Hz (default 10)")
    args = parser.parse_args(argv)
    grid = Grid(df=args.df)
    plan = plan_atlas([f"load=50:400:{args.values}"], model_values(), protocol_set(), grid)
    tasks = plan.tasks()
    with tempfile.TemporaryDirectory() as tmp:
        fmu = build_fmu(out_dir=tmp)
        run_task(fmu, tasks[0], grid)                       # compile cache filled or loaded
        started = time.perf_counter()
        build_atlas(plan, fmu, Path(tmp) / "here")
        t_here = time.perf_counter() - started
        t_task = t_here / len(tasks)
        print(f"{len(tasks)} tasks ({args.values} load values x 2 directions, "
              f"{len(grid.frequencies())} points x {grid.settle}+{grid.record} mesh periods "
              f"each) in this process: {t_here:.1f} s, {t_task:.2f} s per task "
              f"(instantiation and store write included)")
        walls = {}
        for workers in (1, 2):
            dask.config.set({"distributed.worker.profile.enabled": False})   # as atlas does
            t0 = time.perf_counter()
            with LocalCluster(n_workers=workers, threads_per_worker=1,
                              dashboard_address=None) as cluster:
                t_start = time.perf_counter() - t0
                started = time.perf_counter()
                build_atlas(plan, fmu, Path(tmp) / f"w{workers}",
                            scheduler=cluster.scheduler_address)
                walls[workers] = time.perf_counter() - started
            print(f"Dask, {workers} worker{'s' if workers > 1 else ' '}: {walls[workers]:6.1f} s, "
                  f"{len(tasks) / walls[workers]:.2f} tasks/s (FMU shipped and compile cache "
                  f"warmed included; cluster start {t_start:.1f} s apart)")
    dask_cost = walls[1] / t_here
    efficiency = walls[1] / (2 * walls[2])
    per_task = walls[1] / len(tasks)
    print(f"Dask beside this process: {dask_cost:.3f} x; speed-up on 2 workers "
          f"{walls[1] / walls[2]:.2f}, parallel efficiency {efficiency:.0%} (goal >= 90 %)")
    n_tasks = 100 ** 3 * 2
    hours = n_tasks * per_task / (64 * min(efficiency, 1.0)) / 3600
    print(f"projection: 100 values of each of 3 quantities = 1e6 combinations x 2 directions "
          f"= {n_tasks:.0e} tasks of {per_task:.2f} s (a Dask worker's) on 64 workers at "
          f"{min(efficiency, 1.0):.0%} efficiency: {hours:,.0f} h ({hours / 24:,.1f} days); "
          f"store {n_tasks * len(grid.frequencies()) * 47 * 8 / 1e9:,.0f} GB before compression")
    minutes = 200 * per_task / (64 * min(efficiency, 1.0)) / 60
    print(f"  for comparison, one quantity at 100 values (200 tasks): {minutes:.1f} min")


if __name__ == "__main__":
    main()
    os._exit(0)     # pythonfmu leaves the heap damaged at exit (docs/fmi.md: known problem)
