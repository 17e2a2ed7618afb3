"""The import graph of pmke and viz: no circle, and no import from a lower layer to a higher one.

Read from the source with ``ast`` (imports inside functions included), so the check
sees what a newcomer reading the code would see. The layers are docs/architecture.md's.
"""

from __future__ import annotations

import ast
from pathlib import Path

from conftest import ROOT

# Lowest first. A module may import its own layer and the layers below it.
LAYERS = [
    ["pmke.exceptions", "pmke.timing", "pmke.spline", "pmke.output", "pmke.schema", "pmke.yamlio"],
    ["pmke.registry", "pmke.model", "pmke.urdf", "pmke.motors"],
    ["pmke.robot", "pmke.floating", "pmke.collision", "pmke.paths", "pmke.samples", "pmke.pathfiles", "pmke.costs",
     "pmke.motion", "pmke.validate"],
    ["pmke.planners"],  # the package and every planner module in it
    ["pmke.metrics", "pmke.basemetrics", "pmke.reach", "pmke.result"],
    ["pmke.config", "pmke.basesection", "pmke.scenesection"],
    ["pmke.api", "pmke.report", "pmke.bench", "pmke.export"],
    ["pmke.compare", "pmke.sweep"],  # many runs: a comparison, or a sweep on Dask
    ["pmke"],  # the package's public API
    ["viz"],  # reads results; never imported by the planning core
    # the command line composes planning and artifacts
    ["pmke.cli", "pmke.cli_sweep", "pmke.cliargs", "pmke.__main__", "viz.cli"],
]


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _imports(path: Path, modules: set[str]) -> set[str]:
    """The project modules ``path`` imports (``from . import metrics`` imports pmke.metrics, not pmke)."""
    name = _module_name(path)
    package = name if path.name == "__init__.py" else name.rsplit(".", 1)[0]
    found = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            found |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                anchor = package.split(".")[: len(package.split(".")) - node.level + 1]
                base = ".".join(anchor + ([base] if base else []))
            for a in node.names:
                found.add(f"{base}.{a.name}" if f"{base}.{a.name}" in modules else base)
    return found & modules - {name}


def _graph() -> dict[str, set[str]]:
    files = sorted((ROOT / "pmke").rglob("*.py")) + sorted((ROOT / "viz").rglob("*.py"))
    modules = {_module_name(f): f for f in files}
    return {m: _imports(f, set(modules)) for m, f in modules.items()}


def _layer(module: str) -> int:
    best = None
    for rank, names in enumerate(LAYERS):
        for n in names:
            if (module == n or module.startswith(n + ".")) and (best is None or len(n) > len(best[1])):
                best = (rank, n)
    assert best is not None, f"{module} has no layer: add it to LAYERS and docs/architecture.md"
    return best[0]


def test_the_import_graph_has_no_circle():
    graph, state, stack = _graph(), {}, []

    def visit(m: str) -> None:
        state[m] = "open"
        stack.append(m)
        for n in sorted(graph[m]):
            assert state.get(n) != "open", "import circle: " + " -> ".join(stack[stack.index(n):] + [n])
            if n not in state:
                visit(n)
        stack.pop()
        state[m] = "done"

    for m in sorted(graph):
        if m not in state:
            visit(m)


def test_no_module_imports_a_higher_layer():
    bad = [f"{m} (layer {_layer(m)}) imports {n} (layer {_layer(n)})"
           for m, deps in _graph().items() for n in deps if _layer(n) > _layer(m)]
    assert not bad, "; ".join(bad)


def test_the_planning_core_never_imports_viz():
    core = [m for m in _graph() if m.startswith("pmke") and _layer(m) < _layer("viz")]
    assert core and not [m for m in core if any(n.startswith("viz") for n in _graph()[m])]
