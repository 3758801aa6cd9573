"""The digests of the sources that decide the numbers of each generated document: the model
files, the FMU's sources and the harness code that runs, analyses and judges them.

    source_digest()                 # 'sha256:…' of what decides reproduce's numbers
    source_digest(kind="atlas")     # ... of `crossgear atlas`'s (DOCUMENTS: one set per kind)

`reproduce` records its digest (reproduce.json, versions.sources) and `atlas`, `cosim` and
`crosscheck` theirs (harness/results_docs); docs/results.md and docs/results-*.md carry the one
of the run they were written from, and tests/test_documents.py compares each with this tree's:
a change of the model, its core or a rule makes a document stale until its command writes it
again (docs/regenerate.sh).

Code is digested without what cannot move a number: a Python module as its syntax tree with
the docstrings taken out (comments are not in the tree), a C file with its comments and
whitespace taken out. So documenting the code leaves the documents current; changing it does
not.
"""
from __future__ import annotations

import ast
import hashlib
import re
import subprocess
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
               "harness/report_results.py", "harness/results_docs", "harness/progress.py",
               "harness/sources.py")
# What decides each generated document's numbers beyond reproduce's (taken back from
# NOT_NUMBERS): every command here builds the native FMU on the components' C glue
# (fmu_src/components), reads its own command line's defaults (harness/cli/<command>.py,
# common.py) and computes its document's numbers in harness/results_docs/<kind>.py.
_COMMAND = ("fmu_src/components", "harness/cli/common.py")
DOCUMENTS = {
    "reproduce": (),
    "atlas": _COMMAND + ("harness/cli/atlas.py", "harness/cluster.py",
                         "harness/experiments/atlas.py", "harness/output/atlas_store.py",
                         "harness/output/atlas_plots.py",      # safe_region_array
                         "harness/results_docs/atlas.py"),
    # the drivetrain's run-up and coast-down, set against a `crossgear sweep` CSV
    "cosim": _COMMAND + ("models/drivetrain", "harness/cosim", "harness/cli/cosim.py",
                         "harness/cli/sweep.py", "harness/experiments/cosim.py",
                         "harness/output/cosim_files.py", "harness/results_docs/cosim.py"),
    # the kit's FMUs and references (the reference solver is in reproduce's set already)
    "crosscheck": _COMMAND + ("models/crosscheck.toml", "harness/crosscheck",
                              "harness/cosim/master_threads.py", "harness/cli/crosscheck.py",
                              "harness/results_docs/crosscheck.py"),
}
SUFFIXES = (".py", ".c", ".h", ".toml", ".csv")

_C_COMMENT = re.compile(r"/\*.*?\*/|//[^\n]*", re.S)


def _under(rel: str, paths: Iterable[str]) -> bool:
    return any(rel == x or rel.startswith(x + "/") for x in paths)


def source_files(root: Path = ROOT, kind: str = "reproduce") -> list[Path]:
    """The files under `root` that decide the numbers of `kind` (a key of DOCUMENTS), in a
    fixed order."""
    if kind not in DOCUMENTS:
        raise ValueError(f"kind {kind!r}: choose one of {', '.join(DOCUMENTS)}")
    extra = DOCUMENTS[kind]
    out = []
    for top in NUMBER_SOURCES:
        for path in sorted((root / top).rglob("*")):
            rel = path.relative_to(root).as_posix()
            if (path.suffix in SUFFIXES and path.is_file() and "__pycache__" not in rel
                    and (not _under(rel, NOT_NUMBERS) or _under(rel, extra))):
                out.append(path)
    return out


_CANONICAL: dict[tuple[str, bytes], bytes] = {}   # (suffix, sha256 of the text) -> form


def _canonical(path: Path) -> bytes:
    """The file's number-deciding form, once per content in a process: every kind's digest
    and every document's head reads the same files, and parsing them is most of the time."""
    text = path.read_text(encoding="utf-8")
    key = (path.suffix, hashlib.sha256(text.encode()).digest())
    if key not in _CANONICAL:
        _CANONICAL[key] = _canonical_form(text, path.suffix)
    return _CANONICAL[key]


def _canonical_form(text: str, suffix: str) -> bytes:
    if suffix == ".py":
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
    if suffix in (".c", ".h"):
        return " ".join(_C_COMMENT.sub(" ", text).split()).encode()
    return text.encode()


def source_digest(root: Path = ROOT, files: Iterable[Path] | None = None,
                  kind: str = "reproduce") -> str:
    h = hashlib.sha256()
    for path in (source_files(root, kind) if files is None else files):
        h.update(path.relative_to(root).as_posix().encode() + b"\0")
        h.update(_canonical(path) + b"\0")
    return "sha256:" + h.hexdigest()


def revision(root: Path = ROOT) -> str:
    """The tree's commit, short, with " (modified)" when its sources (NUMBER_SOURCES: the
    models, the FMU's sources, the harness) differ from it; "?" without git. Outputs and
    documents do not count: a script that copies a run's figures into docs/ before its next
    run leaves the next run's commit as it is."""
    try:
        rev = subprocess.run(["git", "-C", str(root), "rev-parse", "--short", "HEAD"],
                             capture_output=True, text=True, timeout=10)
        dirty = subprocess.run(["git", "-C", str(root), "status", "--porcelain", "--",
                                *NUMBER_SOURCES], capture_output=True, text=True, timeout=10)
    except (OSError, subprocess.SubprocessError):
        return "?"
    if rev.returncode != 0:
        return "?"
    return rev.stdout.strip() + (" (modified)" if dirty.stdout.strip() else "")
