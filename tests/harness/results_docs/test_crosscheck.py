"""harness/results_docs/crosscheck.py on synthetic references and runs: what a reference does
(its speeds, when a mesh leaves its drive flank and when the last change of flank is) and the
document's verdicts."""
from __future__ import annotations

import math

import numpy as np
import pytest

from harness.results_docs import markdown, crosscheck as rx


@pytest.fixture(autouse=True)
def _digest(monkeypatch):
    """The head's digest as a stand-in: hashing the tree takes a second, and test_markdown.py
    checks the real one."""
    monkeypatch.setattr(markdown, "source_digest", lambda kind: f"sha256:stand-in-{kind}")


def _reference(forces) -> np.ndarray:
    t = 1e-3 * np.arange(len(forces[0]))
    names = ["time", "w_in", *(f"F_mesh[{i + 1}]" for i in range(len(forces)))]
    out = np.zeros(t.size, dtype=[(n, float) for n in names])
    out["time"], out["w_in"] = t, np.linspace(20 * math.pi, 40 * math.pi, t.size)
    for i, f in enumerate(forces):
        out[f"F_mesh[{i + 1}]"] = f
    return out


def test_a_reference_in_contact_throughout():
    s = rx.reference_summary(_reference([[5.0, 6.0, 5.0], [3.0, 3.0, 3.0]]))
    assert s["w_in_rpm"][0] == 600.0 and round(s["w_in_rpm"][1]) == 1200
    assert s["off_drive_s"] is None and s["settled_s"] is None
    assert s["flanks_at_end"] == ["drive"] and s["F_range_N"] == (3.0, 6.0)


def test_a_reversal_that_settles_on_the_back_flanks():
    s = rx.reference_summary(_reference([[5.0, 0.0, -2.0, 1.0, -4.0, -4.0],
                                         [5.0, 5.0, -1.0, -1.0, -1.0, -1.0]]))
    assert s["off_drive_s"] == 1e-3 and s["settled_s"] == 4e-3
    assert s["flanks_at_end"] == ["back"]


def test_the_document(tmp_path):
    runs = [{"model": "M", "master": "fmpy", "problem": None, "deviation": 2e-4},
            {"model": "M", "master": "ecos", "problem": "not in tolerance", "deviation": 0.1}]
    refs = {"M": _reference([[5.0, 0.0, 5.0]])}
    target = rx.write_crosscheck_results(tmp_path, ["crosscheck", "-o", "out/crosscheck"],
                                         runs, refs, (1, 2, ["a problem"]), 12.34,
                                         {"fmpy": "0.3", "ecos": "0.7"})
    text = target.read_text(encoding="utf-8")
    assert "Command: `crossgear crosscheck -o out/crosscheck`" in text
    assert "sha256:stand-in-crosscheck" in text
    assert "1 FMUs, 2 results, 1 problems; 1 of 2 results passed; 12.3 s wall" in text
    assert "Largest deviation from the reference: 1.0e-01 of a signal's range." in text
    assert "- problem: a problem" in text and "| M | ecos | failed: not in tolerance |" in text
    assert "| M | 600 → 1200 | 1.0 | 2.0 | drive | 0 to 5 |" in text
    assert "\n\n\n" not in text


def test_without_masters(tmp_path):
    text = "\n".join(rx.crosscheck_lines(["crosscheck", "--no-masters", "-o", "x"], [],
                                         {"M": _reference([[1.0, 1.0]])}, (1, 0, []), 1.0,
                                         {}))
    assert "No master ran" in text and "Masters: none." in text
