"""The staged pipeline behind the command line: load -> validate -> build -> plan -> write.

Each output folder is written in a sibling staging folder and moved into place
only when complete, with a `manifest.json` describing the run and listing the
files it wrote, so a failed or interrupted run leaves nothing half-written and
wsnsim never deletes a file it cannot prove it wrote (see `staged_output`).
"""

from __future__ import annotations

import fcntl
import functools
import glob
import json
import os
import platform
import shutil
import socket
import subprocess
import tempfile
import time
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from datetime import datetime, timezone
from importlib import metadata
from pathlib import Path, PurePosixPath

import pandas as pd

from wsnsim import __version__
from wsnsim.config import Config, ConfigError
from wsnsim.plan import Plan, load_plan, save_plan
from wsnsim.planning import plan_scheme
from wsnsim.progress import Terminated, terminate_like_interrupt
from wsnsim.results import plan_summary, schedule_table, trajectory_table
from wsnsim.scenario import build

__all__ = [
    "MANIFEST",
    "Terminated",
    "check_out",
    "load_plans",
    "make_plans",
    "manifest",
    "output_lock",
    "owned_files",
    "read_manifest",
    "refuse_foreign",
    "remove_stale_staging",
    "staged_output",
    "staging_folder",
    "terminate_like_interrupt",
    "write_plans",
]

ProgressFactory = Callable[[str, int], Callable[[int, float], None] | None]

_DEPENDENCIES = (
    "numpy",
    "scipy",
    "pandas",
    "cvxpy",
    "piqp",
    "clarabel",
    "highspy",
    "simpy",
    "pydantic",
)


def make_plans(
    config: Config,
    progress: ProgressFactory | None = None,
    battery_j: Sequence[float] | None = None,
) -> list[Plan]:
    """One Plan per configured scheme; `progress(scheme, max_iterations)` may give a callback.

    `battery_j` (K,), J: the nodes' remaining usable energy for the lifetime
    objective (`planner.objective: lifetime`, scheme adaptive); see `plan_scheme`.
    """
    scenario = build(config)
    plans = []
    for scheme in config.planner.schemes:
        callback = progress(scheme, config.planner.max_outer_iterations) if progress else None
        plans.append(plan_scheme(scenario, scheme, progress=callback, battery_j=battery_j))
    return plans


def write_plans(plans: Sequence[Plan], out: Path, figures: bool = True) -> None:
    """`plan_summary.csv`, per scheme `trajectory.csv`, `schedule.csv`, `plan.npz`, and figures.

    `figures=False` skips the PNGs (about 0.6 s for three schemes), as sweeps do by default.
    """
    if figures:  # matplotlib only when drawing: sweep cells and workers never import it
        from wsnsim.plots import plot_schedule, plot_trajectories

    plan_summary(plans).to_csv(out / "plan_summary.csv", index=False)
    for plan in plans:
        d = out / plan.scheme
        d.mkdir(exist_ok=True)
        trajectory_table(plan).to_csv(d / "trajectory.csv", index=False)
        schedule_table(plan).to_csv(d / "schedule.csv", index=False)
        save_plan(plan, d / "plan.npz")
        if figures and plan.feasible:
            plot_schedule(plan, d / "schedule.png")
    if figures:
        plot_trajectories(plans, out / "trajectories.png")


_MAX_SUMMARY_BYTES = 16 << 20


def _planned_scenario(config: Config) -> dict:
    """What a plan depends on: the layout, data, powers, UAV path limits, mission and link."""
    uav = config.uav.model_dump(mode="json")
    uav.pop("propulsion", None)
    return {
        "sensors.positions_m": config.sensor_positions_m().tolist(),
        "sensors.data_bits": config.per_node("data_bits").tolist(),
        "sensors.tx_power_w": config.per_node("tx_power_w").tolist(),
        "uav": uav,
        "mission": config.mission.model_dump(mode="json"),
        "link": config.link.model_dump(mode="json"),
    }


