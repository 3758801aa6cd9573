"""harness/results_docs/cosim.py on a small synthetic run (20 windows: a 12-window hold, then
a ramp with one separated stretch) and a four-point sweep: the stretches with their mesh
frequency and torque at the ends, the start against the settled hold, the sweep's bands."""
from __future__ import annotations

import numpy as np
import pytest

from harness.cosim.recording import CosimResult, Timing, columns
from harness.results_docs import cosim as rc, markdown
from harness.results_docs.markdown import COMMAND_LINE

N = 20


@pytest.fixture(autouse=True)
def _digest(monkeypatch):
    """The head's digest as a stand-in: hashing the tree takes a second, and test_markdown.py
    checks the real one."""
    monkeypatch.setattr(markdown, "source_digest", lambda kind: f"sha256:stand-in-{kind}")


def _result(hold: int = 12, scenario: str = "runup") -> CosimResult:
    rows = np.zeros((N, len(columns())))
    col = {c: i for i, c in enumerate(columns())}
    t = 0.005 * np.arange(1, N + 1)
    f = np.where(np.arange(N) < hold, 275.0, 275.0 + 100.0 * (np.arange(N) - hold + 1))
    rows[:, col["time"]], rows[:, col["f_mesh"]] = t, f
    rows[:, col["tau_in"]] = f / 10.0
    for i in range(1, 5):
        rows[:, col[f"F_max{i}"]] = 100.0
    rows[0, col["F_max1"]] = 101.0                    # the first window 1 % above the hold
    rows[14:17, col["sep2"]] = 0.5                    # separated: windows 14-16
    rows[15, col["F_max3"]] = 900.0
    rows[18, col["sep1"]] = 0.001                     # below the 1 % rule: not separated
    return CosimResult("fmpy", "system", scenario, 1e-4, 0.005, 0.1, rows,
                       Timing(total=0.25))


def test_the_separated_stretches():
    assert rc.stretches(_result()) == [{"f": (575.0, 775.0), "tau_in": (57.5, 77.5),
                                        "t": (0.075, 0.085), "windows": 3, "F_max": 900.0}]


def test_the_start_against_the_settled_hold():
    start = rc.start(_result())
    assert start["f"] == 275.0 and start["held_s"] == pytest.approx(0.06)
    assert start["difference"] == pytest.approx(0.01)
    assert rc.start(_result(hold=rc.MIN_HOLD - 1)) is None


def _sweep_rows():
    out = []
    for direction, freqs, sep in (("forward", [500.0, 600.0, 700.0], [0, 1, 1]),
                                  ("backward", [700.0, 600.0, 500.0], [1, 1, 1])):
        for f, s in zip(freqs, sep):
            out.append({"direction": direction, "f_mesh": f,
                        **{f"sep{i}": 0.2 * s if i == 4 else 0.0 for i in range(1, 5)}})
    return out


def test_the_document(tmp_path):
    sweep = tmp_path / "sweep.csv"
    sweep.write_text("stand-in\n")
    argv = ["cosim", "--sweep", str(sweep), "-o", "out/cosim"]
    run = {"system_file": str(rc.ROOT / "models" / "drivetrain" / "system.toml"),
           "master": "fmpy", "gear": "native", "components": "compiled"}
    target = rc.write_cosim_results([_result(), _result(hold=3, scenario="coastdown")],
                                    tmp_path, argv, run, _sweep_rows(), str(sweep))
    text = target.read_text(encoding="utf-8")
    assert f"{COMMAND_LINE}`crossgear cosim --sweep {sweep} -o out/cosim`" in text
    assert "sha256:stand-in-cosim" in text
    assert "System `models/drivetrain/system.toml` under fmpy" in text
    assert "| 575 → 775 | 57.5 → 77.5 | 0.075 → 0.085 | 3 | 900 |" in text
    assert "by 1.00% (the largest over the four meshes)" in text
    assert "no settled start to compare with" in text.split("### coastdown")[1]
    assert "- forward: 3 points 500–700 Hz; separates at 600–700 Hz" in text
    assert "- backward: 3 points 500–700 Hz; separates at 500–700 Hz" in text
