"""The digest of the sources that decide reproduce's numbers: the model files, the FMU's
sources and the harness code that runs, analyses and judges them.

    source_digest()        # 'sha256:…' of this tree's number-deciding sources

`reproduce` records it (reproduce.json, versions.sources), docs/results.md carries the one of
the run it was written from, and a test compares that with this tree's: a change of the model,
its core or a rule makes results.md stale until a full `reproduce` writes it again.

Code is digested without what cannot move a number: a Python module as its syntax tree with
the docstrings taken out (comments are not in the tree), a C file with its comments and
whitespace taken out. So documenting the code leaves results.md current; changing it does not.
"""
from __future__ import annotations

import ast
import hashlib
import re
from pathlib import Path
from typing import Iterable

ROOT = Path(__file__).resolve().parents[1]

# What decides the numbers of `reproduce` (relative to the tree's root), and what under those
# folders only draws, reports or serves other commands.
NUMBER_SOURCES = ("models", "fmu_src", "harness")
NOT_NUMBERS = ("models/drivetrain", "models/crosscheck.toml",       # cosim, crosscheck
               "fmu_src/components",                       # the drivetrain's FMUs (cosim)
               "harness/cli", "harness/cosim", "harness/crosscheck", "harness/cluster.py",
               "harness/experiments/atlas.py", "harness/experiments/cosim.py",
               "harness/output/atlas_plots.py", "harness/output/atlas_store.py",
               "harness/output/cosim_files.py", "harness/output/cosim_plots.py",
               "harness/output/plots.py", "harness/output/regimes.py",
               "harness/output/nonlinear_plots.py", "harness/output/orbits_plots.py",
               "harness/report.py", "harness/report_claims.py", "harness/report_html.py",
               "harness/report_results.py", "harness/progress.py", "harness/sources.py")
SUFFIXES = (".py", ".c", ".h", ".toml", ".csv")

_C_COMMENT = re.compile(r"/\*.*?\*/|//[^\n]*", re.S)


def source_files(root: Path = ROOT) -> list[Path]:
    """The number-deciding files under `root`, in a fixed order."""
    out = []
    for top in NUMBER_SOURCES:
        for path in sorted((root / top).rglob("*")):
            rel = path.relative_to(root).as_posix()
            if (path.suffix in SUFFIXES and path.is_file() and "__pycache__" not in rel
                    and not any(rel == x or rel.startswith(x + "/") for x in NOT_NUMBERS)):
                out.append(path)
    return out


def _canonical(path: Path) -> bytes:
    text = path.read_text(encoding="utf-8")
    if path.suffix == ".py":
        tree = ast.parse(text)
        for node in ast.walk(tree):
            body = getattr(node, "body", None)
            if (isinstance(node, (ast.Module, ast.ClassDef, ast.FunctionDef,
                                  ast.AsyncFunctionDef)) and body
                    and isinstance(body[0], ast.Expr)
                    and isinstance(body[0].value, ast.Constant)
                    and isinstance(body[0].value.value, str)):
                node.body = body[1:] or [ast.Pass()]
        return ast.dump(tree).encode()
    if path.suffix in (".c", ".h"):
        return " ".join(_C_COMMENT.sub(" ", text).split()).encode()
    return text.encode()


def source_digest(root: Path = ROOT, files: Iterable[Path] | None = None) -> str:
    h = hashlib.sha256()
    for path in (source_files(root) if files is None else files):
        h.update(path.relative_to(root).as_posix().encode() + b"\0")
        h.update(_canonical(path) + b"\0")
    return "sha256:" + h.hexdigest()
