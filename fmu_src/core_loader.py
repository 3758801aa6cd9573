"""Load the numerical core from a stable, content-addressed place, so numba's cache survives.

numba keeps its compiled cache beside the source file. fmpy unpacks an FMU into a new temporary
folder on every run, so a core imported straight from the unpacked resources would compile
again at every instantiation. load_core() therefore copies the core package, once, to

    <cache root>/core-<hash>/crossgear_core_<hash>/

where <hash> is the SHA-256 (16 hex digits) of the core's .py files (sorted relative paths and
bytes), and imports it from there under the package name ``crossgear_core_<hash>``. The same
content gives the same directory and the same compiled cache, shared by every FMU and process;
different content gives a different package name, so two core versions coexist in one process.
The core uses relative imports only, so any package name works.

Cache root: $CROSSGEAR_CACHE_DIR, else ~/.cache/crossgeartrain. If that is not writable, a fresh
temporary directory is used instead and the caller is told (it still works, it just compiles
every time).

This file ships inside the FMU and is loaded by file location under a unique module name (two
FMUs in one process must not share it by name): pure standard library, no package imports.
"""
from __future__ import annotations

import hashlib
import importlib.metadata
import importlib.util
import os
import re
import shutil
import sys
import tempfile
import threading
from pathlib import Path
from typing import Callable, Optional

ENV_CACHE_DIR = "CROSSGEAR_CACHE_DIR"
DEFAULT_CACHE_DIR = Path("~/.cache/crossgeartrain")
PACKAGE_PREFIX = "crossgear_core_"
HASH_LENGTH = 16

_LOCK = threading.Lock()


class CoreLoadError(RuntimeError):
    """The core could not be found, copied or imported; the message names the path."""


def source_files(source_dir: Path) -> list[Path]:
    """The core's .py files relative to `source_dir`, sorted, without __pycache__."""
    files = [p.relative_to(source_dir) for p in source_dir.rglob("*.py")
             if "__pycache__" not in p.parts]
    return sorted(files, key=lambda p: p.as_posix())


def content_hash(source_dir: str | Path) -> str:
    """SHA-256 over the sorted relative paths and bytes of the .py files, 16 hex digits."""
    source_dir = Path(source_dir)
    digest = hashlib.sha256()
    for rel in source_files(source_dir):
        data = (source_dir / rel).read_bytes()
        digest.update(rel.as_posix().encode("utf-8") + b"\0")
        digest.update(len(data).to_bytes(8, "little") + data)
    return digest.hexdigest()[:HASH_LENGTH]


def default_cache_root() -> Path:
    env = os.environ.get(ENV_CACHE_DIR, "").strip()
    return Path(env).expanduser() if env else DEFAULT_CACHE_DIR.expanduser()


def _writable_root(root: Path) -> bool:
    try:
        root.mkdir(parents=True, exist_ok=True)
        fd, probe = tempfile.mkstemp(dir=root, prefix=".probe-")
        os.close(fd)
        os.unlink(probe)
        return True
    except OSError:
        return False


def _copy_package(source_dir: Path, files: list[Path], dest: Path) -> None:
    for rel in files:
        target = dest / rel
        target.parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(source_dir / rel, target)


def _install(source_dir: Path, digest: str, root: Path) -> Path:
    """Copy the core to root/core-<hash>/crossgear_core_<hash> unless there; return that path.

    The copy goes to a temporary sibling first and is renamed into place, which is atomic: a
    reader sees either no package or a complete one. If another process won the race, its copy
    is used. A copy whose content no longer matches its hash is moved aside and replaced.
    """
    package = root / f"core-{digest}" / f"{PACKAGE_PREFIX}{digest}"
    if package.is_dir() and content_hash(package) == digest:
        return package
    package.parent.mkdir(parents=True, exist_ok=True)
    if package.exists():  # damaged or edited by hand: move it aside, never import it
        os.replace(package, tempfile.mkdtemp(dir=package.parent, prefix=".stale-"))
    staging = Path(tempfile.mkdtemp(dir=package.parent, prefix=".tmp-"))
    try:
        _copy_package(source_dir, source_files(source_dir), staging)
        try:
            os.rename(staging, package)
        except OSError:
            if not package.is_dir():  # not a lost race: a real failure
                raise
    finally:
        shutil.rmtree(staging, ignore_errors=True)
    if content_hash(package) != digest:
        raise CoreLoadError(f"{package}: copied core does not match its content hash {digest}")
    return package


