"""The numbers of the default sweep, `verify --quick` and `reproduce --quick` are those of the
design before the continuation engine, bit for bit.

tests/data/outputs_before_engine.json holds a SHA-256 per output file, computed by this
module's fingerprints() from the outputs of the previous design (commit 36f219e) on this
machine. Each file is reduced to what must not move: a CSV as its bytes; a JSON file as its
values, canonically written (floats by repr, so any change of a bit changes the digest), with
the run's timing, paths and versions left out and the prose texts that the redesign rewrote
(tolerance justifications "why", claim methods "method", notes "notes": they cited issue
numbers and moved modules). Figures and report.html are left out: their bytes depend on the
matplotlib build and on timings, and they are drawn from the files checked here.

    python tests/test_outputs_unchanged.py OUT_DIR > tests/data/outputs_before_engine.json
"""
from __future__ import annotations

import hashlib
import json
import sys
from pathlib import Path

import pytest

from harness import cli

DATA = Path(__file__).resolve().parent / "data" / "outputs_before_engine.json"
DROPPED = {"seconds", "wall_seconds", "started", "versions", "fmu", "model", "studies", "out",
           "why", "method", "notes"}
CHECKED = ("sweep.csv", "verify/verify.json", "reproduce/claims.json",
           "reproduce/powerflow/powerflow.json", "reproduce/nonlinear/nonlinear.json",
           "reproduce/bifurcation/bifurcation.json", "reproduce/verify/verify.json")


def _reduced(x):
    if isinstance(x, dict):
        return {k: _reduced(v) for k, v in x.items() if k not in DROPPED}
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
                                   if p.suffix in (".csv", ".json"))
    return {name: digest(out / name) for name in names}


@pytest.mark.slow
def test_outputs_equal_the_previous_design(fmu_path, tmp_path):
    assert cli.main(["sweep", "--fmu", str(fmu_path), "--workers", "2", "--no-progress",
                     "-o", str(tmp_path / "sweep.csv")]) == 0
    assert cli.main(["verify", "--quick", "--fmu", str(fmu_path),
                     "-o", str(tmp_path / "verify")]) == 0
    assert cli.main(["reproduce", "--quick", "--workers", "2", "--fmu", str(fmu_path),
                     "--no-progress", "-o", str(tmp_path / "reproduce")]) == 0
    want = json.loads(DATA.read_text())
    got = fingerprints(tmp_path)
    assert sorted(got) == sorted(want)
    changed = [name for name in want if got[name] != want[name]]
    assert not changed, f"outputs changed: {changed}"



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
    print(json.dumps(fingerprints(Path(sys.argv[1])), indent=1, sort_keys=True))
