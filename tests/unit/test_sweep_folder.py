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


SWEEP = ["--set", "planner.schemes=[static]", "--set", "mission.duration_s=40",
         "--set", "sweep.axes={sensors.data_bits: [1.0e6, 2.0e6]}"]  # fmt: skip


@pytest.mark.parametrize("address", ["bogus://x", "tcp://127.0.0.1:9"])
def test_a_bad_or_unreachable_scheduler_is_one_line_and_leaves_nothing(
    tmp_path: Path, capsys, address: str
) -> None:
    from wsnsim.cli import main

    out = tmp_path / "runs" / "sw"
    args = ["sweep", str(PAPER), "--out", str(out), *SWEEP, "--scheduler", address]
    assert main(args) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith(f"wsnsim: error: --scheduler {address}:")
    assert list(tmp_path.iterdir()) == []


def test_a_sweep_failing_before_its_first_cell_leaves_no_folder(
    tmp_path: Path, monkeypatch
) -> None:
    import wsnsim.sweep as sweep_mod

    def interrupted(*args: object, **kwargs: object) -> None:
        raise KeyboardInterrupt

    monkeypatch.setattr(sweep_mod, "make_plans", interrupted)
    with pytest.raises(KeyboardInterrupt):
        run_sweep(load_config(PAPER, QUICK), tmp_path / "sw")
    assert list(tmp_path.iterdir()) == []


def test_workers_are_capped_at_the_cells_and_refused_beyond_the_cores(
    tmp_path: Path, monkeypatch, capsys
) -> None:
    import wsnsim.sweep as sweep_mod
    from wsnsim.cli import main

    started = []

    class Pool(sweep_mod.ProcessPoolExecutor):
        def __init__(self, max_workers: int, **kwargs: object) -> None:
            started.append(max_workers)
            super().__init__(max_workers, **kwargs)

    monkeypatch.setattr(sweep_mod, "ProcessPoolExecutor", Pool)
    out = tmp_path / "sw"
    assert main(["sweep", str(PAPER), "--out", str(out), *SWEEP, "--workers", "8", "-q"]) == 0
    assert started == [2]  # two cells: two workers, not eight
    too_many = str(sweep_mod.max_workers() + 1)
    assert main(["sweep", str(PAPER), "--out", str(out), *SWEEP, "--workers", too_many]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "per CPU core" in err
    assert main(["sweep", "--help"]) == 0
    assert "4 per CPU core" in " ".join(capsys.readouterr().out.split())


def test_the_manifests_record_the_command_line(tmp_path: Path) -> None:
    from wsnsim.cli import main
    from wsnsim.outputs import read_manifest

    out = tmp_path / "sw"
    args = ["sweep", str(PAPER), "--out", str(out), *SWEEP, "-q"]
    assert main(args) == 0
    assert read_manifest(out)["argv"] == ["wsnsim", *args]
    cell = next(p for p in (out / "cells").iterdir() if p.is_dir())
    assert read_manifest(cell)["argv"] == ["wsnsim", *args]
    assert sorted(read_manifest(out)["files"]) == [
        "sweep.csv", "sweep.parquet", "theta_data_bits.csv", "theta_data_bits.png",
    ]  # fmt: skip


def _as_previous_release(out: Path) -> None:
    """Drop the manifest's file list, as sweeps before it was written left it."""
    import json

    record = json.loads((out / "manifest.json").read_text())
    del record["files"]
    (out / "manifest.json").write_text(json.dumps(record))


def test_a_sweep_folder_of_the_previous_release_resumes_and_is_replaced(tmp_path: Path) -> None:
    out = tmp_path / "old"
    config = load_config(PAPER, QUICK)
    run_sweep(config, out)
    tops = sorted(p.name for p in out.iterdir() if p.is_file())
    _as_previous_release(out)
    run_sweep(config, out)  # same config: its cells reused, its tables and figures replaced
    assert sorted(p.name for p in out.iterdir() if p.is_file()) == tops
    _as_previous_release(out)
    other = load_config(PAPER, [*QUICK, "mission.duration_s=50"])
    run_sweep(other, out, force=True)
    assert sorted(p.name for p in out.iterdir() if p.is_file()) == tops


def test_a_foreign_file_where_the_sweep_writes_is_refused_before_computing(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    import wsnsim.sweep as sweep

    out = tmp_path / "s"
    config = load_config(PAPER, QUICK)
    run_sweep(config, out)
    import json

    record = json.loads((out / "manifest.json").read_text())
    record["files"].remove("sweep.csv")  # a file of the user's at a name the sweep writes
    (out / "manifest.json").write_text(json.dumps(record))
    (out / "sweep.csv").write_text("mine")
    planned = []
    monkeypatch.setattr(sweep, "make_plans", lambda *a, **k: planned.append(1) or [])
    other = load_config(PAPER, [*QUICK, "mission.duration_s=50"])
    with pytest.raises(OutputError, match=r"sweep\.csv there was not written by wsnsim"):
        run_sweep(other, out, force=True)
    assert planned == [] and (out / "sweep.csv").read_text() == "mine"
