"""`crossgear powerflow` (harness/experiments/powerflow.py, harness/cli/powerflow.py) on a fast protocol:
settle 50, record 50 mesh periods, forward continuation in 50 Hz steps below 550 Hz and 10 Hz
above, backward from 3000 Hz in 10 Hz steps. JSON schema, the periodic point 550 Hz (both
branches agree; Kd1 = Kd3 < Kd2 = Kd4, paper §3.1), mode shares, figures, the continuation
path and usage errors."""
from __future__ import annotations

import json

import pytest

from harness import cli
from harness.experiments import powerflow as pf
from harness.output import powerflow_files

FAST = ["--periods", "50", "--settle", "50", "--coarse-df", "50"]
STATS = ("mean", "std", "min", "max")


@pytest.fixture(scope="module")
def result(fmu_path, tmp_path_factory):
    out = tmp_path_factory.mktemp("powerflow")
    assert cli.main(["powerflow", "--fmu", str(fmu_path), *FAST, "-o", str(out)]) == 0
    return out, json.loads((out / "powerflow.json").read_text())


def _by(doc):
    return {(p["f_mesh"], p["branch"]): p for p in doc["points"]}


def test_json_schema(result):
    _, doc = result
    assert [(p["f_mesh"], p["branch"]) for p in doc["points"]] == [
        (550.0, "forward"), (550.0, "backward"), (1650.0, "forward"), (1650.0, "backward")]
    for p in doc["points"]:
        assert len(p["Kd"]) == 4 and len(p["F_max"]) == 4 and len(p["mode_frac"]) == 6
        assert set(p["F_mesh"]) == set(STATS)
        assert all(len(p["F_mesh"][k]) == 4 for k in STATS)
        for port in ("in", "out1", "out2"):
            assert set(p["P"][port]) == set(STATS)
            assert isinstance(p["P"][port]["mean"], float)
        assert all(len(p["P"]["mesh"][k]) == 4 for k in STATS)
        assert set(p["P_mean"]) == {"in", "out1", "out2"}
        assert p["power_balance"]["out1_over_out2"] == pytest.approx(
            p["P_mean"]["out1"] / p["P_mean"]["out2"])
        assert p["window"]["periods"] == 50 and p["window"]["samples_per_period"] == 20
        assert p["window"]["stat_time"] == pytest.approx(50 / p["f_mesh"], rel=1e-9)
        assert p["approach"]["from"] == (200.0 if p["branch"] == "forward" else 3000.0)
        for i in range(4):
            f = p["F_mesh"]
            assert f["min"][i] <= f["mean"][i] <= f["max"][i]
            # the sampled maximum never exceeds the FMU's integrated one
            assert f["max"][i] <= p["F_max"][i] * (1 + 1e-9) + 1e-9
    assert "20 per mesh period" in doc["notes"]["sampled"]
    assert "integrated" in doc["notes"]["integrated"]
    assert doc["settings"]["coarse_df"] == 50.0 and doc["settings"]["periods"] == 50


def test_periodic_point_branches_agree_and_load_sharing(result):
    _, doc = result
    by = _by(doc)
    fw, bw = by[(550.0, "forward")], by[(550.0, "backward")]
    assert bw["Kd"] == pytest.approx(fw["Kd"], rel=1e-6)
    for p in (fw, bw):
        kd = p["Kd"]
        assert kd[0] == pytest.approx(kd[2], rel=1e-9)       # Kd1 = Kd3
        assert kd[1] == pytest.approx(kd[3], rel=1e-9)       # Kd2 = Kd4
        assert kd[0] < kd[1]                                 # the input pinion's halves differ
        assert p["power_balance"]["out1_over_out2"] == pytest.approx(1.0, abs=1e-6)
        assert p["mode_frac"][5] == pytest.approx(1.0)       # periodic: all four in contact
        assert p["impacts"] == [0, 0, 0, 0]
    hyst = {h["f_mesh"]: h for h in doc["hysteresis"]}
    assert hyst[550.0]["branches_differ"] is False


def test_mode_fractions(result):
    _, doc = result
    for p in doc["points"]:
        assert sum(p["mode_frac"]) == pytest.approx(1.0, abs=1e-6)
        assert all(0.0 <= m <= 1.0 + 1e-12 for m in p["mode_frac"])
        assert sum(p["mode_frac_sampled"]) == pytest.approx(1.0, abs=1e-9)
        assert p["dominant_mode"] == max(range(6), key=lambda i: p["mode_frac"][i])


def test_figures_exist(result):
    out, doc = result
    for p in doc["points"]:
        assert set(p["figures"]) == {"forces", "power", "modes"}
        for name in p["figures"].values():
            path = out / name
            assert path.is_file() and path.stat().st_size > 1000
            assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_the_file_reads_back_as_its_typed_result(result, tmp_path):
    out, doc = result
    typed = powerflow_files.read_powerflow(out / "powerflow.json")
    assert isinstance(typed.points[0], pf.PowerflowPoint)
    assert typed.point(550.0, "backward").Kd == _by(doc)[(550.0, "backward")]["Kd"]
    assert typed.hysteresis() == doc["hysteresis"]
    # written again from the typed result: the same bytes (keys, order, float formatting)
    again = powerflow_files.write_json(typed, tmp_path / "powerflow.json")
    assert again.read_bytes() == (out / "powerflow.json").read_bytes()


def test_approach_paths():
    fw = pf.approach([550.0, 1650.0], "forward", 10.0, coarse_df=50.0)
    assert fw[0] == (200.0, False) and fw[-1] == (1650.0, True)
    assert [f for f, t in fw if t] == [550.0, 1650.0]
    assert [f for f, _ in fw[:8]] == [200.0, 250.0, 300.0, 350.0, 400.0, 450.0, 500.0, 550.0]
    assert fw[8][0] == 560.0
    assert all(b - a > 0 for (a, _), (b, _) in zip(fw, fw[1:]))
    bw = pf.approach([550.0, 1650.0], "backward", 10.0)
    assert bw[0] == (3000.0, False) and bw[-1] == (550.0, True)
    assert [f for f, t in bw if t] == [1650.0, 550.0]
    assert all(a - b == pytest.approx(10.0) for (a, _), (b, _) in zip(bw, bw[1:]))
    # a point off the grid is visited at its own frequency
    assert pf.approach([555.0], "forward", 10.0)[-2:] == [(550.0, False), (555.0, True)]
    with pytest.raises(ValueError):
        pf.approach([100.0], "forward")
    with pytest.raises(ValueError):
        pf.approach([550.0], "sideways")


@pytest.mark.parametrize("argv, text", [
    (["--periods", "0"], "--periods"),
    (["--freq", "5000"], "--freq"),
    (["--df", "0"], "--df"),
    (["--set", "f_mesh=600"], "f_mesh"),
])
def test_usage_errors(fmu_path, tmp_path, capsys, argv, text):
    assert cli.main(["powerflow", "--fmu", str(fmu_path), *argv, "-o", str(tmp_path)]) == 2
    assert text in capsys.readouterr().err
