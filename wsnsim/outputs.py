"""Output folders: one writer at a time, staged whole, described by a manifest, never through a
symbolic link.

An output folder is wsnsim's only as far as its `manifest.json` lists the plain files in it:
those may be replaced or deleted, nothing else ever is. A writer holds `.<name>.wsnsim-lock`
beside the folder (an flock, released by the kernel when the process dies, so the lock of a
killed run is free), builds the result in `.<name>.staging-*` beside it (marked by a file
inside, so a killed run's staging is recognised and removed by the next writer) and moves it
in at the end. wsnsim never follows a symbolic link when it writes or deletes inside an output
folder: a folder that is one, or holds one, is refused (naming the link) before anything is
computed.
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
import stat
import subprocess
import tempfile
import time
from collections.abc import Collection, Iterator, Sequence
from contextlib import contextmanager
from datetime import datetime, timezone
from importlib import metadata
from pathlib import Path, PurePosixPath

from wsnsim import __version__
from wsnsim.config import Config

__all__ = [
    "MANIFEST",
    "STAGING_MARK",
    "OutputError",
    "add_files",
    "check_out",
    "manifest",
    "output_lock",
    "owned_files",
    "plain_file",
    "read_manifest",
    "refuse_foreign",
    "refuse_links",
    "remove_owned",
    "remove_stale_staging",
    "staged_output",
    "staging_folder",
    "write_manifest",
]

MANIFEST = "manifest.json"
STAGING_MARK = ".wsnsim-staging"
_LOCK_SUFFIX = ".wsnsim-lock"
_MANIFEST_MAX_BYTES = 16 << 20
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


class OutputError(Exception):
    """An output folder wsnsim refuses to write (the message is one line naming the path)."""


# --------------------------------------------------------------------------- the manifest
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


def manifest(
    config: Config,
    command: str,
    started: float,
    ended: float,
    argv: Sequence[str] | None = None,
) -> dict:
    """What a run was: command (and its full command line), resolved config, versions, seeds,
    git revision, times (started, ended: POSIX seconds)."""
    versions, revision = _provenance()
    iso = lambda t: datetime.fromtimestamp(t, timezone.utc).isoformat()  # noqa: E731
    return {
        "command": command,
        "argv": list(argv) if argv is not None else None,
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


def read_manifest(folder: Path) -> dict | None:
    """The manifest.json of `folder` as a dict, or None when missing, unreadable or no dict."""
    path = Path(folder) / MANIFEST
    try:
        if path.is_symlink() or path.stat().st_size > _MANIFEST_MAX_BYTES:
            return None
        record = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError, UnicodeDecodeError, RecursionError):
        return None
    return record if isinstance(record, dict) else None


def write_manifest(folder: Path, record: dict) -> None:
    """Replace `folder`'s manifest.json by `record` at once (a fresh temporary name, renamed)."""
    fd, tmp = tempfile.mkstemp(prefix=f".{MANIFEST}.", dir=folder)
    try:
        with os.fdopen(fd, "w") as f:
            f.write(json.dumps(record, indent=2))
        os.chmod(tmp, 0o666 & folder_mode())
        os.replace(tmp, Path(folder) / MANIFEST)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def plain_file(folder: Path, name: str) -> bool:
    """`folder/name` is a regular file reached through real folders only (no link on the way)."""
    path = Path(folder)
    for part in PurePosixPath(name).parts:
        path = path / part
        try:
            mode = os.lstat(path).st_mode
        except OSError:
            return False
        if stat.S_ISLNK(mode):
            return False
    return stat.S_ISREG(mode)


def owned_files(folder: Path) -> list[str] | None:
    """The plain files inside `folder` that its manifest says wsnsim wrote, or None when the
    manifest proves nothing (missing, unreadable, or listing a path outside the folder).

    Entries that are not plain files there (missing, a folder, a symbolic link or a path
    through one) are dropped: the list is trusted only for plain files inside the folder.
    """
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
    return [f for f in files if plain_file(folder, f)] if ok else None


# --------------------------------------------------------------------------- checks
def folder_mode() -> int:
    """The mode a new folder gets under the current umask (mkdtemp alone gives 0700)."""
    mask = os.umask(0)
    os.umask(mask)
    return 0o777 & ~mask


def _links(folder: Path) -> list[str]:
    """Relative POSIX paths of the symbolic links under `folder` (none followed), sorted."""
    found = []
    for root, dirs, files in os.walk(folder):  # os.walk lists a link to a folder in dirs
        for name in dirs + files:
            path = Path(root, name)
            if path.is_symlink():
                found.append(path.relative_to(folder).as_posix())
    return sorted(found)


