"""`crossgear verify`: the FMU against the reference solver, case by case (docs/model.md §8).
Exits 1 when a check fails."""
from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path
from typing import Optional

from harness.cli.common import (Command, UsageError, add_fmu_source, add_settings,
                                fmu_from_args, settings_from_args)
from harness.output import verify_files
from harness.protocol import (DEFAULT_MODEL, DEFAULT_STUDIES, ProtocolError, protocol_set,
                              study_case)
from harness.verification.run import case_names, run_verify
from harness.verification.tolerances import TOLERANCES

RESUME_DIR = ".resume"     # DIR/.resume: what verify --full finished, while it runs


def configure(p: argparse.ArgumentParser) -> None:
    level = p.add_mutually_exclusive_group()
    level.add_argument("--quick", dest="level", action="store_const", const="quick",
                       help="the cases that fit in about a minute (default)")
    level.add_argument("--full", dest="level", action="store_const", const="full",
                       help="adds 300 Hz, the default 200..3000 Hz sweep both ways, the "
                            "chaotic points of both branches and the backward exit spread "
                            "(15-20 min on 2 cores)")
    p.set_defaults(level="quick")
    add_fmu_source(p)
    p.add_argument("--case", metavar="STUDY:N",
                   help="run on case N (1-based) of a study of models/studies.toml, e.g. "
                        "backlash:3; FMU and reference alike")
    p.add_argument("--symmetric", action="store_true",
                   help="leave out the protocol's symmetry-breaking imperfection (by default "
                        "both solvers get models/studies.toml [protocol.set])")
    add_settings(p, "a start value for the FMU only (fault injection: the reference keeps the "
                    "FMU's declared values)")
    p.add_argument("--tol", metavar="KEY=VALUE", action="append", default=[],
                   help="override a tolerance of harness/verification/tolerances.py "
                        "(repeatable)")
    p.add_argument("--only", metavar="CASE", action="append", default=None,
                   help="run only this case of the level, by its name in verify.md (e.g. "
                        "'static forces', 'periodic 550 Hz'; repeatable)")
    p.add_argument("--scheduler", metavar="ADDRESS",
                   help="--full: run the two default sweeps on the Dask cluster at ADDRESS")
    p.add_argument("-o", "--out", metavar="DIR", default="out/verify",
                   help="directory for verify.json and verify.md (default out/verify)")


def _tolerances(items) -> dict:
    out = {}
    for item in items:
        key, sep, text = item.partition("=")
        key = key.strip()
        if not sep or key not in TOLERANCES:
            raise UsageError(f"--tol {item!r}: expected KEY=VALUE with KEY one of "
                             f"{', '.join(sorted(TOLERANCES))}")
        try:
            out[key] = float(text)
        except ValueError:
            raise UsageError(f"--tol {item!r}: {text!r} is not a number") from None
    return out


def model_values(args) -> dict:
    """The study protocol's values (unless --symmetric) and the --case values, FMU names."""
    model = args.model or DEFAULT_MODEL
    try:
        protocol = protocol_set(DEFAULT_STUDIES, model)
    except ProtocolError as exc:
        raise UsageError(str(exc)) from None
    values = dict(protocol)
    if args.symmetric:
        values = {"mesh_phase_source": protocol.get("mesh_phase_source", 0)}
    if args.case:
        try:
            values.update(study_case(args.case, DEFAULT_STUDIES, model))
        except ProtocolError as exc:
            raise UsageError(f"--case {exc}") from None
    return values


def _progress(name, seconds, checks) -> None:
    if checks is None:                # a message from inside a long case
        print(f"    {name}", file=sys.stderr, flush=True)
        return
    bad = sum(not c.passed for c in checks)
    print(f"  {name}: {len(checks) - bad}/{len(checks)} pass ({seconds:.1f} s)",
          file=sys.stderr, flush=True)


def _only(level: str, names) -> Optional[list]:
    """The --only case names, each checked against the level's."""
    if names is None:
        return None
    known = case_names(level)
    unknown = [n for n in names if n not in known]
    if unknown:
        raise UsageError(f"--only {unknown[0]!r}: not a case of the {level} level; its cases: "
                         + ", ".join(known))
    return list(names)


def run(args: argparse.Namespace) -> int:
    tolerances = _tolerances(args.tol)
    only = _only(args.level, args.only)
    both = model_values(args)
    started = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="crossgear-verify-") as tmp:
        path = fmu_from_args(args, tmp)
        values = settings_from_args(args, path)
        resume = Path(args.out) / RESUME_DIR
        if args.level == "full" and resume.exists():
            print(f"  continuing from {resume}: parts an interrupted run of these arguments "
                  "finished are read back", file=sys.stderr)
        report = run_verify(path, args.level, values, tolerances, _progress,
                            model_values=both, bars=True, scheduler=args.scheduler,
                            resume_dir=resume, only=only)
    report.fmu = str(args.fmu or (args.model or DEFAULT_MODEL))
    print(verify_files.format_table(report.checks))
    json_path, md_path = verify_files.write_reports(report, args.out)
    print(f"{verify_files.summary(report)} (wall {time.perf_counter() - started:.1f} s); "
          f"written {json_path}, {md_path}")
    return 0 if report.passed else 1


COMMAND = Command("verify", "run the FMU and the reference solver on the same cases and "
                  "compare", configure, run)
