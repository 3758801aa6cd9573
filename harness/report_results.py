"""DIR/results.md: the numbers of a `reproduce` run as Markdown, for docs/results.md.

    write_results_md("out")                 # -> out/results.md (reproduce writes it)

The documents cite the model's results from this file instead of typing them: a full run's
results.md copied to docs/results.md (`cp out/results.md docs/results.md`) is what they link,
and tests/test_documents.py fails when the sources that decide the numbers (harness/sources.py)
have changed since the run it was written from. Sections: the run, the claims (one line each
with the numbers that decide them), the studies' onsets and bands, the baseline's periodic
orbits and sweep jumps, the orbits across the studies, the verification. The frame (the digest
line, the tables) is the one `atlas`, `cosim` and `crosscheck` write theirs on
(harness/results_docs/markdown.py).
"""
from __future__ import annotations

from pathlib import Path
from typing import Mapping, Optional, Sequence

from harness import claims as cl
from harness.results_docs.markdown import DIGEST_LINE, RESULTS_NAME, table as _table


def _short(text: str, most: int = 160) -> str:
    return text if len(text) <= most else text[:most - 1] + "…"


def _hz(x) -> str:
    return "–" if x is None else f"{x:.2f}"


def _band(b) -> str:
    return f"{b[0]:.2f}–{b[1]:.2f}" if b else "–"


def _run(run: Optional[Mapping]) -> list[str]:
    if not run:
        return ["No reproduce.json: the run is unknown."]
    settings, versions = run.get("settings") or {}, run.get("versions") or {}
    mode = "quick (a coarse grid: not the paper's numbers)" if settings.get("quick") else "full"
    out = [f"Run {run.get('started', '?')}, mode {mode}, {settings.get('workers')} workers, "
           f"{run.get('seconds', 0):.0f} s; source {versions.get('source', '?')}.", "",
           f"{DIGEST_LINE}`{versions.get('sources', '?')}`", ""]
    out.append(_table(("stage", "status", "seconds", "result"),
                      [[s.get("name"), s.get("status"),
                        f"{s['seconds']:.1f}" if isinstance(s.get("seconds"), (int, float))
                        else "–", _short(s.get("summary", ""))]
                       for s in run.get("stages", [])]))
    return out


def _claims(claims: Sequence[Mapping]) -> list[str]:
    counts = {v: sum(c["verdict"] == v for c in claims) for v in cl.VERDICTS}
    out = [", ".join(f"{v}: {n}" for v, n in counts.items()) + f" (of {len(claims)}).", ""]
    out.append(_table(("id", "model", "verdict", "deciding numbers"),
                      [[c["id"], c.get("model", cl.PAPER_MODEL), c["verdict"],
                        c.get("decides", "")] for c in claims]))
    return out


def _studies(studies: Mapping) -> list[str]:
    out = []
    for name in cl.STUDIES:
        study = studies.get(name)
        if not study:
            out += [f"### {name}", "", "No results.", ""]
            continue
        label = study["summary"]["label"]
        rows = [[f["value"], f["onset_forward"], f["onset_backward"], f["separated_range"],
                 f["separated_width_hz"], f["hysteresis_width_hz"], f["x_std1_max"],
                 f["Kd_max"], f["impacts"]] for f in cl.case_features(study)]
        out += [f"### {name}", "", _table(
            (label, "onset fwd (Hz)", "onset bwd (Hz)", "separated (Hz)", "width (Hz)",
             "hysteresis x1 (Hz)", "max std x1", "max Kd", "impacts"), rows), ""]
    return out


