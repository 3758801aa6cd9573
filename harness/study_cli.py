"""`crossgear study NAME|all`: the parameter studies of SPEC §6 into DIR/<study>/.

    crossgear study backlash -o studies                 # the default grid of studies.toml
    crossgear study all --workers 2 -o studies
    crossgear study kappa --fmin 600 --fmax 2400 --df 300 --settle 50 --record 30 -o out

Exposes configure(parser) and run(args) -> exit code for harness/cli.py's COMMANDS table;
main(argv) runs the subcommand on its own (tests, `python -m harness.study_cli`).

The studies file (default models/studies.toml) and the model (default models/baseline.toml)
are read with fmu_src.model_file, and the FMU is built with fmu_src.exporter.export: build
and model-file tooling, used from the CLI layer only, as `crossgear export` does. harness/
study.py itself sees FMU names and SI values only. Study names are those of the studies file;
`load` is accepted for `torque` (the paper's "load torque" study).

Errors a user can cause are one line on stderr, exit code 2. A failing sweep job does not stop
the others: every result is written, then each failure is reported on one line (exit 2).
"""
from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path
from typing import Optional, Sequence

ROOT = Path(__file__).resolve().parents[1]
DEFAULT_STUDIES = ROOT / "models" / "studies.toml"
DEFAULT_MODEL = ROOT / "models" / "baseline.toml"
ALIASES = {"load": "torque", "torque": "torque"}   # the paper calls the torque study "load"
SWEPT = ("f_mesh", "stats_reset")                  # driven by the sweep, never a case value
HELP = "run the paper's parameter studies (sweeps both ways per case), summaries and figures"


class StudyUsageError(ValueError):
    """A command-line value or file that cannot be used; the message says which and why."""


def configure(p: argparse.ArgumentParser) -> None:
    p.add_argument("study", metavar="STUDY",
                   help="a study of the studies file (backlash, kappa, twist, helix, torque "
                        "alias load) or all")
    p.add_argument("--studies", metavar="TOML", default=str(DEFAULT_STUDIES),
                   help="the studies file (default models/studies.toml)")
    p.add_argument("--model", metavar="TOML", default=str(DEFAULT_MODEL),
                   help="the model the cases vary (default models/baseline.toml); its FMU is "
                        "built once into a temporary folder")
    p.add_argument("--fmu", metavar="PATH", default=None,
                   help="use this prebuilt FMU instead of building --model (it must have been "
                        "exported from --model)")
    for opt, unit, what in (("--fmin", "HZ", "lowest mesh frequency"),
                            ("--fmax", "HZ", "highest mesh frequency"),
                            ("--df", "HZ", "frequency step")):
        p.add_argument(opt, metavar=unit, type=float, default=None,
                       help=f"{what} (default: the studies file's protocol)")
    p.add_argument("--settle", metavar="N", type=int, default=None,
                   help="mesh periods settled at each point (default: the protocol's)")
    p.add_argument("--record", metavar="N", type=int, default=None,
                   help="mesh periods recorded at each point (default: the protocol's)")
    p.add_argument("--workers", metavar="N", type=int, default=1,
                   help="worker processes, one (case, direction) sweep each (default 1)")
    p.add_argument("--no-figures", action="store_true", help="write CSV and JSON only")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("-o", "--out", metavar="DIR", required=True,
                   help="output directory: DIR/<study>/ per study")


