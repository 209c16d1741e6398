"""Parameter sweeps: a grid of config overrides, run cell by cell, locally or on Dask, resumably.

A sweep folder holds

    manifest.json            the sweep's config, versions and times (rewritten at the end)
    cells/<cell-id>/         one cell: what `wsnsim plan` (and the simulator) write, plus
                             `cell.parquet`, the cell's rows of the sweep table; each folder
                             is written whole by `staged_output` or not at all
    sweep.parquet            the tidy table: one row per (cell, scheme); `sweep.csv` too when small
    <figure>.png, .csv       the figures of `wsnsim.report` with the data they show

A cell id is a hash of the cell's resolved config, so any later run whose grid
holds that cell finds it finished and never computes it twice. Cells are
computed wherever the sweep runs them (this process, local worker processes,
Dask workers) and come back as their rows and file contents: only this
process writes the folder, so Dask workers need no shared file system, and
a killed sweep leaves nothing writing into it (local workers die with it).
One sweep at a time per folder.
"""

from __future__ import annotations

import hashlib
import importlib
import itertools
import json
import multiprocessing
import os
import shutil
import signal
import sys
import tempfile
import threading
import time
from collections import deque
from collections.abc import Callable, Iterable, Iterator
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from contextlib import ExitStack, contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from wsnsim.config import Config, ConfigError, Sweep, apply_overrides, validate
from wsnsim.pipeline import (
    make_plans,
    manifest,
    output_lock,
    refuse_foreign,
    staged_output,
    write_plans,
)
from wsnsim.plan import Plan
from wsnsim.results import PLAN_SUMMARY_COLUMNS, plan_summary

__all__ = [
    "CELL_COLUMNS",
    "WALL_TIME_COLUMNS",
    "Cell",
    "CellOutput",
    "Progress",
    "compute_cell",
    "deterministic",
    "expand",
    "read_sweep",
    "run_cell",
    "run_sweep",
    "store_cell",
]

Progress = Callable[[int, int, float | None], None]
"""`progress(done, total, left_s)`: cells finished, cells in the grid, estimated seconds left."""

CELL_COLUMNS = ["cell", "cell_id", "replicate", "seed"]
"""Columns naming a row's cell; the swept keys follow `cell_id` (in axis order)."""

WALL_TIME_COLUMNS = ["solve_s", "solver_s"]
"""Columns that measure wall time: they vary from run to run, everything else must not."""

CELL_TABLE = "cell.parquet"
SMALL_TABLE_ROWS = 10_000  # sweep.csv is written up to this many rows


@dataclass(frozen=True)
class Cell:
    """One point of a sweep's grid."""

    index: int  # position in grid order (axes in config order, last fastest, then replicate)
    id: str  # hash of the resolved config: the cell's folder name
    params: dict[str, Any]  # swept key -> value (lists as JSON text), then replicate and seed
    config: Config  # the resolved config, without a sweep section


# --------------------------------------------------------------------------- grid
def _sweep_of(config: Config) -> Sweep:
    if config.sweep is None:
        raise ConfigError("sweep: the config has no sweep section")
    return config.sweep


def _column_value(value: Any) -> Any:
    """A swept value as a table cell: scalars as they are, lists and mappings as JSON text."""
    if value is None or isinstance(value, bool | int | float | str):
        return value
    return json.dumps(value)