def _orbits(orbits: Optional[Mapping]) -> list[str]:
    studies = (orbits or {}).get("studies") or {}
    cases = [(name, c) for name in cl.STUDIES for c in (studies.get(name) or {}).get("cases", [])]
    base = next((c for _, c in cases if c["key"] == "baseline"), None)
    if base is None:
        return ["No periodic-orbit results."]
    m, h = base["landmarks"], base["hysteresis"] or {}
    out = ["### The baseline", "", _table(("landmark", "Hz"), [
        ["first grazing (meshes " + ", ".join(map(str, m["first_grazing_meshes"])) + ")",
         _hz(m["first_grazing_hz"])],
        [f"stable contact branch ends ({(m['stability_lost_by'] or '–').replace('_', ' ')})",
         _hz(m["stability_lost_hz"])],
        ["period-1 branch multi-valued", _band(m["multivalued_hz"])],
        ["folds", ", ".join(_hz(f) for f in m["folds_hz"])],
        ["period doublings", ", ".join(_hz(f) for f in m["period_doublings_hz"])],
        ["Neimark–Sacker points", ", ".join(_hz(f) for f in m["neimark_sacker_hz"]) or "–"],
        ["stable period-1 stretches", "; ".join(_band(b) for b in m["stable_runs_hz"])],
        ["hysteresis band, bifurcation ends", _band(h.get("band_hz"))],
        ["stable periodic orbits coexist", "; ".join(_band(b) for b in m["coexistence_hz"])
         or "–"]]), "", "### The baseline's sweep jumps", "",
        _table(("sweep", "jump (Hz)", "what it is"),
               [[j["direction"], f"{j['f_from']:g} → {j['f_to']:g}", j["text"]]
                for j in base["jumps"]]), "", "### Across the studies", ""]
    out.append(_table(("study", "value", "periods traced", "grazing (Hz)",
                       "stable contact ends (Hz)", "multi-valued (Hz)", "hysteresis (Hz)"),
                      [[name, c["value"], c["max_period"],
                        _hz(c["landmarks"]["first_grazing_hz"]),
                        _hz(c["landmarks"]["stability_lost_hz"]),
                        _band(c["landmarks"]["multivalued_hz"]),
                        _band((c["hysteresis"] or {}).get("band_hz"))] for name, c in cases]))
    return out


def _verify(verify: Optional[Mapping]) -> list[str]:
    if not verify:
        return ["No verification results."]
    checks = verify.get("checks", [])
    passed = sum(bool(c.get("passed")) for c in checks)
    by_case: dict[str, list] = {}
    for c in checks:
        by_case.setdefault(c["case"], []).append(c)
    rows = [[case, f"{sum(bool(c.get('passed')) for c in cs)}/{len(cs)}",
             max((float(c["measured"]) / float(c["tolerance"]) for c in cs
                  if float(c.get("tolerance") or 0) > 0), default=None)]
            for case, cs in by_case.items()]
    return [f"Level {verify.get('level')}: {passed}/{len(checks)} checks pass.", "",
            _table(("case", "checks pass", "largest difference / tolerance"), rows)]


def results_markdown(results: Mapping, claims: Sequence[Mapping]) -> str:
    parts = ["# Results", "",
             "Generated by `crossgear reproduce` (harness/report_results.py) into "
             "`DIR/results.md`; docs/results.md is a full run's, copied. Do not edit: run "
             "`bash .ci/reproduce` and `cp out/results.md docs/results.md`. The report "
             "(`DIR/report.html`) has the figures and every record.", "",
             "## The run", "", *_run(results.get("reproduce")), "",
             "## Claims", "", *_claims(claims), "",
             "## Parameter studies", "", "Onsets and bands on the run's sweep grid; x = δ/b_c.",
             "", *_studies(results.get("studies") or {}),
             "## Periodic orbits", "", *_orbits(results.get("orbits")), "",
             "## Verification against the reference solver", "",
             *_verify(results.get("verify")), ""]
    return "\n".join(parts)


def write_results_md(out_dir: str | Path, results: Optional[Mapping] = None,
                     claims: Optional[Sequence[Mapping]] = None) -> Path:
    root = Path(out_dir)
    if results is None:
        results = cl.load_results(root)
    if claims is None:
        claims = cl.claims_of(root, results)
    target = root / RESULTS_NAME
    target.write_text(results_markdown(results, claims), encoding="utf-8")
    return target
