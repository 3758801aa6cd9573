"""Progress bars for long runs (tqdm on stderr), one shape for every experiment.

    with bar_reporter(True, "forward", total=281) as tick:
        ...; tick("550 Hz")             # one step done, with what was done last
"""
from __future__ import annotations

import sys
from contextlib import contextmanager
from typing import Callable, Iterator

from tqdm import tqdm


@contextmanager
def bar_reporter(enabled: bool, desc: str, total: int, position: int = 0,
                 leave: bool = True) -> Iterator[Callable[[str], None]]:
    """Gives tick(text): one step of a bar on terminal line `position`, or nothing."""
    if not enabled:
        yield lambda text: None
        return
    with tqdm(total=total, desc=desc, unit="pt", position=position, leave=leave,
              dynamic_ncols=True, file=sys.stderr) as bar:
        def tick(text: str) -> None:
            bar.set_postfix_str(text, refresh=False)
            bar.update(1)
        yield tick


def counter_bar(enabled: bool, desc: str, total: int):
    """A bar a caller moves itself (bar.update, bar.set_postfix_str); closed by the caller."""
    return tqdm(total=total, unit="pt", desc=desc, dynamic_ncols=True, disable=not enabled,
                file=sys.stderr)