def _cell_id(config: Config) -> str:
    text = json.dumps(config.model_dump(mode="json"), sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()[:12]


def expand(config: Config) -> list[Cell]:
    """Every cell of `config.sweep`, validated, in grid order.

    Raises ConfigError naming the cell when one of its configs is invalid (the
    grid's size is bounded by the config: `wsnsim.config.MAX_SWEEP_CELLS`).
    """
    sweep = _sweep_of(config)
    base = config.model_dump(mode="json", exclude={"sweep"})
    keys = list(sweep.axes)
    cells = []
    grid = itertools.product(*(sweep.values(k) for k in keys), range(sweep.replicates))
    for index, (*values, replicate) in enumerate(grid):
        overrides = list(zip(keys, values, strict=True))
        if "seed" not in sweep.axes:
            overrides.append(("seed", config.seed + replicate))
        try:
            cell_config = validate(apply_overrides(base, overrides))
        except ConfigError as err:
            where = ", ".join(f"{k}={v!r}" for k, v in overrides)
            raise ConfigError(f"sweep cell {where}: {err}") from None
        params = {k: _column_value(v) for k, v in zip(keys, values, strict=True)}
        params |= {"replicate": replicate, "seed": cell_config.seed}
        cells.append(Cell(index, _cell_id(cell_config), params, cell_config))
    if len({c.id for c in cells}) != len(cells):
        raise ConfigError("sweep.axes: two cells resolve to the same config")
    return cells


# --------------------------------------------------------------------------- one cell
def _with_simulation(
    rows: pd.DataFrame, config: Config, plans: list[Plan], folder: Path
) -> pd.DataFrame:
    """Simulate the plans into `folder`; add the summary and lifetime columns to `rows`."""
    from wsnsim.sim import write_simulation
    from wsnsim.world import simulate

    if any(p.scheme == "adaptive" for p in plans):  # under its closed loop, as `wsnsim run`
        from wsnsim.adaptive import simulate_closed_loop

        result, _ = simulate_closed_loop(config, plans)
    else:
        result = simulate(config, plans)
    write_simulation(result, folder)
    for extra in (result.summary, result.lifetime):
        new = [c for c in extra.columns if c not in rows.columns]  # scheme, seed, ... once
        rows = rows.merge(extra[["scheme", *new]], on="scheme", how="left")
    return rows


def _error_rows(config: Config, err: Exception) -> pd.DataFrame:
    """One row per scheme for a cell that raised: infeasible, with the error as reason."""
    schemes = list(config.planner.schemes)
    rows = pd.DataFrame({c: np.nan for c in PLAN_SUMMARY_COLUMNS}, index=range(len(schemes)))
    rows["scheme"] = schemes
    rows["feasible"] = False
    rows["converged"] = False
    rows["outer_iterations"] = 0
    rows["reason"] = f"error: {type(err).__name__}: {err}".splitlines()[0]
    return rows


def _with_params(table: pd.DataFrame, cell: Cell) -> pd.DataFrame:
    params = pd.DataFrame({"cell_id": cell.id, **cell.params}, index=table.index)
    return pd.concat([params, table], axis=1)


@dataclass(frozen=True)
class CellOutput:
    """What computing a cell gives back to the process that owns the sweep folder."""

    rows: pd.DataFrame  # the cell's rows of the sweep table
    files: dict[str, bytes] | None  # relative path -> content of the cell folder; None: failed


_scratch: set[Path] = (
    set()
)  # this process's private cell folders being written (cleaned on SIGTERM)


def compute_cell(
    cell: Cell, simulate: bool = False, figures: bool = False, scratch_in: Path | None = None
) -> CellOutput:
    """Plan (and simulate) one cell in a private scratch folder; return its rows and files.

    Runs wherever the cell is computed (this process, a worker process, a Dask
    worker): it writes nothing but its own scratch folder, deleted before it
    returns, so workers need no file system shared with the sweep folder. The
    scratch folder is made in `scratch_in` (default: the system's temporary
    folder); the sweep's own process uses its `cells/` folder, where a run
    killed mid-cell leaves a dot-folder that the next run removes.
    A cell that raises gives one row per scheme with the error as reason and no files.
    """
    scratch = Path(
        tempfile.mkdtemp(prefix=".scratch-" if scratch_in else "wsnsim-cell-", dir=scratch_in)
    )
    _scratch.add(scratch)
    try:
        plans = make_plans(cell.config)
        write_plans(plans, scratch, figures)
        rows = _with_params(plan_summary(plans), cell)
        if simulate:
            rows = _with_simulation(rows, cell.config, plans, scratch)
        rows.to_parquet(scratch / CELL_TABLE, index=False)
        files = {
            p.relative_to(scratch).as_posix(): p.read_bytes()
            for p in sorted(scratch.rglob("*"))
            if p.is_file()
        }
        return CellOutput(rows, files)
    except Exception as err:  # a failed cell is a row with its reason, not the end of the sweep
        return CellOutput(_with_params(_error_rows(cell.config, err), cell), None)
    finally:
        shutil.rmtree(scratch, ignore_errors=True)
        _scratch.discard(scratch)


def store_cell(cell: Cell, folder: Path, output: CellOutput) -> None:
    """Write a computed cell into `folder`, whole or not at all (a failed cell: nothing)."""
    if output.files is None:
        return
    with staged_output(folder, cell.config, f"sweep cell {cell.id}", force=True) as tmp:
        for name, data in output.files.items():
            path = tmp / name
            path.parent.mkdir(parents=True, exist_ok=True)
            path.write_bytes(data)


def run_cell(
    cell: Cell, folder: Path, simulate: bool = False, figures: bool = False
) -> pd.DataFrame:
    """Plan (and simulate) one cell into `folder`; return its rows of the sweep table.

    An infeasible scheme is a row with the planner's reason. A cell that raises
    becomes one row per scheme with the error as reason and leaves no folder,
    so the next run of the sweep retries it.
    """
    output = compute_cell(cell, simulate, figures)
    store_cell(cell, folder, output)
    return output.rows


# --------------------------------------------------------------------------- worker processes
PR_SET_PDEATHSIG = 1  # linux/prctl.h
START_METHOD: str | None = None  # None: chosen by `_context`; "fork", "forkserver", "spawn"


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


def _die(signum: int = signal.SIGTERM, frame: object = None) -> None:
    for scratch in list(_scratch):
        shutil.rmtree(scratch, ignore_errors=True)
    os._exit(128 + signum)


def _watch_parent(pid: int, period_s: float) -> None:
    while _parent_alive(pid):
        time.sleep(period_s)
    os.kill(os.getpid(), signal.SIGTERM)  # `_die` in the main thread, between two writes
    time.sleep(5.0)  # still in a long solver call: exit from here
    _die()


def _init_worker(sweep_pid: int) -> None:
    """Make a worker process die with the sweep that started it, leaving no scratch behind.

    Linux: PR_SET_PDEATHSIG sends SIGTERM when the worker's parent (the
    forkserver, which exits when the sweep does) dies; everywhere: a thread
    polls the sweep's pid. SIGTERM removes the scratch folder and exits. Ctrl-C
    is the sweep's to handle: it terminates the workers.
    """
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, _die)
    if sys.platform.startswith("linux"):
        import ctypes

        try:
            ctypes.CDLL(None, use_errno=True).prctl(PR_SET_PDEATHSIG, int(signal.SIGTERM))
        except (OSError, AttributeError):
            pass
    if not _parent_alive(sweep_pid):  # died before the prctl took effect
        _die()
    threading.Thread(target=_watch_parent, args=(sweep_pid, 0.2), daemon=True).start()


