"""report.html from a results directory (pure file work: no FMU).

    write_report("out/reproduce")      # -> out/reproduce/report.html

One self-contained page that opens from disk: inline CSS, no JavaScript, figures linked by
relative paths to the PNGs under DIR. Sections follow the paper: summary (stages, times,
verification count), the claims table, the parameter studies §2.1-§2.5 (figures and a table
per study), the bifurcation diagram and the nonlinear states (§2.1's time-domain analysis,
the operating points of §3), the power flow §3.1/§3.2 and Table 4, the verification against
the reference solver, settings and versions. Each figure's caption says what the paper's
figure shows and what ours shows. Every text is HTML-escaped.

Inputs (any may be missing; the page says so): DIR/reproduce.json (stages, settings), DIR/
claims.json (else claims are evaluated from the results), DIR/studies/<name>/summary.json +
case CSVs + figures, DIR/powerflow/powerflow.json + figures, DIR/nonlinear/nonlinear.json +
figures, DIR/bifurcation/bifurcation.json + bifurcation.png, DIR/verify/verify.json, verify.md.
"""
from __future__ import annotations

import json
from pathlib import Path
from typing import Mapping, Optional, Sequence

from harness import claims as cl
from harness.analysis import curves
from harness.report_claims import claims_beside, claims_table
from harness.report_html import Page, esc, fmt, table, verdict_class

REPORT_NAME = "report.html"


# The paper's figures per study, and what each shows (for the captions).
STUDY_TEXT = {
    "backlash": ("§2.1, Table 2", "Figure 4",
                 "frequency-response curves (RMS) for several backlash values: a nonlinear "
                 "resonance region beyond a threshold, amplitude jumps, hysteresis between "
                 "the forward and backward sweep"),
    "kappa": ("§2.2", "Figure 6",
              "frequency-response curves for several stiffness variation coefficients κ: a "
              "higher κ lowers the jump threshold and raises the amplitude"),
    "twist": ("§2.3", "Figure 7",
              "responses for several torsional stiffnesses k_u between the gear halves: a "
              "stiffer coupling strongly reduces u5..u7, little effect on u1..u4"),
    "helix": ("§2.4", "Figure 8",
              "responses for several helix angles β: mesh amplitudes up, torsional "
              "amplitudes down with β"),
    "torque": ("§2.5", "Figures 9 and 10",
               "responses for several load torques: separation suppressed at low frequency, "
               "nonlinear at high frequency, higher overall amplitude, double-sided impacts "
               "(Figure 10)"),
    # the static transmission error (docs/model.md §2.9): not in the paper
    "ste": ("§2.9 (ours)", "(none)",
            "the paper's model has no transmission error; this study adds its first "
            "harmonic at 0, 0.5, 1 and 2 µm at the baseline load"),
    "torque_ste": ("§2.5 with STE (ours)", "Figures 9 and 10",
                   "the load study; ours again at 1 µm of transmission error, where the "
                   "static deflection against the error decides the regime"),
    "backlash_ste": ("§2.1 with STE (ours)", "Figure 4",
                     "the backlash study; ours again at 1 µm of transmission error"),
}
STUDY_FIGURES = (
    ("mesh", "RMS (including the mean) of x1..x4"),
    ("mesh_std", "standard deviation (dynamic part) of x1..x4"),
    ("twist", "RMS (including the mean) of the twists x5..x7"),
    ("twist_std", "standard deviation of the twists x5..x7"),
    ("regimes", "impact regimes (no impact, single-sided, double-sided) of each case, each "
     "direction"),
)
NONLINEAR_FIGURES = (("time", "time history"), ("phase", "phase portrait"),
                     ("poincare", "Poincaré map"), ("spectrum", "amplitude spectrum"))
POWERFLOW_FIGURES = (("forces", "mesh forces over the last mesh periods of the window"),
                     ("power", "instantaneous power of the four paths"),
                     ("modes", "power-flow mode timeline and time shares"))


