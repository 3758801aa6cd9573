"""The numbers of the default sweep, `verify --quick` and `reproduce --quick` are those of the
reference commit, bit for bit, through both FMU backends.

The reference is commit 2686f3c, where the start equilibrium became plain arithmetic in the C
core's order (before it, 44ff030: the last commit checked bit for bit against the design
before the continuation engine, 36f219e; 2686f3c moved the last bits of every equilibrium
start, its message says by how much). tests/data/outputs_before_engine.json holds the
outputs' SHA-256 fingerprints per CPU: numba compiles the core for the host CPU, and the last
bits of a result depend on the instructions it may use (fused multiply-add, vector width), so
fingerprints from one CPU cannot check another. On a CPU with no entry the test makes the
reference's outputs itself, from `git archive` of the reference commit in a temporary folder
(about three minutes more), and compares with those; it fails, never skips, when it cannot.
`python tests/test_outputs_unchanged.py --record` adds this CPU's entry from the reference
commit.

Each file is reduced to what must not move: a CSV as its bytes; a JSON file as its values,
canonically written (floats by repr, so any change of a bit changes the digest), with the run's
timing, paths and versions left out and the prose texts that the redesign rewrote (tolerance
justifications "why", claim methods "method", notes "notes": they cited issue numbers and moved
modules). Figures and report.html are left out: their bytes depend on the matplotlib build and
on timings, and they are drawn from the files checked here.
"""
from __future__ import annotations

import hashlib
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from harness import cli

DATA = Path(__file__).resolve().parent / "data" / "outputs_before_engine.json"
DROPPED = {"seconds", "wall_seconds", "started", "versions", "fmu", "model", "studies", "out",
           "why", "method", "notes",
           # a claim's line of deciding numbers: written from its measured numbers, which
           # are held here
           "decides",
           # the settings record [protocol.set]'s start_state = 0 since the parameter exists:
           # the reference's only start, so the value changes nothing
           "start_state"}
CHECKED = ("sweep.csv", "verify/verify.json", "reproduce/claims.json",
           "reproduce/powerflow/powerflow.json", "reproduce/nonlinear/nonlinear.json",
           "reproduce/bifurcation/bifurcation.json", "reproduce/verify/verify.json")
# Verification cases added after the fingerprints were taken (the run-up in rotation mode, the
# static transmission error's cases):
# their checks, case entries and tolerances are left out of a verify.json, so the
# numbers of every case that existed are still held bit for bit.
ADDED_CASES = ("runup ", "ste_")
ADDED_TOLERANCES = ("runup_", "ste_")
# What the claims cite of the periodic-orbit branches (the orbits stage), measured
# keys added beside the sweeps' numbers: left out, the sweeps' numbers and verdicts held.
ADDED_KEYS = ("orbits_",)
# The static transmission error's studies and the claims judged again on them (claims/ste.py):
# left out, with the verdict counts (they count those claims too; every verdict they count is
# checked one by one).
ADDED_STUDIES = ("ste", "torque_ste", "backlash_ste")
ADDED_CLAIM_SUFFIX = "+ste"


def _reduced(x):
    if isinstance(x, dict):
        out = {}
        for k, v in x.items():
            if k in DROPPED or str(k).startswith(ADDED_KEYS):
                continue
            if k == "checks" and isinstance(v, list):
                v = [c for c in v if not str(c.get("case", "")).startswith(ADDED_CASES)]
            elif k == "cases" and isinstance(v, dict):
                v = {name: c for name, c in v.items() if not name.startswith(ADDED_CASES)}
            elif k == "claims" and isinstance(v, list):
                v = [c for c in v if not str(c.get("id", "")).endswith(ADDED_CLAIM_SUFFIX)]
            elif k == "counts" and isinstance(v, dict) and "holds" in v:
                continue
            elif k == "_tolerances" and isinstance(v, dict):
                v = {name: t for name, t in v.items() if not name.startswith(ADDED_TOLERANCES)}
            out[k] = _reduced(v)
        return out
    if isinstance(x, list):
        return [_reduced(v) for v in x]
    return x