def load_plans(folder: Path, config: Config | None = None) -> list[Plan]:
    """Plans saved by `write_plans` (one sub-folder per scheme, summary order).

    Refuses (ConfigError, naming the file) a folder without plans, a broken manifest.json or
    plan_summary.csv, any plan file `load_plan` refuses, and, given `config`, plans made for
    another scenario (layout, data, powers, UAV, mission or link differ).
    """
    folder = Path(folder)
    if not folder.is_dir():
        raise ConfigError(f"--plan {folder}: no such folder")
    if (folder / MANIFEST).exists() and read_manifest(folder) is None:
        raise ConfigError(f"--plan {folder}: {MANIFEST} is not a readable wsnsim manifest")
    paths = sorted(folder.glob("*/plan.npz"))
    if not paths:
        raise ConfigError(f"--plan {folder}: no saved plans (*/plan.npz) there")
    plans = [load_plan(p) for p in paths]
    for plan, path in zip(plans, paths, strict=True):
        if plan.scheme != path.parent.name:
            raise ConfigError(f"{path}: holds the plan of scheme {plan.scheme!r}")
        if config is not None:
            mine, theirs = _planned_scenario(config), _planned_scenario(plan.config)
            differ = [k for k in mine if mine[k] != theirs[k]]
            if differ:
                raise ConfigError(
                    f"--plan: plan {plan.scheme!r} was made for another scenario "
                    f"({', '.join(differ)} differ from the config)"
                )
    summary = folder / "plan_summary.csv"
    if summary.exists():
        try:
            if summary.stat().st_size > _MAX_SUMMARY_BYTES:
                raise ValueError("too large")
            order = list(pd.read_csv(summary, usecols=["scheme"], dtype=str)["scheme"])
        except (ValueError, OSError, UnicodeDecodeError, pd.errors.ParserError) as err:
            raise ConfigError(
                f"{summary}: not a wsnsim plan summary ({str(err).splitlines()[0][:80]})"
            ) from None
        if sorted(order) != sorted(p.scheme for p in plans):
            raise ConfigError(f"{summary}: its schemes do not match the saved plans")
        plans.sort(key=lambda p: order.index(p.scheme))
    return plans


@functools.cache
def _provenance() -> tuple[dict[str, str | None], str | None]:
    """(dependency versions, git revision of the source): looked up once per process, since
    a sweep writes a manifest per cell and `git rev-parse` costs a process start."""
    versions: dict[str, str | None] = {}
    for name in _DEPENDENCIES:
        try:
            versions[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            versions[name] = None
    try:
        out = subprocess.run(
            ["git", "rev-parse", "HEAD"],
            capture_output=True,
            text=True,
            timeout=5,
            cwd=Path(__file__).resolve().parent,
        )
        revision = out.stdout.strip() or None
    except (OSError, subprocess.SubprocessError):
        revision = None
    return versions, revision


def manifest(config: Config, command: str, started: float, ended: float) -> dict:
    """What a run was: resolved config, versions, seeds, git revision, times."""
    versions, revision = _provenance()
    iso = lambda t: datetime.fromtimestamp(t, timezone.utc).isoformat()  # noqa: E731
    return {
        "command": command,
        "wsnsim": __version__,
        "python": platform.python_version(),
        "dependencies": dict(versions),
        "git_revision": revision,
        "seed": config.seed,
        "config": config.model_dump(mode="json"),
        "started": iso(started),
        "ended": iso(ended),
        "wall_s": ended - started,
    }


# --------------------------------------------------------------------------- output folders
# An output folder is wsnsim's only as far as its manifest.json lists the files in it: those
# files may be replaced or deleted, nothing else ever is. A writer holds `.<name>.wsnsim-lock`
# beside the folder (an flock, released by the kernel when the process dies, so the lock of a
# killed run is free), builds the result in `.<name>.staging-*` beside it (marked by a file
# inside, so a killed run's staging is recognised and removed by the next writer) and moves it
# in at the end.
MANIFEST = "manifest.json"
_LOCK_SUFFIX = ".wsnsim-lock"
_STAGING_MARK = ".wsnsim-staging"
_MANIFEST_MAX_BYTES = 16 << 20


def folder_mode() -> int:
    """The mode a new folder gets under the current umask (mkdtemp alone gives 0700)."""
    mask = os.umask(0)
    os.umask(mask)
    return 0o777 & ~mask


def _holder() -> dict:
    return {"pid": os.getpid(), "host": socket.gethostname(), "started": time.time()}


def _describe(raw: bytes) -> str:
    try:
        h = json.loads(raw)
        when = datetime.fromtimestamp(float(h["started"]), timezone.utc).strftime("%H:%M:%S UTC")
        return f"pid {int(h['pid'])} on {str(h['host'])[:64]}, since {when}"
    except (ValueError, KeyError, TypeError, OverflowError, OSError):
        return "holder unknown"


@contextmanager
def output_lock(out: Path) -> Iterator[Path]:
    """Hold the one-writer lock of output folder `out` (ConfigError if another process holds it).

    The lock is `.<name>.wsnsim-lock` beside `out`, locked with flock and holding the pid,
    host and start time of its holder. A lock left by a killed process is free again (the
    kernel drops an flock with its process) and is simply taken over. Reusable by any
    writer of a folder (sweep.py: around a whole sweep).
    """
    out = Path(out)
    lock = out.parent / f".{out.name}{_LOCK_SUFFIX}"
    while True:
        try:
            fd = os.open(lock, os.O_RDWR | os.O_CREAT, 0o666)
        except OSError as err:
            raise ConfigError(
                f"--out {out}: cannot create its lock file ({err.strerror})"
            ) from None
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            holder = _describe(os.pread(fd, 4096, 0))
            os.close(fd)
            raise ConfigError(
                f"--out {out}: another wsnsim run is writing this folder ({holder}); "
                "wait for it to end or choose another --out"
            ) from None
        try:  # the previous holder may have unlinked the file between our open and flock
            current = os.stat(lock).st_ino == os.fstat(fd).st_ino
        except FileNotFoundError:
            current = False
        if current:
            break
        os.close(fd)
    try:
        os.ftruncate(fd, 0)
        os.pwrite(fd, json.dumps(_holder()).encode(), 0)
        yield lock
    finally:
        try:
            os.unlink(lock)
        except OSError:
            pass
        os.close(fd)


def staging_folder(out: Path) -> Path:
    """A new marked staging folder beside `out`, with the umask's mode; call under output_lock."""
    out = Path(out)
    try:
        tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.staging-", dir=out.parent))
        os.chmod(tmp, folder_mode())
        (tmp / _STAGING_MARK).write_text(json.dumps(_holder()))
    except OSError as err:
        raise ConfigError(f"--out {out}: cannot write beside it ({err.strerror})") from None
    return tmp


def remove_stale_staging(out: Path) -> list[Path]:
    """Remove the staging folders of `out` that killed runs left; call under output_lock(out).

    Only folders named `.<name>.staging-*` that carry wsnsim's staging mark are removed: the
    lock proves no live writer of `out` owns them.
    """
    out = Path(out)
    removed = []
    for path in out.parent.glob(f".{glob.escape(out.name)}.staging-*"):
        if path.is_dir() and not path.is_symlink() and (path / _STAGING_MARK).is_file():
            shutil.rmtree(path, ignore_errors=True)
            removed.append(path)
    return removed


def _files(folder: Path) -> list[str]:
    """Relative POSIX paths of every file (and symlink) under `folder`, sorted."""
    return sorted(
        p.relative_to(folder).as_posix()
        for p in folder.rglob("*")
        if p.is_symlink() or not p.is_dir()
    )


def read_manifest(folder: Path) -> dict | None:
    """The manifest.json of `folder` as a dict, or None when missing or unreadable."""
    path = Path(folder) / MANIFEST
    try:
        if path.stat().st_size > _MANIFEST_MAX_BYTES:
            return None
        record = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError, UnicodeDecodeError, RecursionError):
        return None
    return record if isinstance(record, dict) else None


