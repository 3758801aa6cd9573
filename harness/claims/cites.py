"""The bifurcations behind jumps and hysteresis (the orbits stage), cited beside the sweeps'
numbers.
"""
from __future__ import annotations

from typing import Callable, Mapping, Optional

from .core import STUDIES


# A sweep finds a jump to a grid step; the periodic-orbit branches say which bifurcation it is
# and where it lies to 0.01 Hz (experiments/orbit_studies.py). The claims about jumps,
# hysteresis and onsets cite them beside the sweep's numbers, under keys "orbits_*"; the
# verdicts stay those of the sweeps, the paper's own method, so that both can be read.

def _orbit_cases(results: Mapping, study: str) -> list:
    orbits = results.get("orbits") or {}
    return ((orbits.get("studies") or {}).get(study) or {}).get("cases") or []


def _orbit_baseline(results: Mapping) -> Optional[Mapping]:
    for study in STUDIES:
        for case in _orbit_cases(results, study):
            if case["key"] == "baseline":
                return case
    return None


def _hz(x):
    return None if x is None else round(float(x), 2)


def cite_jumps(results: Mapping) -> dict:
    base = _orbit_baseline(results)
    if base is None:
        return {}
    hyst = base["hysteresis"] or {}
    return {"orbits_jumps": [[j["direction"], j["f_from"], j["f_to"], j["text"]]
                             for j in base["jumps"]],
            "orbits_hysteresis_hz": [_hz(f) for f in hyst.get("band_hz") or []] or None,
            "orbits_multivalued_hz": [_hz(f) for f in base["landmarks"]["multivalued_hz"] or []]
            or None}


def cite_separation(results: Mapping) -> dict:
    base = _orbit_baseline(results)
    if base is None:
        return {}
    marks, hyst = base["landmarks"], base["hysteresis"] or {}
    return {"orbits_grazing_hz": _hz(marks["first_grazing_hz"]),
            "orbits_grazing_meshes": marks["first_grazing_meshes"],
            "orbits_contact_branch_ends": [marks["stability_lost_by"],
                                           _hz(marks["stability_lost_hz"])],
            "orbits_backward_returns_hz": _hz(hyst.get("backward_returns_hz"))}


def cite_onsets(study: str) -> Callable[[Mapping], dict]:
    def cite(results: Mapping) -> dict:
        cases = _orbit_cases(results, study)
        if not cases:
            return {}
        return {"orbits_grazing_hz": {str(c["value"]): _hz(c["landmarks"]["first_grazing_hz"])
                                      for c in cases},
                "orbits_contact_branch_ends_hz": {
                    str(c["value"]): _hz(c["landmarks"]["stability_lost_hz"]) for c in cases}}
    return cite


def cite_width(results: Mapping) -> dict:
    cases = _orbit_cases(results, "backlash")
    if not cases:
        return {}
    return {"orbits_multivalued_hz": {str(c["value"]): [_hz(f) for f in
                                                        c["landmarks"]["multivalued_hz"] or []]
                                      for c in cases}}


def cite_1650(results: Mapping) -> dict:
    base = _orbit_baseline(results)
    if base is None:
        return {}
    band = (base["hysteresis"] or {}).get("band_hz")
    return {"orbits_hysteresis_hz": [_hz(f) for f in band] if band else None,
            "orbits_1650_in_band": bool(band and band[0] <= 1650.0 <= band[1])}
