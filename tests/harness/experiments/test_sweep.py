"""`crossgear sweep` and harness/experiments/sweep.py on a coarse grid (600..2400 Hz step 300, settle 50,
record 30): schema, forward/backward agreement below the jump, hysteresis, --set errors,
serial == --workers 2, and failures keeping the rows computed so far."""
from __future__ import annotations

import csv

import math

import pytest

from harness import engine
from harness import cli
from harness.protocol import ProtocolError, parse_settings
from harness.experiments import sweep as sw
from harness.output.sweep_csv import read_csv
from tests.paths import ROOT

COARSE = ["--fmin", "600", "--fmax", "2400", "--df", "300", "--settle", "50", "--record", "30",
          "--no-progress"]

EXPECTED_COLUMNS = (
    ["direction", "f_mesh", "Omega"]
    + [f"rms_u{i}" for i in range(1, 8)] + [f"std_u{i}" for i in range(1, 8)]
    + [f"x_rms{i}" for i in range(1, 8)] + [f"Kd{i}" for i in range(1, 5)]
    + [f"sep{i}" for i in range(1, 5)] + [f"impacts{i}" for i in range(1, 5)]
    + [f"mode{i}" for i in range(0, 6)] + [f"back{i}" for i in range(1, 5)]
    + ["period", "poincare_spread"]
)


@pytest.fixture(scope="module")
def serial_csv(fmu_path, tmp_path_factory):
    out = tmp_path_factory.mktemp("sweep") / "serial.csv"
    assert cli.main(["sweep", "--fmu", str(fmu_path), *COARSE, "-o", str(out)]) == 0
    return out


def _rows(path):
    rows = read_csv(path)
    return {(r["direction"], r["f_mesh"]): r for r in rows}


def test_csv_schema_and_order(serial_csv):
    with open(serial_csv, newline="") as fh:
        header = next(csv.reader(fh))
    assert header == EXPECTED_COLUMNS
    assert list(sw.COLUMNS) == EXPECTED_COLUMNS
    rows = read_csv(serial_csv)
    grid = [600.0, 900.0, 1200.0, 1500.0, 1800.0, 2100.0, 2400.0]
    assert [(r["direction"], r["f_mesh"]) for r in rows] == \
        [("forward", f) for f in grid] + [("backward", f) for f in reversed(grid)]
    for r in rows:
        assert r["x_rms1"] == pytest.approx(r["rms_u1"] / 5e-5, rel=1e-12)
        assert 0.0 <= r["std_u1"] <= r["rms_u1"]
        assert sum(r[f"mode{i}"] for i in range(6)) == pytest.approx(1.0, abs=1e-6)
    # Omega = 2 pi f / omega_n, baseline omega_n = 2 pi * 1678 Hz (docs/model.md §6)
    r600 = _rows(serial_csv)[("forward", 600.0)]
    assert r600["Omega"] == pytest.approx(600.0 / 1678.0, rel=2e-3)


def test_forward_and_backward_coincide_at_low_frequency(serial_csv):
    rows = _rows(serial_csv)
    for f in (600.0, 900.0):
        fw, bw = rows[("forward", f)], rows[("backward", f)]
        assert bw["x_rms1"] == pytest.approx(fw["x_rms1"], rel=1e-6)
        assert fw["sep1"] == bw["sep1"] == 0.0


def test_backward_sweep_stays_separated_where_forward_does_not(serial_csv):
    # What this coarse grid shows robustly: at 1500 Hz the forward sweep is in full contact
    # while the backward sweep, coming down from the separated branch, still separates
    # (lead's 10 Hz grid: forward separates from 1740 Hz, backward from 2140 down to 1350 Hz).
    rows = _rows(serial_csv)
    assert rows[("forward", 1500.0)]["sep1"] == 0.0
    assert rows[("backward", 1500.0)]["sep1"] > 0.0
    assert any(rows[("backward", f)]["sep1"] > 0.0 for f in (1500.0, 1800.0, 2100.0))
    assert rows[("forward", 1200.0)]["sep1"] == rows[("backward", 1200.0)]["sep1"] == 0.0


def test_workers_give_the_identical_file(fmu_path, serial_csv, tmp_path):
    out = tmp_path / "workers.csv"
    assert cli.main(["sweep", "--fmu", str(fmu_path), *COARSE, "--workers", "2",
                     "-o", str(out)]) == 0
    assert out.read_bytes() == serial_csv.read_bytes()


@pytest.mark.parametrize("assignment, name", [
    ("k_meann[1]=5e8", "k_meann[1]"),       # unknown name
    ("zeta_mesh=2.5", "zeta_mesh"),         # out of its declared range [0, 1]
    ("b[1]=-1e-5", "b[1]"),                 # out of range
    ("f_mesh=800", "f_mesh"),               # driven by the sweep
])
def test_set_errors_exit_2_before_running(fmu_path, tmp_path, capsys, assignment, name):
    out = tmp_path / "never.csv"
    code = cli.main(["sweep", "--fmu", str(fmu_path), *COARSE, "--set", assignment,
                     "-o", str(out)])
    err = capsys.readouterr().err
    assert code == 2
    assert name in err
    assert err.startswith("crossgear sweep: error:") and err.count("\n") == 1
    assert not out.exists()


