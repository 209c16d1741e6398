"""No import circle through the modules that write outputs, imports inside functions counted."""

from __future__ import annotations

import ast
from pathlib import Path

import wsnsim

PACKAGE = Path(wsnsim.__file__).parent
MINE = {"pipeline", "outputs", "sweep", "grid", "workers", "report", "progress", "cli"}


def _runtime_nodes(tree: ast.AST) -> list[ast.AST]:
    """Every node but those under `if TYPE_CHECKING:` (imports for annotations never run)."""
    skip = {
        id(n)
        for block in ast.walk(tree)
        if isinstance(block, ast.If) and ast.unparse(block.test) == "TYPE_CHECKING"
        for stmt in block.body
        for n in ast.walk(stmt)
    }
    return [n for n in ast.walk(tree) if id(n) not in skip]


def _imports() -> dict[str, set[str]]:
    modules = {
        ".".join(p.relative_to(PACKAGE.parent).with_suffix("").parts).removesuffix(".__init__"): p
        for p in PACKAGE.rglob("*.py")
    }

    def owner(name: str) -> str:
        while name not in modules and "." in name:
            name = name.rsplit(".", 1)[0]
        return name

    graph = {}
    for name, path in modules.items():
        deps = set()
        for node in _runtime_nodes(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom) and (node.module or "").startswith("wsnsim"):
                deps.add(owner(node.module))  # type: ignore[arg-type]
                deps |= {f"{node.module}.{a.name}" for a in node.names} & set(modules)
            elif isinstance(node, ast.Import):
                deps |= {owner(a.name) for a in node.names if a.name.startswith("wsnsim")}
        graph[name] = deps - {name}
    return graph


def test_no_import_circle_through_the_output_modules() -> None:
    graph = _imports()
    for start in (f"wsnsim.{m}" for m in MINE):
        reach, todo = set(), list(graph[start])
        while todo:
            module = todo.pop()
            if module not in reach:
                reach.add(module)
                todo += graph.get(module, ())
        assert start not in reach, f"{start} imports itself through {sorted(reach)}"
    assert "wsnsim.sweep" not in graph["wsnsim.report"]
