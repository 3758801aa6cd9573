"""`crossgear atlas`: the plan, the store (resumable, with units), Dask equal to a local run,
a slice equal to the plain sweep, failures reported while the rest goes on."""
from __future__ import annotations

import json
import os
import shlex
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
import xarray as xr

from harness import cli
from harness.analysis.atlas import safe_frequency
from harness.experiments import atlas as at
from harness.experiments.sweep import sweep_direction
from harness.output import atlas_store
from harness.protocol import Grid, model_values, protocol_set
from harness.sources import source_digest
from tests.paths import ROOT

GRID = Grid(f_min=1600.0, f_max=1700.0, df=50.0, settle=20, record=10)


def _plan(varies=("load=100:200:2", "b_mm=0.05:0.08:2"), directions=("forward", "backward")):
    return at.plan_atlas(list(varies), model_values(), protocol_set(), GRID, directions)


def _same(a: xr.Dataset, b: xr.Dataset) -> None:
    assert a.attrs == b.attrs and list(a.data_vars) == list(b.data_vars)
    for name in a.data_vars:
        assert np.array_equal(a[name].values, b[name].values, equal_nan=True), name


# ---- the plan ----------------------------------------------------------------------------------

def test_plan_spans_every_combination_and_direction():
    plan = _plan()
    tasks = plan.tasks()
    assert plan.shape == (2, 2) and len(tasks) == 8
    t = tasks[-1]
    assert t.index == (1, 1) and t.direction == "backward"
    assert t.settings["tau_in"] == 200.0 and t.settings["tau_load1"] == 100.0
    assert [t.settings[f"b[{i}]"] for i in range(1, 5)] == pytest.approx([8e-5] * 4)
    assert t.settings["phi0[3]"] == pytest.approx(1e-9)          # the protocol underneath
    assert t.label == "load = 200, b_mm = 0.08, backward"


@pytest.mark.parametrize("vary, message", [
    ("b_mm", "NAME=START:STOP:N"),
    ("b_mm=0.1:0.2:x", "N an integer"),
    ("b_mm=0.1:0.2:0", "N must be >= 1"),
    ("b_nm=1:2:2", "b_nm: no FMU parameter"),
    ("zeta_mesh=0.5:2:2", "zeta_mesh"),                      # 2 is out of its range [0, 1]
    ("beta_deg=10:60:2", "in deg"),                          # the range given in degrees too
    ("f_mesh=500:600:2", "f_mesh"),                          # driven by the sweep
])
def test_bad_vary_is_refused_naming_it(vary, message):
    with pytest.raises(at.AtlasError, match=message):
        _plan([vary])


def test_a_combination_breaking_a_model_rule_is_refused():
    # the stiffness must stay positive: sum(kappa) < 1 for every combination
    with pytest.raises(at.AtlasError, match="kappa"):
        _plan(["kappa[1]=0.2:1.0:2", "kappa[2]=0.3:0.3:1"])


def test_a_combination_of_valid_values_breaking_a_rule_is_refused():
    # each value alone keeps sum(kappa) < 1; together 0.6 + 0.5 does not
    with pytest.raises(at.AtlasError, match="kappa.*must stay below 1"):
        _plan(["kappa[1]=0.2:0.6:2", "kappa[2]=0.5:0.5:1"])


def test_safe_frequency():
    freqs = [100.0, 200.0, 300.0, 400.0]
    sep = np.array([[False, False, True, True], [False] * 4, [True, False, False, False]])
    assert safe_frequency(sep, freqs) == pytest.approx([200.0, 400.0, np.nan], nan_ok=True)


# ---- the store ---------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def local_atlas(fmu_path, tmp_path_factory):
    folder = tmp_path_factory.mktemp("atlas-local")
    outcome = atlas_store.build_atlas(_plan(), fmu_path, folder)
    return folder, outcome


def test_store_opens_with_xarray_and_carries_units(local_atlas):
    folder, outcome = local_atlas
    assert outcome["tasks"] == 8 and not outcome["failed"] and outcome["skipped"] == 0
    ds = xr.open_zarr(folder / atlas_store.STORE_NAME)
    assert ds["Kd1"].dims == ("load", "b_mm", "direction", "f_mesh")
    assert ds["rms_u1"].attrs["units"] == "m" and ds["f_mesh"].attrs["units"] == "Hz"
    assert list(ds["load"].values) == [100.0, 200.0] and int(ds["done"].sum()) == 8
    assert json.loads(ds.attrs["grid"])["df"] == 50.0
    assert json.loads(ds.attrs["model"])["r_b"] == 0.1
    assert ds["Kd1"].encoding["chunks"] == (1, 1, 1, 3)       # one chunk per task