def digest(path: Path) -> str:
    if path.suffix == ".json":
        data = json.dumps(_reduced(json.loads(path.read_text())), sort_keys=True)
        return hashlib.sha256(data.encode()).hexdigest()
    return hashlib.sha256(path.read_bytes()).hexdigest()


def fingerprints(out: Path) -> dict[str, str]:
    """{file: digest} of the checked outputs under `out` (sweep.csv, verify/, reproduce/)."""
    names = list(CHECKED) + sorted(str(p.relative_to(out))
                                   for p in (out / "reproduce" / "studies").glob("*/*")
                                   if p.suffix in (".csv", ".json")
                                   and p.parent.name not in ADDED_STUDIES)
    return {name: digest(out / name) for name in names}


def cpu() -> str:
    """The host CPU as numba's LLVM targets it: its name and a digest of its features."""
    import llvmlite.binding as llvm
    features = llvm.get_host_cpu_features().flatten()
    return f"{llvm.get_host_cpu_name()} {hashlib.sha256(features.encode()).hexdigest()[:12]}"


def run_outputs(out: Path, python_path: Path | None = None) -> None:
    """The checked outputs into `out`: in this process with this tree's code, or, given
    `python_path` (a tree of another commit), in a subprocess running that tree's code (how
    a CPU without fingerprints gets the reference's)."""
    out.mkdir(parents=True, exist_ok=True)
    fmu = out / "fmu" / "CrossGearTrain.fmu"
    commands = [["export", "models/baseline.toml", "-o", str(fmu.parent)],
                ["sweep", "--fmu", str(fmu), "--workers", "2", "--no-progress",
                 "-o", str(out / "sweep.csv")],
                ["verify", "--quick", "--fmu", str(fmu), "-o", str(out / "verify")],
                ["reproduce", "--quick", "--workers", "2", "--fmu", str(fmu), "--no-progress",
                 "-o", str(out / "reproduce")]]
    root = python_path or Path(__file__).resolve().parents[1]
    for args in commands:
        if python_path is None:
            assert cli.main(args) == 0, args
        else:
            proc = subprocess.run([sys.executable, "-m", "harness.cli", *args], cwd=root,
                                  env={**os.environ, "PYTHONPATH": str(root)},
                                  capture_output=True, text=True)
            assert proc.returncode == 0, f"reference {args[0]}: {proc.stderr[-2000:]}"


def reference_fingerprints(tmp: Path) -> dict[str, str]:
    """This CPU's fingerprints of the reference commit: from the data file, else made now."""
    data = json.loads(DATA.read_text())
    if cpu() in data["by_cpu"]:
        return data["by_cpu"][cpu()]
    tree = tmp / "reference-tree"
    tree.mkdir()
    root = Path(__file__).resolve().parents[1]
    archive = subprocess.run(["git", "-C", str(root), "archive", data["reference_commit"]],
                             capture_output=True)
    assert archive.returncode == 0, (
        f"no fingerprints for CPU {cpu()!r} and no reference commit "
        f"{data['reference_commit']} to make them: {archive.stderr.decode()[-500:]}")
    subprocess.run(["tar", "-x", "-C", str(tree)], input=archive.stdout, check=True)
    run_outputs(tmp / "reference", python_path=tree)
    return fingerprints(tmp / "reference")


