"""Worker processes of a sweep: how they start, die with the sweep, and are stopped.

Nothing here knows what a cell is (`wsnsim.sweep` hands the pool its work): a worker
ignores Ctrl-C (the sweep's to handle), dies with the sweep that started it, and on SIGTERM
removes the scratch folders registered in `SCRATCH` before it exits.
"""

from __future__ import annotations

import multiprocessing
import os
import shutil
import signal
import sys
import threading
import time
from collections.abc import Iterator
from concurrent.futures import ProcessPoolExecutor
from contextlib import contextmanager
from pathlib import Path

__all__ = ["SCRATCH", "context", "die", "init_worker", "stop_workers", "worker_environment"]

SCRATCH: set[Path] = set()
"""This process's private cell folders being written (removed on SIGTERM)."""

PR_SET_PDEATHSIG = 1  # linux/prctl.h


def _parent_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    try:  # a killed parent not yet reaped by its own parent is a zombie: dead to us
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0] != "Z"
    except (OSError, IndexError):
        return True


def die(signum: int = signal.SIGTERM, frame: object = None) -> None:
    for scratch in list(SCRATCH):
        shutil.rmtree(scratch, ignore_errors=True)
    os._exit(128 + signum)


def _watch_parent(pid: int, period_s: float) -> None:
    while _parent_alive(pid):
        time.sleep(period_s)
    os.kill(os.getpid(), signal.SIGTERM)  # `die` in the main thread, between two writes
    time.sleep(5.0)  # still in a long solver call: exit from here
    die()


def init_worker(sweep_pid: int) -> None:
    """Make a worker process die with the sweep that started it, leaving no scratch behind.

    Linux: PR_SET_PDEATHSIG sends SIGTERM when the worker's parent (the
    forkserver, which exits when the sweep does) dies; everywhere: a thread
    polls the sweep's pid. SIGTERM removes the scratch folder and exits. Ctrl-C
    is the sweep's to handle: it terminates the workers.
    """
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, die)
    if sys.platform.startswith("linux"):
        import ctypes

        try:
            ctypes.CDLL(None, use_errno=True).prctl(PR_SET_PDEATHSIG, int(signal.SIGTERM))
        except (OSError, AttributeError):
            pass
    if not _parent_alive(sweep_pid):  # died before the prctl took effect
        die()
    threading.Thread(target=_watch_parent, args=(sweep_pid, 0.2), daemon=True).start()


@contextmanager
def worker_environment() -> Iterator[None]:
    """Start worker processes independently of the current directory.

    A forkserver started from `python -c` has the current directory first on
    sys.path, so a `wsnsim/` folder there (a checkout's parent) shadows the
    package. PYTHONSAFEPATH drops it; PYTHONPATH points at this very wsnsim.
    """
    saved = {k: os.environ.get(k) for k in ("PYTHONSAFEPATH", "PYTHONPATH")}
    here = str(Path(__file__).resolve().parents[1])
    os.environ["PYTHONSAFEPATH"] = "1"
    os.environ["PYTHONPATH"] = os.pathsep.join(p for p in (here, saved["PYTHONPATH"]) if p)
    try:
        yield
    finally:
        for key, value in saved.items():
            if value is None:
                os.environ.pop(key, None)
            else:
                os.environ[key] = value


def context(method: str | None = None) -> multiprocessing.context.BaseContext:
    """How worker processes start (`method` forces one; for tests).

    fork when this process runs no other Python thread (then no lock can be
    held by one across the fork) and Python < 3.12 (which deprecates fork in a
    process with native threads, as numpy's are): workers start at once with
    everything imported. Importing wsnsim's stack costs about 40 % of the
    serial time of configs/paper_fig2a.yaml, which a forkserver pays again
    before the first cell. Otherwise forkserver (a clean server; it needs
    PYTHONSAFEPATH, Python 3.11, to be independent of the current directory),
    else spawn.
    """
    methods = multiprocessing.get_all_start_methods()
    if method is None and "fork" in methods and sys.version_info < (3, 12):
        method = "fork" if threading.active_count() == 1 else None
    if method == "fork":
        return multiprocessing.get_context("fork")
    if method in (None, "forkserver") and "forkserver" in methods and sys.version_info >= (3, 11):
        server = multiprocessing.get_context("forkserver")
        server.set_forkserver_preload(["wsnsim.sweep", "pyarrow.parquet"])
        return server
    return multiprocessing.get_context("spawn")


def stop_workers(pool: ProcessPoolExecutor) -> None:
    """Terminate the pool's workers (killed after 2 s) and unblock its manager thread.

    A worker killed while sending its result leaves half a message in the result
    pipe; the pool's manager thread then waits in recv() for bytes that never come,
    and both `shutdown` and the interpreter's exit hang. Once the workers are dead,
    closing this process's write end of that pipe turns the wait into EOF: the pool
    sees itself broken and shuts down.
    """
    processes = list((getattr(pool, "_processes", None) or {}).values())
    for process in processes:
        process.terminate()
    deadline = time.monotonic() + 2.0
    for process in processes:
        process.join(max(0.0, deadline - time.monotonic()))
        if process.exitcode is None:  # in a long solver call, where SIGTERM waits
            process.kill()
            process.join()
    writer = getattr(getattr(pool, "_result_queue", None), "_writer", None)
    if writer is not None:
        writer.close()
