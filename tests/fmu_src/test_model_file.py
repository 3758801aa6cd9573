"""Model and studies files (fmu_src/model_file.py) against docs/model.md §3 and §6."""
import math
import tomllib
from pathlib import Path

import pytest

from fmu_src import model_file
from fmu_src.crossgear_core import variables
from fmu_src.model_file import ModelFileError, expand, load_model, load_studies
from tests.paths import ROOT

MODELS = ROOT / "models"
BASELINE = MODELS / "baseline.toml"
STUDIES = MODELS / "studies.toml"


# ---- baseline (docs/model.md §3) ----------------------------------------------------------------------

def test_baseline_equals_spec():
    m = load_model(BASELINE)
    assert all(m[f"z_{g}"] == 55 and isinstance(m[f"z_{g}"], int) for g in "abc")
    assert m["beta"] == pytest.approx(math.radians(15.0), rel=1e-15)
    for g in "abc":
        assert m[f"r_{g}"] == 0.100
    for half in ("a1", "a2", "b1", "b2", "c1", "c2"):
        assert m[f"J_{half}"] == 0.09
    for i in (1, 2, 3, 4):
        assert m[f"k_mean[{i}]"] == 5e8
        assert m[f"b[{i}]"] == pytest.approx(5e-5, rel=1e-15)
        assert m[f"phi0[{i}]"] == 0.0
    for j in (1, 2, 3):
        assert m[f"k_twist[{j}]"] == 1e8
    assert [m[f"kappa[{j}]"] for j in range(1, 6)] == [0.2, 0.0, 0.0, 0.0, 0.0]
    assert all(m[f"psi[{j}]"] == 0.0 for j in range(1, 6))
    assert m["zeta_mesh"] == m["zeta_twist"] == 0.02
    assert m["mesh_phase_source"] == 1
    assert m["w_in_start"] == pytest.approx(600.0 * 2 * math.pi / 60, rel=1e-15)
    assert (m["tau_in"], m["tau_load1"], m["tau_load2"], m["f_mesh"]) == (100.0, 50.0, 50.0, 550.0)
    assert m["stats_reset"] is False


def test_baseline_sets_every_parameter_and_converts_types():
    given = expand(tomllib.loads(BASELINE.read_text()))
    settable = {v.name for v in variables.VARIABLES
                if v.causality in (variables.PARAMETER, variables.INPUT)}
    assert settable - set(given) == {"stats_reset"}
    for name, value in given.items():
        kind = variables.BY_NAME[name].type
        assert type(value) is {"Real": float, "Integer": int, "Boolean": bool}[kind], name


def test_baseline_agrees_with_variable_table_start_values():
    # the two descriptions of the baseline must not drift apart
    m = load_model(BASELINE)
    for name, start in {**variables.default_parameters(), **variables.default_inputs()}.items():
        assert m[name] == pytest.approx(start, rel=1e-15), name


def test_suffixes_and_arrays():
    got = expand({"geometry": {"beta_deg": 20.0}, "w_in_start_rpm": 1800.0,
                  "b_mm": [0.04, 0.08, 0.12, 0.1], "psi_deg[2]": 90.0,
                  "kappa[1]": 0.3})
    assert got["beta"] == pytest.approx(math.radians(20.0))
    assert got["w_in_start"] == pytest.approx(1800.0 * math.pi / 30)
    assert [got[f"b[{i}]"] for i in (1, 2, 3, 4)] == pytest.approx([4e-5, 8e-5, 1.2e-4, 1e-4])
    assert got["psi[2]"] == pytest.approx(math.pi / 2)
    assert got["kappa[1]"] == 0.3
    assert len(got) == 8


# ---- errors ------------------------------------------------------------------------------------

def _error(tmp_path, text):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(ModelFileError) as info:
        load_model(path)
    message = str(info.value)
    assert message.startswith(str(path)), message
    assert isinstance(info.value, ValueError)
    return message


def test_unknown_key_names_it_and_suggests(tmp_path):
    msg = _error(tmp_path, "[geometry]\nbetta_deg = 15.0\n")
    assert "betta_deg" in msg and "beta_deg" in msg
    msg = _error(tmp_path, "k_men = [5e8, 5e8, 5e8, 5e8]\n")
    assert "k_men" in msg and "k_mean" in msg
    msg = _error(tmp_path, "\"k_mean[5]\" = 5e8\n")
    assert "k_mean[5]" in msg


