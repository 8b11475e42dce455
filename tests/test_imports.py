"""The package's import graph: every module imports on its own, no two modules import each
other (directly or around a loop), and no layer imports a layer above it, at the top level or
inside functions."""

from __future__ import annotations

import ast
import importlib
import sys
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "pih_drake"

# The layers, lowest first: a module may import its own layer and the layers below it.
# The foundation (config, resources, params) is layer 0.
LAYERS = ["cell", "trajectory", "sim", "robot", "learning", "study"]
FOUNDATION = {"config", "resources", "params", "files"}


def _module_name(path: Path) -> str:
    parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


MODULES = {_module_name(p): p for p in sorted(PACKAGE.rglob("*.py"))}


def _imports_pydrake(path: Path) -> bool:
    tree = ast.parse(path.read_text())
    return any(
        (isinstance(n, ast.Import) and any(a.name.split(".")[0] == "pydrake" for a in n.names))
        or (isinstance(n, ast.ImportFrom) and (n.module or "").split(".")[0] == "pydrake")
        for n in tree.body
    )


DRAKE_MODULES = {name for name, path in MODULES.items() if _imports_pydrake(path)}


def _layer(name: str) -> int:
    """0 for the foundation and the package itself, 1 + the index in LAYERS otherwise."""
    parts = name.split(".")
    if len(parts) == 1 or parts[1] in FOUNDATION:
        return 0
    return 1 + LAYERS.index(parts[1])


def _imports(name: str) -> set[str]:
    """The pih_drake modules ``name`` imports anywhere in its source (no parent packages)."""
    tree = ast.parse(MODULES[name].read_text())
    out = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            targets = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            targets = [f"{node.module}.{a.name}" for a in node.names] + [node.module]
        else:
            continue
        for t in targets:
            if t in MODULES and t != name and not name.startswith(t + "."):
                out.add(t)
    # "from pih_drake.x import y" names the module pih_drake.x.y when y is a module
    return {t for t in out if not any(u.startswith(t + ".") for u in out) or t in MODULES}


def _cycle(graph: dict[str, set[str]]) -> list[str] | None:
    state: dict[str, int] = {}
    stack: list[str] = []

    def visit(n: str) -> list[str] | None:
        state[n] = 1
        stack.append(n)
        for m in sorted(graph.get(n, ())):
            if state.get(m) == 1:
                return stack[stack.index(m) :] + [m]
            if m not in state and (found := visit(m)):
                return found
        stack.pop()
        state[n] = 2
        return None

    for n in sorted(graph):
        if n not in state and (found := visit(n)):
            return found
    return None


def test_the_import_graph_of_the_package_has_no_cycle():
    graph = {}
    for name in MODULES:
        deps = _imports(name)
        # a package's __init__ importing its own submodules is how a package is assembled
        graph[name] = {d for d in deps if not d.startswith(name + ".")}
    assert _cycle(graph) is None, f"import cycle: {' -> '.join(_cycle(graph))}"


def test_the_package_holds_the_layers_and_nothing_else():
    tops = {p.stem if p.is_file() else p.name for p in PACKAGE.iterdir()}
    tops -= {"__init__", "__pycache__", "models", "studies"}
    assert tops == set(LAYERS) | FOUNDATION


def test_no_layer_imports_a_layer_above_it():
    upward = [
        f"{name} (layer {_layer(name)}) imports {dep} (layer {_layer(dep)})"
        for name in MODULES
        for dep in _imports(name)
        if _layer(dep) > _layer(name)
    ]
    assert upward == []


def test_the_layer_check_sees_an_upward_import():
    assert _layer("pih_drake.cell.scenario") < _layer("pih_drake.study.runner")
    assert _layer("pih_drake.params") == 0 == _layer("pih_drake")
    assert "pih_drake.cell.diagram" in DRAKE_MODULES
    assert "pih_drake.cell.scenario" not in DRAKE_MODULES


def test_the_cycle_check_finds_a_cycle():
    assert _cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == ["a", "b", "c", "a"]
    assert _cycle({"a": {"b"}, "b": set()}) is None


@pytest.mark.parametrize(
    "name",
    [
        pytest.param(n, marks=pytest.mark.drake) if n in DRAKE_MODULES else n
        for n in MODULES
        if not n.endswith("__main__")
    ],
)
def test_each_module_imports_on_its_own(name):
    saved = {k: v for k, v in sys.modules.items() if k.split(".")[0] == "pih_drake"}
    for k in saved:
        del sys.modules[k]
    try:
        importlib.import_module(name)
    finally:
        for k in [k for k in sys.modules if k.split(".")[0] == "pih_drake"]:
            del sys.modules[k]
        sys.modules.update(saved)


@pytest.mark.drake
def test_the_cell_package_lends_exactly_the_diagrams_names():
    import pih_drake.cell as cell
    from pih_drake.cell import diagram

    assert all(getattr(cell, n) is getattr(diagram, n) for n in cell.DIAGRAM_NAMES)
    with pytest.raises(AttributeError, match="no attribute 'not_a_name'"):
        _ = cell.not_a_name
