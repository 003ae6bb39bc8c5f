"""Draw docs/images/architecture.png: normbot's packages, the imports between them and the
Protocols each package offers the others, read from the code itself (so the picture cannot
drift from it).

Every `import` and `from ... import` in a package's modules (module level or inside a function)
that names another of normbot's packages is an edge, counted; the Protocols are the classes
deriving from `typing.Protocol` in each package; the registries are its module-level
`NAME: dict[str, ...] = {...}` tables of plug-ins by name.

Run: python docs/architecture_diagram.py [--out docs/images/architecture.png]
"""

from __future__ import annotations

import argparse
import ast
import sys
from collections import Counter
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("agent", "dialogue", "perception", "knowledge", "normbot")
#: where each package sits in the picture (x, y): the agent on top, the ground floor below
PLACE = {"agent": (0.5, 0.9), "dialogue": (0.17, 0.62), "perception": (0.83, 0.62), "knowledge": (0.32, 0.32),
         "normbot": (0.68, 0.08)}


def _modules(package: str) -> list[Path]:
    return sorted(p for p in (ROOT / package).rglob("*.py") if "__pycache__" not in p.parts)


def _imported(tree: ast.AST, package: str, module: Path) -> list[str]:
    """The normbot packages an AST's imports name (relative imports resolve inside `package`)."""
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out += [a.name.split(".")[0] for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:  # relative: inside this package unless it climbs out of it
                depth = len(module.relative_to(ROOT / package).parts) - 1
                out.append(package if node.level <= depth + 1 else (node.module or "").split(".")[0])
            elif node.module:
                out.append(node.module.split(".")[0])
    return [name for name in out if name in PACKAGES]


def import_graph() -> Counter[tuple[str, str]]:
    """(importing package, imported package) -> number of import statements, other packages only."""
    edges: Counter[tuple[str, str]] = Counter()
    for package in PACKAGES:
        for module in _modules(package):
            tree = ast.parse(module.read_text(encoding="utf-8"), filename=str(module))
            for name in _imported(tree, package, module):
                if name != package:
                    edges[(package, name)] += 1
    return edges


def protocols() -> dict[str, list[str]]:
    """package -> the Protocol classes its modules define."""
    found: dict[str, list[str]] = {p: [] for p in PACKAGES}
    for package in PACKAGES:
        for module in _modules(package):
            tree = ast.parse(module.read_text(encoding="utf-8"), filename=str(module))
            for node in ast.walk(tree):
                if isinstance(node, ast.ClassDef) and any(
                        (isinstance(b, ast.Name) and b.id == "Protocol")
                        or (isinstance(b, ast.Attribute) and b.attr == "Protocol") for b in node.bases):
                    found[package].append(node.name)
    return {p: sorted(set(v)) for p, v in found.items()}


def registries() -> dict[str, list[str]]:
    """package -> its registries: the module-level dicts from a name to a class or a factory
    (every value a name or a call, not data), spelt in capitals and declared `dict[str, ...]`
    (`ROBOTS: dict[str, Callable[..., Robot]] = {"sim": _sim, ...}`),
    the tables a plug-in is added to (docs/architecture.md, "How to add ...")."""
    found: dict[str, list[str]] = {p: [] for p in PACKAGES}
    for package in PACKAGES:
        for module in _modules(package):
            tree = ast.parse(module.read_text(encoding="utf-8"), filename=str(module))
            for node in tree.body:
                if (isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name)
                        and node.target.id.isupper() and isinstance(node.value, ast.Dict)
                        and isinstance(node.annotation, ast.Subscript)
                        and isinstance(node.annotation.value, ast.Name) and node.annotation.value.id == "dict"
                        and isinstance(node.annotation.slice, ast.Tuple)
                        and isinstance(node.annotation.slice.elts[0], ast.Name)
                        and node.annotation.slice.elts[0].id == "str"
                        and node.value.values
                        and all(isinstance(v, (ast.Name, ast.Attribute, ast.Call)) for v in node.value.values)):
                    found[package].append(node.target.id)
    return {p: sorted(set(v)) for p, v in found.items()}


def draw(out: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    edges, protos, tables = import_graph(), protocols(), registries()
    fig, ax = plt.subplots(figsize=(11, 7.5))
    ax.set_xlim(0, 1)
    ax.set_ylim(0, 1)
    ax.axis("off")
    boxes = {}
    for package, (x, y) in PLACE.items():
        names = protos[package]
        lines = [f"{package}/"] + [", ".join(names[i:i + 3]) for i in range(0, len(names), 3)]
        if tables[package]:
            lines.append("registries: " + ", ".join(tables[package]))
        boxes[package] = ax.text(x, y, "\n".join(lines), ha="center", va="center", fontsize=8.5, zorder=3,
                                 bbox=dict(boxstyle="round,pad=0.5", fc="#eef3f9", ec="#2d4a6b", lw=1.2))
    for (src, dst), n in sorted(edges.items()):
        (x0, y0), (x1, y1) = PLACE[src], PLACE[dst]
        ax.annotate("", xy=(x1, y1), xytext=(x0, y0),  # from box edge to box edge
                    arrowprops=dict(arrowstyle="-|>", color="#5b6b7f", lw=0.8 + 0.04 * min(n, 60), shrinkA=3,
                                    shrinkB=3, patchA=boxes[src].get_bbox_patch(),
                                    patchB=boxes[dst].get_bbox_patch()))
        ax.text(x0 + 0.45 * (x1 - x0), y0 + 0.45 * (y1 - y0), str(n), fontsize=8, color="#5b6b7f", ha="center",
                bbox=dict(boxstyle="round,pad=0.15", fc="white", ec="none"))
    ax.set_title("normbot: packages, imports between them (counted), the Protocols and the registries each defines\n"
                 "(drawn from the code by docs/architecture_diagram.py)", fontsize=10)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110, bbox_inches="tight")
    plt.close(fig)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=ROOT / "docs" / "images" / "architecture.png")
    args = ap.parse_args()
    draw(args.out)
    edges = import_graph()
    for (src, dst), n in sorted(edges.items()):
        print(f"{src} -> {dst}: {n} imports")
    for package, names in registries().items():
        if names:
            print(f"{package} registries: {', '.join(names)}")
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
