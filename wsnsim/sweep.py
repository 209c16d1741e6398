"""Parameter sweeps: a grid of config overrides, run cell by cell, locally or on Dask, resumably.

A sweep folder holds

    manifest.json            the sweep's config, command line, versions, times and the files
                             it wrote at the top (rewritten at the end)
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
One sweep at a time per folder; like every output folder (`wsnsim.outputs`) it is
never written through a symbolic link and only files its manifests list are deleted.
"""

from __future__ import annotations

import importlib
import os
import shutil
import tempfile
import threading
import time
from collections import deque
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from contextlib import ExitStack, contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from wsnsim.config import Config, ConfigError, Sweep, validate
from wsnsim.formats import FIGURE_FORMATS, chosen_formats, figure_formats
from wsnsim.grid import (
    CELL_COLUMNS,
    WALL_TIME_COLUMNS,
    Cell,
    deterministic,
    expand,
    figure_name,
    figures,
    read_sweep,
    sweep_of,
)
from wsnsim.outputs import (
    MANIFEST,
    STAGING_MARK,
    OutputError,
    add_files,
    check_out,
    manifest,
    output_lock,
    owned_files,
    plain_file,
    read_manifest,
    refuse_foreign,
    refuse_links,
    remove_owned,
    staged_output,
    staging_folder,
    write_manifest,
)
from wsnsim.pipeline import make_plans, run, write_plans
from wsnsim.plan import Plan
from wsnsim.results import PLAN_SUMMARY_COLUMNS, merge_by_scheme, plan_summary
from wsnsim.workers import SCRATCH, context, init_worker, stop_workers, worker_environment

__all__ = [
    "CELL_COLUMNS",
    "MAX_WORKERS_PER_CORE",
    "WALL_TIME_COLUMNS",
    "Cell",
    "CellOutput",
    "Progress",
    "compute_cell",
    "deterministic",
    "expand",
    "max_workers",
    "read_sweep",
    "run_sweep",
    "store_cell",
]

Progress = Callable[[int, int, float | None], None]
"""`progress(done, total, left_s)`: cells finished, cells in the grid, estimated seconds left."""

CELL_TABLE = "cell.parquet"
SMALL_TABLE_ROWS = 10_000  # sweep.csv is written up to this many rows
MAX_WORKERS_PER_CORE = 4  # more processes than this per core only thrash: refused
START_METHOD: str | None = None  # None: chosen by `workers.context`; "fork", "forkserver", ...


def max_workers() -> int:
    """The most `--workers` a sweep accepts here: `MAX_WORKERS_PER_CORE` per CPU core."""
    return MAX_WORKERS_PER_CORE * (os.cpu_count() or 1)


# --------------------------------------------------------------------------- one cell
def _with_simulation(
    rows: pd.DataFrame, config: Config, plans: list[Plan], folder: Path, figures: bool
) -> pd.DataFrame:
    """Simulate the plans into `folder` (its figures too with `figures`); add the summary
    and lifetime columns to `rows`."""
    from wsnsim.sim import write_simulation

    result, _ = run(config, plans)  # the adaptive scheme under its closed loop, as `wsnsim run`
    write_simulation(result, folder, figures)
    return merge_by_scheme(rows, (result.summary, result.lifetime))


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


def compute_cell(
    cell: Cell,
    simulate: bool = False,
    figures: Sequence[str] = (),
    scratch_in: Path | None = None,
) -> CellOutput:
    """Plan (and simulate) one cell in a private scratch folder; return its rows and files.

    Runs wherever the cell is computed (this process, a worker process, a Dask
    worker): it writes nothing but its own scratch folder, deleted before it
    returns, so workers need no file system shared with the sweep folder. The
    scratch folder is made in `scratch_in` (default: the system's temporary
    folder); the sweep's own process uses its `cells/` folder, where a run
    killed mid-cell leaves a marked dot-folder that the next run removes.
    A cell that raises gives one row per scheme with the error as reason and no files.
    `figures`: the formats to draw the cell's own figures in (`wsnsim.formats`; the
    command's, passed on, since a worker process has not chosen any); empty: none.
    """
    scratch = Path(
        tempfile.mkdtemp(prefix=".scratch-" if scratch_in else "wsnsim-cell-", dir=scratch_in)
    )
    SCRATCH.add(scratch)
    try:
        (scratch / STAGING_MARK).touch()
        plans = make_plans(cell.config)
        with figure_formats(figures or FIGURE_FORMATS[:1]):
            write_plans(plans, scratch, bool(figures))
            rows = _with_params(plan_summary(plans), cell)
            if simulate:
                rows = _with_simulation(rows, cell.config, plans, scratch, bool(figures))
        rows.to_parquet(scratch / CELL_TABLE, index=False)
        files = {
            p.relative_to(scratch).as_posix(): p.read_bytes()
            for p in sorted(scratch.rglob("*"))
            if p.is_file() and p.name != STAGING_MARK
        }
        return CellOutput(rows, files)
    except Exception as err:  # a failed cell is a row with its reason, not the end of the sweep
        return CellOutput(_with_params(_error_rows(cell.config, err), cell), None)
    finally:
        shutil.rmtree(scratch, ignore_errors=True)
        SCRATCH.discard(scratch)


