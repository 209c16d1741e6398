"""Fuzz: random trees of files, folders and symbolic links inside and around an output folder,
then `plan`, `run`, `sweep` or `report`, with and without --force. Whatever happens, nothing but
the plain files inside the folder that wsnsim's manifests list (before or after) may change."""

from __future__ import annotations

import json
import os
import shutil
import tempfile
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from tests.conftest import PAPER
from tests.hostile.test_symlinks import GRID, OTHER_GRID, PLAN, RUN, snapshot
from wsnsim.cli import main
from wsnsim.outputs import owned_files, read_manifest

COMMANDS = {
    "plan": ["plan", str(PAPER), *PLAN],
    "run": ["run", str(PAPER), *RUN],
    "sweep": ["sweep", str(PAPER), *PLAN, "--set", GRID],
}
NAMES = ["static", "plan_summary.csv", "alive.png", "cells", "sweep.csv", "notes.txt", "lnk",
         "static/plan.npz", "static/schedule.parquet", "manifest.json", "theta_data_bits.png",
         "out", ".out.wsnsim-lock", ".out.staging-x"]  # fmt: skip
WHERE = ["out", "out", "out", "", "out/static", "out/cells"]
TARGETS = ["outside", "outside/f.txt", "out", "out/static", "nowhere", "../outside/f.txt"]

mutation = st.tuples(
    st.sampled_from(WHERE),
    st.sampled_from(NAMES),
    st.sampled_from(["file", "dir", "link", "link", "list"]),
    st.sampled_from(TARGETS),
)


@pytest.fixture(scope="module")
def templates(tmp_path_factory) -> Path:
    """A plan, a run and a sweep folder, written once and copied into every example."""
    root = tmp_path_factory.mktemp("templates")
    for name, args in COMMANDS.items():
        assert main([args[0], *args[1:], "--out", str(root / name), "-q"]) == 0
    return root


def _mutate(root: Path, where: str, name: str, kind: str, target: str) -> None:
    path = root / where / name
    if kind == "list":  # the manifest claims a file it may not have written
        record = read_manifest(root / "out")
        if record is not None and isinstance(record.get("files"), list):
            record["files"].append(f"{name}" if target != "../outside/f.txt" else target)
            (root / "out" / "manifest.json").write_text(json.dumps(record))
        return
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        if path.is_symlink() or path.is_file():
            path.unlink()
        elif path.is_dir():
            shutil.rmtree(path)
        if kind == "file":
            path.write_text(f"user data {name}")
        elif kind == "dir":
            path.mkdir()
            (path / "inner.txt").write_text("user data inner")
        else:
            path.symlink_to(os.path.relpath(root / target, path.parent))
    except OSError:
        pass  # a parent is a file or a link: this mutation cannot be made


def _listed(out: Path) -> set[str]:
    """Paths (relative to the root) of the plain files wsnsim's manifests in `out` list, and
    of those manifests."""
    found = set()
    folders = [out, *(out / "cells").iterdir()] if (out / "cells").is_dir() else [out]
    for folder in folders:
        if folder.is_symlink() or not folder.is_dir() or read_manifest(folder) is None:
            continue
        rel = folder.relative_to(out.parent).as_posix()
        found.add(f"{rel}/manifest.json")
        found |= {f"{rel}/{f}" for f in owned_files(folder) or []}
    return found


@settings(
    max_examples=36,
    deadline=None,
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
)
@given(
    start=st.sampled_from(["none", "plan", "run", "sweep"]),
    mutations=st.lists(mutation, max_size=5),
    command=st.sampled_from(["plan", "run", "sweep", "report"]),
    force=st.booleans(),
    other=st.booleans(),
)
def test_nothing_but_listed_files_ever_changes(
    templates: Path, start, mutations, command, force, other
) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        (root / "outside").mkdir()
        (root / "outside" / "f.txt").write_text("outside")
        if start != "none":
            shutil.copytree(templates / start, root / "out", symlinks=True)
        for m in mutations:
            _mutate(root, *m)
        before, allowed = snapshot(root), _listed(root / "out")
        if command == "report":
            args = ["report", str(root / "out")]
        else:
            args = [*COMMANDS[command], "--out", str(root / "out")]
            if other:  # another config than the folder's
                args += ["--set", OTHER_GRID] if command == "sweep" else ["--set", "seed=7"]
            args += ["--force"] * force
        code = main([*args, "-q"])
        assert code in (0, 2), (code, args)
        after = snapshot(root)
        allowed |= _listed(root / "out")
        for key in sorted((set(before) | set(after)) - allowed):
            folder = after.get(key, "dir") == "dir" and before.get(key, "dir") == "dir"
            if (key == "out" or key.startswith("out/")) and folder:
                continue  # wsnsim makes and removes its own folders
            assert before.get(key) == after.get(key), (key, args, mutations)
