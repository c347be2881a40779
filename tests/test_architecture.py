"""The architecture's rules, checked on the source (docs/design.md §2).

* Each top-level package imports only the packages below it: solver ← archive ← worker, api, web ← cli,
  and the solver only numerics (other range tools embed it without a server).
* No import cycle among the project's modules, counting imports inside functions too (a cycle hidden in
  a function is still two modules that cannot be understood, tested or moved apart), and counting a
  package ``__init__`` that its own submodule imports.
* No source file over 600 lines, and no Python file citing a document that is not in the repository.

Each rule is a function that returns its violations as readable lines, so that a failure names the
modules or files (and the line of the import) to change; the ``test_*_can_fail`` tests run every rule
on a small synthetic tree to show that it does catch what it is for.
"""

from __future__ import annotations

import ast
import re
import sys
from dataclasses import dataclass
from itertools import pairwise
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("solver", "archive", "worker", "api", "web", "cli")

# Project packages each package may import (itself included): the layers of docs/design.md §2.
MAY_IMPORT = {
    "solver": {"solver"},
    "archive": {"solver", "archive"},
    "worker": {"solver", "archive", "worker"},
    "api": {"solver", "archive", "api"},
    "web": {"solver", "archive", "web"},
    "cli": set(PACKAGES),
}
# Beyond the standard library, the solver uses numerics and input validation only (llvmlite is numba's
# code generator, used for the explicit fused multiply-add).
SOLVER_LIBRARIES = {"numpy", "scipy", "numba", "llvmlite", "pydantic", "yaml", "meshio"}  # meshio: VTU files
# Web, queue and database libraries, and which packages must never import them.
SERVICE_LIBRARIES = {
    "fastapi",
    "starlette",
    "uvicorn",
    "celery",
    "kombu",
    "redis",
    "sqlalchemy",
    "alembic",
    "psycopg",
    "h5py",
    "pyarrow",
    "viser",
    "httpx",
    "requests",
}
NEVER_IMPORT = {
    "solver": SERVICE_LIBRARIES,
    "archive": {"fastapi", "starlette", "uvicorn", "celery", "kombu", "viser"},
    "worker": {"fastapi", "starlette", "uvicorn", "viser"},
    "api": {"viser"},
    "web": {"fastapi", "starlette", "uvicorn", "celery", "kombu"},
}

MAX_LINES = 600
SIZED_DIRECTORIES = (*PACKAGES, "tests", "bench", "examples", "docs")
# The team's brief and style guide, and the folder beside the checkout they live in: not in the
# repository, so nothing in it may point there (the project's own design is docs/design.md).
OUTSIDE_CITATION = re.compile(r"\bDESIGN\.md\b|\bDESIGN §|\bSTYLE\.md\b|\.\./shared\b|/work/(?:shared)\b")
NOT_PROJECT_FILES = {".venv", "build", "dist", "__pycache__", "node_modules"}


@dataclass(frozen=True)
class Import:
    """One imported module as the importing file names it, resolved to a project module if it is one."""

    source: str  # the importing module, dotted
    target: str  # a project module (dotted) or an external top-level package name
    internal: bool
    where: str  # path:line of the import statement

    def __str__(self) -> str:
        return f"{self.source} → {self.target} ({self.where})"

    __repr__ = __str__  # a failing test lists its fixture's imports: keep them one line each


def sources(folder: Path) -> list[Path]:
    """The .py files written by people: not what a run generates into ``__pycache__`` (the 3-D
    ride's per-sled kernels)."""
    return [p for p in sorted(folder.rglob("*.py")) if "__pycache__" not in p.parts]


def module_files(root: Path, packages=PACKAGES) -> dict[str, Path]:
    """Every module of the packages by dotted name; a package is its ``__init__.py``."""
    modules = {}
    for package in packages:
        for path in sources(root / package):
            parts = list(path.relative_to(root).with_suffix("").parts)
            if parts[-1] == "__init__":
                parts.pop()
            modules[".".join(parts)] = path
    return modules


def _project_module(name: str, modules: dict[str, Path]) -> str | None:
    """``name`` itself if it is a module, else its longest prefix that is one (an attribute path)."""
    while name:
        if name in modules:
            return name
        name = name.rpartition(".")[0]
    return None


