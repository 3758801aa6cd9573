"""The architecture of docs/architecture.md, enforced.

The import rules are import-linter contracts in pyproject.toml ([tool.importlinter]): which
packages may import which, as tiers with independent siblings, forbidden and protected
imports, and no cycles (docs/architecture.md lists them). test_the_import_contracts_hold runs
`lint-imports` on this tree and fails with its report; test_a_forbidden_import_breaks_its_contract
shows that a contract can break.

What import-linter cannot see is checked here by reading the source with ast (nothing of the
project is imported but the two tables the last tests read):

- harness/__init__.py (the public API) and harness/cli/__init__.py (the command table) load
  modules by names written as strings: the names exist, the API names nothing of the command
  line, the command table only its own modules, and no module of the project imports the API
  (its lazy names would hide what it imports);
- no cycle between modules, those lazy loads counted as imports (the acyclic contract compares
  sibling packages; this also sees a package's __init__ and its own modules);
- the files shipped inside an FMU are loaded there under a package name unique to the build or
  from a bare file: the core imports the project only relatively, the components' physics only
  the standard library and its own modules relatively, and the slaves, their glue, the exit fix
  and the core's loader no module of the project at all.
"""
from __future__ import annotations

import ast
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from tests.paths import ROOT

PACKAGES = ("harness", "fmu_src")
LINT_IMPORTS = ("from importlinter.cli import lint_imports_command; lint_imports_command()",
                "--no-cache", "--no-logo")


def lint_imports(tree: Path) -> subprocess.CompletedProcess:
    """`lint-imports` on the contracts and packages of `tree` (a checkout), in a process of its
    own with `tree` first on the path (the editable install may point at another checkout)."""
    return subprocess.run([sys.executable, "-c", *LINT_IMPORTS, str(tree / "pyproject.toml")],
                          cwd=tree, env={**os.environ, "PYTHONPATH": str(tree)},
                          capture_output=True, text=True, timeout=300)


def test_the_import_contracts_hold():
    proc = lint_imports(ROOT)
    if "No module named 'importlinter'" in proc.stderr:
        pytest.fail("import-linter is missing: it is a dev dependency (pip install -e '.[dev]')")
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert " 0 broken." in proc.stdout, proc.stdout


def test_a_forbidden_import_breaks_its_contract(tmp_path):
    # in a copy of the packages: the reference solver importing the FMI module, and a module of
    # the harness in none of the tiers, each break the one contract that names them
    for package in PACKAGES:
        shutil.copytree(ROOT / package, tmp_path / package,
                        ignore=shutil.ignore_patterns("__pycache__"))
    shutil.copy(ROOT / "pyproject.toml", tmp_path)
    with (tmp_path / "harness" / "reference" / "window.py").open("a") as f:
        f.write("\nfrom harness import fmi  # noqa\n")
    (tmp_path / "harness" / "untiered.py").write_text("")
    proc = lint_imports(tmp_path)
    assert proc.returncode == 1, proc.stdout + proc.stderr
    report = " ".join(proc.stdout.split())        # the report wraps long contract names
    assert "Contracts: 13 kept, 2 broken." in report, proc.stdout
    assert "no FMI library BROKEN" in report and "harness.reference is not allowed to import " \
        "harness" in report, proc.stdout
    assert "The harness in five tiers, each importing only its own and those below BROKEN" \
        in report and "harness.untiered" in report, proc.stdout


# ---- what import-linter cannot see --------------------------------------------------------

