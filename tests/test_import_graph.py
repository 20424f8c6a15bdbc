"""No import circles inside a package: every `import` / `from ... import` statement of every
module, those inside functions (lazy imports) included, read with `ast` (nothing is imported),
gives an edge from the module to the package's module it names; the graph has no cycle."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]


def _module_name(path: Path, package_dir: Path, package_name: str) -> str:
    parts = list(path.relative_to(package_dir).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join([package_name, *parts])


def _resolve(module: str, is_package: bool, node: ast.ImportFrom) -> str:
    """The absolute name a (possibly relative) `from` import names."""
    if not node.level:
        return node.module or ""
    base = module.split(".") if is_package else module.split(".")[:-1]
    base = base[:len(base) - (node.level - 1)]
    return ".".join(base + ([node.module] if node.module else []))


def import_graph(package_dir: Path, package_name: str) -> dict[str, set[str]]:
    """{module: the package's modules it imports}, from every import statement anywhere in the
    package's .py files. `from pkg import name` counts as importing pkg.name when that is a
    module, else pkg itself; an import of pkg.a.b counts as one of pkg.a.b (and not of its parents,
    whose __init__ Python runs first but which do not import it back)."""
    package_dir = Path(package_dir)
    files = {_module_name(p, package_dir, package_name): p for p in sorted(package_dir.rglob("*.py"))}

    def known(name: str) -> str | None:
        while name and name not in files:
            name = name.rpartition(".")[0]
        return name or None

    graph: dict[str, set[str]] = {name: set() for name in files}
    for module, path in files.items():
        is_package = path.name == "__init__.py"
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"), str(path))):
            targets = []
            if isinstance(node, ast.Import):
                targets = [alias.name for alias in node.names]
            elif isinstance(node, ast.ImportFrom):
                base = _resolve(module, is_package, node)
                targets = [f"{base}.{alias.name}" if f"{base}.{alias.name}" in files else base
                           for alias in node.names]
            for target in targets:
                if target == package_name or target.startswith(package_name + "."):
                    found = known(target)
                    if found and found != module:
                        graph[module].add(found)
    return graph


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The import circles of `graph`, each as the modules in order with the first repeated at the
    end: in every strongly connected component of more than one module (or a module importing
    itself), a shortest circle through each of its modules, each circle once; [] when there is none."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    components: list[list[str]] = []

    def visit(node: str) -> None:         # Tarjan's algorithm
        index[node] = low[node] = len(index)
        stack.append(node)
        on_stack.add(node)
        for other in sorted(graph.get(node, ())):
            if other not in index:
                visit(other)
                low[node] = min(low[node], low[other])
            elif other in on_stack:
                low[node] = min(low[node], index[other])
        if low[node] == index[node]:
            component = []
            while True:
                other = stack.pop()
                on_stack.discard(other)
                component.append(other)
                if other == node:
                    break
            if len(component) > 1 or node in graph.get(node, ()):
                components.append(component)

    for node in sorted(graph):
        if node not in index:
            visit(node)
    found: list[list[str]] = []
    for component in components:
        for start in sorted(component):
            circle = _circle(graph, set(component), start)
            rotations = [circle[i:-1] + circle[:i + 1] for i in range(len(circle) - 1)]
            if not any(r in found for r in rotations):
                found.append(circle)
    return found


def _circle(graph: dict[str, set[str]], members: set[str], start: str) -> list[str]:
    """A shortest circle through `start` inside its strongly connected component `members`."""
    paths = {start: [start]}
    queue = [start]
    while queue:
        node = queue.pop(0)
        for other in sorted(graph.get(node, ())):
            if other == start:
                return paths[node] + [start]
            if other in members and other not in paths:
                paths[other] = paths[node] + [other]
                queue.append(other)
    return [start, start]


def test_cycles_finds_a_circle_and_a_lazy_import(tmp_path):
    """The finder itself, on a made-up package: a circle through a function's import is found and
    printed in order; a package without one has none."""
    package = tmp_path / "pkg"
    package.mkdir()
    (package / "__init__.py").write_text("")
    (package / "a.py").write_text("from pkg import b\n")
    (package / "b.py").write_text("def f():\n    from .c import g\n")
    (package / "c.py").write_text("import os\n\ndef g():\n    import pkg.a\n")
    (package / "d.py").write_text("from pkg.a import x\n")
    graph = import_graph(package, "pkg")
    assert graph == {"pkg": set(), "pkg.a": {"pkg.b"}, "pkg.b": {"pkg.c"}, "pkg.c": {"pkg.a"}, "pkg.d": {"pkg.a"}}
    assert cycles(graph) == [["pkg.a", "pkg.b", "pkg.c", "pkg.a"]]
    (package / "c.py").write_text("def g():\n    pass\n")
    assert cycles(import_graph(package, "pkg")) == []


@pytest.mark.parametrize("package", ["instructor", "course_lib"])
def test_no_import_cycles(package):
    found = cycles(import_graph(REPO / package, package))
    assert not found, "import cycles:\n" + "\n".join("  " + " -> ".join(circle) for circle in found)


GRADING = "course_lib.keys"


def test_answers_depend_on_the_course_never_the_reverse():
    """No module the student release ships (all of course_lib but course_lib.keys) imports the grading
    package, lazily or not; the grading package does import the course (its hidden checks call the
    public judges)."""
    graph = import_graph(REPO / "course_lib", "course_lib")
    shipped = {m for m in graph if m != GRADING and not m.startswith(GRADING + ".")}
    reaching = {m: sorted(t for t in graph[m] if t == GRADING or t.startswith(GRADING + ".")) for m in shipped}
    assert not {m: t for m, t in reaching.items() if t}, reaching
    grading = {m for m in graph if m not in shipped}
    assert any(graph[m] & shipped for m in grading), "the grading package imports no public module"


def test_the_finder_sees_a_public_module_that_reaches_the_grading_package(tmp_path):
    package = tmp_path / "course_lib"
    (package / "keys").mkdir(parents=True)
    for path in ("__init__.py", "keys/__init__.py", "keys/laws.py"):
        (package / path).write_text("")
    (package / "arm.py").write_text("def __getattr__(name):\n    from .keys.laws import planar_jacobian\n")
    assert import_graph(package, "course_lib")["course_lib.arm"] == {"course_lib.keys.laws"}