# ---- small HTML helpers -----------------------------------------------------------------------

# ---- sections -----------------------------------------------------------------------------------

def _summary(page: Page, run: Optional[Mapping], claims: Sequence[Mapping],
             verify: Optional[Mapping]) -> None:
    page.section("summary", "Summary")
    if run is None:
        page.add("<p class=\"missing\">no reproduce.json: the stages' status and times are "
                 "unknown (report written from the files present).</p>")
    else:
        settings = run.get("settings", {})
        page.add(f"<p>Run {esc(run.get('started', ''))}, mode "
                 f"<b>{'quick' if settings.get('quick') else 'full'}</b>, workers "
                 f"{esc(settings.get('workers'))}, total wall time "
                 f"{esc(fmt(run.get('seconds')))} s. Status: <b>"
                 f"{'every stage ran' if run.get('ok') else 'a stage FAILED'}</b>.</p>")
        if settings.get("quick"):
            page.add("<p class=\"missing\">Quick mode: a coarse grid and short windows to "
                     "check the pipeline (the jump region's upper end, for one, comes out "
                     "lower on 50 Hz steps). The paper's numbers come from the full run "
                     "(crossgear reproduce without --quick).</p>")
        rows = []
        for st in run.get("stages", []):
            status = st.get("status", "?")
            seconds = st.get("seconds")
            rows.append([st.get("name"), (status, status),
                         (f"{seconds:.1f}" if isinstance(seconds, (int, float)) else "–", "num"),
                         st.get("summary", ""), st.get("error") or ""])
        page.add(table(("stage", "status", "seconds", "result", "error"), rows))
    counts = {v: sum(c["verdict"] == v for c in claims) for v in cl.VERDICTS}
    page.add("<p>Claims: " + ", ".join(
        f"<span class=\"{verdict_class(v)}\">&nbsp;{esc(v)}: {n}&nbsp;</span>"
        for v, n in counts.items()) + f" (of {len(claims)}).</p>")
    for v in (cl.FAILS, cl.PARTLY, cl.UNMEASURED):
        ids = [c["id"] for c in claims if c["verdict"] == v and not c.get("derived_from")]
        if ids:
            page.add(f"<p class=\"small\">{esc(v)}: {esc(', '.join(ids))}</p>")
    if verify:
        checks = verify.get("checks", [])
        passed = sum(bool(c.get("passed")) for c in checks)
        page.add(f"<p>Verification against the reference solver (level "
                 f"{esc(verify.get('level'))}): {passed}/{len(checks)} checks pass.</p>")
    else:
        page.add("<p class=\"missing\">no verification results.</p>")


def _study_table(study: Mapping) -> str:
    feats = cl.case_features(study)
    label = study["summary"]["label"]
    rows = []
    for f in feats:
        rows.append([fmt(f["value"]), f["onset_forward"], f["onset_backward"],
                     fmt(f["separated_range"]), f["separated_width_hz"],
                     f["hysteresis_width_hz"], f["x_rms1_max"], f["x_std1_max"], f["Kd_max"],
                     f["impacts"], f.get("share_not_periodic"), f.get("back_frac_max")])
    return table((label, "onset fwd (Hz)", "onset bwd (Hz)", "separated range (Hz)",
                  "separated width (Hz)", "hysteresis width x1 (Hz)", "max RMS x1",
                  "max std x1", "max Kd", "impacts", "share not periodic",
                  "max back_frac"), rows)


