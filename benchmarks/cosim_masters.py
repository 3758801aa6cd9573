"""Speed of the drivetrain co-simulation under each master, side by side in one run: the
component FMUs as compiled C FMUs or pythonfmu FMUs, and libcosim and ecos calling the FMUs on
the calling thread or on their own worker pools.

Runs `crossgear cosim --scenario SCENARIO --master M --components C --master-threads T
--no-figures` for every combination asked, each in a fresh process. It prints per master the
wall seconds per simulated second of each combination and the ratios between them, then where
the time goes: the gear's doStep, the other FMUs' doSteps, and the rest (the master's own work
plus every FMU's get/set calls). Only our fmpy loop can time each doStep; for libcosim and ecos
the FMUs' doStep times are taken from the fmpy run with the same components (the same FMUs
doing the same steps), so their split is an estimate and says so.

    python benchmarks/cosim_masters.py [--scenario runup] [--step 1e-4]
                                       [--components compiled,python]
                                       [--master-threads calling,pool] [--repeat N]

The default is the run-up at the step the README recommends. The runs go round-robin over the
combinations, and with --repeat each figure is the fastest of N runs: on a shared machine the
load then weighs on every combination alike.
"""
from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
MASTERS = ("fmpy", "libcosim", "ecos")
IMPLEMENTATIONS = ("compiled", "python")
THREADS = ("calling", "pool")


def run(master: str, components: str, threads: str, scenario: str, step: str | None,
        out: Path) -> dict:
    cmd = [sys.executable, "-m", "harness.cli", "cosim", "--master", master, "--components",
           components, "--master-threads", threads, "--scenario", scenario, "--no-figures",
           "--no-progress", "-o", str(out)]
    if step:
        cmd += ["--step", step]
    proc = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True)
    if proc.returncode != 0:
        raise SystemExit(f"{master} ({components}, {threads}): exit {proc.returncode}: "
                         f"{proc.stderr[-1500:]}")
    data = json.loads((out / "cosim.json").read_text())
    if data.get("components") != components or data.get("master_threads") != threads:
        raise SystemExit(f"{master}: ran with {data.get('components')!r} components and "
                         f"{data.get('master_threads')!r} threads, asked for {components!r}, "
                         f"{threads!r}")
    result = data["runs"][0]
    wanted = "the calling thread" if threads == "calling" else "pool"
    if wanted not in result["fmu_calls_on"]:
        raise SystemExit(f"{master}: asked for {threads!r}, the FMUs were called on "
                         f"{result['fmu_calls_on']}")
    return result


def combinations(master: str, implementations, threads) -> list[tuple[str, str]]:
    """(components, threads) for `master`: our fmpy loop has the calling thread only."""
    chosen = threads if master != "fmpy" else [t for t in threads if t == "calling"]
    return [(c, t) for c in implementations for t in chosen]


def label(components: str, threads: str) -> str:
    return f"{components}/{threads}"


def speed_table(runs: dict, implementations, threads) -> list[str]:
    heads = [label(c, t) for c in implementations for t in threads]
    lines = [f"{'master':>9}" + "".join(f" {h:>17}" for h in heads)]
    for master in MASTERS:
        cells = []
        for c in implementations:
            for t in threads:
                r = runs.get((master, c, t))
                cells.append(f" {r['wall_per_simulated_second']:17.3f}" if r else f" {'-':>17}")
        lines.append(f"{master:>9}" + "".join(cells))
    return lines


def ratio_lines(runs: dict, implementations, threads) -> list[str]:
    lines = []
    for master in MASTERS:
        if "pool" in threads and "calling" in threads and master != "fmpy":
            for c in implementations:
                pool, calling = runs[master, c, "pool"], runs[master, c, "calling"]
                lines.append(f"{master:>9} {c} components: pool / calling thread "
                             f"{pool['wall_seconds'] / calling['wall_seconds']:.2f}")
        if len(implementations) == 2:
            for t in (threads if master != "fmpy" else ["calling"]):
                python, compiled = (runs[master, "python", t], runs[master, "compiled", t])
                lines.append(f"{master:>9} {t} thread{'s' if t == 'pool' else ''}: python / "
                             f"compiled components "
                             f"{python['wall_seconds'] / compiled['wall_seconds']:.2f}")
    return lines


