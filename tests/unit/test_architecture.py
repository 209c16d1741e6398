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
