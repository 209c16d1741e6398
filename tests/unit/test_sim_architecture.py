"""The simulator reads a World, never the config: no module of wsnsim.sim imports
wsnsim.config (or wsnsim.scenario, whose Scenario carries the config) or mentions Config."""

from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest

import wsnsim.sim

SIM_MODULES = sorted(Path(wsnsim.sim.__file__).parent.glob("*.py"))
FORBIDDEN = ("wsnsim.config", "wsnsim.scenario")


def _imports(tree: ast.AST) -> set[str]:
    out = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom) and node.module:
            out.add(node.module)
            out |= {f"{node.module}.{a.name}" for a in node.names}
    return out


def test_every_sim_module_is_checked():
    assert {p.name for p in SIM_MODULES} >= {"engine.py", "node.py", "world.py", "uav.py"}


@pytest.mark.parametrize("path", SIM_MODULES, ids=lambda p: p.name)
def test_sim_module_does_not_read_the_config(path: Path):
    source = path.read_text()
    tree = ast.parse(source)
    bad = {m for m in _imports(tree) if m.startswith(FORBIDDEN)}
    assert not bad, f"{path.name} imports {sorted(bad)}"
    assert not re.search(r"\bConfig\b", source), f"{path.name} mentions Config"
    reads = [
        n.lineno for n in ast.walk(tree) if isinstance(n, ast.Attribute) and n.attr == "config"
    ]
    assert not reads, f"{path.name} reads a .config attribute at lines {reads}"


@pytest.mark.parametrize(
    "probe",
    ["from wsnsim.config import Config", "import wsnsim.scenario", "from wsnsim import config"],
)
def test_the_check_catches_a_config_import(probe: str):
    assert {m for m in _imports(ast.parse(probe)) if m.startswith(FORBIDDEN)}
