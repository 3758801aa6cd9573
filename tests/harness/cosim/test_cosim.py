"""The drivetrain co-simulation under the three masters: they agree, the energy
balances, the mesh frequency follows the speed, and a process that runs one exits with 0.

Each master runs in a process of its own (`crossgear cosim`), as a user runs it, on the
system file's `quick` scenario: 300 -> 900 rpm in 0.4 s, mesh frequency 275 -> 825 Hz, below
the separation band, so the motion is periodic and the masters must agree closely.
"""
from __future__ import annotations

import json
import math
import shlex
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest

from harness import cli
from harness.output.cosim_files import read_csv
from harness.sources import source_digest
from tests.paths import ROOT

SYSTEM = ROOT / "models" / "drivetrain" / "system.toml"
MASTERS = ("fmpy", "libcosim", "ecos")
J_GEAR = 6 * 0.09          # kg.m2: the six gear halves, all at the input speed (ratio 1)
J_FAN = 0.2                # kg.m2 each (system.toml)
Z_B = 55


def cosim(out: Path, master: str, scenario: str = "quick", *extra: str):
    proc = subprocess.run([sys.executable, "-m", "harness.cli", "cosim", "--master", master,
                           "--scenario", scenario, "--no-progress", *extra, "-o", str(out)],
                          capture_output=True, text=True, timeout=600, cwd=ROOT)
    return proc


# the three runs are made once (the module's fixture): the tests that read them on one worker
pytestmark = pytest.mark.xdist_group("cosim_runs")


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    out = {}
    for master in MASTERS:
        folder = tmp_path_factory.mktemp(master)
        proc = cosim(folder, master)
        assert proc.returncode == 0, proc.stderr[-3000:]
        out[master] = {"rows": read_csv(folder / "cosim.csv")["quick"],
                       "summary": json.loads((folder / "cosim.json").read_text()),
                       "stderr": proc.stderr, "folder": folder}
    return out


def test_every_master_exits_with_0_and_writes_its_files(runs):
    digest = source_digest(kind="cosim")
    for master, run in runs.items():
        assert (run["folder"] / "cosim_time.png").stat().st_size > 10_000
        assert (run["folder"] / "cosim_envelope.png").stat().st_size > 10_000
        assert run["summary"]["runs"][0]["master"] == master
        # connected inputs start at their sources' values: no impact at the start
        assert "changed between exitInitializationMode" not in run["stderr"], master
        # DIR/results.md (harness/results_docs/cosim.py): the command line, the cosim set's
        # digest, the scenario and its start
        results = (run["folder"] / "results.md").read_text(encoding="utf-8")
        command = shlex.join(["cosim", "--master", master, "--scenario", "quick",
                              "--no-progress", "-o", str(run["folder"])])
        assert f"Command: `crossgear {command}`" in results, master
        assert f"Sources digest: `{digest}`" in results, master
        assert "### quick" in results and "The start: " in results, master
        # the gear is built for this machine only (build_fmu's this_machine): no Windows DLL
        with zipfile.ZipFile(run["folder"] / "system" / "fmus" / "gear" / "CrossGearTrain.fmu") as z:
            binaries = {n for n in z.namelist() if n.startswith("binaries/")}
        assert binaries == {"binaries/linux64/CrossGearTrain.so"}, binaries


def test_the_three_masters_agree_below_the_separation_band(runs):
    """The three run the same fixed-step Jacobi scheme (one step of delay per connection), so
    the coupling delay is the same and cannot make them differ; what differs is the time
    arithmetic (k*h, integer nanoseconds, t += h: ~1e-16 relative in t), which the adaptive
    integrator turns into differences at its tolerance (rtol 1e-8; test_masters.py).
    So speeds and windowed forces agree to 1e-7 relative. libcosim's observer samples an
    output right after the step, before the connections are copied, so the governor's torque
    (direct feedthrough of the measured speed) is the one of the previous transfer there: it
    may differ by one step's change, Kp times a step's speed change, at most 1 % here."""
    ref = runs["fmpy"]["rows"]
    for master in ("libcosim", "ecos"):
        got = runs[master]["rows"]
        assert np.allclose(got["time"], ref["time"], rtol=1e-12, atol=0)   # ns vs k*h
        for column in ("w_in", "w_out1", "w_out2", "f_mesh", *[f"F_max{i}" for i in range(1, 5)],
                       *[f"Kd{i}" for i in range(1, 5)]):
            scale = np.max(np.abs(ref[column]))
            assert np.max(np.abs(got[column] - ref[column])) <= 1e-7 * scale, (master, column)
        for column in ("sep1", "sep2", "sep3", "sep4"):
            assert np.all(got[column] == 0.0) and np.all(ref[column] == 0.0), (master, column)
        torque_tol = 1e-7 if master == "ecos" else 1e-2
        for column in ("tau_in", "tau_load1", "tau_load2"):
            scale = np.max(np.abs(ref[column]))
            assert np.max(np.abs(got[column] - ref[column])) <= torque_tol * scale, \
                (master, column)


