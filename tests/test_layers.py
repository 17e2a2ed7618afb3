"""The import graph of pmke and viz: no circle, and no import from a lower layer to a higher one.

Read from the source with ``ast`` (imports inside functions included), so the check
sees what a newcomer reading the code would see. The layers are docs/architecture.md's.
"""

from __future__ import annotations

import ast
from functools import cache
from pathlib import Path

from helpers import ROOT

# Lowest first: a folder (a package) is a layer, and a module may import its own layer and the layers
# below it. Only the public API, the named errors and the linear algebra under everything sit at the package's root.
LAYERS = [
    ["pmke.exceptions", "pmke.compat", "pmke.linalg"],  # named errors; the old module paths (imported by name, not
    # by ast); small dense linear algebra without numpy's wrapper (the model and the planners use it)
    ["pmke.model"],  # the model interface, the fixed arm, the free base, collision geometry, registry, motors
    ["pmke.paths", "pmke.costs"],  # end-effector paths; stage costs
    ["pmke.planners"],  # settings, the IK step, LSV, WPINV; predictive/ (PMKE), wholepath/ (GLOBAL)
    ["pmke.evaluate"],  # metrics, the verdict on a motion, the reach checks
    ["pmke.config"],  # run files onto model, path and settings
    ["pmke.io"],  # result folders, reports, trajectories out
    ["pmke.api"],  # pmke.plan
    ["pmke.studies", "pmke.sweep", "pmke.online"],  # many runs: Table 5, the benchmark; Dask sweeps; streaming
    ["pmke"],  # the package's public API
    ["pmke_viz"],  # reads results; never imported by the planning core
    ["pmke.cli", "pmke.__main__"],  # the command line composes planning and artifacts
]
ROOT_MODULES = {"pmke", "pmke.__main__", "pmke.api", "pmke.exceptions", "pmke.compat", "pmke.linalg"}


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    parts[0] = "pmke_viz" if parts[0] == "viz" else parts[0]  # the viz/ folder installs as pmke_viz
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


@cache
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
    core = [m for m in _graph() if m.startswith("pmke.") and _layer(m) < _layer("pmke_viz")]
    assert core and not [m for m in core if any(n.startswith("pmke_viz") for n in _graph()[m])]


def test_every_module_sits_in_a_layer_folder():
    """The folders show the layers: past the root's few modules, every module is in a layer's package."""
    folders = {n for names in LAYERS for n in names} - ROOT_MODULES
    loose = [m for m in _graph() if m not in ROOT_MODULES and m not in folders
             and not any(m.startswith(f + ".") for f in folders)]
    assert not loose, f"modules outside the layer folders: {loose}"

