"""`crossgear crosscheck -o DIR`: the FMI Cross-Check kit of CrossGearTrain, and its results.

Writes DIR/fmus/2.0/cs/linux64/CrossGearTrain/<version>/<Model>/ for every model of the kit
file (default models/crosscheck.toml: the FMU with its start values, the reference solver's
<Model>_ref.csv, <Model>_in.csv where inputs drive it, <Model>_ref.opt, README.md), runs each
model under fmpy, libcosim and ecos and files each result under DIR/results/... (passed or
failed by fmpy.cross_check's validate_result), then checks the whole folder with
fmpy.cross_check's validate_vendor_repo, and writes DIR/results.md, the numbers docs/fmi.md
cites (harness/results_docs/crosscheck.py). Exit 0 only if every result passed and the folder
has no problem.
"""
from __future__ import annotations

import argparse
import contextlib
import io
import sys
import time
from pathlib import Path

import numpy as np
from fmpy.cross_check.validate_vendor_repo import validate_repo

from harness.cli.common import Command, UsageError, add_backend
from harness.cosim.availability import missing
from harness.crosscheck import masters
from harness.crosscheck.kit import DEFAULT_KIT, KitError, load_kit, write_kit
from harness.results_docs.crosscheck import write_crosscheck_results


def configure(p: argparse.ArgumentParser) -> None:
    p.add_argument("-o", "--out", metavar="DIR", required=True,
                   help="the vendor repository's root: fmus/ and results/ are written in it")
    p.add_argument("--kit", metavar="TOML", default=str(DEFAULT_KIT),
                   help="kit file (default models/crosscheck.toml)")
    add_backend(p)
    p.add_argument("--master", action="append", choices=masters.MASTERS, metavar="MASTER",
                   help=f"an importing master ({', '.join(masters.MASTERS)}); repeatable; "
                        "default all three")
    p.add_argument("--no-masters", action="store_true",
                   help="write the FMUs and references only (no results/)")


def run(args: argparse.Namespace) -> int:
    if args.no_masters and args.master:
        raise UsageError("--no-masters with --master: give one or the other")
    chosen = [] if args.no_masters else (args.master or list(masters.MASTERS))
    problems = missing(chosen)
    if problems:
        raise UsageError("; ".join(problems) + " (or leave the master out: --master M, "
                         "--no-masters)")
    try:
        kit = load_kit(args.kit)
    except KitError as exc:
        raise UsageError(str(exc)) from None
    out = Path(args.out)
    started = time.perf_counter()
    say = lambda text: print(f"[{time.perf_counter() - started:5.1f} s] {text}", flush=True)
    folders = write_kit(kit, out, backend=args.backend, say=say)
    runs, references = [], {}
    for folder in folders:
        files = masters.model_files(folder)
        references[folder.name] = files.reference
        for master in chosen:
            runs.append(_run_one(out, master, folder, files, say))
    checked = validate_repo(str(out))
    fmu_count, result_count, problems = checked
    print(f"fmpy.cross_check.validate_vendor_repo {out}: {fmu_count} FMUs, {result_count} "
          f"results, {len(problems)} problems")
    for problem in problems:
        print(f"  {problem}")
    doc = write_crosscheck_results(out, getattr(args, "argv", ["crosscheck"]), runs,
                                   references, checked, time.perf_counter() - started,
                                   {m: masters.master_version(m) for m in chosen})
    print(doc)
    failures = sum(r["problem"] is not None for r in runs)
    return 0 if not problems and not failures else 1


def _run_one(out: Path, master: str, folder: Path, files: masters.ModelFiles, say) -> dict:
    """Run and file one result: {model, master, problem (None if it passed), deviation}. A
    master that fails is a failed result, said in one line; the other results go on."""
    record = {"model": folder.name, "master": master, "deviation": None}
    try:
        with _quiet_fmpy_input():
            result = masters.run_model(master, folder, files)
    except Exception as exc:            # the master's own errors: any type
        problem = " ".join(str(exc).split())
        say(f"{folder.name} under {master}: FAILED: {problem}")
        return {**record, "problem": problem}
    problem = masters.write_result(out, master, folder, files, result)
    deviation = _deviation(files.reference, result)
    verdict = "passed" if problem is None else f"FAILED: {problem}"
    say(f"{folder.name} under {master}: {verdict} (largest |result - reference| "
        f"{deviation:.1e} of the signal's range)")
    return {**record, "problem": problem, "deviation": deviation}


def _deviation(reference: np.ndarray, result: np.ndarray) -> float:
    """The largest |result - reference| over the reference's columns, each over its range."""
    worst = 0.0
    for name in reference.dtype.names[1:]:
        span = float(np.ptp(reference[name])) or 1.0
        worst = max(worst, float(np.max(np.abs(result[name] - reference[name]))) / span)
    return worst


@contextlib.contextmanager
def _quiet_fmpy_input():
    """fmpy prints 'Warning: missing input for variable X' for every input the _in.csv leaves
    at its start value, as the kit does on purpose; every other line is passed on."""
    buffer = io.StringIO()
    with contextlib.redirect_stdout(buffer):
        yield
    for line in buffer.getvalue().splitlines():
        if not line.startswith("Warning: missing input for variable"):
            print(line, file=sys.stdout)


COMMAND = Command("crosscheck", "the FMI Cross-Check kit: test FMUs with references, run "
                                "under fmpy, libcosim and ecos, validated", configure, run)