def test_the_run_follows_the_schedule_and_the_mesh_frequency_the_speed(runs):
    rows = runs["fmpy"]["rows"]
    rpm = rows["w_in"] * 60 / (2 * math.pi)
    assert rpm[0] == pytest.approx(300.0, rel=1e-3)        # a start at steady state
    # the ramp's end reached: the PI (bandwidth ~20 rad/s, a 50 ms response) overshoots the
    # set point after a 3000 rpm/s ramp that stops 50 ms before the end (measured 937 rpm)
    assert 890.0 < rpm[-1] < 960.0
    assert np.all(np.diff(rpm[10:-10]) > 0)                # the speed rises along the ramp
    # mesh_freq is z_b * w_in / (2 pi) at every communication point (rotation mode)
    assert np.allclose(rows["f_mesh"], Z_B * rows["w_in"] / (2 * math.pi), rtol=1e-12, atol=0)
    # the start has no transient: the first window's peak force equals the second's to 2 %
    assert rows["F_max2"][0] == pytest.approx(rows["F_max2"][1], rel=0.02)


def test_energy_balance_of_the_run_up(runs):
    """Over the run, the work the governor puts into the gear equals the work the gear passes
    to the fans plus the kinetic energy the gear halves gain, plus the gear's internal losses
    (mesh and coupling damping of its vibration) and the change of its vibration energy.
    The powers are window means integrated by the gear over every internal step, so the sums
    are exact integrals. The rigid-body kinetic energy is 1/2 * 0.54 kg.m2 * w^2 (all halves at
    the input speed, ratio 1); what is left must be positive (damping dissipates) and small:
    the vibration's damping loss, bounded here by 0.5 % of the input work (it is of order
    zeta times the vibration's share of the power flow)."""
    rows = runs["fmpy"]["rows"]
    window = runs["fmpy"]["summary"]["runs"][0]["window"]
    w_in = np.sum(rows["P_in_mean"]) * window
    w_out = np.sum(rows["P_out1_mean"] + rows["P_out2_mean"]) * window
    w0 = 300 * 2 * math.pi / 60                             # the start speed
    kinetic = 0.5 * J_GEAR * (rows["w_in"][-1] ** 2 - w0 ** 2)
    residual = w_in - w_out - kinetic
    assert w_in > 0 and kinetic > 0.3 * w_in                # a run-up: much of it accelerates
    assert -1e-4 * w_in < residual < 5e-3 * w_in, (w_in, w_out, kinetic, residual)


@pytest.mark.parametrize("master", ("libcosim", "ecos"))
def test_the_worker_pool_gives_the_calling_threads_numbers(runs, master, tmp_path):
    """By default libcosim and ecos call every FMU on the calling thread (faster for FMUs this
    small: harness.cosim.master_threads); with their worker pools the order of the calls
    within a step changes, not what any FMU computes (each steps from the values the last
    transfer set), so every number is the same, bit for bit. Each run says where its calls
    went, so a run that did not get the calling thread cannot pass for one that did."""
    proc = cosim(tmp_path, master, "quick", "--master-threads", "pool", "--no-figures")
    assert proc.returncode == 0, proc.stderr[-3000:]
    pool = read_csv(tmp_path / "cosim.csv")["quick"]
    calling = runs[master]["rows"]
    for column in calling:
        assert np.array_equal(pool[column], calling[column]), column
    assert runs[master]["summary"]["runs"][0]["fmu_calls_on"] == "the calling thread"
    pool_run = json.loads((tmp_path / "cosim.json").read_text())["runs"][0]
    assert pool_run["fmu_calls_on"] in ("libcosim's worker pool", "TBB's worker pool")
    assert runs["fmpy"]["summary"]["runs"][0]["fmu_calls_on"] == "the calling thread"


@pytest.mark.parametrize("master", ("fmpy", "ecos"))
def test_the_pythonfmu_gear_gives_the_native_gears_numbers_bit_for_bit(runs, master, tmp_path):
    """The run-up with CrossGearTrain built by pythonfmu instead of natively (the default
    these runs used): every column of every window the same bits
    (tests/fmu_src/native/test_native_fmu.py holds the two builds' outputs equal; here through
    a master, with the speed-driven mesh phase of rotation mode and the governor's inputs each
    step)."""
    proc = cosim(tmp_path, master, "quick", "--backend", "pythonfmu", "--no-figures")
    assert proc.returncode == 0, proc.stderr[-3000:]
    python = read_csv(tmp_path / "cosim.csv")["quick"]
    native = runs[master]["rows"]
    assert json.loads((tmp_path / "cosim.json").read_text())["gear"] == "pythonfmu"
    assert runs[master]["summary"]["gear"] == "native"            # the default build
    assert "(%s, pythonfmu gear, compiled components)" % master in proc.stdout
    assert sorted(python) == sorted(native)
    for column in native:
        assert np.array_equal(python[column], native[column]), column


def test_a_bad_system_value_is_refused_with_its_name(tmp_path, capsys):
    # refused before any master runs, so in this process: cli.main's exit status (argparse's
    # own refusals exit with 2) and stderr
    def refused(master, scenario, *extra):
        try:
            code = cli.main(["cosim", "--master", master, "--scenario", scenario,
                             "--no-progress", *extra, "-o", str(tmp_path)])
        except SystemExit as exc:
            code = exc.code
        return code, capsys.readouterr().err
    code, err = refused("fmpy", "quick", "--set", "governor.Kp=-3")
    assert code == 2
    assert "Kp" in err and "range" in err
    code, err = refused("fmpy", "nonsense")
    assert code == 2 and "scenario 'nonsense'" in err
    code, err = refused("fmpy", "quick", "--step", "3e-4")
    assert code == 2 and "whole number" in err
    code, err = refused("fmpy", "quick", "--master-threads", "pool")
    assert code == 2 and "fmpy loop has no worker threads" in err
    code, err = refused("libcosim", "quick", "--master-threads", "2")
    assert code == 2 and "--master-threads" in err
