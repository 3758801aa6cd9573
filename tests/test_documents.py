"""The front door and the documents: the README stays a front door (at most 12 KB: the topics
are in docs/), every relative link and image of the README and docs/ names a file that exists,
and the README's two set-up commands are the scripts that exist."""
from __future__ import annotations

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOCUMENTS = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md")),
             ROOT / "benchmarks" / "README.md"]
LINK = re.compile(r"\]\(([^)#\s]+)(?:#[^)]*)?\)")


def test_the_readme_is_a_front_door():
    size = (ROOT / "README.md").stat().st_size
    assert size <= 12_000, f"README.md is {size} bytes: move a topic into docs/"


@pytest.mark.parametrize("document", DOCUMENTS, ids=lambda p: str(p.relative_to(ROOT)))
def test_every_relative_link_names_a_file(document):
    text = document.read_text(encoding="utf-8")
    targets = [t for t in LINK.findall(text) if "://" not in t and not t.startswith("mailto:")]
    missing = [t for t in targets if not (document.parent / t).exists()]
    assert not missing, f"{document.relative_to(ROOT)}: no file for {missing}"


def test_the_set_up_commands_are_the_scripts():
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    block = text.split("## Set up and run", 1)[1].split("```sh", 1)[1].split("```", 1)[0]
    commands = [line.split("#")[0].strip() for line in block.strip().splitlines()]
    assert commands == ["bash .ci/reproduce", "bash .ci/run"]
    for command in commands:
        assert (ROOT / command.split()[1]).is_file()


RESULTS = ROOT / "docs" / "results.md"


def test_docs_results_is_a_full_run_of_these_sources():
    # docs/results.md is generated (harness/report_results.py) from a full reproduce run:
    # the digest of the sources that decide its numbers (harness/sources.py) is this tree's
    from harness.report_results import DIGEST_LINE
    from harness.sources import source_digest
    text = RESULTS.read_text(encoding="utf-8")
    recorded = next((line[len(DIGEST_LINE):].strip("` ") for line in text.splitlines()
                     if line.startswith(DIGEST_LINE)), None)
    assert recorded == source_digest(), (
        "docs/results.md is stale: the model, its core or a rule changed since the run it was "
        "written from; run `bash docs/regenerate.sh` (or `bash .ci/reproduce` and "
        "`cp out/results.md docs/results.md`)")
    assert "mode full" in text, "docs/results.md must come from a full run, not --quick"


# The other generated documents: docs/<copy> is DIR/results.md of the run its topic document
# names (harness/results_docs), made by docs/regenerate.sh: the kind of its digest
# (harness/sources.py DOCUMENTS), the topic document and the command line it names.
GENERATED = {
    "results-atlas-load.md": ("atlas", "atlas.md",
                              "crossgear atlas --vary load=50:400:8 --workers 2 -o out/atlas_load"),
    "results-atlas-kappa.md": ("atlas", "atlas.md", 'crossgear atlas --vary "kappa[1]=0.05:0.35:7" '
                                                    "--workers 2 -o out/atlas_kappa"),
    "results-cosim.md": ("cosim", "cosim.md", "crossgear cosim --sweep out/sweep.csv -o out/cosim"),
    "results-crosscheck.md": ("crosscheck", "fmi.md", "crossgear crosscheck -o out/crosscheck"),
}
# what a command above reads that another command makes (regenerate.sh runs it first)
INPUTS = {"results-cosim.md": "crossgear sweep --workers 2 -o out/sweep.csv"}
REGENERATE = ROOT / "docs" / "regenerate.sh"
RUN_IT = "run `bash docs/regenerate.sh` (`--skip-reproduce` leaves out the 6-minute reproduce)"


def _line(text: str, start: str):
    return next((line[len(start):].strip("` ") for line in text.splitlines()
                 if line.startswith(start)), None)


@pytest.mark.parametrize("copy", GENERATED)
def test_a_generated_document_is_a_run_of_these_sources(copy):
    from harness.results_docs.markdown import DIGEST_LINE
    from harness.sources import source_digest
    kind = GENERATED[copy][0]
    path = ROOT / "docs" / copy
    assert path.is_file(), f"docs/{copy} is missing: {RUN_IT}"
    recorded = _line(path.read_text(encoding="utf-8"), DIGEST_LINE)
    recorded = recorded.split("`")[0] if recorded else None
    assert recorded == source_digest(kind=kind), (
        f"docs/{copy} is stale: the sources that decide `{kind}`'s numbers (harness/sources.py "
        f"DOCUMENTS) changed since the run it was written from; {RUN_IT}")