def owned_files(folder: Path) -> list[str] | None:
    """The files wsnsim's manifest in `folder` says it wrote there, or None (nothing proven)."""
    record = read_manifest(folder)
    files = record.get("files") if record else None
    if not isinstance(files, list):
        return None
    ok = all(
        isinstance(f, str)
        and f
        and not PurePosixPath(f).is_absolute()
        and ".." not in PurePosixPath(f).parts
        and f != MANIFEST
        for f in files
    )
    return files if ok else None


def check_out(out: Path, inputs: Sequence[Path] = ()) -> Path:
    """Refuse (ConfigError) an `--out` that is a file, the current folder or one above it, or
    overlaps an input folder; create its missing parents. Returns `out`."""
    out = Path(out)
    here = Path.cwd().resolve()
    where = out.resolve()
    if where == here or where in here.parents or out.name in ("", ".", ".."):
        raise ConfigError(
            f"--out {out}: is the current folder or one above it; give a new folder, "
            "e.g. --out results/run1"
        )
    for given in inputs:
        src = Path(given).resolve()
        if src == where or (src.is_dir() and (src in where.parents or where in src.parents)):
            raise ConfigError(
                f"--out {out}: is (or overlaps) the input {given}; write to another folder"
            )
    if out.exists() and not out.is_dir():
        raise ConfigError(f"--out {out}: is an existing file, not a folder")
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise ConfigError(
            f"--out {out}: cannot create its parent folder {out.parent} ({err.strerror})"
        ) from None
    if not os.access(out.parent, os.W_OK | os.X_OK):
        raise ConfigError(f"--out {out}: its parent folder {out.parent} is not writable")
    return out


def refuse_foreign(out: Path, command: str) -> None:
    """ConfigError unless `out` is missing, empty, or holds the results of `command` (by its
    manifest), whatever `--force` says: for writers that delete with `--force` (sweep.py's
    folder claim), so they never delete a folder wsnsim did not write or another command's."""
    out = Path(out)
    if not out.is_dir() or not any(out.iterdir()):
        return
    record = read_manifest(out)
    kind = record.get("command") if record else None
    if kind is None:
        raise ConfigError(
            f"--out {out}: folder exists and was not written by wsnsim (no readable "
            "manifest.json); choose another --out"
        )
    if kind != command:
        raise ConfigError(
            f"--out {out}: holds the results of `wsnsim {kind}`; `wsnsim {command}` never "
            "replaces them (even with --force): choose another --out"
        )


