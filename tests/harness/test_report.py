"""harness/report.py and harness/reproduction.py: report.html from a synthetic results directory
(valid HTML, every claim id, every figure present and linked relatively, text escaped,
failed and missing stages shown), failing stages recorded by reproduce() without losing the
others; slow: `crossgear reproduce --quick` end to end and its report rendered in headless
chromium."""
from __future__ import annotations

import html.parser
import json
import shutil
import subprocess
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from harness import cli
from harness import claims as cl
from harness import report, report_claims, report_html, report_results
from harness import reproduction as rp
from harness.output import bifurcation_files, nonlinear_files, powerflow_files
from harness.output.sweep_csv import read_csv, write_csv
from harness.sources import source_digest
from harness.verification import run as verification
from tests.harness.claims.test_claims import (bifurcation_result, nonlinear_result,
                                              paper_like_studies, powerflow_result)

VOID = {"meta", "img", "br", "hr", "link", "input"}


def _png(path: Path, seed: int) -> None:
    import matplotlib.image
    rng = np.random.default_rng(seed)
    path.parent.mkdir(parents=True, exist_ok=True)
    matplotlib.image.imsave(path, rng.random((8, 12, 3)))


def write_results(root: Path, label: str = "half backlash b (mm)") -> Path:
    """A results directory as `crossgear reproduce` writes it, from the synthetic results of
    test_claims, with small PNGs where the figures go."""
    studies = paper_like_studies()
    for name, s in studies.items():
        folder = root / "studies" / name
        folder.mkdir(parents=True)
        for n, case in enumerate(s["cases"]):
            write_csv(case["rows"], folder / f"case{n + 1}.csv")
        summary = dict(s["summary"], label=label if name == "backlash" else name)
        (folder / "summary.json").write_text(json.dumps(summary))
        for k, kind in enumerate(("mesh", "mesh_std", "twist", "twist_std")):
            _png(folder / f"{name}_{kind}.png", k)
    pf = powerflow_result()
    pf = replace(pf, points=tuple(
        replace(p, figures={k: f"powerflow_{p.f_mesh:g}Hz_{p.branch}_{k}.png"
                            for k in ("forces", "power", "modes")}) for p in pf.points))
    for p in pf.points:
        for name in p.figures.values():
            _png(root / "powerflow" / name, 1)
    powerflow_files.write_json(pf, root / "powerflow" / "powerflow.json")
    nl = nonlinear_result()       # one panel for all four keys
    nl = replace(nl, points=tuple(
        replace(p, figures={k: f"state_{p.f_mesh:g}Hz_{p.branch}.png"
                            for k in ("time", "phase", "poincare", "spectrum")})
        for p in nl.points))
    for p in nl.points:
        _png(root / "nonlinear" / p.figures["time"], 2)
    nonlinear_files.write_nonlinear(nl, root / "nonlinear", figures=False)
    bif = bifurcation_result(
        {"f_mesh": [1000.0, 2000.0], "x1": [[0.95] * 12, list(np.linspace(0.8, 1.0, 12))],
         "period": [1, 0]},
        {"f_mesh": [2000.0, 1000.0], "x1": [[0.9, 1.0] * 6, [0.95] * 12], "period": [2, 1]},
        grid={"df": 100.0, "samples": 12})
    bifurcation_files.write_bifurcation(bif, root / "bifurcation", figure=False)
    _png(root / "bifurcation" / "bifurcation.png", 3)
    (root / "verify").mkdir()
    checks = [{"case": "periodic 550 Hz", "quantity": "rms_u[1]", "measured": 1e-7,
               "tolerance": 1e-5, "unit": "rel", "passed": True, "note": "", "verdict": "PASS"},
              {"case": "sweep default", "quantity": "jump frequency", "measured": 3.0,
               "tolerance": 1.0, "unit": "grid steps", "passed": False, "note": "<off>",
               "verdict": "FAIL"}]
    (root / "verify" / "verify.json").write_text(json.dumps(
        {"level": "quick", "passed": False, "seconds": 12.0, "checks": checks, "cases": {}}))
    (root / "verify" / "verify.md").write_text("# verify\n")
    (root / rp.RUN_NAME).write_text(json.dumps({
        "started": "2025-01-01T00:00:00+00:00", "ok": False, "seconds": 42.0,
        "settings": {"quick": True, "workers": 2}, "versions": {"numpy": np.__version__},
        "stages": [{"name": "studies", "status": "ok", "seconds": 20.0, "summary": "5 studies",
                    "error": None},
                   {"name": "verify", "status": "failed", "seconds": 12.0, "summary": "",
                    "error": "1 checks fail: sweep default: jump frequency"}]}))
    cl.write_claims(cl.evaluate(cl.load_results(root)), root / "claims.json")
    return root


