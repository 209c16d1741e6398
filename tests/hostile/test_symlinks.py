"""Output folders and symbolic links: wsnsim never writes or deletes through a link, never
deletes what its manifests do not list, and refuses before computing anything."""

from __future__ import annotations

import json
import os
from pathlib import Path

import pytest

from tests.conftest import PAPER
from wsnsim.cli import main

PLAN = ["--set", "planner.schemes=[static]", "--set", "mission.duration_s=40"]
RUN = [*PLAN, "--set", "simulation.missions=2", "--set", "simulation.until=null"]
GRID = "sweep.axes={sensors.data_bits: [1.0e6, 2.0e6]}"
OTHER_GRID = "sweep.axes={sensors.data_bits: [3.0e6, 4.0e6]}"


def snapshot(root: Path) -> dict[str, str]:
    """Every file's content and every link's target under `root`, no link followed."""
    seen = {}
    for folder, dirs, files in os.walk(root):
        for name in dirs + files:
            path = Path(folder, name)
            key = path.relative_to(root).as_posix()
            if path.is_symlink():
                seen[key] = "-> " + os.readlink(path)
            elif path.is_file():
                seen[key] = path.read_bytes().hex()
            else:
                seen[key] = "dir"
    return seen


def cli(command: str, out: Path, *extra: str) -> int:
    return main([command, str(PAPER), "--out", str(out), *extra])


@pytest.fixture
def no_computing(monkeypatch):
    """Planning fails the test: a refusal must come before anything is computed."""

    def fail(*args: object, **kwargs: object) -> None:
        pytest.fail("computed before refusing")

    def arm() -> None:
        monkeypatch.setattr("wsnsim.pipeline.make_plans", fail)
        monkeypatch.setattr("wsnsim.sweep.make_plans", fail)

    return arm


@pytest.fixture
def elsewhere(tmp_path: Path) -> Path:
    """A folder of the user's outside any output folder."""
    d = tmp_path / "elsewhere"
    d.mkdir()
    (d / "plan.npz").write_text("my own plan")
    (d / "schedule.parquet").write_text("my own table")
    (d / "keep.txt").write_text("keep me")
    return d


def test_sweep_force_keeps_what_it_did_not_write(tmp_path: Path) -> None:
    out = tmp_path / "sw"
    assert cli("sweep", out, *PLAN, "--set", GRID, "-q") == 0
    (out / "my_analysis").mkdir()
    (out / "my_analysis" / "fig.py").write_text("import wsnsim")
    (out / "notes.txt").write_text("mine")
    (out / "cells" / "mine.txt").write_text("mine too")
    assert cli("sweep", out, *PLAN, "--set", OTHER_GRID, "--force", "-q") == 0
    assert (out / "my_analysis" / "fig.py").read_text() == "import wsnsim"
    assert (out / "notes.txt").read_text() == "mine"
    assert (out / "cells" / "mine.txt").read_text() == "mine too"
    assert len([c for c in (out / "cells").iterdir() if c.is_dir()]) == 2  # old cells gone


def test_sweep_force_with_a_link_inside_refuses_before_deleting(
    tmp_path: Path, elsewhere: Path, no_computing, capsys
) -> None:
    out = tmp_path / "sw"
    assert cli("sweep", out, *PLAN, "--set", GRID, "-q") == 0
    (out / "lnk").symlink_to(elsewhere)
    before = snapshot(tmp_path)
    no_computing()
    assert cli("sweep", out, *PLAN, "--set", OTHER_GRID, "--force", "-q") == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "lnk there is a symbolic link" in err
    assert snapshot(tmp_path) == before