def test_a_slice_equals_the_plain_sweep(local_atlas, fmu_path):
    folder, _ = local_atlas
    ds = atlas_store.load(folder)
    task = [t for t in _plan().tasks() if t.index == (1, 0) and t.direction == "backward"][0]
    rows = sweep_direction(fmu_path, "backward", GRID.frequencies(), GRID.settle, GRID.record,
                           task.settings)
    cut = ds.isel(load=1, b_mm=0).sel(direction="backward")
    for row in rows:
        point = cut.sel(f_mesh=row["f_mesh"])
        for name in atlas_store.VARIABLES:
            assert point[name].item() == row[name] or (np.isnan(row[name])
                                                       and np.isnan(point[name].item())), name


def test_dask_cluster_equals_the_local_run(local_atlas, fmu_path, tmp_path):
    folder, _ = local_atlas
    outcome = atlas_store.build_atlas(_plan(), fmu_path, tmp_path, workers=2)
    assert not outcome["failed"]
    _same(atlas_store.load(folder), atlas_store.load(tmp_path))


def test_existing_scheduler_equals_the_local_run(local_atlas, fmu_path, tmp_path):
    from dask.distributed import LocalCluster
    folder, _ = local_atlas
    plan = _plan(directions=("forward",))
    with LocalCluster(n_workers=1, threads_per_worker=1, dashboard_address=None) as cluster:
        atlas_store.build_atlas(plan, fmu_path, tmp_path, scheduler=cluster.scheduler_address)
    there = atlas_store.load(tmp_path)
    here = atlas_store.load(folder).sel(direction=["forward"])
    for name in atlas_store.VARIABLES:
        assert np.array_equal(there[name].values, here[name].values, equal_nan=True), name


def test_interrupted_atlas_resumes_to_the_same_store(local_atlas, fmu_path, tmp_path):
    folder, _ = local_atlas
    calls = []

    def interrupted(folder_, task, grid):
        if len(calls) == 3:
            raise KeyboardInterrupt
        calls.append(task.label)
        return at.run_task(folder_, task, grid)
    with pytest.raises(KeyboardInterrupt):
        atlas_store.build_atlas(_plan(), fmu_path, tmp_path, task_runner=interrupted)
    assert int(xr.open_zarr(tmp_path / atlas_store.STORE_NAME)["done"].sum()) == 3
    outcome = atlas_store.build_atlas(_plan(), fmu_path, tmp_path)
    assert outcome["skipped"] == 3 and len(outcome["seconds"]) == 5
    _same(atlas_store.load(folder), atlas_store.load(tmp_path))


def test_a_failing_task_is_reported_and_the_others_complete(fmu_path, tmp_path):
    def failing(folder_, task, grid):
        if task.index == (0, 1) and task.direction == "forward":
            raise RuntimeError("a worker lost on purpose")
        return at.run_task(folder_, task, grid)
    outcome = atlas_store.build_atlas(_plan(), fmu_path, tmp_path, task_runner=failing)
    assert len(outcome["failed"]) == 1
    assert outcome["failed"][0].startswith("load = 100, b_mm = 0.08, forward: RuntimeError")
    ds = atlas_store.load(tmp_path)
    assert int(ds["done"].sum()) == 7 and ds["done"].values[0, 1, 0] == 0
    assert np.isnan(ds["Kd1"].values[0, 1, 0]).all() and ds["period"].values[0, 1, 0, 0] == -1


def test_another_atlas_in_the_same_folder_is_refused(local_atlas, fmu_path):
    folder, _ = local_atlas
    with pytest.raises(atlas_store.StoreMismatch, match="varies"):
        atlas_store.build_atlas(_plan(["load=100:300:2"]), fmu_path, folder)


# ---- the command -------------------------------------------------------------------------------

ARGS = ["--vary", "load=100:200:2", "--vary", "b_mm=0.05:0.08:2", "--fmin", "1600",
        "--fmax", "1700", "--df", "50", "--settle", "20", "--record", "10", "--no-progress"]


