"""`wsnsim sweep --workers 2` as a real process: started from a folder holding a `wsnsim/`
directory, and killed (SIGTERM, SIGKILL) midway: no worker outlives it, nothing writes
into the folder afterwards, no scratch folder is left behind."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from tests.conftest import PAPER

WSNSIM = Path(sys.executable).parent / "wsnsim"
pytestmark = pytest.mark.skipif(
    not WSNSIM.exists() or not sys.platform.startswith("linux"),
    reason="needs the wsnsim console script and /proc",
)


def _ppid(pid: int) -> int | None:
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return None
    state, ppid = stat.rsplit(")", 1)[1].split()[:2]
    return None if state == "Z" else int(ppid)


def descendants(root: int) -> set[int]:
    """Live (non-zombie) processes below `root`."""
    parents = {int(p.name): _ppid(int(p.name)) for p in Path("/proc").iterdir() if p.name.isdigit()}
    found, frontier = set(), {root}
    while frontier:
        frontier = {pid for pid, ppid in parents.items() if ppid in frontier} - found
        found |= frontier
    return found


def alive(pids: set[int]) -> set[int]:
    return {pid for pid in pids if _ppid(pid) is not None}


def tree(folder: Path) -> dict[str, int]:
    return {str(p.relative_to(folder)): p.stat().st_mtime_ns for p in folder.rglob("*")}


@pytest.fixture
def workdir(tmp_path: Path) -> Path:
    """A checkout's parent: a `wsnsim/` directory that shadows the package if on sys.path."""
    (tmp_path / "wsnsim" / "wsnsim").mkdir(parents=True)
    (tmp_path / "scratch").mkdir()
    return tmp_path


def sweep(workdir: Path, *overrides: str) -> subprocess.Popen:
    args = [str(WSNSIM), "sweep", str(PAPER), "--out", "out", "--workers", "2"]
    for override in overrides:
        args += ["--set", override]
    env = os.environ | {"TMPDIR": str(workdir / "scratch")}
    env.pop("PYTHONPATH", None)
    return subprocess.Popen(
        args, cwd=workdir, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )


def test_workers_start_whatever_the_current_directory(workdir: Path) -> None:
    child = sweep(
        workdir,
        "planner.schemes=[static]",
        "sweep.axes.sensors.data_bits=[1.0e6, 2.0e6, 3.0e6, 4.0e6]",
    )
    _, err = child.communicate(timeout=300)
    assert child.returncode == 0, err
    assert "BrokenProcessPool" not in err
    assert len(list((workdir / "out" / "cells").iterdir())) == 4
    assert list((workdir / "scratch").iterdir()) == []
    assert not alive(descendants(child.pid))


FORKSERVER = """
import sys
import wsnsim.sweep as sweep
from wsnsim.config import load_config
sweep.START_METHOD = "forkserver"
config = load_config(sys.argv[1], ["planner.schemes=[static]",
                                   "sweep.axes.sensors.data_bits=[1.0e6, 2.0e6, 3.0e6, 4.0e6]"])
sweep.run_sweep(config, "out", workers=2)
"""


@pytest.mark.skipif(sys.version_info < (3, 11), reason="the forkserver is used from 3.11 on")
def test_forkserver_workers_start_whatever_the_current_directory(workdir: Path) -> None:
    """The start method used when fork is unsafe (this process runs threads)."""
    env = os.environ | {"TMPDIR": str(workdir / "scratch")}
    env.pop("PYTHONPATH", None)
    done = subprocess.run(
        [sys.executable, "-P", "-c", FORKSERVER, str(PAPER)],
        cwd=workdir, env=env, capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    assert len(list((workdir / "out" / "cells").glob("*/cell.parquet"))) == 4
    assert list((workdir / "scratch").glob("wsnsim-cell-*")) == []


@pytest.mark.slow
@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGKILL], ids=["SIGTERM", "SIGKILL"])
def test_killed_sweep_leaves_no_worker_and_no_writer(workdir: Path, sig: int) -> None:
    child = sweep(workdir, "sweep.axes.sensors.data_bits={start: 1.0e6, stop: 20.0e6, num: 20}")
    try:
        deadline = time.monotonic() + 240
        workers: set[int] = set()
        while len(workers) < 2:  # the two workers (and a forkserver, if one is used)
            assert child.poll() is None, child.communicate()[1]
            assert time.monotonic() < deadline, "the workers never started"
            workers = descendants(child.pid)
            time.sleep(0.05)
        time.sleep(0.5)  # well inside their first cells
        workers |= descendants(child.pid)
        child.send_signal(sig)
        child.wait(timeout=30)
    finally:
        child.kill()
        child.communicate()
    deadline = time.monotonic() + 20
    while alive(workers) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert not alive(workers), "worker processes outlived the sweep"
    out = workdir / "out"
    before = tree(out)
    time.sleep(1.0)
    assert tree(out) == before  # nothing writes into the folder any more
    # workers removed their scratch (multiprocessing's own pymp-* of a killed parent may stay)
    assert list((workdir / "scratch").glob("wsnsim-cell-*")) == []