class Structure(html.parser.HTMLParser):
    """Checks that every non-void tag is closed in order; collects links and images."""

    def __init__(self):
        super().__init__()
        self.stack, self.errors, self.srcs, self.hrefs, self.text = [], [], [], [], []

    def handle_starttag(self, tag, attrs):
        attrs = dict(attrs)
        if tag == "img":
            self.srcs.append(attrs["src"])
        if tag == "a" and "href" in attrs:
            self.hrefs.append(attrs["href"])
        if tag not in VOID:
            self.stack.append(tag)

    def handle_endtag(self, tag):
        if not self.stack or self.stack[-1] != tag:
            self.errors.append(f"</{tag}> closes {self.stack[-1:] or 'nothing'}")
        else:
            self.stack.pop()

    def handle_data(self, data):
        self.text.append(data)


def parse(path: Path) -> Structure:
    s = Structure()
    s.feed(path.read_text(encoding="utf-8"))
    s.close()
    return s


@pytest.fixture(scope="module")
def synthetic(tmp_path_factory):
    root = write_results(tmp_path_factory.mktemp("results"), label="b <mm> & \"case\"")
    return root, report.write_report(root)


def test_report_is_well_formed_html_with_every_claim(synthetic):
    root, path = synthetic
    page = parse(path)
    assert page.errors == [] and page.stack == []
    text = path.read_text()
    assert text.startswith("<!DOCTYPE html>")
    claims = json.loads((root / "claims.json").read_text())["claims"]
    assert len(claims) > 40
    for c in claims:
        assert f">{c['id']}<" in text, c["id"]
    for verdict in (cl.HOLDS, cl.PARTLY, cl.FAILS):
        assert f"class=\"{report.verdict_class(verdict)}\"" in text
    assert "<script" not in text                      # no JavaScript needed


def test_each_claim_is_one_line_with_the_numbers_that_decide_it(synthetic):
    # one table row per claim; a measured claim's line carries its deciding numbers (a
    # figure, not prose: it has a digit) and a combined record names its parts; the record
    # (method, measured, note) stays behind a <details>
    root, path = synthetic
    text = path.read_text()
    claims = json.loads((root / "claims.json").read_text())["claims"]
    start, end = text.index('id="claims"'), text.index('id="studies"')
    table_html = text[start:end]
    assert table_html.count("<tr>") == len(claims) + 2          # two header rows
    for c in claims:
        if c["verdict"] == cl.UNMEASURED:
            continue
        assert any(ch.isdigit() for ch in c["decides"]) or c.get("derived_from"), c["id"]
        assert f"<td>{report_html.esc(c['decides'])}</td>" in table_html, c["id"]
        for part in c.get("derived_from") or ():
            assert part in c["decides"], c["id"]
    assert table_html.count("<details><summary>record</summary>") == len(claims)


def test_claims_stand_beside_the_figure_they_are_read_from(synthetic):
    # every detailed claim links to a figure's anchor present on the page, and its line is
    # repeated in that section, after the section's figures and before the next section
    root, path = synthetic
    text = path.read_text()
    page = parse(path)
    claims = json.loads((root / "claims.json").read_text())["claims"]
    anchors = [h[1:] for h in page.hrefs if h.startswith("#")]
    for c in claims:
        home = report_claims.claim_figure(c["id"])
        if c.get("derived_from"):
            assert home is None
            continue
        assert home is not None, c["id"]
        anchor = home[0]
        assert anchor in anchors and f'id="{anchor}"' in text, c["id"]
        if c["id"].endswith(cl.TWIN_SUFFIX) and anchor not in text:
            continue
        at = text.index(f'id="{anchor}"')
        nxt = min([i for i in (text.find('<h3 id="', at + 1), text.find('<h2 id="', at + 1))
                   if i > 0] or [len(text)])
        section = text[at:nxt]
        assert f"<td>{c['id']}</td>" in section, (c["id"], anchor)
        if "<figure>" in section:             # the synthetic results have no orbits
            assert section.index("<figure>") < section.index(f"<td>{c['id']}</td>"), c["id"]


