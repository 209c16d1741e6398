"""Output folders: wsnsim deletes only what its manifest proves it wrote, one writer at a time."""

from __future__ import annotations

import hashlib
import json
import os
import stat
from pathlib import Path

import pytest

from tests.conftest import PAPER, paper_config
from wsnsim.cli import main
from wsnsim.outputs import (
    OutputError,
    output_lock,
    owned_files,
    remove_stale_staging,
    staged_output,
)

PLAN = ["--set", "planner.schemes=[static]", "--set", "mission.duration_s=40"]


def _hashes(root: Path) -> dict[str, str]:
    return {
        p.relative_to(root).as_posix(): hashlib.sha256(p.read_bytes()).hexdigest()
        for p in sorted(root.rglob("*"))
        if p.is_file()
    }


def _plan(out: Path, *extra: str) -> int:
    return main(["plan", str(PAPER), "--out", str(out), *PLAN, *extra])


def test_manifest_lists_every_file_it_wrote(tmp_path) -> None:
    out = tmp_path / "o"
    assert _plan(out) == 0
    listed = owned_files(out)
    on_disk = sorted(p.relative_to(out).as_posix() for p in out.rglob("*") if p.is_file())
    assert listed == [f for f in on_disk if f != "manifest.json"]
    assert "static/plan.npz" in listed


def test_force_never_deletes_a_folder_wsnsim_did_not_write(tmp_path, capsys) -> None:
    thesis = tmp_path / "thesis"
    thesis.mkdir()
    (thesis / "chapter1.tex").write_text("years of work")
    (thesis / "figs").mkdir()
    (thesis / "figs" / "a.png").write_bytes(b"\x89PNG")
    before = _hashes(thesis)
    assert _plan(thesis) == 2
    assert "not written by wsnsim" in capsys.readouterr().err
    # --force adds wsnsim's files beside the thesis, deletes nothing
    assert _plan(thesis, "--force") == 0
    after = _hashes(thesis)
    assert {k: after[k] for k in before} == before
    # a second --force with another config replaces only wsnsim's files
    assert _plan(thesis, "--force", "--set", "seed=7") == 0
    assert {k: _hashes(thesis)[k] for k in before} == before
    assert json.loads((thesis / "manifest.json").read_text())["seed"] == 7


def test_force_replaces_only_listed_files(tmp_path) -> None:
    out = tmp_path / "o"
    assert _plan(out) == 0
    (out / "notes.txt").write_text("mine")
    (out / "static" / "extra.csv").write_text("mine too")
    assert _plan(out, "--set", "seed=5") == 2  # another config needs --force
    assert _plan(out, "--set", "seed=5", "--force") == 0
    assert (out / "notes.txt").read_text() == "mine"
    assert (out / "static" / "extra.csv").read_text() == "mine too"
    assert json.loads((out / "manifest.json").read_text())["seed"] == 5


def test_user_file_with_a_wsnsim_name_is_never_overwritten(tmp_path, capsys) -> None:
    out = tmp_path / "o"
    out.mkdir()
    (out / "plan_summary.csv").write_text("my own table")
    assert _plan(out, "--force") == 2
    assert "plan_summary.csv there was not written by wsnsim" in capsys.readouterr().err
    assert (out / "plan_summary.csv").read_text() == "my own table"
    assert [p.name for p in tmp_path.iterdir()] == ["o"]  # no staging, no lock left


def test_simulate_never_writes_into_its_plan_folder(tmp_path, capsys) -> None:
    plans = tmp_path / "p"
    assert _plan(plans) == 0
    before = _hashes(plans)
    for out in (plans, plans / "sub", tmp_path):
        args = ["simulate", str(PAPER), "--plan", str(plans), "--out", str(out), *PLAN]
        assert main(args) == 2
        assert "overlaps) the input" in capsys.readouterr().err
    assert _hashes(plans) == before


