"""`crossgear verify [--quick | --full] [-o DIR]`: FMU vs reference, table + JSON + Markdown.

The lead registers it in harness/cli.py:
    register(Command("verify", HELP, verify_cli.configure, verify_cli.run))
Exit code 0 if every check passes, 1 if any fails (2 for usage errors, from cli.main).
"""
from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

HELP = "run the FMU and the reference solver on the same cases and compare"
DEFAULT_MODEL = Path(__file__).resolve().parents[1] / "models" / "baseline.toml"


def configure(p: argparse.ArgumentParser) -> None:
    level = p.add_mutually_exclusive_group()
    level.add_argument("--quick", dest="level", action="store_const", const="quick",
                       help="the cases that fit in about a minute (default)")
    level.add_argument("--full", dest="level", action="store_const", const="full",
                       help="adds 300 Hz, the default 200..3000 Hz sweep both ways, the "
                            "chaotic points of both branches and the backward exit spread "
                            "(15-20 min on 2 cores)")
    p.set_defaults(level="quick")
    src = p.add_mutually_exclusive_group()
    src.add_argument("--fmu", metavar="PATH", help="an existing CrossGearTrain.fmu")
    src.add_argument("--model", metavar="TOML", default=None,
                     help=f"model file the FMU is built from (default {DEFAULT_MODEL.name})")
    p.add_argument("--case", metavar="STUDY:N",
                   help="run on case N (1-based) of a study of models/studies.toml, e.g. "
                        "backlash:3; FMU and reference alike")
    p.add_argument("--symmetric", action="store_true",
                   help="leave out the protocol's symmetry-breaking imperfection (by default "
                        "both solvers get models/studies.toml [protocol.set])")
    p.add_argument("--set", metavar="NAME=VALUE", action="append", default=[],
                   help="a start value for the FMU only (fault injection: the reference keeps "
                        "the FMU's declared values)")
    p.add_argument("--tol", metavar="KEY=VALUE", action="append", default=[],
                   help="override a tolerance of harness.verify.TOLERANCES (repeatable)")
    p.add_argument("-o", "--out", metavar="DIR", default="out/verify",
                   help="directory for verify.json and verify.md (default out/verify)")


def _tolerances(items) -> dict:
    from harness.cli import UsageError
    from harness.verify import TOLERANCES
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
    from fmu_src import model_file   # model-file tooling, CLI layer only
    from harness.cli import UsageError
    studies_file = DEFAULT_MODEL.parent / "studies.toml"
    try:
        protocol, studies = model_file.load_studies(
            studies_file, base=model_file.load_model(args.model or DEFAULT_MODEL))
    except model_file.ModelFileError as exc:
        raise UsageError(str(exc)) from None
    values = {} if args.symmetric else dict(protocol.overrides)
    if args.symmetric:
        values["mesh_phase_source"] = protocol.overrides.get("mesh_phase_source", 0)
    if args.case:
        name, _, number = args.case.partition(":")
        by_name = {s.name: s for s in studies}
        if name not in by_name or not number.isdigit() or \
                not 1 <= int(number) <= len(by_name[name].cases):
            cases = "; ".join(f"{s.name}:1..{len(s.cases)}" for s in studies)
            raise UsageError(f"--case {args.case!r}: expected STUDY:N, one of {cases}")
        values.update(by_name[name].cases[int(number) - 1])
    return values


def run(args: argparse.Namespace) -> int:
    from harness import fmu
    from harness import verify as v
    from harness.cli import fmu_from_args, parse_assignments
    tolerances = _tolerances(args.tol)
    both = model_values(args)
    started = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="crossgear-verify-") as tmp:
        path = fmu_from_args(args, tmp)
        values = parse_assignments(args.set, fmu.model_description(path))

        def progress(name, seconds, checks):
            if checks is None:                # a message from inside a long case
                print(f"    {name}", file=sys.stderr, flush=True)
                return
            bad = sum(not c.passed for c in checks)
            print(f"  {name}: {len(checks) - bad}/{len(checks)} pass ({seconds:.1f} s)",
                  file=sys.stderr, flush=True)

        report = v.run_verify(path, args.level, values, tolerances, progress,
                              model_values=both, bars=True)
    report.fmu = str(args.fmu or (args.model or DEFAULT_MODEL))
    print(v.format_table(report.checks))
    json_path, md_path = v.write_reports(report, args.out)
    print(f"{v.summary(report)} (wall {time.perf_counter() - started:.1f} s); "
          f"written {json_path}, {md_path}")
    return 0 if report.passed else 1
