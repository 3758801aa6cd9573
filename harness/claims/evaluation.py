"""Every claim evaluated on loaded results, and claims.json written.
"""
from __future__ import annotations

import json
from pathlib import Path
from typing import Mapping, Sequence

from . import core
from .core import Claim, Missing, SPECS, UNMEASURED, VERDICTS
from .features import _rounded
from .combined import DERIVED, combine


def evaluate(results: Mapping) -> list[Claim]:
    """Every claim record: the detailed ones (SPECS order), then Table 3 and conclusions."""
    claims: list[Claim] = []
    for spec in SPECS:
        c = Claim(spec.id, spec.source, spec.claim, spec.method)
        try:
            measured, c.verdict, c.note = spec.rule(results)
            c.measured = _rounded(measured)
            if spec.cite is not None:      # already to 0.01 Hz (cites._hz): not to 4 digits
                c.measured.update(spec.cite(results))
        except Missing as exc:
            c.verdict, c.note = UNMEASURED, f"missing: {exc}"
        claims.append(c)
    by_id = {c.id: c for c in claims}
    for cid, source, text, parts in DERIVED:
        verdicts = {p: by_id[p].verdict for p in parts}
        claims.append(Claim(cid, source, text, "combines " + ", ".join(parts),
                            {"parts": verdicts}, combine(verdicts.values()), "", tuple(parts)))
    return claims


def write_claims(claims: Sequence[Claim], path: str | Path) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    counts = {v: sum(c.verdict == v for c in claims) for v in VERDICTS}
    doc = {"claims": [c.as_dict() for c in claims], "counts": counts,
           "thresholds": {k: getattr(core, k) for k in (
               "TREND_EPS", "DRAMATIC_FACTOR", "MINOR_FRACTION", "EQUAL_TOL", "KD_FACTOR",
               "MODE_MIN_SHARE", "WILD_FLUCTUATION", "LARGE_FLUCTUATION", "PREDOMINANT")}}
    path.write_text(json.dumps(doc, indent=1, allow_nan=False) + "\n")
    return path
