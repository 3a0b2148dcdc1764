"""The import graph of the tree: no circle, and the arrows one way between the rooms.

The service, top to bottom: serving (HTTP, WebSocket, wire schemas) and robots (ROS bags) at the
edges; foxglove (the live view) below both; frames (a frame's path: perceiver, scheduler, stream's
frames, networks) below those; config (the settings) below frames; perception, tracking and
planning below config; core at the bottom. Nothing imports serving but the entry points; training,
the benchmarks and the client keep to the arrows below. Function-level imports count too: an
import inside a function is an arrow all the same.
"""

from __future__ import annotations

import ast
from collections.abc import Iterator
from pathlib import Path

import networkx as nx

REPO = Path(__file__).resolve().parents[1]
# The card's folders are source roots: `facing.X.…` lives in `X/facing/X/` (pyproject.toml).
ROOTS = {f"facing.{name}": f"{name}/facing/{name}" for name in ("core", "model", "service", "client", "bench")}
# The HTTP and WebSocket layer: only the entry point may import it.
HTTP_PREFIXES = ("facing.service.serving.http", "facing.service.__main__", "facing.service.serving.stream")
GENERIC = {"core", "model", "service", "client", "bench"}
DOMAIN = {"facing.service.perception", "facing.service.tracking", "facing.service.planning", "facing.core"}
# Each room and the rooms it may import besides itself (facing.service's own docstring says why).
ROOMS: dict[str, set[str]] = {
    "facing.service.serving": {"facing.service.frames", "facing.service.foxglove", "facing.service.config", *DOMAIN},
    # ROS bags in and out run a stream's frames over a bag, and may show them on the Foxglove view.
    "facing.service.robots": {"facing.service.frames", "facing.service.foxglove", "facing.service.config", *DOMAIN},
    # The one label layout is the client's, so that its own package carries it (facing.client.labels).
    "facing.service.foxglove": {"facing.service.frames", "facing.service.config", "facing.client.labels", *DOMAIN},
    "facing.service.frames": {"facing.service.config", *DOMAIN},
    "facing.service.config": {"facing.service.perception", "facing.core"},
    "facing.service.perception": {"facing.core"},
    "facing.service.tracking": {"facing.core"},
    "facing.service.planning": {"facing.core"},
    "facing.model": {"facing.core"},
    # The benchmarks measure what is served, through the frame path and its rooms; servers they start
    # as processes (bench.serving), never by importing serving.
    "facing.bench": {
        "facing.service.robots",
        "facing.service.frames",
        "facing.service.config",
        *DOMAIN,
        "facing.model",
    },
    "facing.client": set(),
    "facing.core": set(),
}
# The service's entry points (python -m facing.service, the container's probe) start the serving room.
ENTRY_POINTS = {"facing.service", "facing.service.__main__", "facing.service.healthcheck"}
# What they read before serving: the settings, and the networks and views opened before the port is bound.
ENTRY_POINT_ROOMS = {"facing.service.serving", "facing.service.config", "facing.service.frames", "facing.service.foxglove", "facing.core"}


def module_files() -> dict[str, Path]:
    files = {}
    for root, folder in ROOTS.items():
        for path in (REPO / folder).rglob("*.py"):
            if "build" in path.relative_to(REPO).parts:  # pip's copy when a test installs the client
                continue
            name = ".".join((root, *path.relative_to(REPO / folder).with_suffix("").parts))
            files[name.removesuffix(".__init__")] = path
    return files


def imports_of(path: Path) -> Iterator[str]:
    for node in ast.walk(ast.parse(path.read_text(), filename=str(path))):
        if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            yield node.module
            yield from (f"{node.module}.{alias.name}" for alias in node.names)
        elif isinstance(node, ast.Import):
            yield from (alias.name for alias in node.names)


def import_graph() -> nx.DiGraph:
    files = module_files()
    graph = nx.DiGraph()
    graph.add_nodes_from(files)
    for name, path in files.items():
        graph.add_edges_from((name, target) for target in imports_of(path) if target in files and target != name)
    return graph


def is_http(name: str) -> bool:
    return any(name == prefix or name.startswith(prefix + ".") for prefix in HTTP_PREFIXES)


def test_the_import_graph_has_no_circle() -> None:
    graph = import_graph()
    assert graph.number_of_nodes() > 60 and graph.number_of_edges() > 100  # the walk found the tree
    circles = [sorted(c) for c in nx.strongly_connected_components(graph) if len(c) > 1]
    assert not circles, f"import circles: {circles}"


def test_nothing_below_the_http_layer_imports_it() -> None:
    graph = import_graph()
    assert any(is_http(n) for n in graph)
    arrows = [(a, b) for a, b in graph.edges if is_http(b) and not is_http(a)]
    assert not arrows, f"arrows into the HTTP layer from below it: {arrows}"


def test_the_core_imports_nothing_of_ours_and_no_torch() -> None:
    files = module_files()
    core = {n: p for n, p in files.items() if n.startswith("facing.core")}
    assert len(core) >= 6
    arrows = [
        (n, t)
        for n, p in core.items()
        for t in imports_of(p)
        if t.split(".")[0] == "torch" or t.startswith(("facing.service", "facing.model", "facing.client", "facing.bench"))
    ]
    assert not arrows, f"the core reaches out of itself: {arrows}"