def test_output_is_not_settable(tmp_path):
    msg = _error(tmp_path, "w_out1 = 3.0\n")
    assert "w_out1" in msg and "output" in msg


def test_wrong_type_names_key_and_expected_type(tmp_path):
    msg = _error(tmp_path, "z_a = 55.5\n")
    assert "z_a" in msg and "Integer" in msg
    msg = _error(tmp_path, "r_a = \"0.1\"\n")
    assert "r_a" in msg and "Real" in msg
    msg = _error(tmp_path, "stats_reset = 1\n")
    assert "stats_reset" in msg and "Boolean" in msg
    msg = _error(tmp_path, "beta = [0.1, 0.2]\n")
    assert "beta" in msg and "scalar" in msg


def test_wrong_array_length(tmp_path):
    msg = _error(tmp_path, "k_mean = [5e8, 5e8, 5e8]\n")
    assert "k_mean" in msg and "4" in msg and "3" in msg
    msg = _error(tmp_path, "k_twist = 1e8\n")
    assert "k_twist" in msg and "array of 3" in msg


def test_out_of_range_names_key_and_range(tmp_path):
    msg = _error(tmp_path, "beta_deg = 50.0\n")
    assert "beta_deg" in msg and "[0, 0.785398]" in msg and "[0, 45]" in msg
    msg = _error(tmp_path, "b_mm = [0.05, 2.0, 0.05, 0.05]\n")
    assert "b_mm[2]" in msg and "b[2]" in msg and "[0, 0.001]" in msg
    msg = _error(tmp_path, "zeta_mesh = -0.1\n")
    assert "zeta_mesh" in msg and "[0, 1]" in msg
    msg = _error(tmp_path, "mesh_phase_source = 2\n")
    assert "mesh_phase_source" in msg and "[0, 1]" in msg


def test_suffix_must_match_unit(tmp_path):
    msg = _error(tmp_path, "beta_mm = 1.0\n")
    assert "beta_mm" in msg and "rad" in msg


def test_kappa_sum_must_stay_below_one(tmp_path):
    msg = _error(tmp_path, "kappa = [0.5, 0.3, 0.2, 0.0, 0.0]\n")
    assert "kappa" in msg and "below 1" in msg
    # the rule sees the start values of the elements the mapping leaves out
    with pytest.raises(ModelFileError, match="kappa\\[2\\]"):
        expand({"kappa[2]": 0.8})
    assert expand({"kappa[2]": 0.7})["kappa[2]"] == 0.7


def test_set_twice(tmp_path):
    msg = _error(tmp_path, "beta = 0.2\nbeta_deg = 15.0\n")
    assert "beta_deg" in msg and "beta" in msg
    msg = _error(tmp_path, "[a]\nz_a = 55\n[b]\nz_a = 56\n")
    assert "z_a" in msg and "twice" in msg
    msg = _error(tmp_path, "b_mm = [0.05, 0.05, 0.05, 0.05]\n\"b[2]\" = 6e-5\n")
    assert "b[2]" in msg


def test_not_toml_and_missing_file(tmp_path):
    msg = _error(tmp_path, "beta = \n")
    assert "TOML" in msg
    with pytest.raises(ModelFileError, match="cannot read"):
        load_model(tmp_path / "missing.toml")


def test_expand_source_prefix():
    with pytest.raises(ModelFileError) as info:
        expand({"nope": 1}, source="case 3")
    assert str(info.value).startswith("case 3: nope")


# ---- studies (docs/model.md §6) -------------------------------------------------------------------------

def test_studies_protocol_equals_spec():
    protocol, studies = load_studies(STUDIES)
    assert (protocol.f_min, protocol.f_max, protocol.df) == (200.0, 3000.0, 10.0)
    assert (protocol.settle_periods, protocol.record_periods) == (200, 100)
    assert protocol.b_c == 5e-5
    # prescribed phase (the swept f_mesh acts), the paper's start state (docs/model.md §4), and
    # the documented 1e-9 rad imperfection that breaks the exact A/C symmetry (models/studies.toml)
    assert protocol.overrides == {"mesh_phase_source": 0, "start_state": 0, "phi0[3]": 1e-9}
    f = protocol.frequencies()
    assert len(f) == 281 and f[0] == 200.0 and f[-1] == pytest.approx(3000.0)
    # the paper's five, then the static transmission error's (docs/model.md §2.9)
    assert [s.name for s in studies] == ["backlash", "kappa", "twist", "helix", "torque",
                                         "ste", "torque_ste", "backlash_ste"]
    assert all(s.label for s in studies)


