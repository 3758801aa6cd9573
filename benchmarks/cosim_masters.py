"""Speed of the drivetrain co-simulation under each master, side by side in one run: the gear
FMU as the native build or the pythonfmu one, the component FMUs as compiled C FMUs or pythonfmu
FMUs, and libcosim and ecos calling the FMUs on the calling thread or on their own worker
pools.

Runs `crossgear cosim --scenario SCENARIO --master M --backend G --components C
--master-threads T --no-figures` for every combination asked, each in a fresh process. It
prints per master the wall seconds per simulated second of each combination and the ratios
between them, then where the time goes: the gear's doStep, the other FMUs' doSteps, and the
rest (the master's own work plus every FMU's get/set calls). Only our fmpy loop can time each
doStep; for libcosim and ecos the FMUs' doStep times are taken from the fmpy run with the same
FMUs (the same FMUs doing the same steps), so their split is an estimate and says so.

    python benchmarks/cosim_masters.py [--scenario runup] [--step 1e-4]
                                       [--gear native,pythonfmu]
                                       [--components compiled,python]
                                       [--master-threads calling,pool] [--repeat N]

The default is the run-up at the step docs/cosim.md recommends, both gear builds, the compiled
components on the calling thread (the `crossgear cosim` defaults; the other components and
threads by option). The runs go round-robin over the combinations, and with --repeat each
figure is the fastest of N runs: on a shared machine the load then weighs on every
combination alike.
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
GEARS = ("native", "pythonfmu")
IMPLEMENTATIONS = ("compiled", "python")
THREADS = ("calling", "pool")


def run(master: str, combo: tuple, scenario: str, step: str | None, out: Path) -> dict:
    gear, components, threads = combo
    cmd = [sys.executable, "-m", "harness.cli", "cosim", "--master", master, "--backend", gear,
           "--components", components, "--master-threads", threads, "--scenario", scenario,
           "--no-figures", "--no-progress", "-o", str(out)]
    if step:
        cmd += ["--step", step]
    proc = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True)
    if proc.returncode != 0:
        raise SystemExit(f"{master} ({label(combo)}): exit {proc.returncode}: "
                         f"{proc.stderr[-1500:]}")
    data = json.loads((out / "cosim.json").read_text())
    got = (data.get("gear"), data.get("components"), data.get("master_threads"))
    if got != combo:
        raise SystemExit(f"{master}: ran with gear, components, threads {got}, asked for "
                         f"{combo}")
    result = data["runs"][0]
    wanted = "the calling thread" if threads == "calling" else "pool"
    if wanted not in result["fmu_calls_on"]:
        raise SystemExit(f"{master}: asked for {threads!r}, the FMUs were called on "
                         f"{result['fmu_calls_on']}")
    return result


def combinations(master: str, gears, implementations, threads) -> list[tuple]:
    """(gear, components, threads) for `master`: our fmpy loop has the calling thread only."""
    chosen = threads if master != "fmpy" else [t for t in threads if t == "calling"]
    return [(g, c, t) for g in gears for c in implementations for t in chosen]


def label(combo: tuple) -> str:
    return "/".join(combo)


def speed_table(runs: dict, combos) -> list[str]:
    width = max(len(label(c)) for c in combos) + 1
    lines = [f"{'master':>9}" + "".join(f" {label(c):>{width}}" for c in combos)]
    for master in MASTERS:
        cells = [f" {runs[master, c]['wall_per_simulated_second']:{width}.3f}"
                 if (master, c) in runs else f" {'-':>{width}}" for c in combos]
        lines.append(f"{master:>9}" + "".join(cells))
    return lines


def ratio_lines(runs: dict, combos) -> list[str]:
    """Each pair of runs of one master that differ in one choice only: the wall-time ratio."""
    pairs = (("gear", 0, "pythonfmu", "native"), ("components", 1, "python", "compiled"),
             ("threads", 2, "pool", "calling"))
    lines = []
    for master in MASTERS:
        for what, i, slow, fast in pairs:
            for combo in combos:
                if combo[i] != fast:
                    continue
                other = (*combo[:i], slow, *combo[i + 1:])
                if (master, combo) in runs and (master, other) in runs:
                    ratio = runs[master, other]["wall_seconds"] / runs[master, combo][
                        "wall_seconds"]
                    rest = "/".join(x for j, x in enumerate(combo) if j != i)
                    lines.append(f"{master:>9} {rest}: {what} {slow} / {fast} {ratio:.2f}")
    return lines


def split_table(runs: dict, combo: tuple) -> list[str]:
    gear_build, components, threads = combo
    fmpy = runs.get(("fmpy", (gear_build, components, "calling")))
    if fmpy is None:
        return []
    duration = fmpy["duration"]
    gear = fmpy["do_step_seconds"]["gear"]
    others = sum(v for k, v in fmpy["do_step_seconds"].items() if k != "gear")
    lines = [f"{label(combo)}:",
             f"{'master':>9} {'wall/sim s':>11} {'x fmpy':>7} {'gear doStep':>12} "
             f"{'other doSteps':>14} {'rest':>8}"]
    for master in MASTERS:
        r = runs.get((master, combo if master != "fmpy" else (gear_build, components,
                                                               "calling")))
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
    p.add_argument("--gear", default=",".join(GEARS),
                   help="gear builds to run, comma-separated (default native,pythonfmu)")
    p.add_argument("--components", default="compiled",
                   help="component implementations, comma-separated (compiled,python; "
                        "default compiled)")
    p.add_argument("--master-threads", default="calling",
                   help="where libcosim and ecos call the FMUs, comma-separated "
                        "(calling,pool; default calling)")
    p.add_argument("--repeat", type=int, default=1,
                   help="runs of each combination; the fastest is reported")
    args = p.parse_args()
    if args.repeat < 1:
        raise SystemExit(f"--repeat {args.repeat}: must be 1 or more")
    gears = _choices(args.gear, GEARS, "--gear")
    implementations = _choices(args.components, IMPLEMENTATIONS, "--components")
    threads = _choices(args.master_threads, THREADS, "--master-threads")
    if "calling" not in threads:
        raise SystemExit("--master-threads: include calling (the fmpy loop has only that, and "
                         "the split is measured under fmpy)")
    combos = [(g, c, t) for g in gears for c in implementations for t in threads]
    runs = {}
    with tempfile.TemporaryDirectory() as tmp:
        for repeat in range(args.repeat):
            for master in MASTERS:
                for combo in combinations(master, gears, implementations, threads):
                    r = run(master, combo, args.scenario, args.step,
                            Path(tmp) / f"{master}-{'-'.join(combo)}-{repeat}")
                    best = runs.get((master, combo))
                    if best is None or r["wall_seconds"] < best["wall_seconds"]:
                        runs[master, combo] = r
                    print(f"{master} ({label(combo)}): "
                          f"{r['wall_per_simulated_second']:.3f}", file=sys.stderr, flush=True)
    first = next(iter(runs.values()))
    fastest = f", the fastest of {args.repeat} runs" if args.repeat > 1 else ""
    print(f"{args.scenario}, {first['duration']:g} s simulated at step {first['step']:g} s; "
          f"wall seconds per simulated second (gear/components/threads){fastest}")
    print("\n".join(speed_table(runs, combos)))
    ratios = ratio_lines(runs, combos)
    if ratios:
        print("\nratios of wall time, measured side by side:")
        print("\n".join(ratios))
    print("\nwhere the time goes (seconds per simulated second):")
    for combo in combos:
        print("\n".join(split_table(runs, combo)))
    print("(rest: the master's own work plus every get/set call into the FMUs)")


if __name__ == "__main__":
    main()
