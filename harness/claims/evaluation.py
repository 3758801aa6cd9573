"""Every claim evaluated on loaded results, and claims.json written.
"""
from __future__ import annotations

import json
from pathlib import Path
from typing import Mapping, Sequence

from . import core, lines
from .core import Claim, Missing, SPECS, UNMEASURED, VERDICTS
from .features import _rounded
from .combined import DERIVED, combine
from .ste import (DERIVED_TWINNED, ERROR_MODEL, TWINNED, twin_cite, twin_id, twin_rule)


def evaluate(results: Mapping) -> list[Claim]:
    """Every claim record: the detailed ones (SPECS order), then Table 3 and conclusions;
    each load and backlash record followed by its twin on the model with a transmission
    error (ste.py)."""
    claims: list[Claim] = []
    for spec in SPECS:
        claims.append(_detailed(spec, spec.id, spec.rule, spec.cite, results))
        if spec.id in TWINNED:
            claims.append(_detailed(spec, twin_id(spec.id), twin_rule(spec), twin_cite(spec),
                                    results, ERROR_MODEL))
    by_id = {c.id: c for c in claims}
    for cid, source, text, parts in DERIVED:
        claims.append(_derived(cid, source, text, parts, by_id))
        if cid in DERIVED_TWINNED:
            twins = tuple(twin_id(p) if p in TWINNED else p for p in parts)
            claims.append(_derived(twin_id(cid), source, text, twins, by_id, ERROR_MODEL))
    return claims


def _detailed(spec, cid, rule, cite, results, model=None) -> Claim:
    c = Claim(cid, spec.source, spec.claim, spec.method)
    if model is not None:
        c.model = model
    try:
        measured, c.verdict, c.note = rule(results)
        c.measured = _rounded(measured)
        # a rule that found nothing to measure says why in its note
        c.decides = spec.decides(c.measured) if c.measured else c.note
        if cite is not None:      # already to 0.01 Hz (cites._hz): not to 4 digits
            c.measured.update(cite(results))
    except Missing as exc:
        c.verdict, c.note = UNMEASURED, f"missing: {exc}"
    return c


def _derived(cid, source, text, parts, by_id, model=None) -> Claim:
    verdicts = {p: by_id[p].verdict for p in parts}
    c = Claim(cid, source, text, "combines " + ", ".join(parts), {"parts": verdicts},
              combine(verdicts.values()), "", tuple(parts), decides=lines.parts(verdicts))
    if model is not None:
        c.model = model
    return c


CLAIMS_NAME = "claims.json"


def claims_of(out_dir: str | Path, results: Mapping) -> list[dict]:
    """The claim records of a reproduction's folder: its claims.json, else evaluated now from
    `results` (as load_results gives them)."""
    path = Path(out_dir) / CLAIMS_NAME
    if path.is_file():
        return json.loads(path.read_text())["claims"]
    return [c.as_dict() for c in evaluate(results)]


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