def refuse_links(out: Path, flag: str = "--out") -> None:
    """OutputError when `out` is a symbolic link or holds one at any depth, naming it."""
    out = Path(out)
    if out.is_symlink():
        raise OutputError(
            f"{flag} {out}: is a symbolic link (to {os.readlink(out)}); wsnsim never writes "
            "through one: give the folder it points to"
        )
    links = _links(out) if out.is_dir() else []
    if links:
        raise OutputError(
            f"{flag} {out}: {links[0]} there is a symbolic link; wsnsim never writes or "
            "deletes through one in an output folder: move it away or choose another folder"
        )


def check_out(out: Path, inputs: Sequence[Path] = ()) -> Path:
    """Refuse (OutputError) an `--out` that is a symbolic link or a file, the current folder or
    one above it, or overlaps an input folder; create its missing parents. Returns `out`."""
    out = Path(out)
    if out.is_symlink():
        refuse_links(out)
    here = Path.cwd().resolve()
    where = out.resolve()
    if where == here or where in here.parents or out.name in ("", ".", ".."):
        raise OutputError(
            f"--out {out}: is the current folder or one above it; give a new folder, "
            "e.g. --out results/run1"
        )
    for given in inputs:
        src = Path(given).resolve()
        if src == where or (src.is_dir() and (src in where.parents or where in src.parents)):
            raise OutputError(
                f"--out {out}: is (or overlaps) the input {given}; write to another folder"
            )
    if out.exists() and not out.is_dir():
        raise OutputError(f"--out {out}: is an existing file, not a folder")
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise OutputError(
            f"--out {out}: cannot create its parent folder {out.parent} ({err.strerror})"
        ) from None
    if not os.access(out.parent, os.W_OK | os.X_OK):
        raise OutputError(f"--out {out}: its parent folder {out.parent} is not writable")
    return out


def _another_command(out: Path, kind: str, command: str) -> OutputError:
    return OutputError(
        f"--out {out}: holds the results of `wsnsim {kind}`; `wsnsim {command}` never "
        "replaces them (even with --force): choose another --out"
    )


def refuse_foreign(out: Path, command: str) -> None:
    """OutputError unless `out` is missing, empty, or holds the results of `command` (by its
    manifest), whatever `--force` says: for writers that delete with `--force` (sweep.py's
    folder claim), so they never delete a folder wsnsim did not write or another command's."""
    out = Path(out)
    if not out.is_dir() or not any(out.iterdir()):
        return
    record = read_manifest(out)
    kind = record.get("command") if record else None
    if kind is None:
        raise OutputError(
            f"--out {out}: folder exists and was not written by wsnsim (no readable "
            "manifest.json); choose another --out"
        )
    if kind != command:
        raise _another_command(out, str(kind), command)