@pytest.mark.parametrize("copy", GENERATED)
def test_a_generated_document_is_the_run_its_topic_names(copy):
    import shlex

    from harness.results_docs.markdown import COMMAND_LINE
    _, topic, command = GENERATED[copy]
    path = ROOT / "docs" / copy
    assert path.is_file(), f"docs/{copy} is missing: {RUN_IT}"
    recorded = _line(path.read_text(encoding="utf-8"), COMMAND_LINE)
    assert recorded is not None and shlex.split(recorded) == shlex.split(command), (
        f"docs/{copy} was made by `{recorded}`, not by docs/{topic}'s `{command}`: {RUN_IT}")
    text = (ROOT / "docs" / topic).read_text(encoding="utf-8")
    assert f"`{command}`" in text, f"docs/{topic} does not name `{command}`"
    assert f"]({copy})" in text, f"docs/{topic} does not link {copy}"
    if copy in INPUTS:
        assert f"`{INPUTS[copy]}`" in text, f"docs/{topic} does not name `{INPUTS[copy]}`"


def test_regenerate_runs_the_documented_commands_and_copies_each_document():
    import shlex
    script = REGENERATE.read_text(encoding="utf-8")
    lines = [shlex.split(line) for line in script.splitlines()
             if line.startswith(("crossgear ", "    crossgear ", "copy ", "    copy "))]
    commands = [words for words in lines if words[0] == "crossgear"]
    for copy, (_, _, command) in GENERATED.items():
        assert shlex.split(command) in commands, f"docs/regenerate.sh does not run `{command}`"
        out = shlex.split(command)[-1]
        assert ["copy", f"{out}/results.md", f"docs/{copy}"] in lines, copy
    for command in INPUTS.values():
        assert shlex.split(command) in commands, f"docs/regenerate.sh does not run `{command}`"
    assert ["crossgear", "reproduce", "--workers", "2", "-o", "out/reproduce"] in commands
    assert ["copy", "out/reproduce/results.md", "docs/results.md"] in lines
    assert "set -euo pipefail" in script and "--skip-reproduce" in script


def test_the_documents_cite_results_md():
    # the README and the orbits document point at the generated numbers
    for doc in (ROOT / "README.md", ROOT / "docs" / "orbits.md"):
        assert "results.md" in doc.read_text(encoding="utf-8"), doc.name


def test_the_digest_ignores_documentation_and_sees_code(tmp_path):
    # a docstring or comment edit leaves the digest as it was; a changed constant moves it
    import shutil

    from harness.sources import source_digest
    tree = tmp_path / "tree"
    (tree / "harness").mkdir(parents=True)
    (tree / "fmu_src").mkdir()
    (tree / "models").mkdir()
    module = tree / "fmu_src" / "physics.py"
    c_file = tree / "fmu_src" / "physics.c"
    module.write_text('"""The mesh."""\nK = 1.0  # N/m\n')
    c_file.write_text("/* the mesh */\ndouble k = 1.0; // N/m\n")
    shutil.copy(ROOT / "models" / "baseline.toml", tree / "models")
    before = source_digest(tree)
    module.write_text('"""The mesh, documented."""\n# why\nK = 1.0\n')
    c_file.write_text("/* the mesh,\n   documented */\ndouble k = 1.0;\n")
    assert source_digest(tree) == before
    module.write_text('"""The mesh."""\nK = 2.0\n')
    assert source_digest(tree) != before


def test_the_revision_counts_the_sources_only(tmp_path):
    # a generated document's "source <commit>" is marked modified by a changed source, not by
    # the figures and documents a regeneration copies into docs/
    import subprocess

    from harness.sources import revision
    git = ["git", "-C", str(tmp_path), "-c", "user.name=t", "-c", "user.email=t@t"]
    subprocess.run([*git, "init", "-q"], check=True)
    (tmp_path / "harness").mkdir()
    (tmp_path / "docs").mkdir()
    (tmp_path / "harness" / "a.py").write_text("K = 1\n")
    (tmp_path / "docs" / "a.md").write_text("# a\n")
    subprocess.run([*git, "add", "-A"], check=True)
    subprocess.run([*git, "commit", "-qm", "a"], check=True)
    clean = revision(tmp_path)
    assert clean and "modified" not in clean and clean != "?"
    (tmp_path / "docs" / "a.md").write_text("# b\n")
    assert revision(tmp_path) == clean
    (tmp_path / "harness" / "a.py").write_text("K = 2\n")
    assert revision(tmp_path) == clean + " (modified)"
    assert revision(tmp_path / "nothing") == "?"
