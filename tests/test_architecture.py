"""The harness's import graph: the layers of docs/architecture.md, enforced.

Read from the source with ast (nothing is imported), every `import harness...` and
`from harness... import ...` at any depth of a module is an edge. The rules:

- no cycles between modules;
- the layers point one way (LAYERS: a module may import its own layer and those below);
- the command line (harness/cli/) is imported by nothing outside it;
- experiments import neither output nor cli (they compute; other layers present);
- the reference solver imports nothing of the harness but itself (it is written again from
  the model document and shares no code with the FMU or the FMI side);
- of fmu_src, the harness imports the variable table and the model files only, and the
  exporters (CrossGearTrain's and the components') only in harness/build.py (building an FMU
  is build tooling).
"""
from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
HARNESS = ROOT / "harness"

# Bottom to top. A module belongs to the first layer whose prefix matches its name.
LAYERS = [
    ("base", ("harness.fmi", "harness.protocol", "harness.parallel", "harness.schedule",
              "harness.progress", "harness.jsondata", "harness.build", "harness.sources")),
    ("engine", ("harness.engine", "harness.cluster")),
    ("cosim", ("harness.cosim",)),          # co-simulation systems and their masters
    ("analysis", ("harness.analysis",)),
    ("reference", ("harness.reference",)),
    ("experiments", ("harness.experiments",)),
    ("verification", ("harness.verification",)),
    ("crosscheck", ("harness.crosscheck",)),    # the FMI Cross-Check kit and its masters
    ("output", ("harness.output",)),
    ("claims", ("harness.claims",)),
    ("report", ("harness.report", "harness.report_html", "harness.report_claims",
                "harness.report_results")),
    ("reproduction", ("harness.reproduction", "harness.reproduction_stages")),
    ("cli", ("harness.cli",)),
    ("api", ("harness",)),          # harness/__init__.py: the public API, loaded lazily
]
FMU_SRC_ALLOWED = {"fmu_src.model_file", "fmu_src.crossgear_core.variables"}
EXPORTERS = {"fmu_src.exporter", "fmu_src.components.exporter",      # harness/build.py only
             "fmu_src.components.compiled_exporter", "fmu_src.native.exporter"}


def module_name(path: Path) -> str:
    rel = path.relative_to(ROOT).with_suffix("")
    parts = list(rel.parts)
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(parts)


def imports(path: Path) -> set[str]:
    """Every module `path` imports (absolute names; `from a import b` counts a.b if it is a
    module of the project, else a)."""
    tree = ast.parse(path.read_text())
    out = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out |= {alias.name for alias in node.names}
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                package = module_name(path).rsplit(".", node.level - (path.name == "__init__.py")
                                                   )[0]
                base = f"{package}.{node.module}" if node.module else package
            else:
                base = node.module
            for alias in node.names:
                candidate = f"{base}.{alias.name}"
                out.add(candidate if _is_module(candidate) else base)
    # harness/__init__.py and harness/cli/__init__.py name modules in tables, loaded lazily
    if path.name == "__init__.py":
        out |= {v.value for v in ast.walk(tree)
                if isinstance(v, ast.Constant) and isinstance(v.value, str)
                and v.value.startswith("harness.")}
    return out


def _is_module(name: str) -> bool:
    path = ROOT.joinpath(*name.split("."))
    return path.with_suffix(".py").is_file() or (path / "__init__.py").is_file()


def graph() -> dict[str, set[str]]:
    return {module_name(p): {m for m in imports(p) if m.startswith(("harness", "fmu_src"))}
            for p in sorted(HARNESS.rglob("*.py"))}


def layer(name: str) -> int:
    for i, (_, prefixes) in enumerate(LAYERS):
        if any(name == p or name.startswith(p + ".") for p in prefixes):
            return i
    raise AssertionError(f"{name}: in no layer of LAYERS (add it)")


GRAPH = graph()


def test_every_module_has_a_layer():
    for name in GRAPH:
        layer(name)


def test_no_cycles():
    state: dict[str, int] = {}

    def visit(node, stack):
        state[node] = 1
        for nxt in GRAPH.get(node, ()):
            if nxt not in GRAPH:
                continue
            if state.get(nxt) == 1:
                cycle = stack[stack.index(nxt):] + [nxt]
                pytest.fail("import cycle: " + " -> ".join(cycle))
            if state.get(nxt) is None:
                visit(nxt, stack + [nxt])
        state[node] = 2

    for node in GRAPH:
        if node not in state:
            visit(node, [node])


def test_layers_point_one_way():
    wrong = [f"{a} ({LAYERS[layer(a)][0]}) imports {b} ({LAYERS[layer(b)][0]})"
             for a, deps in GRAPH.items() for b in deps
             if b.startswith("harness") and b != "harness" and layer(b) > layer(a)]
    assert not wrong, "\n".join(wrong)


def test_cli_is_imported_by_nothing_outside_it():
    users = [a for a, deps in GRAPH.items() if not a.startswith("harness.cli")
             and any(b.startswith("harness.cli") for b in deps)]
    assert not users


def test_experiments_import_neither_output_nor_cli():
    wrong = [f"{a} imports {b}" for a, deps in GRAPH.items()
             if a.startswith("harness.experiments") for b in deps
             if b.startswith(("harness.output", "harness.cli", "harness.report",
                              "harness.reproduction", "harness.claims"))]
    assert not wrong


def test_reference_solver_is_independent():
    wrong = [f"{a} imports {b}" for a, deps in GRAPH.items()
             if a.startswith("harness.reference") for b in deps
             if not b.startswith("harness.reference")]
    assert not wrong


def test_fmu_src_only_through_the_variable_table_model_files_and_build():
    wrong = [f"{a} imports {b}" for a, deps in GRAPH.items() for b in deps
             if b.startswith("fmu_src") and b not in FMU_SRC_ALLOWED
             and not (a == "harness.build" and b in EXPORTERS)]
    assert not wrong, "\n".join(wrong)


def test_the_rules_can_fail(monkeypatch):
    # an upward edge and a cycle, injected into a copy of the graph, are found
    bad = {k: set(v) for k, v in GRAPH.items()}
    bad["harness.engine"].add("harness.output.plots")
    bad["harness.output.plots"].add("harness.engine")
    monkeypatch.setitem(globals(), "GRAPH", bad)
    with pytest.raises(AssertionError):
        test_layers_point_one_way()
    with pytest.raises(pytest.fail.Exception):
        test_no_cycles()


def test_the_command_table_matches_the_command_modules():
    from harness import cli
    for name, (module, text) in cli.COMMANDS.items():
        command = cli.command(name)
        assert module in GRAPH["harness.cli"]
        assert (command.name, command.help) == (name, text), name