@contextmanager
def _worker_environment() -> Iterator[None]:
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


def _context(method: str | None = None) -> multiprocessing.context.BaseContext:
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
        context = multiprocessing.get_context("forkserver")
        context.set_forkserver_preload(["wsnsim.sweep", "pyarrow.parquet"])
        return context
    return multiprocessing.get_context("spawn")


# --------------------------------------------------------------------------- execution
def _completed(
    tasks: list[tuple[Cell, Path]], simulate: bool, figures: bool,
    workers: int, scheduler: str | None, dask: bool,
) -> Iterator[tuple[Cell, CellOutput]]:  # fmt: skip
    """Compute the tasks; yield (cell, output) as each finishes (the caller stores them)."""
    if not tasks:
        return
    if scheduler or dask:
        yield from _completed_dask(tasks, simulate, figures, workers, scheduler)
    elif workers == 1:
        for cell, folder in tasks:
            yield cell, compute_cell(cell, simulate, figures, folder.parent)
    else:
        yield from _completed_local(tasks, simulate, figures, workers)


def _completed_local(
    tasks: list[tuple[Cell, Path]], simulate: bool, figures: bool, workers: int
) -> Iterator[tuple[Cell, CellOutput]]:
    """`workers` local processes; this process computes cells too until the first one returns.

    The workers take a while to start (the forkserver imports cvxpy and
    pandas); this process, which has them imported already, uses that time.
    Each worker holds at most two cells at a time, so the cells are shared
    out as workers free up. On any exit (error, Ctrl-C, SIGTERM turned into
    an exception) the workers are terminated, not waited for.
    """
    queue = deque(cell for cell, _ in tasks)
    cells_dir = tasks[0][1].parent
    running: dict[Future, Cell] = {}
    helping = True
    with _worker_environment():
        pool = ProcessPoolExecutor(
            max_workers=workers,
            mp_context=_context(START_METHOD),
            initializer=_init_worker,
            initargs=(os.getpid(),),
        )
        try:
            while queue or running:
                while queue and len(running) < 2 * workers:
                    cell = queue.popleft()
                    running[pool.submit(compute_cell, cell, simulate, figures)] = cell
                if helping and any(f.done() for f in running):
                    helping = False
                if helping and queue:
                    cell = queue.pop()  # from the far end: the workers work from the front
                    yield cell, compute_cell(cell, simulate, figures, cells_dir)
                    continue
                done, _ = wait(running, return_when=FIRST_COMPLETED)
                for future in done:
                    yield running.pop(future), future.result()
        finally:
            _stop_workers(pool)
            pool.shutdown(wait=True, cancel_futures=True)