def _import_package(name: str, package: Path):
    init = package / "__init__.py"
    spec = importlib.util.spec_from_file_location(
        name, init, submodule_search_locations=[str(package)])
    if spec is None or spec.loader is None:
        raise CoreLoadError(f"{init}: cannot create an import spec")
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    try:
        spec.loader.exec_module(module)
    except BaseException:
        for key in [k for k in sys.modules if k == name or k.startswith(name + ".")]:
            del sys.modules[key]
        raise
    return module


def load_core(source_dir: str | Path, cache_root: Optional[str | Path] = None,
              report: Optional[Callable[[str], None]] = None):
    """Import the core package found in `source_dir` from the content-addressed cache.

    Returns the package module (named crossgear_core_<hash>). Same content in one process
    returns the module already imported. `report`, if given, receives one line saying where
    the core was loaded from (on every call), and a warning line if the cache root was not
    writable. The module
    carries __core_hash__, __core_dir__ and __core_cache_persistent__ for inspection.
    """
    source_dir = Path(source_dir)
    if not (source_dir / "__init__.py").is_file():
        raise CoreLoadError(f"{source_dir}: not a Python package (no __init__.py)")
    say = report or (lambda message: None)
    digest = content_hash(source_dir)
    name = f"{PACKAGE_PREFIX}{digest}"
    with _LOCK:
        module = sys.modules.get(name)
        if module is not None:
            say(f"core {digest} loaded from {getattr(module, '__core_dir__', '?')} "
                "(already imported in this process)")
            return module
        root = Path(cache_root).expanduser() if cache_root is not None else default_cache_root()
        persistent = _writable_root(root)
        if not persistent:
            fallback = Path(tempfile.mkdtemp(prefix="crossgear-cache-"))
            say(f"core cache {root} is not writable: using {fallback} (numba compiles again "
                f"in every process); set {ENV_CACHE_DIR} to a writable directory")
            root = fallback
        try:
            package = _install(source_dir, digest, root)
        except OSError as exc:
            raise CoreLoadError(f"{root}: cannot install the core there: {exc}") from None
        module = _import_package(name, package)
        module.__core_hash__ = digest
        module.__core_dir__ = str(package)
        module.__core_cache_persistent__ = persistent
        say(f"core {digest} loaded from {package}")
        return module


# ---- requirements -----------------------------------------------------------------------

_REQUIREMENT = re.compile(r"^\s*([A-Za-z0-9][A-Za-z0-9._-]*)\s*(?:>=\s*([0-9][0-9A-Za-z.+-]*))?"
                          r"\s*$")


def _release(version: str) -> tuple[int, ...]:
    parts = []
    for piece in version.split("."):
        digits = re.match(r"\d+", piece)
        if digits is None:
            break
        parts.append(int(digits.group()))
    return tuple(parts)


def check_requirements(requirements_txt: str | Path) -> list[str]:
    """The requirements of `requirements_txt` that are not met, each as a readable line.

    Understands one requirement a line, ``name`` or ``name>=version``; blank lines and
    ``#`` comments are ignored. A line it cannot parse is reported as unmet, not skipped.
    """
    path = Path(requirements_txt)
    try:
        lines = path.read_text(encoding="utf-8").splitlines()
    except OSError as exc:
        return [f"{path}: cannot read the requirements: {exc.strerror or exc}"]
    missing = []
    for line in lines:
        text = line.split("#", 1)[0].strip()
        if not text:
            continue
        match = _REQUIREMENT.match(text)
        if match is None:
            missing.append(f"{text} (cannot parse this requirement in {path})")
            continue
        dist, lower = match.groups()
        try:
            installed = importlib.metadata.version(dist)
        except importlib.metadata.PackageNotFoundError:
            missing.append(f"{text} (not installed)")
            continue
        if lower is not None and _release(installed) < _release(lower):
            missing.append(f"{text} (installed {installed})")
    return missing
