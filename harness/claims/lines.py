"""The numbers of a claim's line in the report: short, fixed formats for the `decides=` of each
rule (core.rule), so that every line reads alike.

    cases({"0.04": 1750.0, "0.08": 1750.0}, " Hz")   # '1750/1750 Hz (cases 0.04/0.08)'
"""
from __future__ import annotations

from typing import Any, Iterable, Mapping


def num(x: Any) -> str:
    """A number to four significant digits (an integer, a bool or None as itself)."""
    if x is None:
        return "–"
    if isinstance(x, (bool, int)):
        return str(x)
    return f"{float(x):.4g}"


def pct(x: float) -> str:
    """A share in per cent, to two significant digits (0.3 %, 52 %)."""
    return f"{100.0 * float(x):.2g} %"


def seq(xs: Iterable[Any]) -> str:
    return ", ".join(num(x) for x in xs)


def cases(by_case: Mapping[str, Any], unit: str = "") -> str:
    """A study's per-case values in case order, with the cases' values after them."""
    values = [v if not isinstance(v, (list, tuple)) else "–".join(num(x) for x in v)
              for v in by_case.values()]
    return ("/".join(v if isinstance(v, str) else num(v) for v in values) + unit
            + " (cases " + "/".join(by_case) + ")")


def yes(x: Any) -> str:
    return "yes" if x else "no"


def parts(verdicts: Mapping[str, str]) -> str:
    """Table 3's and the conclusions' line: the verdicts they combine."""
    return "; ".join(f"{cid} {verdict}" for cid, verdict in verdicts.items())


def slashed(xs: Iterable[Any]) -> str:
    """The four meshes' (or paths') values: 0.7418/1.318/0.7418/1.318."""
    return "/".join(num(x) for x in xs)