def _absolute_base(node: ast.ImportFrom, module: str, is_package: bool) -> str:
    if not node.level:
        return node.module or ""
    package = module.split(".") if is_package else module.split(".")[:-1]
    package = package[: len(package) - (node.level - 1)]
    return ".".join([*package, *([node.module] if node.module else [])])


def imports_of(module: str, path: Path, modules: dict[str, Path], root: Path) -> list[Import]:
    """Every import in the file, at module level, in functions, under ``if``: all of them."""
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    is_package = path.name == "__init__.py"
    found = []

    def add(name: str, node: ast.stmt, relative: bool) -> None:
        where = f"{path.relative_to(root)}:{node.lineno}"
        target = _project_module(name, modules)
        if target is not None:
            found.append(Import(module, target, True, where))
        elif not relative and name and name.split(".")[0] != "__future__":
            found.append(Import(module, name.split(".")[0], False, where))

    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for alias in node.names:
                add(alias.name, node, relative=False)
        elif isinstance(node, ast.ImportFrom):
            base = _absolute_base(node, module, is_package)
            for alias in node.names:
                submodule = f"{base}.{alias.name}" if base else alias.name
                add(submodule if submodule in modules else base, node, relative=bool(node.level))
    lines = {imp: int(imp.where.rpartition(":")[2]) for imp in found}  # one per target and statement
    return sorted(lines, key=lines.get)


def project_imports(root: Path = ROOT, packages=PACKAGES) -> list[Import]:
    modules = module_files(root, packages)
    return [i for module, path in modules.items() for i in imports_of(module, path, modules, root)]


def layering_violations(imports: list[Import], package: str) -> list[str]:
    """Imports of ``package`` that reach a project package above it or a library it must not use."""
    problems = []
    for imp in imports:
        if imp.source.split(".")[0] != package:
            continue
        top = imp.target.split(".")[0]
        if imp.internal and top not in MAY_IMPORT[package]:
            problems.append(f"{imp}: {package} may import only {', '.join(sorted(MAY_IMPORT[package]))}")
        elif not imp.internal and top in NEVER_IMPORT.get(package, ()):
            problems.append(f"{imp}: {package} must not import {top} (a web, queue or database library)")
        elif not imp.internal and package == "solver" and not _solver_may_use(top):
            problems.append(f"{imp}: the solver uses the standard library and {', '.join(sorted(SOLVER_LIBRARIES))}")
    return problems


def _solver_may_use(library: str) -> bool:
    return library in SOLVER_LIBRARIES or library in sys.stdlib_module_names


def import_graph(imports: list[Import]) -> dict[str, dict[str, Import]]:
    """module → {imported project module → its first import statement}; self-imports dropped."""
    graph: dict[str, dict[str, Import]] = {}
    for imp in imports:
        graph.setdefault(imp.source, {})
        if imp.internal and imp.target != imp.source:
            graph[imp.source].setdefault(imp.target, imp)
            graph.setdefault(imp.target, {})
    return graph


def strongly_connected(graph: dict[str, set[str] | dict]) -> list[list[str]]:
    """Tarjan's strongly connected components of more than one module, each sorted, iteratively."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    components = []
    for start in sorted(graph):
        if start in index:
            continue
        work = [(start, iter(sorted(graph[start])))]
        index[start] = low[start] = len(index)
        stack.append(start)
        on_stack.add(start)
        while work:
            node, successors = work[-1]
            for succ in successors:
                if succ not in index:
                    index[succ] = low[succ] = len(index)
                    stack.append(succ)
                    on_stack.add(succ)
                    work.append((succ, iter(sorted(graph.get(succ, ())))))
                    break
                if succ in on_stack:
                    low[node] = min(low[node], index[succ])
            else:
                work.pop()
                if work:
                    parent = work[-1][0]
                    low[parent] = min(low[parent], low[node])
                if low[node] == index[node]:
                    component = []
                    while True:
                        member = stack.pop()
                        on_stack.discard(member)
                        component.append(member)
                        if member == node:
                            break
                    if len(component) > 1:
                        components.append(sorted(component))
    return sorted(components)


def shortest_cycle(graph: dict[str, set[str] | dict], component: list[str]) -> list[str]:
    """A shortest cycle through the component's first module, staying inside the component."""
    start, members = component[0], set(component)
    previous = {start: None}
    frontier = [start]
    while frontier:
        following = []
        for node in frontier:
            for succ in sorted(graph[node]):
                if succ == start:
                    path = [node]
                    while previous[path[-1]] is not None:
                        path.append(previous[path[-1]])
                    return [*reversed(path), start]
                if succ in members and succ not in previous:
                    previous[succ] = node
                    following.append(succ)
        frontier = following
    raise AssertionError(f"{component} is not strongly connected")


