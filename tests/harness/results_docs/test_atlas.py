"""harness/results_docs/atlas.py on a small synthetic atlas (two loads, both directions, ten
frequencies) whose bands are known: the per-combination bands, the one-direction band, the
safe frequency, and what separates at every combination and at some only."""
from __future__ import annotations

import json

import numpy as np
import pytest
import xarray as xr

from harness.results_docs import markdown, atlas as ra
from harness.results_docs.markdown import COMMAND_LINE, DIGEST_LINE

F = np.arange(1000.0, 1100.0, 10.0)          # 1000..1090 Hz


@pytest.fixture(autouse=True)
def _digest(monkeypatch):
    """The head's digest as a stand-in: hashing the tree takes a second, and test_markdown.py
    checks the real one."""
    monkeypatch.setattr(markdown, "source_digest", lambda kind: f"sha256:stand-in-{kind}")


def _atlas(separates: dict, done=True) -> xr.Dataset:
    """`separates[(load, direction)]` the frequencies where mesh 1 separates."""
    loads, directions = [100.0, 200.0], ["forward", "backward"]
    shape = (len(loads), len(directions), F.size)
    sep1 = np.zeros(shape)
    for (load, direction), freqs in separates.items():
        sep1[loads.index(load), directions.index(direction), np.isin(F, freqs)] = 0.3
    dims = ("load", "direction", "f_mesh")
    data = {f"sep{i}": (dims, sep1 if i == 1 else np.zeros(shape)) for i in range(1, 5)}
    data["x_rms1"] = (dims, 1.0 + sep1 * np.array([1.0, 0.0])[None, :, None])  # fw only
    data["Kd1"] = (dims, 1.0 + 10.0 * sep1)
    data["done"] = (("load", "direction"), np.full(shape[:2], 1 if done else 0, np.int8))
    grid = {"df": 10.0, "f_max": 1090.0, "f_min": 1000.0, "record": 10, "settle": 20}
    return xr.Dataset(data, coords={"load": loads, "direction": directions, "f_mesh": F},
                      attrs={"grid": json.dumps(grid)})


SEPARATES = {(100.0, "forward"): [1040, 1050, 1060], (100.0, "backward"): [1020, 1030, 1040,
                                                                            1050, 1060],
             (200.0, "forward"): [1040, 1050, 1060, 1070], (200.0, "backward"): [1020, 1030,
                                                                                  1040, 1050,
                                                                                  1060, 1070]}


def test_the_bands_of_each_combination():
    rows = ra.combination_rows(_atlas(SEPARATES))
    assert [r["values"] for r in rows] == [[100.0], [200.0]]
    assert rows[0]["forward"] == [[1040.0, 1060.0]] and rows[0]["backward"] == [[1020.0,
                                                                                  1060.0]]
    assert rows[0]["one_direction"] == [[1020.0, 1030.0]]
    # x_rms1 differs where the forward sweep separates (the test's construction)
    assert rows[1]["hysteresis"] == [[1040.0, 1070.0]]
    assert rows[0]["Kd1_max"] == pytest.approx(4.0)
    assert rows[0]["f_safe"] == 1010.0 and rows[1]["f_safe"] == 1010.0


def test_across_the_combinations():
    rows = ra.combination_rows(_atlas(SEPARATES))
    every, some = ra.everywhere_and_somewhere(rows, "forward", F)
    assert every == [[1040.0, 1060.0]] and some == [[1070.0, 1070.0]]


def test_an_unfinished_atlas_has_no_safe_frequency():
    rows = ra.combination_rows(_atlas(SEPARATES, done=False))
    assert all(r["f_safe"] is None and not r["done"] for r in rows)
    text = "\n".join(ra.atlas_lines(_atlas(SEPARATES, done=False), ["atlas"]))
    assert "Combinations with a sweep missing: load = 100; load = 200." in text


def test_the_document():
    argv = ["atlas", "--vary", "load=100:200:2", "-o", "out/a"]
    outcome = {"tasks": 4, "skipped": 1, "failed": [], "seconds": [1.0, 2.0, 3.0], "wall": 7.5}
    lines = ra.atlas_lines(_atlas(SEPARATES), argv, outcome)
    text = "\n".join(lines)
    assert f"{COMMAND_LINE}`crossgear atlas --vary load=100:200:2 -o out/a`" in lines
    assert any(l.startswith(DIGEST_LINE) and "sha256:stand-in-atlas" in l for l in lines)
    assert "| 100 | 1040–1060 Hz | 1020–1060 Hz | 1020–1030 Hz | 4.00 | 1010 |" in text
    assert "4 tasks (1 already done), 0 failed, 7.5 s wall, 6.0 s in sweeps" in text
    assert ("- forward separates: at every combination 1040–1060 Hz; at some but not all "
            "1070 Hz.") in lines
    assert "safe mesh frequency 1010 Hz at every combination." in text


def test_one_direction_has_no_comparison(tmp_path):
    ds = _atlas(SEPARATES).sel(direction=["forward"])
    rows = ra.combination_rows(ds)
    assert rows[0]["one_direction"] is None and rows[0]["hysteresis"] is None
    target = ra.write_atlas_results(ds, tmp_path, ["atlas"])
    text = target.read_text(encoding="utf-8")
    assert "directions differ" not in text.split("## The run")[1]
