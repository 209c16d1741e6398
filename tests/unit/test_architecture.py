"""The two halves stay apart: the planner never imports SimPy, the simulator never cvxpy."""

from __future__ import annotations

import subprocess
import sys

import pytest


@pytest.mark.parametrize(
    ("module", "forbidden"),
    [("wsnsim.planning", "simpy"), ("wsnsim.pipeline", "simpy"), ("wsnsim.sim", "cvxpy")],
)
def test_import_boundaries(module: str, forbidden: str) -> None:
    code = f"import sys, {module}; print({forbidden!r} in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


def test_commands_import_only_what_they_need(tmp_path) -> None:
    # the paper's plan goes to HiGHS and Clarabel directly: no cvxpy, no scipy.stats or
    # scipy.optimize; a config error needs neither numpy nor the planner
    probe = (
        "import sys, runpy\n"
        "sys.argv = ['wsnsim', *sys.argv[1:]]\n"
        "try:\n"
        "    runpy.run_module('wsnsim.cli', run_name='__main__')\n"
        "except SystemExit:\n"
        "    pass\n"
        "heavy = ['cvxpy', 'scipy.stats', 'scipy.optimize', 'numpy', 'wsnsim.planning']\n"
        "print('loaded:', *(m for m in heavy if m in sys.modules), file=sys.stderr)\n"
    )
    paper = "configs/paper.yaml"

    def loaded(*args: str) -> set[str]:
        out = subprocess.run(
            [sys.executable, "-c", probe, *args], capture_output=True, text=True, check=False
        )
        return set(out.stderr.strip().splitlines()[-1].split()[1:])

    assert loaded("plan", paper, "--out", str(tmp_path / "p"), "-q") == {
        "numpy",
        "wsnsim.planning",
    }
    bad = loaded("plan", paper, "--out", str(tmp_path / "bad"), "--set", "uav.altitude_m=-1")
    assert bad == set()


def test_planner_functions_and_modules_stay_short() -> None:
    import ast
    from pathlib import Path

    root = Path(__file__).resolve().parents[2] / "wsnsim" / "planning"
    for path in sorted(root.glob("*.py")):
        text = path.read_text()
        assert text.count("\n") <= 600, f"{path.name}: over 600 lines"
        for node in ast.walk(ast.parse(text)):
            if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
                length = (node.end_lineno or node.lineno) - node.lineno + 1
                assert length <= 80, f"{path.name}: {node.name} has {length} lines"


def test_the_trajectory_step_has_one_entry_point() -> None:
    # the backends of (P4) are chosen in planning/step.py alone
    from pathlib import Path

    root = Path(__file__).resolve().parents[2] / "wsnsim"
    callers = {
        path.relative_to(root).as_posix()
        for path in root.rglob("*.py")
        for backend in ("fast.sca_step", "budgeted.sca_step")
        if backend + "(" in path.read_text()
    }
    assert callers == {"planning/step.py"}
