"""The shape of the packages, read from the source with ``ast`` (nothing is imported): no import cycle among the
modules of ``hazard/`` and ``debrisflow/`` (imports inside functions count: a cycle there is a cycle of
dependence all the same), ``debrisflow`` never imports ``hazard``, each room of ``hazard/`` imports only from the
rooms before it (:data:`ROOMS`), no module of ``hazard/`` takes another's private name (``_x``), and none is
longer than :data:`MAX_LINES`."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
PACKAGES = ("hazard", "debrisflow")
#: The longest a module of hazard/ may be (lines).
MAX_LINES = 700
#: hazard's rooms (subpackages), each importing only from those before it (docs/code_map.md).
ROOMS = ("common", "scene", "inputs", "pipeline", "studies", "qgis")


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def _modules() -> dict[str, Path]:
    return {_module_name(p): p for pkg in PACKAGES for p in sorted((ROOT / pkg).rglob("*.py"))}


MODULES = _modules()


def _package_of(name: str) -> str:
    """The package a module's relative imports start from."""
    return name if MODULES[name].name == "__init__.py" else name.rpartition(".")[0]


def _resolve(name: str, node: ast.ImportFrom) -> str:
    if not node.level:
        return node.module or ""
    base = _package_of(name).split(".")
    base = base[:len(base) - node.level + 1]
    return ".".join(base + ([node.module] if node.module else []))


def _imports(name: str) -> list[tuple[str, list[str], int]]:
    """(imported module, names taken from it, line) for every import statement of module ``name``, at any depth;
    ``from pkg import sub`` counts as an import of ``pkg.sub`` where that is a module."""
    tree = ast.parse(MODULES[name].read_text(), filename=str(MODULES[name]))
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out.extend((a.name, [], node.lineno) for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            target = _resolve(name, node)
            plain = []
            for a in node.names:
                if f"{target}.{a.name}" in MODULES:
                    out.append((f"{target}.{a.name}", [], node.lineno))
                else:
                    plain.append(a.name)
            if plain:
                out.append((target, plain, node.lineno))
    return out


def _graph() -> dict[str, set[str]]:
    return {name: {t for t, _, _ in _imports(name) if t in MODULES and t != name} for name in MODULES}


def _cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan), each sorted."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in sorted(graph[v]):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                found.append(sorted(comp))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return found


def test_the_walk_sees_the_packages():
    graph = _graph()
    assert {"hazard", "hazard.cli", "hazard.studies.ensemble", "debrisflow"} <= set(graph)
    assert any(t.startswith("debrisflow") for t in graph["hazard.pipeline.run"])  # hazard uses the core
    # a cycle is found where there is one
    assert _cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]


def test_no_import_cycle():
    cycles = _cycles(_graph())
    assert not cycles, "import cycles: " + "; ".join(" <-> ".join(c) for c in cycles)


def test_debrisflow_never_imports_hazard():
    bad = [f"{name}:{line} imports {target}" for name in MODULES if name.split(".")[0] == "debrisflow"
           for target, _, line in _imports(name) if target.split(".")[0] == "hazard"]
    assert not bad, bad


def test_rooms_import_only_the_rooms_before_them():
    rooms = {p.name for p in (ROOT / "hazard").iterdir() if (p / "__init__.py").exists()}
    assert rooms == set(ROOMS), "a new room of hazard/: place it in ROOMS (and docs/code_map.md)"
    bad = []
    for name in MODULES:
        parts = name.split(".")
        if parts[0] != "hazard" or len(parts) < 3:
            continue
        for target, _, line in _imports(name):
            t = target.split(".")
            if t[0] == "hazard" and len(t) > 1 and t[1] in ROOMS and ROOMS.index(t[1]) > ROOMS.index(parts[1]):
                bad.append(f"{name}:{line} imports {target}")
    assert not bad, bad


def _private(name: str) -> bool:
    return name.startswith("_") and not (name.startswith("__") and name.endswith("__"))


def test_no_private_name_taken_across_modules():
    bad = []
    for name, path in MODULES.items():
        if not name.startswith("hazard"):
            continue
        for target, names, line in _imports(name):
            if target.split(".")[0] in PACKAGES and target != name:
                bad += [f"{name}:{line} takes {target}.{n}" for n in names if _private(n)]
        # and module._x through a module imported by name (`from . import ensemble as ens; ens._identity`)
        tree = ast.parse(path.read_text())
        aliases = {}
        for node in ast.walk(tree):
            if isinstance(node, ast.ImportFrom):
                target = _resolve(name, node)
                for a in node.names:
                    if f"{target}.{a.name}" in MODULES:
                        aliases[a.asname or a.name] = f"{target}.{a.name}"
            elif isinstance(node, ast.Import):
                for a in node.names:
                    if a.asname and a.name in MODULES:
                        aliases[a.asname] = a.name
        for node in ast.walk(tree):
            if (isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name) and node.value.id in aliases
                    and _private(node.attr)):
                bad.append(f"{name}:{node.lineno} takes {aliases[node.value.id]}.{node.attr}")
    assert not bad, bad


@pytest.mark.parametrize("name", sorted(n for n in MODULES if n.startswith("hazard")))
def test_module_length(name):
    lines = len(MODULES[name].read_text().splitlines())
    assert lines <= MAX_LINES, f"{MODULES[name].relative_to(ROOT)}: {lines} lines (at most {MAX_LINES}): split it"