def _studies(page: Page, results: Mapping, claims: Sequence[Mapping]) -> None:
    page.section("studies", "Parameter studies (§2.1–§2.5)")
    page.add("<p>Frequency sweeps forward (solid) and backward (dashed) with continuation "
             "(docs/model.md §6); x = δ/b_c with b_c = 0.05 mm for every study. The RMS includes the "
             "mean (≈ b/b_c + static deflection, the paper's choice); the standard deviation "
             "beside it is the dynamic part. 'Separated' = some mesh loses contact "
             "(sep_frac > 0).</p>")
    studies = results.get("studies") or {}
    for name in cl.STUDIES:
        section, fig_no, paper = STUDY_TEXT[name]
        page.add(f"<h3 id=\"study-{esc(name)}\">{esc(section)}: {esc(name)} study</h3>")
        study = studies.get(name)
        if not study:
            page.add(f"<p class=\"missing\">no results for the {esc(name)} study.</p>")
            claims_beside(page, claims, f"study-{name}")
            continue
        summ = study["summary"]
        grid = summ["grid"]
        values = ", ".join(f"{v:g}" for v in summ.get("values", []))
        page.add(f"<p class=\"small\">{esc(summ['label'])} = {esc(values)}; grid "
                 f"{esc(fmt(grid['f_min']))}–{esc(fmt(grid['f_max']))} Hz in "
                 f"{esc(fmt(grid['df']))} Hz steps, settle {esc(grid['settle'])}, record "
                 f"{esc(grid['record'])} mesh periods.</p>")
        try:
            page.add(_study_table(study))
            feats = cl.case_features(study)
            onsets = "/".join(fmt(f["onset_forward"]) for f in feats)
            ours = (f"forward onsets {onsets} Hz for {values}")
        except (KeyError, ValueError) as exc:
            page.add(f"<p class=\"missing\">study table unavailable: {esc(exc)}</p>")
            ours = ""
        folder = Path(study["folder"])
        for kind, what in STUDY_FIGURES:
            page.figure(folder / f"{name}_{kind}.png",
                        f"Paper {fig_no}: {paper}. Ours: {what} against the mesh frequency "
                        f"(Ω on the top axis), one colour per {summ['label']}; {ours}.")
        claims_beside(page, claims, f"study-{name}")


def _bifurcation(page: Page, root: Path, results: Mapping,
                 claims: Sequence[Mapping]) -> None:
    page.section("bifurcation", "Bifurcation diagram (§2.1: sub-harmonic and chaotic motion)")
    bif = results.get("bifurcation")
    if not bif:
        page.add("<p class=\"missing\">no bifurcation diagram (stage failed or not run).</p>")
        return
    rows = []
    for d in cl.BRANCHES:
        part = bif.branch(d)
        fs = [float(f) for f in part.f_mesh] if part is not None else []
        ps = [int(p) for p in part.period] if part is not None else []   # the experiment's
        for label, test in (("period 1", lambda p: p == 1), ("period 2..8", lambda p: p >= 2),
                            ("no period (quasi-periodic or chaotic)", lambda p: p == 0)):
            bands = curves.bands(fs, [test(p) for p in ps])
            rows.append([d, label, sum(test(p) for p in ps),
                         ", ".join(f"{lo:g}–{hi:g}" if hi > lo else f"{lo:g}"
                                   for lo, hi in bands) or "–"])
    page.add(table(("branch", "Poincaré samples of x1", "points", "frequencies (Hz)"), rows))
    grid = bif.grid
    page.figure(root / "bifurcation" / "bifurcation.png",
                "The paper shows no bifurcation diagram; its §2.1 text describes periodic, "
                "sub-harmonic and chaotic motion in the jump region. Ours: Poincaré samples "
                "(once per mesh period) of x1 = δ1/b_c against the mesh frequency along the "
                f"forward and backward sweeps ({fmt(grid)}).")
    claims_beside(page, claims, "bifurcation")


def _hz(x) -> str:
    return "–" if x is None else f"{x:.2f}"


def _band(band) -> str:
    return f"{band[0]:.2f}–{band[1]:.2f}" if band else "–"


def _freqs(values, most: int = 3) -> str:
    shown = ", ".join(f"{f:.2f}" for f in values[:most])
    return (shown + (f" (+{len(values) - most})" if len(values) > most else "")) or "–"