@pytest.mark.slow
def test_killed_atlas_resumes_to_the_same_store(local_atlas, fmu_path, tmp_path):
    # SIGKILL while tasks run, then the same command again: the store ends as a whole run's
    folder, _ = local_atlas
    command = [sys.executable, "-m", "harness.cli", "atlas", "--fmu", str(fmu_path), *ARGS,
               "--no-figures", "-o", str(tmp_path)]
    proc = subprocess.Popen(command, cwd=ROOT, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)
    store = tmp_path / atlas_store.STORE_NAME
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and proc.poll() is None:
        if store.exists() and int(xr.open_zarr(store)["done"].sum()) >= 2:
            break
        time.sleep(0.05)
    if proc.poll() is None:
        os.kill(proc.pid, signal.SIGKILL)
    proc.wait(30)
    done_before = int(xr.open_zarr(store)["done"].sum())
    print(f"killed with {done_before} of 8 tasks done")
    assert 2 <= done_before < 8
    assert cli.main(["atlas", "--fmu", str(fmu_path), *ARGS, "--no-figures",
                     "-o", str(tmp_path)]) == 0
    _same(atlas_store.load(folder), atlas_store.load(tmp_path))


def test_command_writes_store_maps_and_safe_region(fmu_path, tmp_path, capsys):
    assert cli.main(["atlas", "--fmu", str(fmu_path), *ARGS, "-o", str(tmp_path)]) == 0
    assert "8 tasks (0 already done), 0 failed" in capsys.readouterr().out
    for name in ("atlas.png", "atlas_load.png", "atlas_b_mm.png", "atlas_load_b_mm.png"):
        assert (tmp_path / name).stat().st_size > 10_000, name
    safe = json.loads((tmp_path / "safe_region.json").read_text())
    assert safe["varied"] == ["load", "b_mm"] and len(safe["combinations"]) == 4
    # DIR/results.md (harness/results_docs/atlas.py): the command line, the atlas set's digest
    # and a row per combination, its safe frequency the JSON's
    results = (tmp_path / "results.md").read_text(encoding="utf-8")
    command = shlex.join(["atlas", "--fmu", str(fmu_path), *ARGS, "-o", str(tmp_path)])
    assert f"Command: `crossgear {command}`" in results
    assert f"Sources digest: `{source_digest(kind='atlas')}`" in results
    first = safe["combinations"][0]
    cell = "–" if first["f_safe_hz"] is None else f"{first['f_safe_hz']:g}"
    assert f"| {first['load']:g} | {first['b_mm']:g} | " in results and f"| {cell} |" in results
    assert "8 tasks (0 already done), 0 failed" in results
    assert cli.main(["atlas", "--fmu", str(fmu_path), *ARGS, "-o", str(tmp_path)]) == 0
    assert "8 tasks (8 already done)" in capsys.readouterr().out


@pytest.mark.parametrize("argv, message", [
    (["--vary", "b_mm=1:2"], "NAME=START:STOP:N"),
    (["--vary", "b_mm=0.05:0.08:2", "--df", "-5"], "--fmin/--fmax/--df"),
    (["--vary", "b_mm=0.05:0.08:2", "--workers", "0"], "--workers 0"),
])
def test_usage_errors_are_one_line_exit_2(fmu_path, tmp_path, capsys, argv, message):
    assert cli.main(["atlas", "--fmu", str(fmu_path), *argv, "-o", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and message in err


def test_maps_of_a_single_frequency_or_value_are_drawn(fmu_path, tmp_path):
    from harness.output.atlas_plots import atlas_figures
    grid = Grid(f_min=1000.0, f_max=1000.0, df=10.0, settle=5, record=5)
    plan = at.plan_atlas(["b_mm=0.05:0.06:2"], model_values(), protocol_set(), grid,
                         ("forward",))
    atlas_store.build_atlas(plan, fmu_path, tmp_path)
    pngs = atlas_figures(atlas_store.load(tmp_path), tmp_path)
    assert [p.name for p in pngs] == ["atlas.png", "atlas_regimes_b_mm.png"]
    assert all(p.stat().st_size > 5_000 for p in pngs)


def test_impact_regimes_of_the_four_meshes():
    """The worst regime over the meshes: back-flank contact anywhere is double-sided, a
    separation without it single-sided; a point not computed stays unknown."""
    from harness.analysis.atlas import DOUBLE_SIDED, NO_IMPACT, SINGLE_SIDED, impact_regime
    sep = np.array([[0.0, 0.2, 0.3, np.nan], [0.0, 0.0, 0.1, np.nan],
                    [0.0, 0.0, 0.0, np.nan], [0.0, 0.0, 0.0, np.nan]])
    back = np.array([[0.0, 0.0, 0.0, np.nan], [0.0, 0.0, 0.05, np.nan],
                     [0.0, 0.0, 0.0, np.nan], [0.0, 0.0, 0.0, np.nan]])
    got = impact_regime(sep, back)
    assert got[:3].tolist() == [NO_IMPACT, SINGLE_SIDED, DOUBLE_SIDED]
    assert np.isnan(got[3])