def load_plans(args):
    """(grid, plans, protocol overrides) from the studies and model files."""
    from fmu_src import model_file   # model-file tooling, CLI layer only
    from harness import study as st
    from harness import sweep as sw
    try:
        base = model_file.load_model(args.model)
        protocol, studies = model_file.load_studies(args.studies, base=base)
    except model_file.ModelFileError as exc:
        raise StudyUsageError(str(exc)) from None
    except OSError as exc:
        raise StudyUsageError(f"{exc.filename}: {exc.strerror}") from None
    if abs(protocol.b_c - sw.B_C) > 1e-12 * sw.B_C:
        raise StudyUsageError(f"{args.studies}: protocol.b_c = {protocol.b_c:g} m, but the "
                              f"harness normalizes by b_c = {sw.B_C:g} m (SPEC §6)")
    names = [s.name for s in studies]
    wanted = args.study
    if wanted == "all":
        chosen = list(studies)
    else:
        name = ALIASES.get(wanted, wanted) if wanted not in names else wanted
        if name not in names:
            raise StudyUsageError(f"study {wanted!r}: not in {args.studies} (studies: "
                                  f"{', '.join(names)}, all; load = torque)")
        chosen = [s for s in studies if s.name == name]
    grid = st.Grid(
        f_min=protocol.f_min if args.fmin is None else args.fmin,
        f_max=protocol.f_max if args.fmax is None else args.fmax,
        df=protocol.df if args.df is None else args.df,
        settle=protocol.settle_periods if args.settle is None else args.settle,
        record=protocol.record_periods if args.record is None else args.record)
    if grid.settle < 0:
        raise StudyUsageError(f"--settle {grid.settle}: must be >= 0")
    if grid.record < 1:
        raise StudyUsageError(f"--record {grid.record}: must be >= 1")
    try:
        grid.frequencies()
    except ValueError as exc:
        raise StudyUsageError(f"--fmin/--fmax/--df: {exc}") from None
    plans = []
    for s in chosen:
        cases = []
        for n, case in enumerate(s.cases, 1):
            swept = sorted(set(SWEPT) & set(case))
            if swept:
                raise StudyUsageError(f"{args.studies}: study {s.name!r} case {n}: {swept[0]} "
                                      "is driven by the sweep and cannot be a case value")
            cases.append({**protocol.overrides, **case})
        plans.append(st.StudyPlan(s.name, s.label, tuple(s.values), tuple(cases)))
    return grid, plans


def run(args: argparse.Namespace) -> int:
    from harness import study as st
    from harness.cli import fmu_from_args
    if args.workers < 1:
        raise StudyUsageError(f"--workers {args.workers}: must be >= 1")
    grid, plans = load_plans(args)
    out = Path(args.out)
    with tempfile.TemporaryDirectory(prefix="crossgear-study-") as tmp:
        path = fmu_from_args(args, tmp)
        bar = None
        progress = None
        if not args.no_progress:
            from tqdm import tqdm
            n_points = len(grid.frequencies()) * 2 * sum(len(p.cases) for p in plans)
            bar = tqdm(total=n_points, unit="pt", desc="study", dynamic_ncols=True)

            def progress(done, total, text):
                bar.set_postfix_str(text, refresh=False)
                bar.update(done - bar.n)
        try:
            results = st.run_studies(plans, path, grid, workers=args.workers,
                                     progress=progress)
        finally:
            if bar is not None:
                bar.close()
    failures = []
    for res in results:
        folder = st.write_study(res, out, figures=not args.no_figures)
        curves = sum(len(c.rows) for c in res.cases)
        seconds = [s for c in res.cases for s in c.seconds.values()]
        print(f"{folder}: {len(res.cases)} cases, {curves} curves, "
              f"{sum(seconds):.1f} s of sweeps ({sum(seconds) / max(len(seconds), 1):.1f} s per "
              f"curve)")
        failures += res.errors
    if results:
        wall = results[0].wall_seconds
        busy = sum(s for r in results for c in r.cases for s in c.seconds.values())
        print(f"wall time {wall:.1f} s, {busy:.1f} s in sweeps, workers {args.workers}, "
              f"worker utilization {busy / (wall * args.workers):.0%}")
    for text in failures:
        print(f"crossgear study: error: {' '.join(text.split())}", file=sys.stderr)
    return 2 if failures else 0


def main(argv: Optional[Sequence[str]] = None) -> int:
    """`crossgear study ...` by itself (same errors and exit codes as the crossgear CLI)."""
    from harness.cli import main as crossgear
    return crossgear(["study", *(sys.argv[1:] if argv is None else argv)])


if __name__ == "__main__":
    sys.exit(main())
