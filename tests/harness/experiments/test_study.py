"""`crossgear study` (harness/cli/study.py, harness/experiments/study.py) on a coarse grid (1200..2400 Hz
step 300, settle 50, record 30): the files written, the summary schema, the figures,
serial == --workers 2 byte for byte, the `load` alias, failures kept per job, errors."""
from __future__ import annotations

import json

import pytest

from harness import cli
from harness.experiments import study as study_module
from harness.experiments import sweep as sw
from harness.output import study_files
from harness.protocol import Grid, StudyPlan
from harness.output.sweep_csv import read_csv, write_csv
COARSE = ["--fmin", "1200", "--fmax", "2400", "--df", "300", "--settle", "50", "--record", "30",
          "--no-progress"]
GRID = [1200.0, 1500.0, 1800.0, 2100.0, 2400.0]
PNG = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def serial_dir(fmu_path, tmp_path_factory):
    out = tmp_path_factory.mktemp("study-serial")
    assert cli.main(["study", "kappa", "--fmu", str(fmu_path), *COARSE, "-o", str(out)]) == 0
    return out / "kappa"


def test_writes_one_csv_per_case_with_both_directions(serial_dir):
    for n in (1, 2, 3):
        rows = read_csv(serial_dir / f"case{n}.csv")
        assert [(r["direction"], r["f_mesh"]) for r in rows] == \
            [("forward", f) for f in GRID] + [("backward", f) for f in reversed(GRID)]
    # the cases differ (kappa 0.1, 0.2, 0.3 were applied as start values)
    a = read_csv(serial_dir / "case1.csv")
    c = read_csv(serial_dir / "case3.csv")
    assert a[0]["std_u1"] < c[0]["std_u1"]


def test_summary_schema(serial_dir):
    data = json.loads((serial_dir / "summary.json").read_text())
    assert data["schema"] == study_files.SUMMARY_SCHEMA
    assert data["study"] == "kappa"
    assert data["label"] == "stiffness variation coefficient κ"
    assert data["values"] == [0.1, 0.2, 0.3]
    assert data["grid"] == {"f_min": 1200.0, "f_max": 2400.0, "df": 300.0, "settle": 50,
                            "record": 30, "b_c": 5e-5}
    assert [c["case"] for c in data["cases"]] == [1, 2, 3]
    for case, kappa in zip(data["cases"], (0.1, 0.2, 0.3)):
        assert case["value"] == kappa
        assert case["start_values"]["kappa[1]"] == kappa
        assert case["start_values"]["mesh_phase_source"] == 0
        assert case["csv"] == f"case{case['case']}.csv"
        assert case["errors"] == {}
        assert set(case["seconds"]) == {"forward", "backward"}
        curves = case["curves"]
        assert set(curves) == {"rule", "forward", "backward", "hysteresis",
                               "separation_hysteresis"}
        for d in ("forward", "backward"):
            one = curves[d]
            assert one["points"] == len(GRID)
            assert one["onset"] is None or one["onset"] in GRID
            assert set(one["onset_per_mesh"]) == {"sep1", "sep2", "sep3", "sep4"}
            assert set(one["columns"]) == {f"x_rms{i}" for i in range(1, 8)}
            for col in one["columns"].values():
                assert set(col) == {"jump_up", "jump_down", "jumps", "max"}
                assert col["max"]["f_mesh"] in GRID and col["max"]["value"] > 0
                for j in col["jumps"]:
                    assert set(j) == {"f_from", "f_to", "delta", "kind"}
        for bands in curves["hysteresis"].values():
            assert all(len(b) == 2 and b[0] <= b[1] for b in bands)


def test_figures_are_pngs(serial_dir):
    for kind in ("mesh", "twist", "mesh_std", "twist_std"):
        path = serial_dir / f"kappa_{kind}.png"
        assert path.read_bytes()[:8] == PNG and path.stat().st_size > 10_000


def test_workers_give_identical_csv_files(fmu_path, serial_dir, tmp_path):
    assert cli.main(["study", "kappa", "--fmu", str(fmu_path), *COARSE, "--workers", "2",
                           "-o", str(tmp_path)]) == 0
    for n in (1, 2, 3):
        assert (tmp_path / "kappa" / f"case{n}.csv").read_bytes() == \
            (serial_dir / f"case{n}.csv").read_bytes()


def test_a_dask_scheduler_gives_identical_csv_files(fmu_path, serial_dir, tmp_path):
    from dask.distributed import LocalCluster
    with LocalCluster(n_workers=2, threads_per_worker=1, dashboard_address=None) as cluster:
        assert cli.main(["study", "kappa", "--fmu", str(fmu_path), *COARSE, "--scheduler",
                         cluster.scheduler_address, "-o", str(tmp_path)]) == 0
    for n in (1, 2, 3):
        assert (tmp_path / "kappa" / f"case{n}.csv").read_bytes() == \
            (serial_dir / f"case{n}.csv").read_bytes()