def test_another_command_never_replaces_a_folder(tmp_path, capsys) -> None:
    out = tmp_path / "o"
    assert main(["run", str(PAPER), "--out", str(out), *PLAN]) == 0
    before = _hashes(out)
    assert _plan(out) == 2
    assert "holds the results of `wsnsim run`" in capsys.readouterr().err
    assert _plan(out, "--force") == 2
    assert _hashes(out) == before


def test_a_second_writer_is_refused_and_a_dead_writers_lock_is_free(tmp_path) -> None:
    out = tmp_path / "o"
    config = paper_config()
    with output_lock(out):
        with pytest.raises(OutputError, match=r"another wsnsim run is writing .*pid \d+ on"):
            with staged_output(out, config, "plan"):
                pass
    # a lock file left by a killed process holds no flock: taken over
    (tmp_path / ".o.wsnsim-lock").write_text('{"pid": 999999999, "host": "x", "started": 0}')
    with staged_output(out, config, "plan") as tmp:
        (tmp / "a.txt").write_text("a")
    assert (out / "a.txt").is_file() and not (tmp_path / ".o.wsnsim-lock").exists()


def test_stale_staging_is_removed_and_only_marked_folders(tmp_path) -> None:
    out = tmp_path / "o"
    config = paper_config()
    stale = tmp_path / ".o.staging-abc"
    stale.mkdir()
    (stale / ".wsnsim-staging").write_text("{}")
    (stale / "x.csv").write_text("half")
    foreign = tmp_path / ".o.staging-mine"  # not marked: not wsnsim's
    foreign.mkdir()
    (foreign / "keep.txt").write_text("keep")
    with output_lock(out):
        assert remove_stale_staging(out) == [stale]
    assert not stale.exists() and (foreign / "keep.txt").is_file()
    with staged_output(out, config, "plan") as tmp:
        assert tmp.parent == tmp_path
    assert sorted(p.name for p in tmp_path.iterdir()) == [".o.staging-mine", "o"]


def test_folders_get_the_umask_mode(tmp_path) -> None:
    old = os.umask(0o022)
    try:
        assert _plan(tmp_path / "o") == 0
    finally:
        os.umask(old)
    assert stat.S_IMODE((tmp_path / "o").stat().st_mode) == 0o755
    assert stat.S_IMODE((tmp_path / "o" / "static").stat().st_mode) == 0o755


@pytest.mark.parametrize("case", ["dot", "file", "parent_is_file", "cwd_parent"])
def test_bad_out_is_one_line(tmp_path, monkeypatch, capsys, case) -> None:
    (tmp_path / "f").write_text("x")
    (tmp_path / "sub").mkdir()
    monkeypatch.chdir(tmp_path / "sub" if case == "cwd_parent" else tmp_path)
    out = {"dot": ".", "file": "f", "parent_is_file": "f/o", "cwd_parent": ".."}[case]
    before = _hashes(tmp_path)
    assert _plan(Path(out)) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("wsnsim: error: --out")
    assert _hashes(tmp_path) == before


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes into read-only folders")
def test_read_only_parent_is_one_line(tmp_path, capsys) -> None:
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o555)
    try:
        assert _plan(ro / "o") == 2
        assert "not writable" in capsys.readouterr().err
    finally:
        ro.chmod(0o755)


def test_refuse_foreign_for_writers_that_delete(tmp_path) -> None:
    from wsnsim.outputs import refuse_foreign

    refuse_foreign(tmp_path / "missing", "sweep")
    (tmp_path / "thesis").mkdir()
    (tmp_path / "thesis" / "a.tex").write_text("x")
    with pytest.raises(OutputError, match="not written by wsnsim"):
        refuse_foreign(tmp_path / "thesis", "sweep")
    assert _plan(tmp_path / "p") == 0
    with pytest.raises(OutputError, match="holds the results of `wsnsim plan`"):
        refuse_foreign(tmp_path / "p", "sweep")
    refuse_foreign(tmp_path / "p", "plan")