# --------------------------------------------------------------------------- the lock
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
    """Hold the one-writer lock of output folder `out` (OutputError if another process holds
    it, or if the lock's name is taken by a symbolic link).

    The lock is `.<name>.wsnsim-lock` beside `out`, locked with flock and holding the pid,
    host and start time of its holder. A lock left by a killed process is free again (the
    kernel drops an flock with its process) and is simply taken over. Reusable by any
    writer of a folder (sweep.py: around a whole sweep).
    """
    out = Path(out)
    lock = out.parent / f".{out.name}{_LOCK_SUFFIX}"
    while True:
        try:  # O_NOFOLLOW: a link in the lock's place would have its target truncated
            fd = os.open(lock, os.O_RDWR | os.O_CREAT | os.O_NOFOLLOW, 0o666)
        except OSError as err:
            what = "is a symbolic link" if lock.is_symlink() else err.strerror
            raise OutputError(f"--out {out}: cannot create its lock file {lock} ({what})") from None
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            holder = _describe(os.pread(fd, 4096, 0))
            os.close(fd)
            raise OutputError(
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


# --------------------------------------------------------------------------- staging
def staging_folder(out: Path) -> Path:
    """A new marked staging folder beside `out`, with the umask's mode; call under output_lock."""
    out = Path(out)
    try:
        tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.staging-", dir=out.parent))
        os.chmod(tmp, folder_mode())
        (tmp / STAGING_MARK).write_text(json.dumps(_holder()))
    except OSError as err:
        raise OutputError(f"--out {out}: cannot write beside it ({err.strerror})") from None
    return tmp


def remove_stale_staging(out: Path) -> list[Path]:
    """Remove the staging folders of `out` that killed runs left; call under output_lock(out).

    Only folders named `.<name>.staging-*` that carry wsnsim's staging mark are removed: the
    lock proves no live writer of `out` owns them.
    """
    out = Path(out)
    removed = []
    for path in out.parent.glob(f".{glob.escape(out.name)}.staging-*"):
        if path.is_dir() and not path.is_symlink() and plain_file(path, STAGING_MARK):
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


def remove_owned(folder: Path, names: Collection[str]) -> None:
    """Delete the plain files `names` of `folder` (no link followed), then their emptied
    parent folders up to `folder`."""
    for name in names:
        if not plain_file(folder, name):
            continue
        path = folder / name
        path.unlink()
        for parent in path.parents:
            if parent == folder or any(parent.iterdir()):
                break
            parent.rmdir()


def add_files(tmp: Path, out: Path, owned: Collection[str]) -> list[str]:
    """Move every file of the staging folder `tmp` into the existing folder `out`, replacing
    only the plain files `owned` (OutputError, nothing moved, if another file is in the way);
    `tmp` is removed. Returns the names moved (its manifest, if any, among them, last)."""
    refuse_links(out)  # checked before computing too: this catches a link made meanwhile
    new = [n for n in _files(tmp) if n != STAGING_MARK]
    theirs = set(_files(out)) - set(owned) - {MANIFEST}
    clash = sorted(theirs & set(new))
    if clash:
        raise OutputError(f"--out {out}: {clash[0]} there was not written by wsnsim; move it away")
    for name in sorted(new, key=lambda n: n == MANIFEST):  # the manifest last
        (out / name).parent.mkdir(parents=True, exist_ok=True)
        os.replace(tmp / name, out / name)
    shutil.rmtree(tmp, ignore_errors=True)
    return new


def _replaceable(out: Path, config: Config, command: str, force: bool) -> list[str]:
    """The files of `out` this run may replace (OutputError when it may not write there)."""
    refuse_links(out)
    if not out.exists() or not any(out.iterdir()):
        return []
    record = read_manifest(out)
    kind = record.get("command") if record else None
    if kind is not None and kind != command:
        raise _another_command(out, str(kind), command)
    owned = owned_files(out)
    if record is None or owned is None:
        if (out / MANIFEST).exists() or not force:
            raise OutputError(
                f"--out {out}: folder exists and was not written by wsnsim (no manifest.json "
                "listing its files); choose another --out, or --force to add wsnsim's files "
                "beside its contents (nothing there is deleted)"
            )
        return []
    if record.get("config") != config.model_dump(mode="json") and not force:
        raise OutputError(
            f"--out {out}: folder holds results of a different config (use --force to replace "
            "the files wsnsim wrote there)"
        )
    return owned


def _install(tmp: Path, out: Path, owned: list[str]) -> None:
    """Move the finished staging folder `tmp` to `out`, replacing only the `owned` files."""
    if not out.exists() or not any(out.iterdir()):
        if out.is_symlink():
            refuse_links(out)
        os.replace(tmp, out)
        return
    refuse_links(out)
    new = _files(tmp)
    theirs = set(_files(out)) - set(owned) - {MANIFEST}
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
        (old / STAGING_MARK).touch()
        shutil.rmtree(old, ignore_errors=True)
        return
    # a folder shared with files wsnsim did not write: replace file by file, manifest last
    add_files(tmp, out, owned)
    remove_owned(out, set(owned) - set(new))


@contextmanager
def staged_output(
    out: Path,
    config: Config,
    command: str,
    force: bool = False,
    inputs: Sequence[Path] = (),
    argv: Sequence[str] | None = None,
) -> Iterator[Path]:
    """Yield a staging folder; on success move it to `out` with a manifest listing its files
    (and `argv`, the command line, if given).

    Refuses (OutputError), before anything is computed: an `--out` that `check_out` refuses;
    a folder another process is writing (`output_lock`); a folder that holds a symbolic link;
    a folder holding another command's results; a non-empty folder wsnsim cannot prove it
    wrote, unless `force` (its contents are then kept, never deleted); results of a different
    config, unless `force`. Only the plain files the old manifest lists are ever replaced or
    deleted. On an exception (also Ctrl-C and, within `terminate_like_interrupt`, SIGTERM)
    the staging folder is removed and `out` is left as it was; staging folders of killed runs
    are removed by the next writer.
    """
    out = check_out(out, inputs)
    with output_lock(out):
        remove_stale_staging(out)
        owned = _replaceable(out, config, command, force)
        tmp = staging_folder(out)
        started = time.time()
        try:
            yield tmp
            (tmp / STAGING_MARK).unlink()
            record = manifest(config, command, started, time.time(), argv)
            record["files"] = _files(tmp)
            (tmp / MANIFEST).write_text(json.dumps(record, indent=2))
            try:
                _install(tmp, out, owned)
            except OSError as err:
                raise OutputError(f"--out {out}: cannot move the results in ({err})") from None
        except BaseException:
            shutil.rmtree(tmp, ignore_errors=True)
            raise