def _stop_workers(pool: ProcessPoolExecutor) -> None:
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


def _completed_dask(
    tasks: list[tuple[Cell, Path]],
    simulate: bool,
    figures: bool,
    workers: int,
    scheduler: str | None,
) -> Iterator[tuple[Cell, CellOutput]]:
    """The cells on Dask; their outputs come back to this process, which writes the folders."""
    from dask.distributed import Client, LocalCluster
    from dask.distributed import as_completed as dask_completed

    with ExitStack() as stack:
        if scheduler:
            try:
                client = stack.enter_context(Client(scheduler))
            except OSError as err:
                raise ConfigError(f"--scheduler {scheduler}: cannot connect ({err})") from None
        else:
            cluster = stack.enter_context(
                LocalCluster(
                    n_workers=workers, threads_per_worker=1, processes=True,
                    host="127.0.0.1", dashboard_address="127.0.0.1:0",
                )
            )  # fmt: skip
            client = stack.enter_context(Client(cluster))
        futures = {
            client.submit(compute_cell, c, simulate, figures, pure=False): c for c, _ in tasks
        }
        for future in dask_completed(futures):
            yield futures[future], future.result()


# --------------------------------------------------------------------------- the folder
def _recorded_config(folder: Path) -> dict | None:
    try:
        return json.loads((folder / "manifest.json").read_text())["config"]
    except (OSError, ValueError, KeyError):
        return None


def _finished(folder: Path, cell: Cell) -> bool:
    """Written whole by `run_cell` for this very config."""
    return (folder / CELL_TABLE).is_file() and _recorded_config(folder) == cell.config.model_dump(
        mode="json"
    )


def _write_atomic(path: Path, write: Callable[[Path], Any]) -> None:
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
    write(tmp)
    os.replace(tmp, path)


def _claim(out: Path, config: Config, cells: list[Cell], force: bool) -> None:
    """Make `out` this sweep's folder: refuse one from another config unless `force`.

    With `force`, a folder from another config keeps only the finished cells
    this grid shares with it; everything else in it is deleted.
    """
    if (
        out.exists()
        and any(out.iterdir())
        and _recorded_config(out) != config.model_dump(mode="json")
    ):
        if not force:
            raise ConfigError(
                f"--out {out}: folder exists and holds results of a different config (use --force)"
            )
        refuse_foreign(out, "sweep")  # --force replaces only another sweep's folder
        keep = {c.id for c in cells}
        for path in out.iterdir():
            if path.name == "cells" and path.is_dir():
                for cell in path.iterdir():
                    if cell.name not in keep:
                        shutil.rmtree(cell, ignore_errors=True)
            elif path.is_dir():
                shutil.rmtree(path)
            else:
                path.unlink()
    cells_dir = out / "cells"
    cells_dir.mkdir(parents=True, exist_ok=True)
    for leftover in cells_dir.glob(".*"):  # staging folders of cells killed mid-write
        shutil.rmtree(leftover, ignore_errors=True)


def _write_manifest(
    out: Path, config: Config, started: float, counts: dict[str, int], complete: bool
) -> None:
    record = manifest(config, "sweep", started, time.time()) | {
        "complete": complete,
        "cells": counts,
    }
    _write_atomic(out / "manifest.json", lambda p: p.write_text(json.dumps(record, indent=2)))