def _replaceable(out: Path, config: Config, command: str, force: bool) -> list[str]:
    """The files of `out` this run may replace (ConfigError when it may not write there)."""
    if not out.exists() or not any(out.iterdir()):
        return []
    record = read_manifest(out)
    kind = record.get("command") if record else None
    if kind is not None and kind != command:
        raise ConfigError(
            f"--out {out}: holds the results of `wsnsim {kind}`; `wsnsim {command}` never "
            "replaces them (even with --force): choose another --out"
        )
    owned = owned_files(out)
    if owned is None:
        if (out / MANIFEST).exists() or not force:
            raise ConfigError(
                f"--out {out}: folder exists and was not written by wsnsim (no manifest.json "
                "listing its files); choose another --out, or --force to add wsnsim's files "
                "beside its contents (nothing there is deleted)"
            )
        return []
    if record.get("config") != config.model_dump(mode="json") and not force:
        raise ConfigError(
            f"--out {out}: folder holds results of a different config (use --force to replace "
            "the files wsnsim wrote there)"
        )
    return owned


def _install(tmp: Path, out: Path, owned: list[str]) -> None:
    """Move the finished staging folder `tmp` to `out`, replacing only the `owned` files."""
    new = _files(tmp)
    if not out.exists() or not any(out.iterdir()):
        os.replace(tmp, out)
        return
    theirs = set(_files(out)) - set(owned) - {MANIFEST}
    clash = sorted(theirs & set(new))
    if clash:
        raise ConfigError(f"--out {out}: {clash[0]} there was not written by wsnsim; move it away")
    dirs = {p.relative_to(out).as_posix() for p in out.rglob("*") if p.is_dir()}
    parents = {PurePosixPath(f).parent.as_posix() for f in owned} | {"."}
    if not theirs and all(
        d in parents or any(p.startswith(d + "/") for p in parents) for d in dirs
    ):
        # only wsnsim's files there: swap the folders (two renames)
        old = Path(tempfile.mkdtemp(prefix=f".{out.name}.staging-", dir=out.parent))
        os.rmdir(old)
        os.rename(out, old)
        try:
            os.rename(tmp, out)
        except OSError:
            os.rename(old, out)
            raise
        (old / _STAGING_MARK).touch()
        shutil.rmtree(old, ignore_errors=True)
        return
    # a folder shared with files wsnsim did not write: replace file by file, manifest last
    for name in new:
        if name != MANIFEST:
            (out / name).parent.mkdir(parents=True, exist_ok=True)
            os.replace(tmp / name, out / name)
    for name in set(owned) - set(new):
        path = out / name
        path.unlink(missing_ok=True)
        for parent in path.parents:
            if parent == out or any(parent.iterdir()):
                break
            parent.rmdir()
    os.replace(tmp / MANIFEST, out / MANIFEST)
    shutil.rmtree(tmp, ignore_errors=True)


@contextmanager
def staged_output(
    out: Path,
    config: Config,
    command: str,
    force: bool = False,
    inputs: Sequence[Path] = (),
) -> Iterator[Path]:
    """Yield a staging folder; on success move it to `out` with a manifest listing its files.

    Refuses (ConfigError), before anything is computed: an `--out` that `check_out` refuses;
    a folder another process is writing (`output_lock`); a folder holding another command's
    results; a non-empty folder wsnsim cannot prove it wrote, unless `force` (its contents are
    then kept, never deleted); results of a different config, unless `force`. Only the files the
    old manifest lists are ever replaced or deleted. On an exception (also Ctrl-C and, within
    `terminate_like_interrupt`, SIGTERM) the staging folder is removed and `out` is left as it
    was; staging folders of killed runs are removed by the next writer.
    """
    out = check_out(out, inputs)
    with output_lock(out):
        remove_stale_staging(out)
        owned = _replaceable(out, config, command, force)
        tmp = staging_folder(out)
        started = time.time()
        try:
            yield tmp
            (tmp / _STAGING_MARK).unlink()
            record = manifest(config, command, started, time.time())
            record["files"] = _files(tmp)
            (tmp / MANIFEST).write_text(json.dumps(record, indent=2))
            try:
                _install(tmp, out, owned)
            except OSError as err:
                raise ConfigError(f"--out {out}: cannot move the results in ({err})") from None
        except BaseException:
            shutil.rmtree(tmp, ignore_errors=True)
            raise
