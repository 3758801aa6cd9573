"""What a long verification has finished, kept on disk so that an interrupted run resumes.

    kept = Resume(folder, fingerprint)
    runs = kept.get_or_run("sweep backward", lambda: ...)    # computed once, then read back

`crossgear verify --full` keeps each direction of its default sweep (both solvers, with every
point's FMU state), each chaotic point and the exit spread as they finish. Started again with
the same arguments (the same FMU build, level, model values, tolerances), it reads them back
instead of running them, and its reports are the same. The files are pickles of the
verification's own results, written aside and renamed, read only under the fingerprint of
the run that wrote them; they are removed when the run completes.
"""
from __future__ import annotations

import hashlib
import json
import os
import pickle
import shutil
from pathlib import Path
from typing import Any, Callable, Mapping

from harness.jsondata import jsonable


def fingerprint(parts: Mapping[str, Any]) -> str:
    """A digest of what a verification's results depend on."""
    text = json.dumps(jsonable(parts, str), sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()


class Resume:
    def __init__(self, folder: str | Path, key: str):
        self.folder, self.key = Path(folder), key

    def _path(self, name: str) -> Path:
        slug = "".join(c if c.isalnum() else "_" for c in name)
        return self.folder / f"{slug}.pickle"

    def get_or_run(self, name: str, compute: Callable[[], Any]) -> Any:
        """The kept result of `name` if this run's fingerprint wrote it, else compute()."""
        value = self.get(name)
        if value is not None:
            return value
        value = compute()
        self.put(name, value)
        return value

    def get(self, name: str) -> Any:
        """The kept result of `name` if this run's fingerprint wrote it, else None."""
        try:
            with open(self._path(name), "rb") as fh:
                key, value = pickle.load(fh)
        except (OSError, pickle.UnpicklingError, EOFError, ValueError, TypeError):
            return None
        return value if key == self.key else None

    def put(self, name: str, value: Any) -> None:
        self.folder.mkdir(parents=True, exist_ok=True)
        path = self._path(name)
        partial = path.with_name(f"{path.name}.{os.getpid()}.tmp")
        with open(partial, "wb") as fh:
            pickle.dump((self.key, value), fh)
        partial.replace(path)

    def clear(self) -> None:
        shutil.rmtree(self.folder, ignore_errors=True)
