"""The report's claims: the claims table (one line per claim: the paper's words, the verdict,
the numbers that decide it, a link to the figure it is read from, the record behind a
<details>) and the same lines again beside each figure.

    claims_table(page, claims)                    # claims as in claims.json
    claims_beside(page, claims, "study-kappa")    # the claims read from that figure
"""
from __future__ import annotations

from typing import Mapping, Optional, Sequence

from harness import claims as cl
from harness.report_html import Page, Raw, details, esc, fmt, table, verdict_class


def claims_table(page: Page, claims: Sequence[Mapping]) -> None:
    page.section("claims", "Claims of the paper, checked")
    page.add("<p>Every claim of the paper as an automated check (harness/claims/): the "
             "paper's words, the verdict and the numbers that decide it, computed by the "
             "rule stated; how we measure, the full record and the note behind each line's "
             "<i>record</i> (thresholds and what each word was taken to mean are written in "
             "harness/claims/core.py). The figure column links to the figure the claim is "
             "read from, where the claims stand again beside it. Amplitudes are standard "
             "deviations of x = δ/b_c (the dynamic part) unless the rule says RMS. Table 3 "
             "and the conclusions combine the detailed records they name.</p>")
    header = ("id", "source", "model", "claim (paper)", "verdict", "deciding numbers",
              "figure", "record")

    def rows(chosen):
        return [[c["id"], c["source"], c.get("model", cl.PAPER_MODEL), c["claim"],
                 (c["verdict"], verdict_class(c["verdict"])), c.get("decides", ""),
                 _figure_link(c["id"]), _claim_record(c)] for c in chosen]
    page.add(table(header, rows([c for c in claims if not c.get("derived_from")])))
    page.add("<h3>Table 3 and the conclusions</h3><p>Each restates detailed claims above; its "
             "verdict combines theirs: all hold → holds, none holds or holds partly → does "
             "not hold, otherwise partly (also when a part is not measured).</p>")
    page.add(table(header, rows([c for c in claims if c.get("derived_from")])))


def _claim_record(c: Mapping):
    """A claim's record behind a <details>: how we measure it, the numbers, the note."""
    return details("record", (("how we measure:", c["method"]),
                              ("measured:", fmt(c.get("measured") or {})),
                              ("note:", c.get("note") or "")))


# The figure each detailed claim is read from: (claim id prefix, report anchor, its name); a
# twin with a transmission error (claims/ste.py) is read from its study's figures.
CLAIM_FIGURES = (
    ("S2.1.chaos", "bifurcation", "bifurcation diagram"),
    ("S2.1.", "orbits", "baseline orbits and sweeps"),
    ("T2.", "study-backlash", "backlash study"),
    ("S2.2.", "study-kappa", "κ study"),
    ("S2.3.", "study-twist", "k_u study"),
    ("S2.4.", "study-helix", "helix study"),
    ("S2.5.", "study-torque", "load study"),
    ("S3.", "powerflow", "power flow"),
    ("T4.", "powerflow", "power flow"),
)
TWIN_FIGURES = {"study-backlash": ("study-backlash_ste", "backlash study with STE"),
                "study-torque": ("study-torque_ste", "load study with STE")}


def claim_figure(claim_id: str) -> Optional[tuple[str, str]]:
    """(anchor, name) of the figure a claim is read from; None for a combined record."""
    plain = claim_id.removesuffix(cl.TWIN_SUFFIX)
    for prefix, anchor, name in CLAIM_FIGURES:
        if plain.startswith(prefix):
            if plain != claim_id:
                return TWIN_FIGURES.get(anchor, (anchor, name))
            return anchor, name
    return None


def _figure_link(claim_id: str):
    home = claim_figure(claim_id)
    if home is None:
        return "–"
    return Raw(f"<a href=\"#{esc(home[0])}\">{esc(home[1])}</a>")


def claims_beside(page: Page, claims: Sequence[Mapping], anchor: str) -> None:
    """The claims read from the figure(s) at `anchor`, one line each, beside them."""
    here = [c for c in claims if (claim_figure(c["id"]) or ("",))[0] == anchor]
    if here:
        page.add("<p class=\"small\">The claims read from this figure (the full records in "
                 "the <a href=\"#claims\">claims table</a>):</p>"
                 + table(("id", "claim (paper)", "verdict", "deciding numbers"),
                         [[c["id"], c["claim"], (c["verdict"], verdict_class(c["verdict"])),
                           c.get("decides", "")] for c in here]))
