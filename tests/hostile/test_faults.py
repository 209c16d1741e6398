"""Fault tests: kill -9 and SIGTERM during `wsnsim run`, concurrent writers of one folder."""

from __future__ import annotations

import hashlib
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from tests.conftest import PAPER
from wsnsim.cli import main

FAST = ["--set", "planner.schemes=[static]", "--set", "mission.duration_s=40"]
LONG = [*FAST, "--set", "simulation.missions=1000000", "--set", "simulation.until=null"]


def _hashes(root: Path) -> dict[str, str]:
    return {
        p.relative_to(root).as_posix(): hashlib.sha256(p.read_bytes()).hexdigest()
        for p in sorted(root.rglob("*"))
        if p.is_file()
    }


def _start(out: Path, *extra: str) -> subprocess.Popen:
    cmd = [sys.executable, "-m", "wsnsim.cli", "run", str(PAPER), "--out", str(out), *extra]
    return subprocess.Popen(
        cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, start_new_session=True
    )


def _wait_for(path_glob: Path, proc: subprocess.Popen, timeout_s: float = 60) -> None:
    """Wait until the run is inside its staging folder (the folder exists)."""
    end = time.monotonic() + timeout_s
    while not list(path_glob.parent.glob(path_glob.name)):
        assert proc.poll() is None, proc.stderr.read().decode()
        assert time.monotonic() < end, "the run never started staging"
        time.sleep(0.05)
    time.sleep(1.0)  # well inside planning or simulating


def _group_gone(pgid: int) -> bool:
    try:
        os.killpg(pgid, 0)
    except ProcessLookupError:
        return True
    return False


@pytest.fixture
def previous(tmp_path) -> tuple[Path, dict[str, str]]:
    out = tmp_path / "o"
    assert (
        main(["run", str(PAPER), "--out", str(out), *FAST, "--set", "simulation.missions=2"]) == 0
    )
    return out, _hashes(out)


@pytest.mark.slow
@pytest.mark.parametrize("sig", [signal.SIGKILL, signal.SIGTERM])
def test_killed_run_keeps_the_previous_result(tmp_path, previous, sig) -> None:
    out, before = previous
    proc = _start(out, *LONG, "--force")
    _wait_for(tmp_path / ".o.staging-*", proc)
    os.killpg(proc.pid, sig)
    code = proc.wait(timeout=30)
    err = proc.stderr.read().decode()
    assert _hashes(out) == before  # previous result intact
    deadline = time.monotonic() + 10
    while not _group_gone(proc.pid) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert _group_gone(proc.pid), "a process of the run outlived it"
    if sig == signal.SIGTERM:
        assert code == 128 + signal.SIGTERM and "Traceback" not in err, err
        assert "interrupted (SIGTERM)" in err
        assert sorted(p.name for p in tmp_path.iterdir()) == ["o"]  # cleaned up at once
    else:
        assert code == -signal.SIGKILL
        assert list(tmp_path.glob(".o.staging-*"))  # kill -9 cannot clean up ...
    # ... the next run recognises and removes the stale staging and the lock
    assert main(["run", str(PAPER), "--out", str(out), *FAST, "--set", "seed=3", "--force"]) == 0
    assert sorted(p.name for p in tmp_path.iterdir()) == ["o"]


@pytest.mark.slow
def test_a_second_writer_is_refused(tmp_path, capsys) -> None:
    out = tmp_path / "o"
    proc = _start(out, *LONG)
    try:
        _wait_for(tmp_path / ".o.staging-*", proc)
        other = ["run", str(PAPER), "--out", str(out), *FAST, "--set", "seed=9", "--force"]
        assert main(other) == 2
        err = capsys.readouterr().err
        assert f"another wsnsim run is writing this folder (pid {proc.pid} on" in err
        assert err.count("\n") == 1
    finally:
        os.killpg(proc.pid, signal.SIGTERM)
        proc.wait(timeout=30)
    assert not out.exists()