def test_studies_cases_equal_spec():
    _, studies = load_studies(STUDIES)
    by = {s.name: s for s in studies}
    for case, b in zip(by["backlash"].cases, (0.04, 0.08, 0.12), strict=True):
        assert [case[f"b[{i}]"] for i in (1, 2, 3, 4)] == pytest.approx([b * 1e-3] * 4)
    assert [c for c in by["kappa"].cases] == [{"kappa[1]": k} for k in (0.1, 0.2, 0.3)]
    assert [[c[f"k_twist[{j}]"] for j in (1, 2, 3)] for c in by["twist"].cases] == \
        [[k] * 3 for k in (5e7, 1e8, 2e8)]
    assert [c["beta"] for c in by["helix"].cases] == \
        pytest.approx([math.radians(d) for d in (10, 15, 20, 25)])
    for case, tau in zip(by["torque"].cases, (50.0, 100.0, 200.0, 400.0), strict=True):
        assert case == {"tau_in": tau, "tau_load1": tau / 2, "tau_load2": tau / 2}
    assert [c for c in by["ste"].cases] == [{"ste[1]": e * 1e-6} for e in (0, 0.5, 1, 2)]
    for case, tau in zip(by["torque_ste"].cases, (50.0, 100.0, 200.0, 400.0), strict=True):
        assert case == {"tau_in": tau, "tau_load1": tau / 2, "tau_load2": tau / 2,
                        "ste[1]": 1e-6}
    for case, b in zip(by["backlash_ste"].cases, (0.04, 0.08, 0.12), strict=True):
        assert [case[f"b[{i}]"] for i in (1, 2, 3, 4)] == pytest.approx([b * 1e-3] * 4)
        assert case["ste[1]"] == 1e-6
    for s in studies:
        assert len(s.values) == len(s.cases)


def test_every_study_case_validates_over_the_baseline():
    base = load_model(BASELINE)
    _, studies = load_studies(STUDIES, base=base)
    for study in studies:
        for case in study.cases:
            merged = {**base, **case}
            assert set(merged) == set(base)
            for name, value in merged.items():
                variables.BY_NAME[name].check(value)
            assert sum(merged[f"kappa[{j}]"] for j in range(1, 6)) < 1


def _studies_error(tmp_path, text):
    path = tmp_path / "studies.toml"
    path.write_text(text)
    with pytest.raises(ModelFileError) as info:
        load_studies(path)
    assert str(info.value).startswith(str(path))
    return str(info.value)


PROTOCOL = ("[protocol]\nf_min = 200.0\nf_max = 3000.0\ndf = 10.0\nsettle_periods = 200\n"
            "record_periods = 100\nb_c = 5e-5\n")


def test_studies_errors(tmp_path):
    msg = _studies_error(tmp_path, PROTOCOL + "[[study]]\nname = \"x\"\nlabel = \"x\"\n"
                         "cases = [{ beta_deg = 60.0 }]\n")
    assert "study 'x' case 1" in msg and "beta_deg" in msg and "[0, 45]" in msg
    msg = _studies_error(tmp_path, PROTOCOL.replace("df = 10.0", "d_f = 10.0")
                         + "[[study]]\nname = \"x\"\nlabel = \"x\"\ncases = [{}]\n")
    assert "d_f" in msg and "df" in msg
    msg = _studies_error(tmp_path, PROTOCOL.replace("settle_periods = 200",
                                                    "settle_periods = 2.5")
                         + "[[study]]\nname = \"x\"\nlabel = \"x\"\ncases = [{}]\n")
    assert "settle_periods" in msg and "integer" in msg
    msg = _studies_error(tmp_path, PROTOCOL + "[[study]]\nname = \"x\"\nlabel = \"x\"\n"
                         "values = [1.0, 2.0]\ncases = [{ tau_in = 5.0 }]\n")
    assert "values" in msg


def test_module_is_pure_standard_library():
    source = Path(model_file.__file__).read_text()
    for banned in ("import numpy", "import numba", "pythonfmu", "fmpy"):
        assert banned not in source