def test_every_figure_exists_and_is_linked_relatively(synthetic):
    root, path = synthetic
    page = parse(path)
    # 5 studies x 4, bifurcation, 3 nonlinear panels (one per point), 4 points x 3 power flow
    assert len(page.srcs) == 20 + 1 + 3 + 12
    for src in page.srcs + [h for h in page.hrefs if not h.startswith("#")]:
        assert not Path(src).is_absolute() and ".." not in src, src
        assert (root / src).is_file(), src
    order = [s.split("/")[0] + "/" + s.split("/")[1] if s.startswith("studies") else
             s.split("/")[0] for s in page.srcs]
    # the paper's order: §2.1..§2.5, then the bifurcation and nonlinear states, then §3
    assert list(dict.fromkeys(order)) == [
        "studies/backlash", "studies/kappa", "studies/twist", "studies/helix",
        "studies/torque", "bifurcation", "nonlinear", "powerflow"]
    assert "Paper Figure 4" in path.read_text()


def test_text_is_escaped(synthetic):
    root, path = synthetic
    text = path.read_text()
    assert "b &lt;mm&gt; &amp; &quot;case&quot;" in text
    assert "<mm>" not in text and "<off>" not in text
    assert "&lt;off&gt;" in text                     # the failing check's note


def test_failed_stage_and_failing_checks_are_shown(synthetic):
    root, path = synthetic
    text = path.read_text()
    assert "a stage FAILED" in text
    assert "<td class=\"failed\">failed</td>" in text
    assert "1 checks fail: sweep default: jump frequency" in text
    assert "Failing checks" in text and "1/2 checks pass" in text


def test_missing_results_are_reported_not_hidden(tmp_path):
    root = write_results(tmp_path)
    shutil.rmtree(root / "powerflow")
    (root / rp.RUN_NAME).unlink()
    (root / "claims.json").unlink()               # evaluated from the files present
    path = report.write_report(root)
    page = parse(path)
    assert page.errors == []
    text = path.read_text()
    assert "no power flow results" in text and "no reproduce.json" in text
    assert "missing: powerflow.json (power flow stage)" in text
    assert f"class=\"{report.verdict_class(cl.UNMEASURED)}\"" in text


def test_reproduce_records_failing_stages_and_still_reports(tmp_path):
    bogus = tmp_path / "bogus.fmu"
    bogus.write_bytes(b"not a zip archive")
    started = time.perf_counter()
    record = rp.reproduce(tmp_path / "out", quick=True, workers=1, fmu_path=bogus, bars=False,
                          progress=lambda text: None, stages={"studies", "powerflow"})
    assert time.perf_counter() - started < 20      # nothing ran long: every FMU stage failed
    assert record["ok"] is False
    stages = {s["name"]: s for s in record["stages"]}
    assert stages["fmu"]["status"] == "ok"
    for name in ("studies", "powerflow"):
        assert stages[name]["status"] == "failed" and stages[name]["error"], name
    for name in ("nonlinear", "bifurcation", "verify"):
        assert stages[name]["status"] == "skipped"
    assert stages["claims"]["status"] == "ok"
    out = tmp_path / "out"
    doc = json.loads((out / rp.RUN_NAME).read_text())
    assert doc["ok"] is False and doc["settings"]["quick"] is True
    claims = json.loads((out / "claims.json").read_text())["claims"]
    assert all(c["verdict"] == cl.UNMEASURED for c in claims)
    text = (out / "report.html").read_text()
    assert stages["studies"]["error"].split(":")[0] in text


@pytest.mark.xdist_group("short_full_verification")
@pytest.mark.slow
def test_reproduce_verify_full_runs_the_full_level(short_full_verification):
    # `reproduce --verify full` once recorded its verify stage as failed with a TypeError (the
    # stage was called without the protocol). The full level's whole default sweep (20 min) is
    # replaced by a 3-point sweep in contact (conftest.short_full_sweep); the cases the quick
    # level has too are left to the session's quick run (conftest.full_only_plan); every
    # other case of the level runs as it is.
    record, lines, out = short_full_verification
    stages = {s["name"]: s for s in record["stages"]}
    assert stages["verify"]["status"] == "ok", stages["verify"]["error"]
    assert "verify full:" in stages["verify"]["summary"]
    data = json.loads((out / "verify" / "verify.json").read_text())
    assert data["level"] == "full" and data["passed"] is True
    assert {"sweep forward", "sweep backward", "chaotic 1650 Hz (backward)",
            "exit frequency (backward)", "periodic 300 Hz"} <= {c["case"] for c in data["checks"]}
    assert not {c["case"] for c in data["checks"]} & set(verification.case_names("quick"))
    assert data["cases"]["_model_values"]["phi0[3]"] == pytest.approx(1e-9)   # the protocol
    assert record["ok"] is True and (out / "report.html").is_file()


