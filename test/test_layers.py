"""The package's layers only point down, and no two modules import each other (docs/ARCHITECTURE.md).

Every ``import`` is read from the source (function-local imports included), so a layer violation
cannot hide behind a lazy import.
"""

from __future__ import annotations

import ast
from collections.abc import Iterator
from pathlib import Path

PKG = Path(__file__).resolve().parents[1] / "auv_sync_ros"

LEAVES = {"errors", "progress", "__main__", "__init__"}
"""Modules anyone may import (``__main__``/``__init__`` of the package import nothing of ours but the CLI)."""

ALLOWED: dict[str, set[str]] = {
    "core": set(),
    "interface": set(),
    "config": {"core"},
    "ros": {"core", "interface"},
    "bag": set(),
    "analysis": {"core", "interface", "bag"},
    "nodes": {"ros", "interface", "core", "bag"},
    "launch": {"ros", "interface", "core", "config"},
    "campaign": {"core", "config", "analysis"},
    "bench": {"core", "interface", "config", "ros", "bag", "analysis", "launch", "nodes", "campaign"},
    "commands": {"core", "interface", "config", "ros", "bag", "analysis", "launch", "bench", "nodes",
                 "campaign"},
    "cli": {"commands"},
}
"""Layer -> the layers it may import besides itself and the leaves."""


def _modules() -> Iterator[tuple[str, Path]]:
    for path in sorted(PKG.rglob("*.py")):
        rel = path.relative_to(PKG.parent).with_suffix("")
        parts = list(rel.parts)
        if parts[-1] == "__init__":
            parts.pop()
        yield ".".join(parts), path


def _imports(module: str, path: Path) -> set[str]:
    out: set[str] = set()
    is_pkg = path.name == "__init__.py"
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            out.update(a.name for a in node.names if a.name.split(".")[0] == "auv_sync_ros")
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = module.split(".")[: len(module.split(".")) - node.level + (1 if is_pkg else 0)]
                name = ".".join(base + ([node.module] if node.module else []))
            else:
                name = node.module or ""
            if name.split(".")[0] != "auv_sync_ros":
                continue
            out.add(name)
            # ``from auv_sync_ros.bag import reader`` imports the module auv_sync_ros.bag.reader
            for a in node.names:
                if (PKG.parent / name.replace(".", "/") / f"{a.name}.py").exists():
                    out.add(f"{name}.{a.name}")
    return out


def _layer(module: str) -> str:
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else "__init__"


GRAPH = {m: _imports(m, p) for m, p in _modules()}


def test_every_module_belongs_to_a_known_layer() -> None:
    unknown = {m for m in GRAPH if _layer(m) not in ALLOWED and _layer(m) not in LEAVES}
    assert not unknown, f"modules outside the layer table (add them to ALLOWED): {sorted(unknown)}"


def test_layers_only_point_down() -> None:
    bad = []
    for mod, deps in GRAPH.items():
        layer = _layer(mod)
        if layer in LEAVES and layer not in ALLOWED:
            allowed = {"cli"} if layer in {"__main__"} else set()
        else:
            allowed = ALLOWED.get(layer, set())
        for dep in deps:
            dl = _layer(dep)
            if dl == layer or dl in LEAVES or dl in allowed:
                continue
            bad.append(f"{mod} imports {dep} ({layer} -> {dl})")
    assert not bad, "imports against the layers:\n" + "\n".join(sorted(bad))


def test_no_import_cycles_between_modules() -> None:
    # A package's __init__ re-exporting its modules is not a cycle of theirs.
    graph = {
        m: {d for d in deps if d in GRAPH and d != m and not m.startswith(d + ".")}
        for m, deps in GRAPH.items()
    }
    cycles = []
    state: dict[str, int] = {}
    stack: list[str] = []

    def visit(m: str) -> None:
        state[m] = 1
        stack.append(m)
        for d in sorted(graph[m]):
            if state.get(d) == 1:
                cycles.append(" -> ".join([*stack[stack.index(d) :], d]))
            elif d not in state:
                visit(d)
        stack.pop()
        state[m] = 2

    for m in sorted(graph):
        if m not in state:
            visit(m)
    assert not cycles, "import cycles:\n" + "\n".join(cycles)


def test_the_core_imports_neither_rclpy_nor_yaml() -> None:
    bad = []
    for mod, path in _modules():
        if _layer(mod) != "core":
            continue
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            names = []
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and not node.level:
                names = [node.module or ""]
            bad += [f"{mod}: {n}" for n in names if n.split(".")[0] in {"rclpy", "yaml", "rcl_interfaces"}]
    assert not bad, bad