def _orbit_cases_table(studies: Mapping) -> str:
    rows = []
    for name in cl.STUDIES:
        study = studies.get(name)
        for c in (study or {}).get("cases", []):
            m, h = c["landmarks"], c["hysteresis"] or {}
            named = [j for j in c["jumps"] if j.get("explained")
                     or (j.get("delayed") or {}).get("bifurcations")]
            chaos = [j for j in c["jumps"] if j.get("explained") is None and j not in named]
            rows.append([name, fmt(c["value"]), c["max_period"],
                         (_hz(m["first_grazing_hz"]), "num"),
                         f"{(m['stability_lost_by'] or '–').replace('_', ' ')} "
                         f"{_hz(m['stability_lost_hz'])}",
                         _band(m["multivalued_hz"]), _band(h.get("band_hz")),
                         _freqs(m["period_doublings_hz"]), _freqs(m["neimark_sacker_hz"]),
                         f"{len(named)} of {len(c['jumps'])} ({len(chaos)} from chaos)"])
    return table(("study", "value", "periods traced", "grazing onset (Hz)",
                  "stable contact branch ends (Hz)", "period-1 multi-valued (Hz)",
                  "hysteresis, bifurcation ends (Hz)", "period doublings (Hz)",
                  "Neimark–Sacker (Hz)", "sweep jumps named"), rows)


def _orbits(page: Page, root: Path, results: Mapping, claims: Sequence[Mapping]) -> None:
    page.section("orbits", "Periodic orbits and stability")
    summary = results.get("orbits")
    if not summary:
        page.add("<p class=\"missing\">no periodic-orbit results (orbits stage failed or not "
                 "run).</p>")
        claims_beside(page, claims, "orbits")
        return
    page.add("<p>Periodic orbits by shooting through the FMU (Newton on the stroboscopic map "
             "over n mesh periods), their Floquet multipliers, and pseudo-arclength branches "
             "in the mesh frequency on each study's sweep grid, through folds and on unstable "
             "parts; folds, period doublings, Neimark–Sacker points and grazings (a mesh's "
             "smallest gap on the orbit reaching zero) located to 0.01 Hz "
             "(harness/experiments/orbits/). A sweep jump is matched to the bifurcation "
             "where the stable stretch it leaves ends; a jump out of a motion without a "
             "period (chaos, quasi-periodicity) has no periodic branch to explain it and is "
             "listed as such.</p>")
    studies = summary.get("studies") or {}
    base = next((c for s in studies.values() for c in s["cases"] if c["key"] == "baseline"),
                None)
    if base is not None:
        m, h = base["landmarks"], base["hysteresis"] or {}
        page.add("<h3>The baseline's sweep jumps</h3>")
        page.add(table(("sweep", "jump (Hz)", "what it is"),
                       [[j["direction"], f"{fmt(j['f_from'])} → {fmt(j['f_to'])}", j["text"]]
                        for j in base["jumps"]]))
        text = (f"<p>The period-1 branch grazes at {_hz(m['first_grazing_hz'])} Hz (meshes "
                f"{', '.join(map(str, m['first_grazing_meshes']))}: tooth separation begins) "
                f"and its stable contact stretch ends at the "
                f"{esc((m['stability_lost_by'] or '').replace('_', ' '))} at "
                f"{_hz(m['stability_lost_hz'])} Hz; the branch is multi-valued between its "
                f"outer folds, {_band(m['multivalued_hz'])} Hz.")
        if h.get("band_hz"):
            lo, hi = h["band_hz"]
            text += (f" The hysteresis the sweeps show is bounded exactly by two bifurcations: "
                     f"the forward sweep leaves the contact branch at {hi:.2f} Hz and the "
                     f"backward sweep falls back onto it at {lo:.2f} Hz.")
        if m["coexistence_hz"]:
            text += (" Stable periodic orbits coexist at "
                     + ", ".join(_band(b) for b in m["coexistence_hz"]) + " Hz (elsewhere "
                     "in the loop a stable periodic orbit coexists with a motion without a "
                     "period).")
        page.add(text + "</p>")
        page.figure(root / "orbits" / base["key"] / "orbits.png",
                    "Baseline: Kd1 and the RMS of x1 along the periodic-orbit branches "
                    "(stable solid, unstable dashed; colour = period), bifurcations marked, "
                    "the forward and backward sweep points overlaid.")
        claims_beside(page, claims, "orbits")
    page.add("<h3>How the bifurcations move across the five studies</h3>")
    page.add("<p>Per case, on the period-1 branch: the grazing onset, where its stable contact "
             "stretch ends, its multi-valued band, its period doublings and Neimark–Sacker "
             "points; the hysteresis band where the sweeps' jumps are explained at both ends. "
             "The baseline is traced to period 2, the other cases as the table says (the "
             "quick run traces them to period 1 only: a jump out of a period-2 stretch is then "
             "not explained by a traced branch). Cases of the same model (the baseline in four "
             "studies) are computed once.</p>")
    page.add(_orbit_cases_table(studies))
    page.figure(root / "orbits" / "landmarks.png",
                "Grazing onset, the end of the stable contact branch, the period-1 "
                "multi-valued band and the sweeps' hysteresis band against each study's "
                "value.")


