"""What every `crossgear` subcommand shares: the FMU source, --set, grids, usage errors.

A subcommand module defines COMMAND = Command(name, help, configure, run); harness/cli/
__init__.py lists them. Errors a user can cause raise UsageError (exit 2, one line).
"""
from __future__ import annotations

import argparse
import tempfile
from contextlib import contextmanager
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Callable, Iterator, Optional, Sequence

from harness import fmi
from harness.build import BACKENDS, DEFAULT_BACKEND, build_fmu
from harness.protocol import (DEFAULT_MODEL, DEFAULT_STUDIES, DF, DRIVEN, F_MAX, F_MIN, Grid,
                              ProtocolError, frequencies, parse_settings, protocol_set)


# What a continuation drives at every point: the mesh frequency it prescribes, the statistics
# reset of each window, and the mesh phase source (prescribed, docs/model.md §6)
CONTINUATION_DRIVEN = DRIVEN + ("mesh_phase_source",)


class UsageError(ValueError):
    """A command-line value that cannot be used; the message says which and why."""


@dataclass(frozen=True)
class Command:
    name: str
    help: str
    configure: Callable[[argparse.ArgumentParser], None]
    run: Callable[[argparse.Namespace], int]


# ---- options ------------------------------------------------------------------------------

def add_fmu_source(p: argparse.ArgumentParser) -> None:
    """--fmu PATH | --model TOML (default the baseline), --backend: what fmu_from_args
    reads."""
    src = p.add_mutually_exclusive_group()
    src.add_argument("--fmu", metavar="PATH", help="the CrossGearTrain.fmu to run")
    src.add_argument("--model", metavar="TOML",
                     help="a model file: the FMU is built from it into a temporary folder "
                          "(default models/baseline.toml)")
    add_backend(p)


def add_backend(p: argparse.ArgumentParser) -> None:
    """--backend native|pythonfmu: how CrossGearTrain.fmu is built (harness.build)."""
    p.add_argument("--backend", choices=BACKENDS, default=None,
                   help=f"how the FMU is built: native (C, gcc; no Python inside) or "
                        f"pythonfmu (default {DEFAULT_BACKEND}; pythonfmu with a note when "
                        "gcc is missing)")


def add_settings(p: argparse.ArgumentParser, what: str = "an FMU parameter or input start "
                 "value") -> None:
    p.add_argument("--set", metavar="NAME=VALUE", action="append", default=[],
                   help=f"{what}, as in a model file: SI units, or a unit suffix "
                        "(beta_deg=20, w_in_start_rpm=600, b_mm=0.1) (repeatable)")


def add_studies_file(p: argparse.ArgumentParser) -> None:
    p.add_argument("--studies", metavar="TOML", default=str(DEFAULT_STUDIES),
                   help="the studies file whose [protocol.set] gives the sweep's FMU values "
                        "(default models/studies.toml)")


def add_model_options(p: argparse.ArgumentParser, studies: bool = True) -> None:
    """--fmu | --model, --studies (the protocol's file) and --set."""
    add_fmu_source(p)
    if studies:
        add_studies_file(p)
    add_settings(p)


def add_frequency_grid(p: argparse.ArgumentParser) -> None:
    """--fmin, --fmax, --df: the sweep grid of docs/model.md §6."""
    p.add_argument("--fmin", metavar="HZ", type=float, default=F_MIN,
                   help=f"lowest mesh frequency (default {F_MIN:g})")
    p.add_argument("--fmax", metavar="HZ", type=float, default=F_MAX,
                   help=f"highest mesh frequency (default {F_MAX:g})")
    p.add_argument("--df", metavar="HZ", type=float, default=DF,
                   help=f"frequency step (default {DF:g})")


def add_where(p: argparse.ArgumentParser, workers_help: str) -> None:
    """--workers N | --scheduler ADDRESS: where the sweeps run."""
    where = p.add_mutually_exclusive_group()
    where.add_argument("--workers", metavar="N", type=int, default=1, help=workers_help)
    where.add_argument("--scheduler", metavar="ADDRESS",
                       help="run the sweeps on the Dask cluster at ADDRESS (tcp://host:8786)")


def add_out_dir(p: argparse.ArgumentParser, default: str = "out") -> None:
    p.add_argument("-o", "--out", metavar="DIR", default=default,
                   help=f"output directory (default: {default})")


# ---- values -------------------------------------------------------------------------------