def cycle_report(imports: list[Import]) -> list[str]:
    """One line per cycle: its modules, then one closed path through it with each import's place."""
    graph = import_graph(imports)
    lines = []
    for component in strongly_connected(graph):
        path = shortest_cycle(graph, component)
        steps = "; ".join(str(graph[a][b]) for a, b in pairwise(path))
        lines.append(f"cycle among {', '.join(component)} — e.g. {steps}")
    return lines


def long_files(root: Path = ROOT, directories=SIZED_DIRECTORIES, limit: int = MAX_LINES) -> list[str]:
    problems = []
    for directory in directories:
        for path in sources(root / directory):
            n = len(path.read_text(encoding="utf-8").splitlines())
            if n > limit:
                problems.append(f"{path.relative_to(root)}: {n} lines (at most {limit})")
    return problems


def outside_citations(root: Path = ROOT) -> list[str]:
    problems = []
    for path in sorted(root.rglob("*.py")):
        relative = path.relative_to(root)
        if any(
            part in NOT_PROJECT_FILES or part.startswith(".") or part.endswith(".egg-info") for part in relative.parts
        ):
            continue
        for number, line in enumerate(path.read_text(encoding="utf-8").splitlines(), 1):
            match = OUTSIDE_CITATION.search(line)
            if match:
                problems.append(f"{relative}:{number}: cites {match.group(0)!r}, which is not in the repository")
    return problems


def _report(problems: list[str]) -> str:
    return f"{len(problems)} problem(s):\n" + "\n".join(problems)


# The rules, on the repository.


@pytest.fixture(scope="module")
def imports() -> list[Import]:
    return project_imports()


@pytest.mark.parametrize("package", PACKAGES)
def test_package_imports_only_the_layers_below(imports, package):
    problems = layering_violations(imports, package)
    assert not problems, _report(problems)


def test_no_import_cycle(imports):
    problems = cycle_report(imports)
    assert not problems, _report(problems)


def test_no_source_file_over_600_lines():
    problems = long_files()
    assert not problems, _report(problems)


def test_no_python_file_cites_a_document_outside_the_repository():
    problems = outside_citations()
    assert not problems, _report(problems)


def test_the_rules_see_the_whole_project(imports):
    """A guard on the checks themselves: every package is found and its imports are resolved."""
    modules = module_files(ROOT)
    assert {m.split(".")[0] for m in modules} == set(PACKAGES)
    assert len(modules) > 100
    internal = [i for i in imports if i.internal]
    assert len(internal) > 300
    assert {i.source.split(".")[0] for i in internal if i.target.startswith("solver")} >= {"solver", "web", "cli"}


# Each rule can fail: the same functions on small synthetic trees.


def write_tree(root: Path, files: dict[str, str]) -> Path:
    for name, text in files.items():
        (root / name).parent.mkdir(parents=True, exist_ok=True)
        (root / name).write_text(text, encoding="utf-8")
    return root


def test_layering_can_fail(tmp_path):
    root = write_tree(
        tmp_path,
        {
            "solver/__init__.py": "",
            "solver/ride.py": "import math\nimport numpy\n\ndef store():\n    import sqlalchemy\n    from worker import tasks\n",
            "solver/plot.py": "import matplotlib.pyplot\n",
            "worker/__init__.py": "",
            "worker/tasks.py": "from solver import ride\n",
            "api/__init__.py": "",
            "api/routes.py": "from worker.tasks import ride\nfrom solver.ride import store\n",
            "web/__init__.py": "",
            "web/panel.py": "if True:\n    import api.routes\n    import celery\n",
        },
    )
    found = project_imports(root, ("solver", "worker", "api", "web"))
    solver = layering_violations(found, "solver")
    assert len(solver) == 3, solver
    assert any("solver.ride → worker.tasks (solver/ride.py:6)" in p for p in solver)
    assert any("must not import sqlalchemy" in p and "solver/ride.py:5" in p for p in solver)
    assert any("solver.plot → matplotlib" in p for p in solver)
    api = layering_violations(found, "api")
    assert [p.split(":")[0] for p in api] == ["api.routes → worker.tasks (api/routes.py"]
    web = layering_violations(found, "web")
    assert any("web.panel → api.routes" in p for p in web)
    assert any("must not import celery" in p for p in web)
    assert layering_violations(found, "worker") == []