def test_an_interrupted_study_resumes_to_the_same_files(fmu_path, serial_dir, tmp_path,
                                                        monkeypatch, capsys):
    # Ctrl-C after 2 of the 6 sweeps: they are kept; the same command runs the other 4 only
    from harness.output import study_files as sf
    kept = []
    original = sf.JobCache.keep

    def keep_then_interrupt(self, key, rows, seconds):
        original(self, key, rows, seconds)
        kept.append(key)
        if len(kept) == 2:
            raise KeyboardInterrupt
    monkeypatch.setattr(sf.JobCache, "keep", keep_then_interrupt)
    assert cli.main(["study", "kappa", "--fmu", str(fmu_path), *COARSE,
                     "-o", str(tmp_path)]) == 130                   # interrupted, as Ctrl-C
    assert len(list((tmp_path / "kappa" / sf.JOBS_DIR).glob("*.json"))) == 2
    monkeypatch.setattr(sf.JobCache, "keep", original)
    ran = []
    monkeypatch.setattr(study_module, "sweep_direction",
                        lambda *a, **k: ran.append(a[1]) or sw.sweep_direction(*a, **k))
    assert cli.main(["study", "kappa", "--fmu", str(fmu_path), *COARSE,
                     "-o", str(tmp_path)]) == 0
    seen = capsys.readouterr()
    assert len(ran) == 4 and "2 sweeps taken from an interrupted run" in seen.err
    # the timing counts this run's work only: the 2 read back took no time here
    line = next(x for x in seen.out.splitlines() if x.startswith("wall time"))
    assert "in the 4 sweeps run now (2 read back from an interrupted run)" in line, line
    assert int(line.rsplit(" ", 1)[1].rstrip("%")) <= 100, line
    for n in (1, 2, 3):
        assert (tmp_path / "kappa" / f"case{n}.csv").read_bytes() == \
            (serial_dir / f"case{n}.csv").read_bytes()
    assert not (tmp_path / "kappa" / sf.JOBS_DIR).exists()      # removed once written whole


def test_a_study_all_read_back_says_so_instead_of_a_utilization():
    from harness.cli.study import timing_line
    from harness.experiments.study import CaseResult, RESUMED, StudyResult
    plan = StudyPlan("kappa", "κ", (0.1,), ({"kappa[1]": 0.1},))
    case = CaseResult(0, 0.1, {}, rows={"forward": [], "backward": []},
                      seconds={"forward": 3.0, "backward": 3.0},
                      origin={"forward": RESUMED, "backward": RESUMED})
    line = timing_line([StudyResult(plan, None, (case,), 1e-6, 2)], 2)
    assert line == "no sweep run now: all 2 (2 read back from an interrupted run)"


def test_kept_sweeps_of_other_arguments_are_not_used(fmu_path, tmp_path):
    from harness.output.study_files import JobCache
    plan = StudyPlan("kappa", "κ", (0.1,), ({"kappa[1]": 0.1},))
    grid = Grid(600.0, 900.0, 300.0, 20, 10)
    identity = "build-a"
    JobCache(tmp_path, [plan], grid, identity).keep(("kappa", 0, "forward"), [{"x": 1}], 1.0)
    assert JobCache(tmp_path, [plan], grid, identity).finished() == \
        {("kappa", 0, "forward"): ([{"x": 1}], 1.0)}
    assert JobCache(tmp_path, [plan], grid, "build-b").finished() == {}
    assert JobCache(tmp_path, [plan], Grid(600.0, 900.0, 300.0, 20, 11),
                    identity).finished() == {}
    other = StudyPlan("kappa", "κ", (0.2,), ({"kappa[1]": 0.2},))
    assert JobCache(tmp_path, [other], grid, identity).finished() == {}


def test_load_is_the_torque_study(fmu_path, tmp_path):
    args = ["load", "--fmu", str(fmu_path), "--fmin", "600", "--fmax", "900", "--df", "300",
            "--settle", "20", "--record", "10", "--no-progress", "--no-figures",
            "-o", str(tmp_path)]
    assert cli_main("study", args) == 0
    data = json.loads((tmp_path / "torque" / "summary.json").read_text())
    assert data["values"] == [50.0, 100.0, 200.0, 400.0]
    assert data["cases"][3]["start_values"]["tau_load2"] == 200.0
    assert not (tmp_path / "torque" / "torque_mesh.png").exists()


def test_a_failing_job_is_reported_and_the_others_are_kept(fmu_path, tmp_path):
    plan = StudyPlan("broken", "case", (1.0, 2.0),
                        ({}, {"b[1]": -1.0}))              # out of range: the FMU refuses it
    grid = Grid(600.0, 900.0, 300.0, 20, 10)
    for workers in (1, 2):
        res = study_module.run_study(plan, fmu_path, grid, workers=workers)
        good, bad = res.cases
        assert good.errors == {} and len(good.all_rows()) == 4
        assert set(bad.errors) == {"forward", "backward"}
        assert bad.all_rows() == []
        assert all("b[1]" in e for e in res.errors)
        assert all("case 2" in e for e in res.errors)
    folder = study_files.write_study(res, tmp_path)
    data = json.loads((folder / "summary.json").read_text())
    assert data["cases"][1]["errors"]["forward"]
    assert len(read_csv(folder / "case1.csv")) == 4


@pytest.mark.parametrize("argv, message", [
    (["bogus"], "study 'bogus': not in"),
    (["kappa", "--workers", "0"], "--workers 0: must be >= 1"),
    (["kappa", "--df", "-1"], "--fmin/--fmax/--df"),
    (["kappa", "--record", "0"], "--record 0: must be >= 1"),
    (["kappa", "--fmu", "/nonexistent.fmu"], "/nonexistent.fmu: no such FMU file"),
])
def test_usage_errors_are_one_line_with_exit_2(argv, message, tmp_path, capsys):
    assert cli.main(["study", *argv, "-o", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and message in err


def cli_main(command, argv):
    """`crossgear COMMAND ARGV...` through the command line's main()."""
    return cli.main([command, *argv])
