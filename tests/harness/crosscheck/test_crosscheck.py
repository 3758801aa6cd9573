"""The FMI Cross-Check kit (`crossgear crosscheck`, harness/crosscheck) and the compliance
tools on both builds of the FMU.

One run of the command (module fixture: three native FMUs, three references, nine master
runs, about 10 s) is read by every kit test: the layout fmpy.cross_check.validate_vendor_repo
checks, each result passed by validate_result under fmpy, libcosim and ecos, and the judgement
able to fail (a driven model run without its inputs is refused). fmutool -check
(fmu-manipulation-toolbox) and fmpy validate must be clean on the native and the pythonfmu
FMU, and fmutool must refuse a damaged one.
"""
from __future__ import annotations

import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest
from fmpy.cross_check.validate_vendor_repo import validate_repo
from fmpy.util import read_csv

from fmu_src import model_file
from harness import fmi
from harness.crosscheck import masters
from harness.crosscheck.kit import KitError, load_kit, model_folder, version
from harness.sources import source_digest
from tests.paths import ROOT

KIT = load_kit()
MODELS = [m.name for m in KIT.models]

pytestmark = [pytest.mark.skipif(shutil.which("gcc") is None, reason="gcc is not installed"),
              pytest.mark.xdist_group("crosscheck")]      # one worker runs the kit once


@pytest.fixture(scope="module")
def kit_run(tmp_path_factory):
    """(the command's exit status, its output, DIR) of `crossgear crosscheck -o DIR`."""
    out = tmp_path_factory.mktemp("crosscheck")
    done = subprocess.run([sys.executable, "-m", "harness.cli", "crosscheck", "-o", str(out)],
                          capture_output=True, text=True, timeout=600, cwd=ROOT)
    return done.returncode, done.stdout + done.stderr, out


def test_the_kit_has_the_three_models_the_issue_names():
    by_name = {m.name: m for m in KIT.models}
    assert by_name["Baseline550Hz"].values["mesh_phase_source"] == 0
    assert by_name["Baseline550Hz"].values["f_mesh"] == 550.0 and not by_name[
        "Baseline550Hz"].inputs
    assert by_name["RunUp"].values["mesh_phase_source"] == 1            # rotation mode
    assert [i.name for i in by_name["RunUp"].inputs] == ["tau_in"]      # from an input CSV
    assert {i.name for i in by_name["TorqueReversal"].inputs} == {"tau_in", "tau_load1",
                                                                  "tau_load2"}


def test_the_command_writes_a_layout_validate_vendor_repo_finds_clean(kit_run):
    rc, output, out = kit_run
    assert rc == 0, output
    assert validate_repo(str(out)) == (len(MODELS), len(MODELS) * len(masters.MASTERS), [])
    assert f"{len(MODELS)} FMUs, {len(MODELS) * 3} results, 0 problems" in output
    # DIR/results.md (harness/results_docs/crosscheck.py): the command line, the crosscheck
    # set's digest, every result and what each reference does
    results = (out / "results.md").read_text(encoding="utf-8")
    assert f"Command: `crossgear crosscheck -o {out}`" in results
    assert f"Sources digest: `{source_digest(kind='crosscheck')}`" in results
    assert f"{len(MODELS) * 3} of {len(MODELS) * 3} results passed" in results
    for model in MODELS:
        assert all(f"| {model} | {m} | passed |" in results for m in masters.MASTERS), model
        assert f"\n| {model} | 600 → " in results, model            # w_in starts at 600 rpm
    for model in KIT.models:
        folder = model_folder(out, model.name)
        assert folder == out.joinpath("fmus", "2.0", "cs", "linux64", "CrossGearTrain",
                                      version(), model.name)
        expected = {f"{model.name}.fmu", f"{model.name}_ref.csv", f"{model.name}_ref.opt",
                    "README.md"} | ({f"{model.name}_in.csv"} if model.inputs else set())
        assert {p.name for p in folder.iterdir()} == expected
        md = fmi.model_description(folder / f"{model.name}.fmu")
        assert md.coSimulation.needsExecutionTool is False       # the native build
        starts = {v.name: v.start for v in md.modelVariables}
        assert float(starts["mesh_phase_source"]) == model.values["mesh_phase_source"]


@pytest.mark.parametrize("master", masters.MASTERS)
@pytest.mark.parametrize("model", MODELS)
def test_each_reference_is_reproduced_under_each_master(kit_run, model, master):
    rc, output, out = kit_run
    folder = model_folder(out, model)
    filed = masters.result_folder(out, master, folder)
    assert (filed / "passed").is_file(), output
    assert not (filed / "failed").exists()
    result = read_csv(str(filed / f"{model}_out.csv"))
    assert masters.judge(masters.model_files(folder), result) is None
    assert f"{model} under {master}: passed" in output


@pytest.mark.parametrize("model", [m.name for m in KIT.models if m.inputs])
def test_the_judgement_refuses_a_run_without_its_inputs(kit_run, model):
    # the check can fail: the FMU run with its start values only (no run-up, no reversal)
    _, _, out = kit_run
    folder = model_folder(out, model)
    opt = {"step": KIT.step, "stop": next(m.stop for m in KIT.models if m.name == model)}
    reference = read_csv(str(folder / f"{model}_ref.csv"))
    undriven = masters.run_master("fmpy", folder / f"{model}.fmu", opt["step"], opt["stop"],
                                  None, reference.dtype.names[1:])
    assert masters.judge(masters.model_files(folder), undriven) is not None


