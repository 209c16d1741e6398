"""A sweep's output folder: one writer at a time, and --force never deletes what another
command or the user put there (issue 7)."""

from __future__ import annotations

import fcntl
import os
from pathlib import Path

import pytest

from tests.conftest import PAPER
from wsnsim.config import load_config
from wsnsim.outputs import OutputError
from wsnsim.sweep import run_sweep

QUICK = [
    "planner.schemes=[straight]",
    "mission.duration_s=40",
    "sweep.axes.sensors.data_bits=[1.0e6]",
]


def test_force_never_deletes_a_folder_wsnsim_did_not_write(tmp_path: Path) -> None:
    out = tmp_path / "thesis"
    out.mkdir()
    (out / "chapter1.tex").write_text("years of work")
    with pytest.raises(OutputError, match="not written by wsnsim"):
        run_sweep(load_config(PAPER, QUICK), out, force=True)
    assert (out / "chapter1.tex").read_text() == "years of work"
    assert sorted(p.name for p in out.iterdir()) == ["chapter1.tex"]


def test_a_second_writer_is_refused(tmp_path: Path) -> None:
    out = tmp_path / "sweep"
    lock = tmp_path / ".sweep.wsnsim-lock"
    fd = os.open(lock, os.O_RDWR | os.O_CREAT, 0o666)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)  # another run holding the folder
        with pytest.raises(OutputError, match="another wsnsim run is writing"):
            run_sweep(load_config(PAPER, QUICK), out)
    finally:
        os.close(fd)
    assert not out.exists()
