"""harness/results_docs/markdown.py: the frame of the generated documents (the head's command
line and digest lines, the tables, the bands), on small inputs."""
from __future__ import annotations

import shlex

from harness.results_docs import markdown as md
from harness.sources import source_digest


def test_cells_and_tables():
    assert md.cell(None) == "–" and md.cell(1.23456789) == "1.23457"
    assert md.cell([1740.0, 2810.0]) == "1740–2810" and md.cell("a|b\nc") == "a\\|b c"
    assert md.table(("f", "x"), [[1.0, None]]).splitlines() == ["| f | x |", "|---|---|",
                                                               "| 1 | – |"]


def test_bands_in_hz():
    assert md.hz_bands([]) == "none"
    assert md.hz_bands([[1740.0, 2390.0], [2700.0, 2700.0]]) == "1740–2390, 2700 Hz"


def test_the_head_names_the_command_and_the_kinds_digest():
    argv = ["atlas", "--vary", "kappa[1]=0.05:0.35:7", "-o", "out/atlas_kappa"]
    lines = md.head("Atlas results", "atlas", argv, "A note.")
    assert lines[0] == "# Atlas results" and "A note." in lines
    command = next(l for l in lines if l.startswith(md.COMMAND_LINE))
    assert shlex.split(command[len(md.COMMAND_LINE):].strip("`")) == ["crossgear", *argv]
    digest = next(l for l in lines if l.startswith(md.DIGEST_LINE))
    assert f"`{source_digest(kind='atlas')}`" in digest and "`atlas` set" in digest
    assert any(l.startswith("Run ") and " cores." in l for l in lines)


def test_write_makes_the_folder(tmp_path):
    target = md.write(tmp_path / "new", ["# T", "", "text"])
    assert target == tmp_path / "new" / md.RESULTS_NAME
    assert target.read_text(encoding="utf-8") == "# T\n\ntext\n"
