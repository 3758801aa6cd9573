"""Speed of the drivetrain co-simulation under each master, with the component FMUs built as
pythonfmu FMUs and as compiled C FMUs, side by side in one run.

Runs `crossgear cosim --scenario SCENARIO --master M --components C --no-figures` for fmpy,
libcosim and ecos and for both implementations of the governor, fan and clock FMUs, each in a
fresh process, and prints per master the wall seconds per simulated second with each
implementation and their ratio, then where the time goes: the gear's doStep, the other FMUs'
doSteps, and the rest (the master's own work plus every FMU's get/set calls). Only our fmpy
loop can time each doStep; for libcosim and ecos the FMUs' doStep times are taken from the
fmpy run with the same components (the same FMUs doing the same steps), so their split is an
estimate and says so.

    python benchmarks/cosim_masters.py [--scenario hold] [--step 1e-4]
                                       [--components python,compiled] [--repeat N]

The runs alternate between the implementations master by master, and with --repeat each
figure is the fastest of N runs: on a shared machine the load then weighs on both sides alike.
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
IMPLEMENTATIONS = ("python", "compiled")


def run(master: str, components: str, scenario: str, step: str | None, out: Path) -> dict:
    cmd = [sys.executable, "-m", "harness.cli", "cosim", "--master", master, "--components",
           components, "--scenario", scenario, "--no-figures", "--no-progress", "-o", str(out)]
    if step:
        cmd += ["--step", step]
    proc = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True)
    if proc.returncode != 0:
        raise SystemExit(f"{master} ({components}): exit {proc.returncode}: "
                         f"{proc.stderr[-1500:]}")
    data = json.loads((out / "cosim.json").read_text())
    if data.get("components") != components:
        raise SystemExit(f"{master}: ran with {data.get('components')!r} components, "
                         f"asked for {components!r}")
    return data["runs"][0]


def speed_table(runs: dict, implementations) -> list[str]:
    lines = [f"{'master':>9}" + "".join(f" {c:>10}" for c in implementations)
             + ("   python/compiled" if len(implementations) == 2 else "")]
    for master in MASTERS:
        per = [runs[master, c]["wall_per_simulated_second"] for c in implementations]
        ratio = f" {per[0] / per[1]:17.2f}" if len(per) == 2 else ""
        lines.append(f"{master:>9}" + "".join(f" {x:10.3f}" for x in per) + ratio)
    return lines


def split_table(runs: dict, components: str) -> list[str]:
    fmpy = runs["fmpy", components]
    duration = fmpy["duration"]
    gear = fmpy["do_step_seconds"]["gear"]
    others = sum(v for k, v in fmpy["do_step_seconds"].items() if k != "gear")
    lines = [f"{components} components:",
             f"{'master':>9} {'wall/sim s':>11} {'x fmpy':>7} {'gear doStep':>12} "
             f"{'other doSteps':>14} {'rest':>8}"]
    for master in MASTERS:
        r = runs[master, components]
        total = r["wall_seconds"]
        estimate = "" if master == "fmpy" else " (doSteps as measured under fmpy)"
        rest = total - gear - others
        lines.append(f"{master:>9} {r['wall_per_simulated_second']:11.3f} "
                     f"{total / fmpy['wall_seconds']:7.2f} {gear / duration:12.3f} "
                     f"{others / duration:14.3f} {rest / duration:8.3f}{estimate}")
    return lines


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--scenario", default="hold")
    p.add_argument("--step", help="communication step [s] (default: the system file's)")
    p.add_argument("--components", default=",".join(IMPLEMENTATIONS),
                   help="implementations to run, comma-separated (default python,compiled)")
    p.add_argument("--repeat", type=int, default=1,
                   help="runs of each master and implementation; the fastest is reported")
    args = p.parse_args()
    implementations = tuple(args.components.split(","))
    unknown = set(implementations) - set(IMPLEMENTATIONS)
    if unknown:
        raise SystemExit(f"--components: unknown {', '.join(sorted(unknown))}")
    runs = {}
    with tempfile.TemporaryDirectory() as tmp:
        for repeat in range(args.repeat):
            for master in MASTERS:
                for components in implementations:
                    r = run(master, components, args.scenario, args.step,
                            Path(tmp) / f"{master}-{components}-{repeat}")
                    best = runs.get((master, components))
                    if best is None or r["wall_seconds"] < best["wall_seconds"]:
                        runs[master, components] = r
                    print(f"{master} ({components}): {r['wall_per_simulated_second']:.3f}",
                          file=sys.stderr, flush=True)
    first = runs["fmpy", implementations[0]]
    fastest = f", the fastest of {args.repeat} runs" if args.repeat > 1 else ""
    print(f"{args.scenario}, {first['duration']:g} s simulated at step {first['step']:g} s; "
          f"wall seconds per simulated second{fastest}")
    print("\n".join(speed_table(runs, implementations)))
    print("\nwhere the time goes (seconds per simulated second):")
    for components in implementations:
        print("\n".join(split_table(runs, components)))
    print("(rest: the master's own work plus every get/set call into the FMUs)")


if __name__ == "__main__":
    main()