@pytest.mark.xdist_group("quick_reproduction")
@pytest.mark.slow
def test_outputs_equal_the_reference_through_both_backends(tmp_path, fmu_path, native_fmu_path,
                                                           quick_verification,
                                                           quick_reproduction):
    """This tree's outputs: on the native FMU the session's `reproduce --quick` (conftest:
    every test that reads it shares it) and, as verify/, its quick verification; on the
    pythonfmu FMU `verify --quick` run here; the default sweep run here on each backend; all
    exports of models/baseline.toml."""
    want = reference_fingerprints(tmp_path)
    got = {}
    for backend, fmu in (("native", native_fmu_path), ("pythonfmu", fmu_path)):
        now = tmp_path / backend
        now.mkdir()
        assert cli.main(["sweep", "--fmu", str(fmu), "--workers", "2", "--no-progress",
                         "-o", str(now / "sweep.csv")]) == 0
        if backend == "pythonfmu":
            assert cli.main(["verify", "--quick", "--fmu", str(fmu),
                             "-o", str(now / "verify")]) == 0
        else:
            code, folder = quick_verification
            assert code == 0
            (now / "verify").symlink_to(folder, target_is_directory=True)
        code, folder = quick_reproduction
        assert code == 0
        (now / "reproduce").symlink_to(folder, target_is_directory=True)
        got[backend] = fingerprints(now)
    for backend in got:
        assert sorted(got[backend]) == sorted(want)
        changed = [name for name in want if got[backend][name] != want[name]]
        assert not changed, f"outputs changed through the {backend} FMU: {changed}"


def test_digest_leaves_out_the_cases_added_since(tmp_path):
    path = tmp_path / "verify.json"
    base = {"checks": [{"case": "static forces", "measured": 1e-12}],
            "cases": {"static forces": {"seconds": 1.0}, "_tolerances": {"static_forces": 1e-9}}}
    path.write_text(json.dumps(base))
    before = digest(path)
    added = json.loads(json.dumps(base))
    added["checks"].append({"case": "runup 300-900 rpm", "measured": 3.0})
    added["cases"]["runup 300-900 rpm"] = {"data": {"steps": 2000}}
    added["cases"]["_tolerances"]["runup_speed"] = 100.0
    path.write_text(json.dumps(added))
    assert digest(path) == before
    added["checks"][0]["measured"] = 2e-12
    path.write_text(json.dumps(added))
    assert digest(path) != before


def test_digest_leaves_out_the_orbit_citations_only(tmp_path):
    path = tmp_path / "claims.json"
    base = {"claims": [{"id": "S2.1.jump", "measured": {"forward_jumps": [[1740.0, 1750.0]]},
                        "verdict": "holds"}]}
    path.write_text(json.dumps(base))
    before = digest(path)
    cited = json.loads(json.dumps(base))
    cited["claims"][0]["measured"]["orbits_hysteresis_hz"] = [1377.11, 1748.88]
    path.write_text(json.dumps(cited))
    assert digest(path) == before
    cited["claims"][0]["verdict"] = "partly"
    path.write_text(json.dumps(cited))
    assert digest(path) != before


def test_digest_sees_one_bit_and_ignores_timing(tmp_path):
    import math
    path = tmp_path / "a.json"
    path.write_text(json.dumps({"Kd": [1.25, 2.5], "seconds": 3.0, "why": "text"}))
    base = digest(path)
    path.write_text(json.dumps({"Kd": [1.25, 2.5], "seconds": 9.0, "why": "other text"}))
    assert digest(path) == base
    path.write_text(json.dumps({"Kd": [math.nextafter(1.25, 2.0), 2.5], "seconds": 3.0}))
    assert digest(path) != base


if __name__ == "__main__":
    # --record: add this CPU's fingerprints of the reference commit to the data file
    import tempfile
    if sys.argv[1:] != ["--record"]:
        sys.exit("usage: python tests/test_outputs_unchanged.py --record")
    data = json.loads(DATA.read_text())
    data["by_cpu"].pop(cpu(), None)
    with tempfile.TemporaryDirectory() as tmp:
        data["by_cpu"][cpu()] = reference_fingerprints(Path(tmp))
    DATA.write_text(json.dumps(data, indent=1, sort_keys=True) + "\n")
    print(f"{DATA}: fingerprints for {cpu()}")
    os._exit(0)
