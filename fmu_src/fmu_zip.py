"""Writing an FMU's zip, for every exporter: to a temporary file beside the target, then
replacing the target, so a failed or interrupted write never leaves half an FMU where a
whole one was.

    write_fmu(target, [("modelDescription.xml", xml), ("binaries/linux64/X.so", path)])
    with_model_description(built, target, lambda xml: new_xml)   # a pythonfmu build, rewritten
"""
from __future__ import annotations

import os
import tempfile
import zipfile
from contextlib import contextmanager
from pathlib import Path
from typing import Callable, Iterable, Iterator

MODEL_DESCRIPTION = "modelDescription.xml"


class FmuZipError(OSError):
    """The FMU could not be written; the message names the file and why."""


@contextmanager
def _beside(target: Path) -> Iterator[zipfile.ZipFile]:
    fd, tmp_name = tempfile.mkstemp(dir=target.parent, prefix=f".{target.stem}-",
                                    suffix=".fmu.tmp")
    os.close(fd)
    tmp = Path(tmp_name)
    try:
        with zipfile.ZipFile(tmp, "w", compression=zipfile.ZIP_DEFLATED) as z:
            yield z
        os.replace(tmp, target)
    except OSError as exc:
        raise FmuZipError(f"{target}: cannot write the FMU: {exc}") from None
    finally:
        tmp.unlink(missing_ok=True)


def write_fmu(target: Path, entries: Iterable[tuple[str, bytes | Path]]) -> None:
    """The FMU `target` holding `entries`: (name in the zip, bytes or a file to copy)."""
    with _beside(Path(target)) as z:
        for name, content in entries:
            if isinstance(content, Path):
                z.write(content, name)
            else:
                z.writestr(name, content)


def with_model_description(built: Path, target: Path,
                           rewrite: Callable[[bytes], bytes]) -> None:
    """`target`: the FMU `built` with its modelDescription.xml replaced by rewrite(old xml);
    every other entry copied as it is. KeyError if `built` has no modelDescription.xml."""
    with zipfile.ZipFile(built) as src, _beside(Path(target)) as dst:
        xml = src.read(MODEL_DESCRIPTION)
        for info in src.infolist():
            if info.filename != MODEL_DESCRIPTION:
                dst.writestr(info, src.read(info), compress_type=zipfile.ZIP_DEFLATED)
        dst.writestr(MODEL_DESCRIPTION, rewrite(xml), compress_type=zipfile.ZIP_DEFLATED)
