"""The import graph of the tree: no circle, and the arrows one way (HTTP → core, bench → core, never back).

Function-level imports count too: an import inside a function is an arrow all the same.
"""

from __future__ import annotations

import ast
from pathlib import Path

import networkx as nx

REPO = Path(__file__).resolve().parents[1]
PACKAGES = ("model", "service", "client", "bench")
# The HTTP and WebSocket layer: only the entry point may import it.
HTTP = {"service.app", "service.stream", "service.plan_routes", "service.__main__"}


def module_name(path: Path) -> str:
    name = ".".join(path.relative_to(REPO).with_suffix("").parts)
    return name.removesuffix(".__init__")


def import_graph() -> nx.DiGraph:
    files = {module_name(p): p for package in PACKAGES for p in (REPO / package).rglob("*.py")}
    graph = nx.DiGraph()
    graph.add_nodes_from(files)
    for name, path in files.items():
        for node in ast.walk(ast.parse(path.read_text(), filename=str(path))):
            if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
                targets = [node.module, *(f"{node.module}.{alias.name}" for alias in node.names)]
            elif isinstance(node, ast.Import):
                targets = [alias.name for alias in node.names]
            else:
                continue
            graph.add_edges_from((name, target) for target in targets if target in files and target != name)
    return graph


def test_the_import_graph_has_no_circle() -> None:
    graph = import_graph()
    assert graph.number_of_nodes() > 50  # the walk found the tree
    circles = [sorted(c) for c in nx.strongly_connected_components(graph) if len(c) > 1]
    assert not circles, f"import circles: {circles}"


def test_nothing_below_the_http_layer_imports_it() -> None:
    graph = import_graph()
    arrows = [(a, b) for a, b in graph.edges if b in HTTP and a not in HTTP]
    assert not arrows, f"arrows into the HTTP layer from below it: {arrows}"


def test_the_service_never_imports_training_code() -> None:
    graph = import_graph()
    training = {n for n in graph if n.startswith("model.") and n not in {"model.config", "model.orientation", "model.crop", "model.pets"}}
    upward = [(a, b) for a, b in graph.edges if a.startswith("service.") and b in training]
    assert not upward, f"the service imports training code (torch): {upward}"