def split_table(runs: dict, components: str, threads: str) -> list[str]:
    fmpy = runs["fmpy", components, "calling"]
    duration = fmpy["duration"]
    gear = fmpy["do_step_seconds"]["gear"]
    others = sum(v for k, v in fmpy["do_step_seconds"].items() if k != "gear")
    lines = [f"{components} components, {threads} thread(s):",
             f"{'master':>9} {'wall/sim s':>11} {'x fmpy':>7} {'gear doStep':>12} "
             f"{'other doSteps':>14} {'rest':>8}"]
    for master in MASTERS:
        r = runs.get((master, components, threads if master != "fmpy" else "calling"))
        if r is None:
            continue
        total = r["wall_seconds"]
        estimate = "" if master == "fmpy" else " (doSteps as measured under fmpy)"
        rest = total - gear - others
        lines.append(f"{master:>9} {r['wall_per_simulated_second']:11.3f} "
                     f"{total / fmpy['wall_seconds']:7.2f} {gear / duration:12.3f} "
                     f"{others / duration:14.3f} {rest / duration:8.3f}{estimate}")
    return lines


def _choices(text: str, allowed, option: str) -> tuple[str, ...]:
    chosen = tuple(text.split(","))
    unknown = set(chosen) - set(allowed)
    if unknown:
        raise SystemExit(f"{option}: unknown {', '.join(sorted(unknown))} "
                         f"(choose from {', '.join(allowed)})")
    return chosen


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--scenario", default="runup")
    p.add_argument("--step", help="communication step [s] (default: the system file's)")
    p.add_argument("--components", default=",".join(IMPLEMENTATIONS),
                   help="implementations to run, comma-separated (default compiled,python)")
    p.add_argument("--master-threads", default=",".join(THREADS),
                   help="where libcosim and ecos call the FMUs, comma-separated (default "
                        "calling,pool)")
    p.add_argument("--repeat", type=int, default=1,
                   help="runs of each combination; the fastest is reported")
    args = p.parse_args()
    if args.repeat < 1:
        raise SystemExit(f"--repeat {args.repeat}: must be 1 or more")
    implementations = _choices(args.components, IMPLEMENTATIONS, "--components")
    threads = _choices(args.master_threads, THREADS, "--master-threads")
    if "calling" not in threads:
        raise SystemExit("--master-threads: include calling (the fmpy loop has only that, and "
                         "the split is measured under fmpy)")
    runs = {}
    with tempfile.TemporaryDirectory() as tmp:
        for repeat in range(args.repeat):
            for master in MASTERS:
                for components, t in combinations(master, implementations, threads):
                    r = run(master, components, t, args.scenario, args.step,
                            Path(tmp) / f"{master}-{components}-{t}-{repeat}")
                    best = runs.get((master, components, t))
                    if best is None or r["wall_seconds"] < best["wall_seconds"]:
                        runs[master, components, t] = r
                    print(f"{master} ({label(components, t)}): "
                          f"{r['wall_per_simulated_second']:.3f}", file=sys.stderr, flush=True)
    first = runs["fmpy", implementations[0], "calling"]
    fastest = f", the fastest of {args.repeat} runs" if args.repeat > 1 else ""
    print(f"{args.scenario}, {first['duration']:g} s simulated at step {first['step']:g} s; "
          f"wall seconds per simulated second (components/threads){fastest}")
    print("\n".join(speed_table(runs, implementations, threads)))
    ratios = ratio_lines(runs, implementations, threads)
    if ratios:
        print("\nratios of wall time, measured side by side:")
        print("\n".join(ratios))
    print("\nwhere the time goes (seconds per simulated second):")
    for components in implementations:
        for t in threads:
            print("\n".join(split_table(runs, components, t)))
    print("(rest: the master's own work plus every get/set call into the FMUs)")


if __name__ == "__main__":
    main()