def test_the_references_come_from_the_reference_solver_not_the_fmu(kit_run):
    # the kit's _ref.csv is the independent solver's: close to the FMU's run (validate_result
    # passed) but not its numbers
    _, _, out = kit_run
    folder = model_folder(out, "Baseline550Hz")
    reference = read_csv(str(folder / "Baseline550Hz_ref.csv"))
    result = read_csv(str(masters.result_folder(out, "fmpy", folder) / "Baseline550Hz_out.csv"))
    assert any((reference[n] != result[n]).any() for n in reference.dtype.names[1:])


BAD_KITS = [
    ("step = 1e-4\noutputs = ['w_in']\n[models.A]\nmodel = 'baseline.toml'\nstop = 0.01\n"
     "colour = 1\n", "unknown key 'colour'"),
    ("step = 1e-4\noutputs = ['u[1]']\n[models.A]\nmodel = 'baseline.toml'\nstop = 0.01\n",
     "'u[1]' is not an output the reference solver gives"),
    ("step = 1e-4\noutputs = ['w_in']\n[models.1A]\nmodel = 'baseline.toml'\nstop = 0.01\n",
     "a model name is a letter"),
    ("step = 1e-4\noutputs = ['w_in']\n[models.A]\nmodel = 'none.toml'\nstop = 0.01\n",
     "no file"),
    ("step = 1e-4\noutputs = ['w_in']\n[models.A]\nmodel = 'baseline.toml'\nstop = 0.00015\n",
     "not a whole number of steps"),
    ("step = -1\noutputs = ['w_in']\n[models.A]\nmodel = 'baseline.toml'\nstop = 0.01\n",
     "step: expected a positive number of seconds"),
    ("step = 1e-4\noutputs = ['w_in']\n[models.A]\nmodel = 'baseline.toml'\nstop = 0.01\n"
     "set = { zeta_mesh = 5.0 }\n", "zeta_mesh"),
    ("step = 1e-4\noutputs = ['w_in']\n[models.A]\nmodel = 'baseline.toml'\nstop = 0.01\n"
     "[models.A.input]\ntau_in = { t = [0.0, 0.01], value = [90.0, 100.0] }\n",
     "not the input's start value 100.0"),
    ("step = 1e-4\noutputs = ['w_in']\n[models.A]\nmodel = 'baseline.toml'\nstop = 0.01\n"
     "[models.A.input]\nw_in = { t = [0.0, 0.01], value = [1.0, 1.0] }\n",
     "'w_in' is not a Real input"),
    ("step = 1e-4\noutputs = ['w_in']\n[models.A]\nmodel = 'baseline.toml'\nstop = 0.01\n"
     "[models.A.input]\ntau_in = { t = [0.0, 0.005], value = [100.0, 100.0] }\n",
     "to at least stop"),
]


@pytest.mark.parametrize("text, message", BAD_KITS)
def test_a_bad_kit_file_is_refused_naming_the_key(tmp_path, text, message):
    path = tmp_path / "kit.toml"
    shutil.copy(ROOT / "models" / "baseline.toml", tmp_path / "baseline.toml")
    path.write_text(text)
    with pytest.raises(KitError, match="kit.toml") as caught:
        load_kit(path)
    assert message in str(caught.value)


def test_a_model_file_written_by_dump_model_reads_back_the_same_values(tmp_path):
    values = next(m for m in KIT.models if m.name == "RunUp").values
    path = tmp_path / "m.toml"
    path.write_text(model_file.dump_model(values, "a comment\nof two lines"))
    again = model_file.load_model(path)
    assert again == values and all(type(again[k]) is type(values[k]) for k in values)
    with pytest.raises(model_file.ModelFileError, match="'colour' is no parameter"):
        model_file.dump_model({"colour": 1.0})


# ---- fmutool -check and fmpy validate on both builds ----------------------------------------

def _fmutool(fmu: Path) -> subprocess.CompletedProcess:
    tool = shutil.which("fmutool")
    assert tool, "fmutool is not installed (fmu-manipulation-toolbox, a dev dependency)"
    return subprocess.run([tool, "-input", str(fmu), "-check"], capture_output=True,
                          text=True, timeout=120)


@pytest.mark.parametrize("build", ["native_fmu_path", "fmu_path"])
def test_fmutool_check_and_fmpy_validate_are_clean_on_both_builds(build, request):
    fmu = request.getfixturevalue(build)
    done = _fmutool(fmu)
    text = done.stdout + done.stderr
    assert done.returncode == 0 and "ERROR" not in text, text
    assert "compliant with FMI-2.0" in text and "No semantic error" in text, text
    checked = subprocess.run([sys.executable, "-m", "fmpy", "validate", str(fmu)],
                             capture_output=True, text=True, timeout=120)
    assert checked.returncode == 0 and "No problems found" in checked.stdout, checked.stdout


def test_fmutool_refuses_a_damaged_model_description(native_fmu_path, tmp_path):
    # the check can fail: a parameter given a variability FMI 2.0 does not have
    damaged = tmp_path / "damaged.fmu"
    with zipfile.ZipFile(native_fmu_path) as source, zipfile.ZipFile(damaged, "w") as target:
        for item in source.infolist():
            data = source.read(item)
            if item.filename == "modelDescription.xml":
                data = data.replace(b'variability="fixed"', b'variability="bogus"', 1)
            target.writestr(item, data)
    done = _fmutool(damaged)
    assert done.returncode != 0 and "variability='bogus'" in done.stdout + done.stderr
