"""`crossgear study NAME|all`: the paper's parameter studies (docs/model.md §6) into DIR/<study>/.

    crossgear study backlash -o studies                 # the default grid of studies.toml
    crossgear study all --workers 2 -o studies
    crossgear study kappa --fmin 600 --fmax 2400 --df 300 --settle 50 --record 30 -o out

Study names are those of the studies file; `load` is accepted for `torque` (the paper's "load
torque" study). A failing sweep job does not stop the others: every result is written, then
each failure is reported on one line (exit 1; usage errors exit 2).
"""
from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

from harness.cli.common import (Command, UsageError, add_backend, add_protocol_grid, add_where,
                                at_least, fmu_from_args, grid_over)
from harness.experiments.study import COPIED, RESUMED, RUN, run_studies
from harness.fmi import build_identity
from harness.output.study_files import JobCache, write_study
from harness.progress import counter_bar
from harness.protocol import DEFAULT_MODEL, DEFAULT_STUDIES, ProtocolError, load_protocol


def _default_names() -> str:
    """The default studies file's study names, for the help (what `crossgear study` takes)."""
    from fmu_src.model_file import ModelFileError, load_studies
    try:
        return ", ".join(s.name for s in load_studies(DEFAULT_STUDIES)[1])
    except (ModelFileError, OSError) as exc:
        return f"unreadable: {exc}"


def configure(p: argparse.ArgumentParser) -> None:
    p.add_argument("study", metavar="STUDY",
                   help="a study of the studies file (default: " + _default_names()
                        + "; load is torque) or all")
    p.add_argument("--studies", metavar="TOML", default=str(DEFAULT_STUDIES),
                   help="the studies file (default models/studies.toml)")
    p.add_argument("--model", metavar="TOML", default=str(DEFAULT_MODEL),
                   help="the model the cases vary (default models/baseline.toml); its FMU is "
                        "built once into a temporary folder")
    p.add_argument("--fmu", metavar="PATH", default=None,
                   help="use this prebuilt FMU instead of building --model (it must have been "
                        "exported from --model)")
    add_backend(p)
    add_protocol_grid(p)
    add_where(p, "worker processes, one (case, direction) sweep each (default 1)")
    p.add_argument("--no-figures", action="store_true", help="write CSV and JSON only")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("-o", "--out", metavar="DIR", required=True,
                   help="output directory: DIR/<study>/ per study")


def plans_from_args(args: argparse.Namespace):
    """(grid, plans) of the studies file, the grid options applied over its protocol."""
    try:
        grid, plans, _ = load_protocol(args.studies, args.model, names=[args.study])
    except ProtocolError as exc:
        raise UsageError(str(exc)) from None
    return grid_over(grid, args), plans


def run(args: argparse.Namespace) -> int:
    at_least("--workers", args.workers, 1)
    grid, plans = plans_from_args(args)
    with tempfile.TemporaryDirectory(prefix="crossgear-study-") as tmp:
        path = fmu_from_args(args, tmp)
        n_points = len(grid.frequencies()) * 2 * sum(len(p.cases) for p in plans)
        bar = counter_bar(not args.no_progress, "study", n_points)

        def progress(done, total, text):
            bar.set_postfix_str(text, refresh=False)
            bar.update(done - bar.n)
        cache = JobCache(args.out, plans, grid, build_identity(path))
        finished = cache.finished()
        if finished:
            print(f"{len(finished)} sweeps taken from an interrupted run of these arguments",
                  file=sys.stderr)
        try:
            results = run_studies(plans, path, grid, workers=args.workers,
                                  progress=None if args.no_progress else progress,
                                  scheduler=args.scheduler, finished=finished,
                                  on_job=cache.keep)
        except KeyboardInterrupt:
            print(f"\ncrossgear study: interrupted; the sweeps finished are kept in "
                  f"{args.out}/<study>/.jobs: the same command again runs the rest",
                  file=sys.stderr)
            raise
        finally:
            bar.close()
    failures = []
    for res in results:
        folder = write_study(res, Path(args.out), figures=not args.no_figures)
        cache.clear(res)
        seconds = [c.seconds[d] for c in res.cases for d in c.rows if c.origin.get(d) == RUN]
        print(f"{folder}: {len(res.cases)} cases, {sum(len(c.rows) for c in res.cases)} "
              f"curves, {len(seconds)} swept now in {sum(seconds):.1f} s "
              f"({sum(seconds) / max(len(seconds), 1):.1f} s per curve)")
        failures += res.errors
    if results:
        print(timing_line(results, args.workers))
    for text in failures:
        print(f"crossgear study: error: {' '.join(text.split())}", file=sys.stderr)
    return 1 if failures else 0


def timing_line(results, workers: int) -> str:
    """This run's wall time and its workers' use: only the sweeps run now count as work (a
    sweep read back from an interrupted run, or copied from an identical case, took no time
    here)."""
    origins = [(c.origin.get(d), c.seconds.get(d, 0.0)) for r in results for c in r.cases
               for d in c.rows]
    run = [seconds for origin, seconds in origins if origin == RUN]
    resumed = sum(origin == RESUMED for origin, _ in origins)
    copied = sum(origin == COPIED for origin, _ in origins)
    wall = results[0].wall_seconds
    others = ", ".join(text for n, text in ((resumed, f"{resumed} read back from an interrupted "
                                                     "run"),
                                            (copied, f"{copied} copied from an identical case"))
                       if n)
    others = f" ({others})" if others else ""
    if not run:
        return f"no sweep run now: all {len(origins)}{others}"
    busy = sum(run)
    return (f"wall time {wall:.1f} s, {busy:.1f} s in the {len(run)} sweeps run now{others}, "
            f"workers {workers}, worker utilization {busy / (wall * workers):.0%}")


COMMAND = Command("study", "run the paper's parameter studies (sweeps both ways per case), "
                  "summaries and figures", configure, run)