def test_reproduce_cli_usage_errors(tmp_path, capsys):
    assert cli.main(["reproduce", "--workers", "0", "-o", str(tmp_path)]) == 2
    assert "--workers 0: must be >= 1" in capsys.readouterr().err
    assert cli.main(["reproduce", "--fmu", str(tmp_path / "none.fmu"), "-o", str(tmp_path)]) == 2
    assert "no such FMU file" in capsys.readouterr().err


# ---- end to end ----------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def quick_run(quick_reproduction):
    """The session's `crossgear reproduce --quick` (conftest.quick_reproduction)."""
    return quick_reproduction


@pytest.mark.xdist_group("quick_reproduction")
@pytest.mark.slow
def test_reproduce_quick_end_to_end(quick_run):
    code, out = quick_run
    doc = json.loads((out / rp.RUN_NAME).read_text())
    assert code == 0, [s for s in doc["stages"] if s["status"] != "ok"]
    assert all(s["status"] == "ok" for s in doc["stages"] if s["name"] != "fmu")
    claims = json.loads((out / "claims.json").read_text())["claims"]
    assert not [c["id"] for c in claims if c["verdict"] == cl.UNMEASURED]
    assert not [c["id"] for c in claims if not any(ch.isdigit() for ch in c["decides"])
                and not c["derived_from"]]
    # results.md: the same claims' lines, the run's sources digest (this tree's)
    results_md = (out / "results.md").read_text()
    assert f"{report_results.DIGEST_LINE}`{source_digest()}`" in results_md
    for c in claims:
        assert f"| {c['id']} |" in results_md, c["id"]
    assert "### The baseline's sweep jumps" in results_md and "mode quick" in results_md
    page = parse(out / "report.html")
    assert page.errors == []
    assert len(page.srcs) >= 20 + 1 + 3 + 12
    assert all((out / s).is_file() for s in page.srcs)
    # the quick grid still resolves the jump region of the baseline: separation on both
    # branches, the backward one reaching lower than the forward onset (hysteresis)
    s = cl.load_results(out)["studies"]["torque"]
    feats = cl.case_features(s)[1]
    assert feats["separated_points"] > 0
    assert feats["lowest_separated"] < feats["onset_forward"]
    # the orbits stage: every study case followed, the baseline's hysteresis ends the
    # bifurcations the full grid finds too (the stable contact branch ends at the period-1
    # fold 1748.88 Hz, the backward sweep falls back at the period-2 fold 1377.11 Hz; located
    # to 0.01 Hz on either grid, so 0.05 Hz covers the two grids' location error). Whether the
    # quick grid's forward drop 1700 -> 1750 Hz counts as a jump depends on the chaotic points
    # after it, whose last bits depend on the CPU (on rocketlake it does not: the curve's
    # fluctuations there are as large as the drop); where it does, the band is the two folds.
    orbits = json.loads((out / "orbits" / "summary.json").read_text())["studies"]
    assert sorted(orbits) == sorted(cl.STUDIES)
    assert all(len(orbits[n]["cases"]) == len(s_["summary"]["cases"])
               for n, s_ in cl.load_results(out)["studies"].items())
    base = next(c for c in orbits["torque"]["cases"] if c["key"] == "baseline")
    m, h = base["landmarks"], base["hysteresis"]
    assert m["stability_lost_by"] == "fold" and abs(m["stability_lost_hz"] - 1748.88) < 0.05
    assert abs(h["backward_returns_hz"] - 1377.11) < 0.05
    if h["band_hz"]:
        lo, hi = h["band_hz"]
        assert abs(hi - 1748.88) < 0.05 and abs(lo - 1377.11) < 0.05
    # the backlash and load cases are the baseline's, mapped (experiments/homogeneity.py)
    derived = [c for n in ("backlash", "torque") for c in orbits[n]["cases"]
               if c["key"] != "baseline"]
    assert len(derived) == 6
    for c in derived:
        members = json.loads((out / "orbits" / c["key"] / "members.json").read_text())
        assert members["derived"]["load_factor"] > 0
        assert c["landmarks"]["stability_lost_hz"] == pytest.approx(m["stability_lost_hz"],
                                                                    abs=1e-9)
    assert (out / "orbits" / "landmarks.png").is_file()
    assert "Periodic orbits and stability" in (out / "report.html").read_text()