def grid_from_args(args: argparse.Namespace) -> list[float]:
    try:
        return frequencies(args.fmin, args.fmax, args.df)
    except ValueError as exc:
        raise UsageError(f"--fmin/--fmax/--df: {exc}") from None


def add_protocol_grid(p: argparse.ArgumentParser) -> None:
    """--fmin/--fmax/--df/--settle/--record over the studies file's protocol (grid_over)."""
    for opt, unit, what in (("--fmin", "HZ", "lowest mesh frequency"),
                            ("--fmax", "HZ", "highest mesh frequency"),
                            ("--df", "HZ", "frequency step")):
        p.add_argument(opt, metavar=unit, type=float, default=None,
                       help=f"{what} (default: the studies file's protocol)")
    p.add_argument("--settle", metavar="N", type=int, default=None,
                   help="mesh periods settled at each point (default: the protocol's, 200)")
    p.add_argument("--record", metavar="N", type=int, default=None,
                   help="mesh periods recorded at each point (default: the protocol's, 100)")


def grid_over(grid: Grid, args: argparse.Namespace) -> Grid:
    """The protocol's grid with the options of add_protocol_grid given, checked."""
    given = {"f_min": args.fmin, "f_max": args.fmax, "df": args.df, "settle": args.settle,
             "record": args.record}
    grid = replace(grid, **{k: v for k, v in given.items() if v is not None})
    at_least("--settle", grid.settle, 0)
    at_least("--record", grid.record, 1)
    grid_from_args(argparse.Namespace(fmin=grid.f_min, fmax=grid.f_max, df=grid.df))
    return grid


def at_least(option: str, value, low) -> None:
    if value < low:
        raise UsageError(f"{option} {value}: must be >= {low}")


def fmu_from_args(args: argparse.Namespace, folder) -> Path:
    """The FMU a command works on: --fmu as given, else built from --model (default the
    baseline) into folder with --backend, for this machine (build_fmu's this_machine)."""
    backend = getattr(args, "backend", None)
    if getattr(args, "fmu", None) is not None:
        path = Path(args.fmu)
        if backend is not None:
            raise UsageError(f"--backend {backend}: the FMU is given (--fmu {path}), not built")
        if not path.is_file():
            raise UsageError(f"{path}: no such FMU file")
        return path
    return build_fmu(getattr(args, "model", None) or DEFAULT_MODEL, folder, backend=backend,
                     this_machine=True)


def settings_from_args(args: argparse.Namespace, fmu_path: Path,
                       driven: Sequence[str] = ()) -> dict:
    """--set values by FMU name, SI: model-file syntax, then checked by the FMU's own model
    description (type, range); a value the command drives is refused."""
    try:
        given = parse_settings(args.set)
    except ProtocolError as exc:
        raise UsageError(str(exc)) from None
    variables = fmi.variables_by_name(fmi.model_description(fmu_path))
    for name, value in given.items():
        var = fmi.lookup(variables, name)
        if not fmi.settable(var):
            raise UsageError(f"--set {name}: is an {var.causality}; only parameters and inputs "
                             "can be set")
        given[name] = fmi.check_value(var, value)
    fixed = sorted(set(driven) & set(given))
    if fixed:
        raise UsageError(f"--set {fixed[0]}: is driven by the command and cannot be set")
    return given


def protocol_values(args: argparse.Namespace) -> dict:
    """The study protocol's FMU values ([protocol.set] of --studies) over --model."""
    try:
        return protocol_set(getattr(args, "studies", None) or DEFAULT_STUDIES,
                            getattr(args, "model", None))
    except ProtocolError as exc:
        raise UsageError(str(exc)) from None


@contextmanager
def fmu_with_settings(args: argparse.Namespace, driven: Sequence[str] = ()
                      ) -> Iterator[tuple[Path, dict]]:
    """(FMU path, start values): the protocol's values under --set, the FMU built into a
    temporary folder kept for the block when --fmu is not given."""
    with tempfile.TemporaryDirectory(prefix=f"crossgear-{args.command}-") as tmp:
        path = fmu_from_args(args, tmp)
        given = settings_from_args(args, path, driven)
        yield path, {**protocol_values(args), **given}


def partial_written(exc, count: int, target: Path) -> RuntimeError:
    """The error a command raises after writing what a failing run finished."""
    return RuntimeError(f"{exc} ({count} results computed before the failure written to "
                        f"{target})")


def optional_path(value: Optional[str]) -> Optional[str]:
    return str(value) if value else None