def _table(cells: list[Cell], out: Path, failed: dict[str, pd.DataFrame]) -> pd.DataFrame:
    """The sweep table in grid order, rebuilt from the cell folders (failed cells: their rows)."""
    parts = []
    for cell in cells:
        rows = failed.get(cell.id)
        if rows is None:
            rows = pd.read_parquet(out / "cells" / cell.id / CELL_TABLE)
        parts.append(rows.assign(cell=cell.index))
    table = pd.concat(parts, ignore_index=True)
    first = ["cell", "cell_id", *cells[0].params]
    return table[first + [c for c in table.columns if c not in first]]


def _write_table(table: pd.DataFrame, out: Path) -> None:
    _write_atomic(out / "sweep.parquet", lambda p: table.to_parquet(p, index=False))
    if len(table) <= SMALL_TABLE_ROWS:
        _write_atomic(out / "sweep.csv", lambda p: table.to_csv(p, index=False))
    else:
        (out / "sweep.csv").unlink(missing_ok=True)


def read_sweep(folder: Path) -> pd.DataFrame:
    """The sweep table `run_sweep` wrote into `folder`."""
    path = Path(folder) / "sweep.parquet"
    if not path.is_file():
        raise ConfigError(f"{folder}: no sweep table (sweep.parquet) there")
    return pd.read_parquet(path)


def run_sweep(
    config: Config,
    out: Path,
    workers: int = 1,
    scheduler: str | None = None,
    dask: bool = False,
    progress: Progress | None = None,
    force: bool = False,
) -> pd.DataFrame:
    """Run every cell of `config.sweep` not finished yet in `out`; return the sweep table.

    `workers` local processes (1: in this process); `dask=True`: a local Dask
    cluster of `workers` processes; `scheduler="tcp://host:port"`: a running
    Dask cluster (of its own size: `workers` and `dask` are then unused). The
    table (one row per cell and scheme, sorted by cell then scheme) does not
    depend on how it was run, apart from `WALL_TIME_COLUMNS`.
    `progress(done, total, left_s)` is called at the start and after each cell;
    with tqdm: `bar.total, bar.n = total, done; bar.refresh()`.
    Raises ConfigError for a bad sweep or a folder of another config (without `force`).
    """
    if workers < 1:
        raise ConfigError(f"--workers: must be at least 1 (got {workers})")
    out = Path(out)
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise ConfigError(f"--out {out}: cannot create its parent ({err.strerror})") from None
    with output_lock(out):  # one writer per folder, as for the other commands
        return _run_sweep(config, out, workers, scheduler, dask, progress, force)


def _run_sweep(
    config: Config,
    out: Path,
    workers: int,
    scheduler: str | None,
    dask: bool,
    progress: Progress | None,
    force: bool,
) -> pd.DataFrame:
    sweep = _sweep_of(config)
    cells = expand(config)
    _claim(out, config, cells, force)
    started = time.time()
    todo = [(c, out / "cells" / c.id) for c in cells if not _finished(out / "cells" / c.id, c)]
    total, done = len(cells), len(cells) - len(todo)
    counts = {"total": total, "reused": done, "computed": 0, "failed": 0}
    _write_manifest(out, config, started, counts, complete=False)
    if progress:
        progress(done, total, None if todo else 0.0)
    failed: dict[str, pd.DataFrame] = {}
    t0 = time.perf_counter()
    for n, (cell, output) in enumerate(
        _completed(todo, sweep.simulate, sweep.cell_figures, workers, scheduler, dask), start=1
    ):
        store_cell(cell, out / "cells" / cell.id, output)
        if output.files is None:
            failed[cell.id] = output.rows
        if n == 1 and len(todo) > 1 and (workers > 1 or dask):
            # the figures' modules (matplotlib: about 0.5 s) load while the workers compute,
            # not after them; started once the workers exist, so none is forked mid-import
            threading.Thread(target=importlib.import_module, args=("wsnsim.report",)).start()
        done += 1
        if progress:
            progress(done, total, (time.perf_counter() - t0) / n * (total - done))
    table = _table(cells, out, failed)
    _write_table(table, out)
    from wsnsim.report import report

    report(out)
    counts |= {"computed": len(todo) - len(failed), "failed": len(failed)}
    _write_manifest(out, config, started, counts, complete=True)
    return table


def deterministic(table: pd.DataFrame, drop: Iterable[str] = WALL_TIME_COLUMNS) -> pd.DataFrame:
    """The table without its wall-time columns: equal for equal sweeps however they ran."""
    return table.drop(columns=[c for c in drop if c in table.columns])