@pytest.mark.xdist_group("quick_reproduction")
@pytest.mark.slow
def test_the_orbits_stage_alone_reads_the_studies_back(quick_run, native_fmu_path, tmp_path):
    # `reproduce --stage orbits` on a folder whose studies are there: the orbits are traced
    # again (on the worker pool), their sweep jumps matched against the CSVs read back, and the
    # summary's entry is the whole run's. One study (κ: the baseline to period 2 and two
    # traced cases) stands for all: the stage plans each study alike, and tracing all of them
    # again would repeat the session's most expensive stage for no other check.
    _, out = quick_run
    again = tmp_path / "again"
    shutil.copytree(out, again)
    shutil.rmtree(again / "orbits")
    protocol, *blocks = (rp.DEFAULT_STUDIES.read_text()).split("[[study]]")
    kappa = [b for b in blocks if 'name = "kappa"' in b]
    assert len(kappa) == 1
    studies_file = tmp_path / "kappa.toml"
    studies_file.write_text(protocol + "[[study]]" + kappa[0])
    record = rp.reproduce(again, quick=True, workers=2, fmu_path=native_fmu_path, bars=False,
                          progress=lambda text: None, stages={"orbits"},
                          studies_file=studies_file)
    stages = {s["name"]: s for s in record["stages"]}
    assert stages["orbits"]["status"] == "ok", stages["orbits"]["error"]
    assert stages["studies"]["status"] == "skipped"
    traced = json.loads((again / "orbits" / "summary.json").read_text())["studies"]
    assert list(traced) == ["kappa"]
    assert traced["kappa"] == json.loads((out / "orbits" / "summary.json").read_text()
                                         )["studies"]["kappa"]


@pytest.mark.xdist_group("quick_reproduction")
@pytest.mark.slow
def test_report_renders_in_headless_chromium(quick_run, tmp_path):
    import matplotlib.image
    _, out = quick_run
    browser = shutil.which("chromium") or shutil.which("chromium-browser")
    assert browser, "headless chromium is needed (Debian: apt-get install chromium)"
    shot = tmp_path / "report.png"
    subprocess.run([browser, "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic",
                    "--no-first-run", "--disable-background-networking",
                    "--disable-component-update", "--disable-sync",
                    f"--user-data-dir={tmp_path / 'profile'}", f"--screenshot={shot}",
                    "--window-size=1280,2400", (out / "report.html").resolve().as_uri()],
                   check=True, capture_output=True, timeout=120)
    img = matplotlib.image.imread(shot)[..., :3]
    assert img.shape[:2] == (2400, 1280)
    assert shot.stat().st_size > 50_000            # text and tables, not a blank page
    colours = {tuple(c) for c in (img[::7, ::7] * 255).astype(int).reshape(-1, 3)}
    assert len(colours) > 50
    # the verdict colours of the claims table are rendered (green holds, red does not hold)
    for css in ("d4f4d4", "f8d0d0"):
        rgb = np.array([int(css[i:i + 2], 16) for i in (0, 2, 4)]) / 255
        assert (np.abs(img - rgb).max(axis=2) < 2 / 255).sum() > 500, css


def test_full_verification_runs_are_listed(tmp_path):
    # `crossgear verify --full -o DIR/verify_full/<case>` reports appear in a table, a failing
    # run as FAIL with its failing checks named, each linked to its verify.md
    root = write_results(tmp_path / "r")
    coexist = {"case": "chaotic 1650 Hz (backward)", "quantity": "Kd[1]", "measured": 0.3,
               "tolerance": 0.05, "unit": "rel", "passed": True, "verdict": "COEXIST",
               "coexisting": True}
    for name, passed in (("baseline", True), ("kappa_3", False)):
        folder = root / report.FULL_VERIFY_DIR / name
        folder.mkdir(parents=True)
        checks = [{"case": "sweep forward", "quantity": "Kd[1] worst point", "measured": 1.0,
                   "tolerance": 2.0 if passed else 0.5, "unit": "rel", "passed": passed}]
        checks += [coexist] if passed else []
        (folder / "verify.json").write_text(json.dumps(
            {"level": "full", "checks": checks, "seconds": 900.0,
             "cases": {"_model_values": {"kappa[1]": 0.3} if not passed else {}}}))
        (folder / "verify.md").write_text("# table\n")
    text = report.write_report(root).read_text()
    assert "Full verification runs" in text
    assert '<a href="verify_full/baseline/verify.md">baseline</a>' in text
    assert "<td>kappa_3</td><td>kappa[1] = 0.3" in text.replace("0.300", "0.3")
    assert "sweep forward: Kd[1] worst point" in text
    assert text.count('<td class="failed">FAIL</td>') >= 1
    # a COEXIST check does not fail its run and is named in its own column
    assert "<td>2/2</td>" in text and "1 in chaotic 1650 Hz (backward)" in text
    assert "sweep forward: Kd[1] worst point 1" in text      # closest to its tolerance