def _figure_path(root: Path, folder: Path, name: Optional[str]) -> Optional[Path]:
    if not name:
        return None
    p = Path(name)
    for cand in ((p,) if p.is_absolute() else (folder / p, root / p)):
        if cand.is_file():
            return cand
    return folder / p


def _nonlinear(page: Page, root: Path, results: Mapping) -> None:
    page.section("nonlinear", "Nonlinear states at the operating points (§2.1, §3)")
    nl = results.get("nonlinear")
    if not nl:
        page.add("<p class=\"missing\">no nonlinear states (stage failed or not run).</p>")
        return
    rows = [[p.f_mesh, p.branch, p.kind, p.period, p.lyapunov_per_s, p.lyapunov_per_period,
             p.lyapunov_spread, p.poincare_spread, fmt(p.spectrum_peaks_hz)]
            for p in nl.points]
    page.add(table(("f_mesh (Hz)", "branch", "kind", "period", "λ (1/s)", "λ per period",
                    "λ spread", "Poincaré spread", "spectrum peaks (Hz)"), rows))
    folder = root / "nonlinear"
    for p in nl.points:
        title = f"{p.f_mesh:g} Hz, {p.branch} branch ({p.kind})"
        page.add(f"<h3>{esc(title)}</h3><div class=\"figs\">")
        seen = set()
        for key, what in NONLINEAR_FIGURES:
            path = _figure_path(root, folder, p.figures.get(key))
            if path is not None and path in seen:
                continue                          # one panel figure listed under every key
            seen.add(path)
            page.figure(path, f"Paper §2.1: phase portraits and time histories show the jump "
                              f"as the onset of separation and impacts, a broadband spectrum "
                              f"for chaotic motion. Ours: {what} at {title}.")
        page.add("</div>")
    if nl.settings:
        page.add(f"<p class=\"small\">settings: {esc(fmt(nl.settings))}</p>")