def test_frequency_out_of_range_exit_2_before_running(fmu_path, tmp_path, capsys):
    out = tmp_path / "never.csv"
    code = cli.main(["sweep", "--fmu", str(fmu_path), "--fmin", "99990", "--fmax", "100010",
                     "--no-progress", "-o", str(out)])
    assert code == 2 and "f_mesh" in capsys.readouterr().err and not out.exists()


def test_set_applies_and_model_builds(tmp_path):
    # --model builds the FMU; --set changes a parameter (a stiffer mesh raises omega_n)
    out = tmp_path / "stiff.csv"
    assert cli.main(["sweep", "--model", str(ROOT / "models" / "baseline.toml"),
                     "--fmin", "600", "--fmax", "600", "--settle", "20", "--record", "10",
                     "--direction", "forward", "--no-progress", "--set", "k_mean[1]=2e9",
                     "-o", str(out)]) == 0
    (row,) = read_csv(out)
    assert row["Omega"] == pytest.approx(600.0 / 1678.0 / 2.0, rel=2e-3)


def test_defaults_to_the_baseline_and_set_takes_unit_suffixes(tmp_path, native_fmu_path):
    # neither --fmu nor --model: the baseline is built (the session's export of it gives the
    # same bits); --set beta_deg=20 is 20 degrees in rad and w_in_start_rpm is rev/min, as in
    # a model file
    out = tmp_path / "helix.csv"
    common = ["--fmin", "600", "--fmax", "600", "--settle", "20", "--record", "10",
              "--direction", "forward", "--no-progress"]
    assert cli.main(["sweep", *common, "--set", "beta_deg=20", "--set", "w_in_start_rpm=600",
                     "-o", str(out)]) == 0
    in_rad = tmp_path / "helix_rad.csv"
    assert cli.main(["sweep", "--fmu", str(native_fmu_path), *common,
                     "--set", f"beta={math.radians(20.0)!r}",
                     "--set", f"w_in_start={600 * 2 * math.pi / 60!r}", "-o", str(in_rad)]) == 0
    assert out.read_bytes() == in_rad.read_bytes()


def test_parse_settings_converts_suffixes_and_names_bad_ones():
    values = parse_settings(["beta_deg=20", "b_mm=[0.1, 0.1, 0.1, 0.1]", "k_mean[2]=6e8",
                             "mesh_phase_source=0", "stats_reset=true", "zeta_mesh=.03"])
    assert values["beta"] == pytest.approx(math.radians(20.0))
    assert [values[f"b[{i}]"] for i in range(1, 5)] == pytest.approx([1e-4] * 4)
    assert values["k_mean[2]"] == 6e8 and values["mesh_phase_source"] == 0
    assert values["stats_reset"] is True and values["zeta_mesh"] == 0.03
    with pytest.raises(ProtocolError, match="beta_deg.*in deg"):
        parse_settings(["beta_deg=2000"])                 # range given in degrees too
    with pytest.raises(ProtocolError, match="r_b_rpm.*drop the suffix"):
        parse_settings(["r_b_rpm=3"])                     # rpm is not a unit of a radius
    with pytest.raises(ProtocolError, match="NAME=VALUE"):
        parse_settings(["beta"])
    with pytest.raises(ProtocolError, match="not a number"):
        parse_settings(["beta=fast"])


def test_failure_names_frequency_and_direction_and_keeps_rows(fmu_path):
    with pytest.raises(engine.PartialResult) as info:
        sw.sweep_direction(fmu_path, "forward", [600.0, 2.0e5], settle=20, record=10)
    exc = info.value
    assert "forward" in str(exc) and "200000 Hz" in str(exc)
    assert [r["f_mesh"] for r in exc.done] == [600.0]
    assert exc.where == {"direction": "forward", "f_mesh": 2.0e5}


def test_frequencies_grid():
    assert sw.frequencies(200, 3000, 10)[:2] == [200.0, 210.0]
    assert len(sw.frequencies()) == 281 and sw.frequencies()[-1] == 3000.0
    with pytest.raises(ValueError):
        sw.frequencies(0, 100, 10)


def test_poincare_section_marks_periodic_points(serial_csv):
    # Below the jump region (600..1200 Hz) the motion is a settled period-1 orbit: the Poincaré
    # samples repeat to the integrator's error (harness/analysis/poincare.py X_TOL). The backward branch
    # at 1500 Hz separates (test above); whatever its period, the spread must be far above X_TOL
    # unless it is periodic, and a period-1 point has a spread of at most X_TOL.
    rows = _rows(serial_csv)
    for f in (600.0, 900.0, 1200.0):
        r = rows[("forward", f)]
        assert r["period"] == 1 and r["poincare_spread"] <= 1e-5
    for r in rows.values():
        assert (r["period"] == 1) == (r["poincare_spread"] <= 1e-5)
        assert 0.0 <= r["back1"] <= 1.0


def test_poincare_window_is_checked(fmu_path):
    with pytest.raises(ValueError, match="poincare"):
        sw.sweep_direction(fmu_path, "forward", [600.0], settle=10, record=5, poincare=6)