@pytest.mark.parametrize("whose", ["foreign", "wsnsim"])
def test_force_never_writes_through_a_linked_scheme_folder(
    tmp_path: Path, elsewhere: Path, no_computing, capsys, whose: str
) -> None:
    out = tmp_path / "o"
    if whose == "wsnsim":  # a folder wsnsim wrote, with static/ replaced by a link
        assert cli("plan", out, *PLAN, "-q") == 0
        for f in (out / "static").iterdir():
            f.unlink()
        (out / "static").rmdir()
    else:
        out.mkdir()
    (out / "static").symlink_to(elsewhere)
    before = snapshot(tmp_path)
    no_computing()
    assert cli("plan", out, *PLAN, "--set", "seed=3", "--force") == 2
    assert "static there is a symbolic link" in capsys.readouterr().err
    assert snapshot(tmp_path) == before


def test_a_manifest_listing_a_path_through_a_link_deletes_nothing_outside(
    tmp_path: Path, elsewhere: Path, capsys
) -> None:
    out = tmp_path / "o"
    assert cli("plan", out, *PLAN, "-q") == 0
    record = json.loads((out / "manifest.json").read_text())
    record["files"] += ["lnk/keep.txt", "static"]  # through a link; a folder
    (out / "manifest.json").write_text(json.dumps(record))
    (out / "lnk").symlink_to(elsewhere)
    before = snapshot(tmp_path)
    assert cli("plan", out, *PLAN, "--set", "seed=5", "--force") == 2
    assert "lnk there is a symbolic link" in capsys.readouterr().err
    assert snapshot(tmp_path) == before
    from wsnsim.outputs import owned_files

    assert "lnk/keep.txt" not in owned_files(out) and "static" not in owned_files(out)
    (out / "lnk").unlink()  # without the link: the untrusted entries are not wsnsim's files
    assert cli("plan", out, *PLAN, "--set", "seed=5", "--force", "-q") == 0
    assert (elsewhere / "keep.txt").read_text() == "keep me"


def test_report_never_writes_through_a_link(tmp_path: Path, elsewhere: Path, capsys) -> None:
    out = tmp_path / "o"
    assert cli("run", out, *RUN, "-q") == 0
    (out / "alive.png").unlink()
    (out / "alive.png").symlink_to(elsewhere / "keep.txt")
    before = snapshot(tmp_path)
    assert main(["report", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "alive.png there is a symbolic link" in err
    assert snapshot(tmp_path) == before


def test_report_never_overwrites_a_file_the_manifest_does_not_list(tmp_path: Path, capsys) -> None:
    out = tmp_path / "o"
    assert cli("plan", out, *PLAN, "-q") == 0  # no figures: trajectories.png is not listed
    (out / "trajectories.png").write_text("my own figure")
    assert main(["report", str(out)]) == 2
    assert "trajectories.png there was not written by wsnsim" in capsys.readouterr().err
    assert (out / "trajectories.png").read_text() == "my own figure"
    (out / "trajectories.png").unlink()
    assert main(["report", str(out)]) == 0  # drawn now, and listed as wsnsim's
    assert "trajectories.png" in json.loads((out / "manifest.json").read_text())["files"]


@pytest.mark.parametrize("target", ["results", "empty"])
def test_out_given_as_a_link_is_refused_before_computing(
    tmp_path: Path, no_computing, capsys, target: str
) -> None:
    real = tmp_path / "real"
    if target == "results":
        assert cli("run", real, *RUN, "-q") == 0
    else:
        real.mkdir()
    link = tmp_path / "link"
    link.symlink_to(real)
    before = snapshot(tmp_path)
    no_computing()
    assert cli("run", link, *RUN, "--force") == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "is a symbolic link" in err
    assert snapshot(tmp_path) == before


def test_a_link_in_the_lock_files_place_is_not_followed(
    tmp_path: Path, elsewhere: Path, capsys
) -> None:
    (tmp_path / ".o.wsnsim-lock").symlink_to(elsewhere / "keep.txt")
    before = snapshot(tmp_path)
    assert cli("plan", tmp_path / "o", *PLAN) == 2
    assert "lock file" in capsys.readouterr().err
    assert snapshot(tmp_path) == before
