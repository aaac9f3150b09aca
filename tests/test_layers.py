"""The package's import graph: no import cycle between modules, and no arrow up a layer.

Every module of ``dynamics``, ``ocp`` and ``problems`` is parsed with ``ast`` (nothing is
imported) and every import of these packages, at module level or inside a function, is an
arrow from the importing module to the imported one. Layers, bottom to top:

    dynamics < ocp < problems.common < problems.mocap (with mocap.formats, keypoints)
        < {problems.contact, problems.gaits} < {problems.smooth, problems.track}
        < entry points (problems/*.py, problems/*/__main__.py)

An arrow may point down a layer or stay inside its own room (e.g. problems.contact.fit ->
problems.contact.data); rooms on the same layer do not import each other, and of the
layer below them problems.smooth may use only contact (and mocap, common, ... further
down) and problems.track only gaits and contact. bench/ and tests/ may import anything
and are not checked. A new room under problems/ must be given a layer here.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("dynamics", "ocp", "problems")
ENTRY = "entry point"
ROOMS = {  # room -> layer
    "dynamics": 0,
    "ocp": 1,
    "problems": 2,  # the package's own __init__
    "problems.common": 2,
    "problems.mocap": 3,
    "problems.contact": 4,
    "problems.gaits": 4,
    "problems.smooth": 5,
    "problems.track": 5,
    "problems.batch": 5,  # runs the task CLIs over many clips, by module name (no static import)
    ENTRY: 6,
}
ALLOWED_FROM_BELOW = {  # a room on layer 5 may import only these rooms of layer 4
    "problems.smooth": {"problems.contact"},
    "problems.track": {"problems.gaits", "problems.contact"},
}


def module_files() -> dict[str, Path]:
    """Dotted module name -> file, for every .py file of the packages."""
    out = {}
    for package in PACKAGES:
        for path in sorted((ROOT / package).rglob("*.py")):
            parts = list(path.relative_to(ROOT).with_suffix("").parts)
            if parts[-1] == "__init__":
                parts = parts[:-1]
            out[".".join(parts)] = path
    return out


def is_package(name: str, modules: dict[str, Path]) -> bool:
    return modules[name].name == "__init__.py"


def imports_of(name: str, modules: dict[str, Path]) -> set[str]:
    """The modules of the packages that ``name`` imports (resolved to module names)."""
    tree = ast.parse(modules[name].read_text(), filename=str(modules[name]))
    package = name if is_package(name, modules) else name.rpartition(".")[0]
    targets = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for alias in node.names:
                targets.add(_deepest(alias.name, modules))
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[: len(base) - node.level + 1]
                source = ".".join(base + ([node.module] if node.module else []))
            else:
                source = node.module or ""
            for alias in node.names:
                candidate = f"{source}.{alias.name}"
                targets.add(candidate if candidate in modules else _deepest(source, modules))
    targets.discard(None)
    targets.discard(name)
    return targets


def _deepest(dotted: str, modules: dict[str, Path]) -> str | None:
    """The longest prefix of ``dotted`` that is one of our modules (None: not ours)."""
    parts = dotted.split(".")
    for k in range(len(parts), 0, -1):
        prefix = ".".join(parts[:k])
        if prefix in modules:
            return prefix
    return None


def room(name: str, modules: dict[str, Path]) -> str:
    """The room of a module: its top package for dynamics and ocp, its subpackage of
    problems (``problems.mocap.formats.trc`` -> ``problems.mocap``), or the entry points."""
    parts = name.split(".")
    if parts[0] != "problems" or len(parts) == 1:
        return parts[0]
    if parts[-1] == "__main__" or (len(parts) == 2 and not is_package(name, modules)):
        return ENTRY
    return ".".join(parts[:2])


@pytest.fixture(scope="module")
def graph() -> tuple[dict[str, Path], dict[str, set[str]]]:
    modules = module_files()
    return modules, {name: imports_of(name, modules) for name in modules}


def test_every_room_has_a_layer(graph):
    modules, _ = graph
    unknown = sorted({room(m, modules) for m in modules} - set(ROOMS))
    assert not unknown, f"rooms without a layer (add them to ROOMS in {Path(__file__).name}): {unknown}"


def test_no_arrow_points_up_a_layer(graph):
    modules, edges = graph
    bad = []
    for source, targets in edges.items():
        a = room(source, modules)
        if a not in ROOMS:
            continue
        for target in sorted(targets):
            b = room(target, modules)
            if a == b and a != ENTRY:
                continue
            below = ROOMS.get(b, -1) < ROOMS[a]
            if below and ROOMS[a] - ROOMS.get(b, -1) == 1 and a in ALLOWED_FROM_BELOW:
                below = b in ALLOWED_FROM_BELOW[a]
            if not below:
                bad.append(f"{source} ({a}) -> {target} ({b})")
    assert not bad, "imports against the layers:\n  " + "\n  ".join(bad)


def test_no_import_cycle_between_modules(graph):
    """Strongly connected components of the import graph (Tarjan) must be single modules."""
    _, edges = graph
    index, low, on_stack, stack, cycles = {}, {}, set(), [], []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in sorted(edges.get(v, ())):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                cycles.append(" <-> ".join(sorted(component)))

    for v in sorted(edges):
        if v not in index:
            visit(v)
    assert not cycles, "import cycles:\n  " + "\n  ".join(cycles)


def test_the_checker_sees_what_it_should():
    """The graph reader on a few known arrows (guards against a checker that sees nothing)."""
    modules = module_files()
    assert "problems.contact.fit" in imports_of("problems.contact.estimation", modules)
    assert "dynamics.quaternion" in imports_of("dynamics.body3d.model", modules)
    assert room("problems.contact.__main__", modules) == ENTRY
    assert room("problems.cyclic_gaits", modules) == ENTRY
    assert room("problems.mocap.formats", modules) == "problems.mocap"
    assert room("dynamics.body3d.model", modules) == "dynamics"