def store_cell(
    cell: Cell, folder: Path, output: CellOutput, argv: Sequence[str] | None = None
) -> None:
    """Write a computed cell into `folder`, whole or not at all (a failed cell: nothing)."""
    if output.files is None:
        return
    command = f"sweep cell {cell.id}"
    with staged_output(folder, cell.config, command, force=True, argv=argv) as tmp:
        for name, data in output.files.items():
            path = tmp / name
            path.parent.mkdir(parents=True, exist_ok=True)
            path.write_bytes(data)


# --------------------------------------------------------------------------- execution
def _completed(
    tasks: list[tuple[Cell, Path]], simulate: bool, figures: Sequence[str],
    workers: int, client: Any, dask: bool,
) -> Iterator[tuple[Cell, CellOutput]]:  # fmt: skip
    """Compute the tasks on at most one worker per task; yield (cell, output) as each
    finishes (the caller stores them). `client`: a connected Dask client, or None."""
    if not tasks:
        return
    workers = min(workers, len(tasks))
    if client is not None or dask:
        yield from _completed_dask(tasks, simulate, figures, workers, client)
    elif workers == 1:
        for cell, folder in tasks:
            yield cell, compute_cell(cell, simulate, figures, folder.parent)
    else:
        yield from _completed_local(tasks, simulate, figures, workers)


