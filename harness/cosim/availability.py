"""Whether a co-simulation master can run here, asked before any FMU is built or any progress
shown: libcosim and ecos come with the `cosim` extra (pip install -e '.[cosim]'; `dev` pulls
it in), and ecospy's library needs Debian's libtbb12. A missing piece is named with the
command that installs it.
"""
from __future__ import annotations

import ctypes
import importlib.util
from typing import Optional

INSTALL_EXTRA = "pip install -e '.[cosim]'"
PACKAGES = {"libcosim": "libcosimpy", "ecos": "ecospy"}
TBB = "libtbb.so.12"


def master_problem(master: str) -> Optional[str]:
    """None if `master` ("fmpy", "libcosim", "ecos") can run here, else what is missing and
    how to install it."""
    package = PACKAGES.get(master)
    if package is None:
        return None                                  # fmpy: a main dependency
    if importlib.util.find_spec(package) is None:
        return (f"the {master} master needs the Python package {package}, which is not "
                f"installed: {INSTALL_EXTRA} (the README's test command installs it too)")
    if master == "ecos":
        try:
            ctypes.CDLL(TBB)
        except OSError:
            return (f"the ecos master needs {TBB} (Intel TBB), which is not installed: "
                    "apt-get install libtbb12 (Debian; .ci/run installs it)")
    return None


def missing(masters) -> list[str]:
    """The problems of every master in `masters` that cannot run here."""
    return [problem for problem in map(master_problem, masters) if problem]