def module_name(path: Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(parts)


def is_module(name: str) -> bool:
    path = ROOT.joinpath(*name.split("."))
    return path.with_suffix(".py").is_file() or (path / "__init__.py").is_file()


def imports(path: Path) -> set[str]:
    """Every module of the project `path` imports, at any depth (absolute names; `from a import
    b` counts a.b if it is a module, else a), and in a package's __init__.py the modules it
    names as strings (harness's API and the command table load them lazily by name)."""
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
                out.add(candidate if is_module(candidate) else base)
    if path.name == "__init__.py":
        out |= lazy_names(path)
    return {m for m in out if m.split(".")[0] in PACKAGES}


def lazy_names(path: Path) -> set[str]:
    """The modules of the project an __init__.py names in strings."""
    return {v.value for v in ast.walk(ast.parse(path.read_text()))
            if isinstance(v, ast.Constant) and isinstance(v.value, str)
            and v.value.split(".")[0] in PACKAGES and " " not in v.value}


def graph() -> dict[str, set[str]]:
    return {module_name(p): imports(p)
            for package in PACKAGES for p in sorted((ROOT / package).rglob("*.py"))}


GRAPH = graph()


def test_the_lazy_tables_name_modules_the_contracts_allow():
    api = lazy_names(ROOT / "harness" / "__init__.py")
    commands = lazy_names(ROOT / "harness" / "cli" / "__init__.py")
    assert api and commands
    missing = sorted(m for m in api | commands if not is_module(m))
    assert not missing, f"lazily loaded, but no such module: {missing}"
    assert not [m for m in api if m.startswith("harness.cli")], "the API names the command line"
    assert all(m.startswith("harness.cli.") for m in commands), commands


def test_nothing_imports_the_api():
    # `import harness` (or a name of harness/__init__.py's table) in a module of the project
    # would load modules lazily that the contracts never see
    users = sorted(a for a, deps in GRAPH.items() if a != "harness" and "harness" in deps)
    assert not users, f"import the API harness/__init__.py: {users}"


def test_no_cycles_between_modules():
    state: dict[str, int] = {}

    def visit(node, stack):
        state[node] = 1
        for nxt in sorted(GRAPH.get(node, ())):
            if nxt not in GRAPH:
                continue
            if state.get(nxt) == 1:
                pytest.fail("import cycle: " + " -> ".join(stack[stack.index(nxt):] + [nxt]))
            if state.get(nxt) is None:
                visit(nxt, stack + [nxt])
        state[node] = 2

    for node in sorted(GRAPH):
        if node not in state:
            visit(node, [node])


def test_a_cycle_is_found(monkeypatch):
    bad = {k: set(v) for k, v in GRAPH.items()}
    bad["harness.engine"].add("harness.experiments.sweep")      # the sweep imports the engine
    monkeypatch.setitem(globals(), "GRAPH", bad)
    with pytest.raises(pytest.fail.Exception) as found:
        test_no_cycles_between_modules()
    assert "harness.engine -> harness.experiments.sweep" in str(found.value) \
        or "harness.experiments.sweep -> harness.engine" in str(found.value), found.value


def import_nodes(path: Path):
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            for alias in node.names:
                yield alias.name, 0
        elif isinstance(node, ast.ImportFrom):
            yield node.module or "", node.level


def shipped() -> dict[str, list[Path]]:
    """The project's Python files inside an FMU, from the exporters' own lists, by how they
    are loaded there."""
    from fmu_src import components, exporter
    from fmu_src.components import exporter as component_exporter
    here = ROOT / "fmu_src" / "components"
    return {
        "package": sorted(exporter.CORE_DIR.glob("*.py")),
        "stdlib package": [here / f for f in component_exporter.SHIPPED]
        + [here / f"{name}.py" for name in components.COMPONENTS],
        "file": sorted({exporter.SLAVE_TEMPLATE, exporter.LOADER, exporter.PYTHONFMU_FIXES,
                        exporter.PYTHONFMU_GLUE, component_exporter.SLAVE_TEMPLATE,
                        component_exporter.PYTHONFMU_FIXES, component_exporter.PYTHONFMU_GLUE}),
    }


def test_the_files_shipped_in_an_fmu_import_the_project_only_as_they_are_loaded_there():
    wrong = []
    for kind, paths in shipped().items():
        assert paths, kind
        for path in paths:
            assert path.is_file(), path
            for name, level in import_nodes(path):
                top = name.split(".")[0]
                if level == 0 and top in PACKAGES + ("crossgear_core", "components"):
                    wrong.append(f"{path.relative_to(ROOT)}: imports {name} by its package path")
                elif level and kind == "file":
                    wrong.append(f"{path.relative_to(ROOT)}: a relative import, in a bare file")
                elif (level == 0 and kind == "stdlib package" and top != "__future__"
                      and top not in sys.stdlib_module_names):
                    wrong.append(f"{path.relative_to(ROOT)}: imports {name}, not the standard "
                                 "library")
    assert not wrong, "\n".join(wrong)


def test_the_command_table_matches_the_command_modules():
    from harness import cli
    for name, (module, text) in cli.COMMANDS.items():
        command = cli.command(name)
        assert module in GRAPH["harness.cli"]
        assert (command.name, command.help) == (name, text), name