def _completed_local(
    tasks: list[tuple[Cell, Path]], simulate: bool, figures: Sequence[str], workers: int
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
    with worker_environment():
        pool = ProcessPoolExecutor(
            max_workers=workers,
            mp_context=context(START_METHOD),
            initializer=init_worker,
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
            stop_workers(pool)
            pool.shutdown(wait=True, cancel_futures=True)


@contextmanager
def _scheduler(address: str | None) -> Iterator[Any]:
    """A Dask client connected to the running cluster at `address` (None: no client).

    Connected before the sweep touches its folder, so a bad or unreachable address is one
    line (ConfigError) and leaves nothing behind.
    """
    if not address:
        yield None
        return
    from dask.distributed import Client

    try:
        client = Client(address, timeout=10)
    except (OSError, ValueError, TypeError, TimeoutError) as err:
        first = (str(err).splitlines() or [type(err).__name__])[0][:160]
        raise ConfigError(f"--scheduler {address}: cannot connect ({first})") from None
    with client:
        yield client


def _completed_dask(
    tasks: list[tuple[Cell, Path]],
    simulate: bool,
    figures: Sequence[str],
    workers: int,
    client: Any,
) -> Iterator[tuple[Cell, CellOutput]]:
    """The cells on Dask (`client`, else a local cluster of `workers` processes); their
    outputs come back to this process, which writes the folders."""
    from dask.distributed import Client, LocalCluster
    from dask.distributed import as_completed as dask_completed

    with ExitStack() as stack:
        if client is None:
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
def _finished(folder: Path, cell: Cell) -> bool:
    """Written whole by `store_cell` for this very config."""
    record = read_manifest(folder)
    config = record.get("config") if record else None
    return (folder / CELL_TABLE).is_file() and config == cell.config.model_dump(mode="json")


def _remove_cell(folder: Path) -> None:
    """Delete what wsnsim wrote in the cell folder `folder` (its manifest's files, then the
    manifest); anything else there is kept, and the folder with it."""
    record = read_manifest(folder)
    if not str((record or {}).get("command", "")).startswith("sweep cell "):
        return
    remove_owned(folder, owned_files(folder) or [])
    (folder / MANIFEST).unlink()
    if not any(folder.iterdir()):
        folder.rmdir()


def _claim(out: Path, config: Config, cells: list[Cell], force: bool) -> list[str]:
    """Make `out` this sweep's folder; return the files at its top this sweep may replace.

    A folder wsnsim did not write, or another command wrote, is refused; one from another
    sweep config too, unless `force`: it then keeps the finished cells this grid shares with
    it, and loses only what the old sweep's manifests list (its top files, its other cells).
    """
    refuse_links(out)
    mine = config.model_dump(mode="json")
    owned: list[str] = []
    if out.exists() and any(out.iterdir()):
        refuse_foreign(out, "sweep")
        record = read_manifest(out) or {}
        owned = owned_files(out) or _legacy_files(out, record)
        _refuse_foreign_targets(out, config, owned)
        if record.get("config") != mine:
            if not force:
                raise OutputError(
                    f"--out {out}: folder exists and holds results of a different config "
                    "(use --force)"
                )
            keep = {c.id for c in cells}
            remove_owned(out, owned)
            owned = []
            if (out / "cells").is_dir():
                for cell in (out / "cells").iterdir():
                    if cell.name not in keep and cell.is_dir():
                        _remove_cell(cell)
    cells_dir = out / "cells"
    cells_dir.mkdir(parents=True, exist_ok=True)
    for leftover in cells_dir.glob(".*"):  # scratch and staging folders of killed runs
        if leftover.is_dir() and plain_file(leftover, STAGING_MARK):
            shutil.rmtree(leftover, ignore_errors=True)
    return owned_files(out) or owned


STATISTICS_TABLE = "statistics.csv"  # written by sweeps with replicates


def _top_names(sweep: Sweep | None) -> list[str]:
    """The files a sweep writes at its folder's top: the sweep table, the statistics, and
    each figure's PNG and CSV (`sweep` None: a config this release no longer reads, whose
    tables are still known)."""
    names = ["sweep.parquet", "sweep.csv", STATISTICS_TABLE]
    if sweep is not None:
        stems = [figure_name(f, sweep) for f in figures(sweep)]
        names += [f"{stem}{suffix}" for stem in stems for suffix in (".png", ".csv")]
    return names


def _legacy_files(out: Path, record: dict) -> list[str]:
    """The top files of a sweep folder written before sweep manifests listed them, those
    that are plain files there (so that folder is resumed, not refused as foreign)."""
    if record.get("command") != "sweep" or "files" in record:
        return []
    config = record.get("config")
    try:
        sweep = validate(config).sweep if isinstance(config, dict) else None
    except ConfigError:
        sweep = None
    return [n for n in _top_names(sweep) if plain_file(out, n)]


def _refuse_foreign_targets(out: Path, config: Config, owned: list[str]) -> None:
    """Refuse, before computing, a folder holding a file this sweep would write at its top
    that wsnsim did not write (it is found otherwise only when the results move in)."""
    for name in _top_names(config.sweep):
        if (out / name).exists() and name not in owned:
            raise OutputError(f"--out {out}: {name} there was not written by wsnsim; move it away")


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


def statistics(table: pd.DataFrame, sweep: Sweep) -> pd.DataFrame:
    """Per swept point and scheme, over the replicates: n, n_feasible and every metric's
    mean, std and 95 % interval (`wsnsim.stats.replicate_statistics`; wall times left out)."""
    from wsnsim.stats import replicate_statistics

    return replicate_statistics(table, list(sweep.axes), skip=WALL_TIME_COLUMNS)


def _write_table(table: pd.DataFrame, out: Path, owned: list[str], sweep: Sweep) -> list[str]:
    """Install sweep.parquet (and sweep.csv when small; statistics.csv with replicates) in
    `out`; return the files owned now."""
    tmp = staging_folder(out)
    try:
        table.to_parquet(tmp / "sweep.parquet", index=False)
        if len(table) <= SMALL_TABLE_ROWS:
            table.to_csv(tmp / "sweep.csv", index=False)
        if sweep.replicates > 1:
            statistics(table, sweep).to_csv(tmp / STATISTICS_TABLE, index=False)
        new = add_files(tmp, out, owned)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    if len(table) > SMALL_TABLE_ROWS and "sweep.csv" in owned:
        remove_owned(out, ["sweep.csv"])
    return sorted(set(owned_files(out) or []) | set(new))


def run_sweep(
    config: Config,
    out: Path,
    workers: int = 1,
    scheduler: str | None = None,
    dask: bool = False,
    progress: Progress | None = None,
    force: bool = False,
    argv: Sequence[str] | None = None,
) -> pd.DataFrame:
    """Run every cell of `config.sweep` not finished yet in `out`; return the sweep table.

    `workers` local processes (1: in this process; never more than cells to compute, and
    at most `max_workers()`); `dask=True`: a local Dask cluster of `workers` processes;
    `scheduler="tcp://host:port"`: a running Dask cluster (of its own size: `workers` and
    `dask` are then unused). The table (one row per cell and scheme, sorted by cell then
    scheme) does not depend on how it was run, apart from `WALL_TIME_COLUMNS`.
    `progress(done, total, left_s)` is called at the start and after each cell;
    with tqdm: `bar.total, bar.n = total, done; bar.refresh()`. `argv`, the command line,
    goes into the manifests.
    Raises ConfigError for a bad sweep, workers or scheduler, OutputError for a folder it
    may not write (another config's without `force`); either before computing anything.
    """
    if workers < 1:
        raise ConfigError(f"--workers: must be at least 1 (got {workers})")
    if workers > max_workers():
        raise ConfigError(
            f"--workers: at most {max_workers()} ({MAX_WORKERS_PER_CORE} per CPU core of "
            f"this machine; got {workers})"
        )
    cells = expand(config)
    with _scheduler(scheduler) as client:  # before the folder: a bad address leaves nothing
        out = check_out(Path(out))
        with output_lock(out):  # one writer per folder, as for the other commands
            created = not out.exists()
            fresh = created or not any(out.iterdir())
            owned = _claim(out, config, cells, force)
            try:
                return _run_sweep(config, out, cells, owned, workers, client, dask, progress, argv)
            except BaseException:
                if fresh and not any((out / "cells").iterdir()):  # nothing to resume: no folder
                    (out / MANIFEST).unlink(missing_ok=True)
                    (out / "cells").rmdir()
                    if created and not any(out.iterdir()):
                        out.rmdir()
                raise


def _run_sweep(
    config: Config,
    out: Path,
    cells: list[Cell],
    owned: list[str],
    workers: int,
    client: Any,
    dask: bool,
    progress: Progress | None,
    argv: Sequence[str] | None,
) -> pd.DataFrame:
    sweep = sweep_of(config)
    started = time.time()
    todo = [(c, out / "cells" / c.id) for c in cells if not _finished(out / "cells" / c.id, c)]
    total, done = len(cells), len(cells) - len(todo)
    counts = {"total": total, "reused": done, "computed": 0, "failed": 0}

    def record(complete: bool) -> None:
        write_manifest(
            out,
            manifest(config, "sweep", started, time.time(), argv)
            | {"complete": complete, "cells": counts, "files": owned},
        )

    record(complete=False)
    if progress:
        progress(done, total, None if todo else 0.0)
    failed: dict[str, pd.DataFrame] = {}
    cell_figures = chosen_formats() if sweep.cell_figures else ()
    t0 = time.perf_counter()
    parallel = min(workers, len(todo)) > 1 or dask
    for n, (cell, output) in enumerate(
        _completed(todo, sweep.simulate, cell_figures, workers, client, dask), start=1
    ):
        store_cell(cell, out / "cells" / cell.id, output, argv)
        if output.files is None:
            failed[cell.id] = output.rows
        if n == 1 and len(todo) > 1 and parallel:
            # the figures' modules (matplotlib: about 0.5 s) load while the workers compute,
            # not after them; started once the workers exist, so none is forked mid-import
            threading.Thread(target=importlib.import_module, args=("wsnsim.report",)).start()
        done += 1
        if progress:
            progress(done, total, (time.perf_counter() - t0) / n * (total - done))
    table = _table(cells, out, failed)
    owned = _write_table(table, out, owned, sweep)
    record(complete=False)  # the table's files listed before the figures are added
    from wsnsim.report import report

    report(out, lock=False)
    owned = owned_files(out) or []
    counts |= {"computed": len(todo) - len(failed), "failed": len(failed)}
    record(complete=True)
    return table
