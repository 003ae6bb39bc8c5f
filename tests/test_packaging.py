"""Packaging metadata and one-way imports (issue 10, item 15)."""

from __future__ import annotations

import ast
import tomllib
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


def test_packaging_metadata_is_current():
    meta = tomllib.loads((REPO / "pyproject.toml").read_text())
    assert meta["project"]["license"] == "Apache-2.0"  # an SPDX string, not the deprecated table
    assert "perception.data" in meta["tool"]["setuptools"]["packages"]
    assert meta["tool"]["setuptools"]["package-data"]["perception.data"] == ["*.npz"]
    assert any(r.startswith("setuptools>=77") for r in meta["build-system"]["requires"])
    assert list((REPO / "perception" / "data").glob("*.npz"))


def _import_graph() -> dict[str, set[str]]:
    """module -> the project modules it imports when run (function-level imports included,
    `if TYPE_CHECKING:` blocks and a module's own parent packages left out)."""
    files = {}
    for pkg in ("normbot", "knowledge", "perception", "dialogue", "agent"):
        for p in (REPO / pkg).rglob("*.py"):
            parts = list(p.relative_to(REPO).with_suffix("").parts)
            files[".".join(parts[:-1] if parts[-1] == "__init__" else parts)] = p
    graph = {}
    for name, path in files.items():
        base = name.split(".") if path.name == "__init__.py" else name.split(".")[:-1]
        found: set[str] = set()

        def walk(node):
            for child in ast.iter_child_nodes(node):
                if isinstance(child, ast.If) and "TYPE_CHECKING" in ast.unparse(child.test):
                    for c in child.orelse:
                        walk(c)
                    continue
                if isinstance(child, ast.Import):
                    found.update(a.name for a in child.names)
                elif isinstance(child, ast.ImportFrom):
                    mod = ".".join(base[: len(base) - child.level + 1] + [child.module or ""]).strip(".") \
                        if child.level else child.module
                    found.add(mod)
                    found.update(f"{mod}.{a.name}" for a in child.names)
                walk(child)

        walk(ast.parse(path.read_text()))
        parents = {".".join(name.split(".")[:k]) for k in range(1, name.count(".") + 1)}
        graph[name] = {m for m in found if m in files and m != name and m not in parents}
    return graph


def test_imports_run_one_way():
    graph = _import_graph()
    assert "knowledge.kb" not in graph["knowledge.store"]  # store takes the KB's class as an argument
    assert "agent.commands.sim_pepper" not in graph["agent.robots.naoqi_sim"]

    reach = {}
    for start in graph:
        seen, todo = set(), [start]
        while todo:
            for m in graph[todo.pop()] - seen:
                seen.add(m)
                todo.append(m)
        reach[start] = seen
    assert [(a, b) for a in graph for b in graph[a] if a in reach[b]] == []  # no module reaches itself