def test_the_service_never_imports_training_code() -> None:
    graph = import_graph()
    upward = [(a, b) for a, b in graph.edges if a.startswith("facing.service") and b.startswith("facing.model")]
    assert not upward, f"the service imports training code (torch): {upward}"


def test_the_client_stands_alone() -> None:
    graph = import_graph()
    outward = [(a, b) for a, b in graph.edges if a.startswith("facing.client") and not b.startswith("facing.client")]
    assert not outward, f"the client imports the server side: {outward}"


def test_every_import_of_ours_is_namespaced() -> None:
    """A bare ``import service`` works from the repository root only, and would load a second copy."""
    sources = [*module_files().values(), *(REPO / "tests").rglob("*.py")]
    bare = [(str(p.relative_to(REPO)), t) for p in sources for t in imports_of(p) if t.split(".")[0] in GENERIC]
    assert not bare, f"imports without the facing root: {bare}"


def test_every_import_name_is_one_real_file_at_its_path() -> None:
    """No links and no second copy: the file of ``facing.X.y`` is ``X/facing/X/y.py``, as a reader
    (or a tool given the source roots) walks to it, and the namespace ``facing`` has no __init__."""
    files = module_files()
    assert all(not p.is_symlink() and p.resolve() == p for p in files.values())
    assert not (REPO / "facing").exists(), "a facing/ folder at the top would be a second path"
    for name, path in files.items():
        root, folder = next((r, f) for r, f in ROOTS.items() if name == r or name.startswith(r + "."))
        parts = name.removeprefix(root).strip(".").split(".") if name != root else []
        expected = REPO / folder / Path(*parts) if parts else REPO / folder
        assert path in {expected.with_suffix(".py"), expected / "__init__.py"}, (name, path)
    for folder in ROOTS.values():
        assert not (REPO / folder).parent.joinpath("__init__.py").exists(), f"{folder}: facing must stay a namespace"


def room_of(name: str) -> str | None:
    return next((room for room in sorted(ROOMS, key=len, reverse=True) if name == room or name.startswith(room + ".")), None)


def test_every_service_module_lives_in_a_room() -> None:
    homeless = [n for n in module_files() if n.startswith("facing.service") and n not in ENTRY_POINTS and room_of(n) is None]
    assert not homeless, f"modules of the service outside its rooms: {homeless}"


def test_the_arrows_between_rooms_run_one_way() -> None:
    graph = import_graph()
    wrong = []
    for a, b in graph.edges:
        source, target = room_of(a), room_of(b)
        if a in ENTRY_POINTS:
            if target not in ENTRY_POINT_ROOMS and b not in ENTRY_POINTS:
                wrong.append((a, b))
        elif source is not None and target != source and target not in ROOMS[source] and b not in ROOMS[source]:
            wrong.append((a, b))
    assert not wrong, f"arrows against the rooms' order: {wrong}"
    rooms_seen = {room_of(a) for a, b in graph.edges} | {room_of(b) for a, b in graph.edges}
    assert set(ROOMS) <= rooms_seen  # every room is in the graph, so the rule was tested on it


def test_nothing_but_the_entry_points_imports_serving() -> None:
    graph = import_graph()
    into = [(a, b) for a, b in graph.edges if room_of(b) == "facing.service.serving" and room_of(a) != "facing.service.serving"]
    assert not [(a, b) for a, b in into if a not in ENTRY_POINTS], into
    assert into  # the entry points do: the rule was tried on real arrows


def test_the_frame_path_takes_the_settings_groups_it_needs_not_the_whole_settings() -> None:
    files = module_files()
    frame_path = {n: p for n, p in files.items() if n.startswith("facing.service.frames")}
    assert {"facing.service.frames.perceiver", "facing.service.frames.stream", "facing.service.frames.scheduling"} <= set(frame_path)
    whole = [n for n, p in frame_path.items() if "facing.service.config.settings.Settings" in set(imports_of(p))]
    assert not whole, f"the frame path reads the whole Settings: {whole}"
    groups = {t for p in frame_path.values() for t in imports_of(p) if t.startswith("facing.service.config.settings.")}
    assert groups and all(t.endswith("Settings") for t in groups), groups


def service_lines() -> dict[str, int]:
    """Lines of the service's code by room, its page included (as a reader counts what a room holds)."""
    folder = REPO / ROOTS["facing.service"]
    lines: dict[str, int] = {}
    for path in folder.rglob("*"):
        if path.suffix in {".py", ".js", ".html", ".css"} and "build" not in path.relative_to(REPO).parts:
            parts = path.relative_to(folder).parts
            room = parts[0] if len(parts) > 1 else "(entry points)"
            lines[room] = lines.get(room, 0) + len(path.read_text().splitlines())
    return lines


def test_serving_holds_at_most_two_fifths_of_the_service() -> None:
    lines = service_lines()
    assert {"serving", "frames", "perception", "tracking", "planning", "robots", "foxglove", "config"} <= set(lines)
    share = lines["serving"] / sum(lines.values())
    assert share <= 0.40, f"serving is {share:.0%} of the service's lines: {lines}"


def test_the_stream_session_keeps_to_the_sockets_concerns() -> None:
    """Issue 34: the session reads and writes the socket; the frames' logic is the frame path's room."""
    path = module_files()["facing.service.serving.stream"]
    (session,) = [n for n in ast.parse(path.read_text()).body if isinstance(n, ast.ClassDef) and n.name == "StreamSession"]
    assert session.end_lineno is not None and session.end_lineno - session.lineno + 1 < 120