def test_imports_resolve_relative_and_submodule_forms(tmp_path):
    root = write_tree(
        tmp_path,
        {
            "pkg/__init__.py": "from .sub import thing\n",
            "pkg/sub/__init__.py": "from . import leaf\nfrom .leaf import value\n",
            "pkg/sub/leaf.py": "from .. import other\nimport pkg.sub.leaf2\nfrom pkg.sub import leaf2, name\n",
            "pkg/sub/leaf2.py": "from pkg.other import attribute\n",
            "pkg/other.py": "def later():\n    from .sub.leaf import value\n",
        },
    )
    edges = {(i.source, i.target) for i in project_imports(root, ("pkg",)) if i.internal}
    assert edges == {
        ("pkg", "pkg.sub"),
        ("pkg.sub", "pkg.sub.leaf"),
        ("pkg.sub.leaf", "pkg.other"),
        ("pkg.sub.leaf", "pkg.sub.leaf2"),
        ("pkg.sub.leaf", "pkg.sub"),  # ``name`` is an attribute of the package: its __init__ is imported
        ("pkg.sub.leaf2", "pkg.other"),
        ("pkg.other", "pkg.sub.leaf"),
    }


def test_cycle_finder_on_small_graphs():
    assert strongly_connected({"a": {"b"}, "b": {"c"}, "c": set()}) == []
    graph = {"a": {"b"}, "b": {"c", "d"}, "c": {"a"}, "d": {"e"}, "e": {"d"}, "f": {"a"}}
    assert strongly_connected(graph) == [["a", "b", "c"], ["d", "e"]]
    assert shortest_cycle(graph, ["a", "b", "c"]) == ["a", "b", "c", "a"]
    chain = {str(i): {str(i + 1)} for i in range(5000)} | {"5000": {"0"}}  # deep: no recursion limit
    assert len(strongly_connected(chain)[0]) == 5001


def test_cycles_can_fail_through_functions_and_package_inits(tmp_path):
    root = write_tree(
        tmp_path,
        {
            "solver/__init__.py": "",
            "solver/ride/__init__.py": "from solver.ride.driver import simulate\n",
            "solver/ride/driver.py": "from solver.ride import spec\n",
            "solver/ride/spec.py": "from solver.ride import RideSpec\n",
            "solver/rail/__init__.py": "",
            "solver/rail/grid.py": "def stations():\n    from .profile import Profile\n",
            "solver/rail/profile.py": "import solver.rail.grid\n",
        },
    )
    problems = cycle_report(project_imports(root, ("solver",)))
    assert problems == [
        "cycle among solver.rail.grid, solver.rail.profile — e.g. "
        "solver.rail.grid → solver.rail.profile (solver/rail/grid.py:2); "
        "solver.rail.profile → solver.rail.grid (solver/rail/profile.py:1)",
        "cycle among solver.ride, solver.ride.driver, solver.ride.spec — e.g. "
        "solver.ride → solver.ride.driver (solver/ride/__init__.py:1); "
        "solver.ride.driver → solver.ride.spec (solver/ride/driver.py:1); "
        "solver.ride.spec → solver.ride (solver/ride/spec.py:1)",
    ]


def test_long_files_can_fail(tmp_path):
    write_tree(tmp_path, {"solver/ok.py": "x = 1\n" * 600, "docs/big.py": "x = 1\n" * 601, "other/big.py": "x\n" * 700})
    assert long_files(tmp_path) == ["docs/big.py: 601 lines (at most 600)"]


def test_outside_citations_can_fail(tmp_path):
    brief = "DESIGN" + ".md"
    write_tree(
        tmp_path,
        {
            "solver/a.py": f'"""As {brief} §5 says."""\n',
            "solver/b.py": "# see DESIGN" + " §10\n",
            "tests/c.py": "path = '../" + "shared/seed/x.json'\n",
            "web/d.py": "# the project's own docs/design.md §3 is fine, and so is design in prose\n",
            ".venv/lib/e.py": f"# {brief}\n",
        },
    )
    problems = outside_citations(tmp_path)
    assert [p.split(":")[0:2] for p in problems] == [["solver/a.py", "1"], ["solver/b.py", "1"], ["tests/c.py", "1"]]