def _powerflow(page: Page, root: Path, results: Mapping,
               claims: Sequence[Mapping]) -> None:
    page.section("powerflow", "Power flow (§3.1, §3.2, Table 4)")
    pf = results.get("powerflow")
    if not pf:
        page.add("<p class=\"missing\">no power flow results (stage failed or not run).</p>")
        return
    rows = []
    for p in pf.points:
        rows.append([p.f_mesh, p.branch, fmt(p.Kd), fmt(p.mode_frac), fmt(p.sep_frac),
                     fmt(p.back_frac), fmt(p.impacts), fmt(p.P["mesh"]["mean"]),
                     fmt(p.P["mesh"]["std"]), p.power_balance.get("out1_over_out2")])
    page.add(table(("f_mesh (Hz)", "branch", "Kd 1..4", "mode shares 0,I..V", "sep_frac 1..4",
                    "back_frac 1..4", "impacts 1..4", "P_mesh mean 1..4 (W)",
                    "P_mesh std 1..4 (W)", "P_out1 / P_out2"), rows))
    if pf.settings:
        page.add(f"<p class=\"small\">settings: {esc(fmt(pf.settings))}</p>")
    folder = root / "powerflow"
    for p in pf.points:
        regime = ("§3.1 periodic regime (600 rpm)" if p.f_mesh < 1000
                  else "§3.2 nonlinear regime (1800 rpm)")
        title = f"{p.f_mesh:g} Hz, {p.branch} branch"
        page.add(f"<h3>{esc(title)}: {esc(regime)}</h3><div class=\"figs\">")
        for key, what in POWERFLOW_FIGURES:
            paper = ("Paper §3.1: Kd1 = Kd3, Kd2 = Kd4, Kd2 > Kd1, even output split"
                     if p.f_mesh < 1000 else
                     "Paper §3.2 and Figure 13: Kd up by 2x or more, path powers fluctuate, "
                     "five power-flow modes I–V switch chaotically")
            page.figure(_figure_path(root, folder, (p.figures or {}).get(key)),
                        f"{paper}. Ours: {what}, {title}; Kd = {fmt(p.Kd)}.")
        page.add("</div>")
    claims_beside(page, claims, "powerflow")


def _verify(page: Page, root: Path, verify: Optional[Mapping]) -> None:
    page.section("verify", "Verification against the reference solver")
    if not verify:
        page.add("<p class=\"missing\">no verification results (stage failed or not run)."
                 "</p>")
        return
    checks = verify.get("checks", [])
    failed = [c for c in checks if not c.get("passed")]
    page.add(f"<p>Level {esc(verify.get('level'))}: {len(checks) - len(failed)}/{len(checks)}"
             f" checks pass, {len(failed)} fail, {esc(fmt(verify.get('seconds')))} s. Each "
             f"tolerance and its reason: <a href=\"verify/verify.md\">verify/verify.md</a>.</p>")
    header = ("case", "quantity", "difference", "tolerance", "unit", "verdict", "note")

    def row(c):
        v = c.get("verdict", "PASS" if c.get("passed") else "FAIL")
        return [c["case"], c["quantity"], c["measured"], c["tolerance"], c["unit"],
                (v, _verdict_style(c)), c.get("note", "")]
    if failed:
        page.add("<h3>Failing checks</h3>" + table(header, [row(c) for c in failed]))
    page.add("<details><summary>all checks</summary>" + table(header, [row(c) for c in checks])
             + "</details>")


def _verdict_style(check: Mapping) -> str:
    if check.get("verdict") == "COEXIST":
        return "coexist"
    return "ok" if check.get("passed") else "failed"


FULL_VERIFY_DIR = "verify_full"      # `crossgear verify --full -o DIR/verify_full/<case>`


def _verify_full(page: Page, root: Path) -> None:
    """One row per `crossgear verify --full` report found under DIR/verify_full/."""
    reports = sorted((root / FULL_VERIFY_DIR).glob("*/verify.json"))
    page.section("verify_full", "Full verification runs (crossgear verify --full)")
    if not reports:
        page.add(f"<p class=\"missing\">none found in {esc(FULL_VERIFY_DIR)}/: run "
                 f"<code>crossgear verify --full -o {esc(FULL_VERIFY_DIR)}/baseline</code> "
                 "(about 20 minutes on 2 cores) and write the report again.</p>")
        return
    rows, links = [], []
    for path in reports:
        data = json.loads(path.read_text())
        checks = data.get("checks", [])
        failed = [c for c in checks if not c.get("passed")]
        coexist = [c for c in checks if c.get("verdict") == "COEXIST"]
        values = data.get("cases", {}).get("_model_values", {})
        rel = path.relative_to(root).parent
        links.append(f"<a href=\"{esc(str(rel / 'verify.md'))}\">{esc(rel.name)}</a>")
        rows.append([rel.name,
                     ", ".join(f"{k} = {fmt(v)}" for k, v in values.items()),
                     f"{len(checks) - len(failed)}/{len(checks)}",
                     ("PASS", "ok") if checks and not failed else ("FAIL", "failed"),
                     "; ".join(f"{c['case']}: {c['quantity']}" for c in failed[:4]),
                     _closest(checks), _coexisting(coexist), fmt(data.get("seconds"))])
    page.add("<p>The whole default sweep both ways in both solvers, the chaotic points "
             "(1650 Hz on the backward branch; on the forward branch the middle of its first "
             "chaotic stretch above 1650 Hz) over 10000 mesh periods, each as a spread over 8 "
             "FMU runs, and the backward exit "
             "frequency as a spread, on the baseline and on one extreme case of each study. "
             "COEXIST: the two solvers' own sweeps reached different coexisting attractors "
             "while the reference, started from the FMU's state, reproduces the FMU (a shadow "
             "check, which does count).</p>"
             + table(("run", "model values", "checks pass", "verdict", "failing",
                      "closest to its tolerance", "COEXIST (not failing)", "seconds"), rows)
             + "<p>Tables with every tolerance and its reason: " + ", ".join(links) + ".</p>")


def _closest(checks) -> str:
    """The passing check nearest its tolerance (largest difference / tolerance)."""
    def ratio(c):
        t = float(c.get("tolerance") or 0.0)
        return float(c["measured"]) / t if t > 0 else 0.0
    passing = [c for c in checks if c.get("verdict", "PASS") == "PASS" and c.get("passed")]
    if not passing:
        return "none"
    c = max(passing, key=ratio)
    return (f"{c['case']}: {c['quantity']} {fmt(c['measured'])} of {fmt(c['tolerance'])} "
            f"{c.get('unit', '')}".rstrip())


def _coexisting(checks) -> str:
    if not checks:
        return "none"
    cases = sorted({c["case"] for c in checks})
    return f"{len(checks)} in " + "; ".join(cases)


def _settings(page: Page, run: Optional[Mapping]) -> None:
    page.section("settings", "Settings and versions")
    if not run:
        page.add("<p class=\"missing\">no reproduce.json.</p>")
        return
    rows = [[k, fmt(v)] for k, v in (run.get("settings") or {}).items()]
    rows += [[k, fmt(v)] for k, v in (run.get("versions") or {}).items()]
    page.add(table(("setting / package", "value"), rows))


# ---- the page ------------------------------------------------------------------------------------

def write_report(out_dir: str | Path, results: Optional[Mapping] = None,
                 claims: Optional[Sequence[Mapping]] = None) -> Path:
    """Write DIR/report.html from the results under DIR; returns its path. `results` (as
    claims.load_results) and `claims` (dicts as in claims.json) are read from DIR if not
    given."""
    root = Path(out_dir)
    root.mkdir(parents=True, exist_ok=True)
    if results is None:
        results = cl.load_results(root)
    if claims is None:
        claims = cl.claims_of(root, results)
    run = results.get("reproduce")
    page = Page(root)
    _summary(page, run, claims, results.get("verify"))
    claims_table(page, claims)
    _studies(page, results, claims)
    _bifurcation(page, root, results, claims)
    _orbits(page, root, results, claims)
    _nonlinear(page, root, results)
    _powerflow(page, root, results, claims)
    _verify(page, root, results.get("verify"))
    _verify_full(page, root)
    _settings(page, run)
    target = root / REPORT_NAME
    target.write_text(page.html("CrossGearTrain: the paper reproduced"), encoding="utf-8")
    return target
