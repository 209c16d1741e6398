"""Figures drawn again from saved tables, without planning or simulating: `report(dir)`.

Each figure is written as `<name>.png` (or in the formats `wsnsim.formats.figure_formats`
chose) next to `<name>.csv`, the data it shows.
The figures are the sweep's `figures` (see `wsnsim.config.SweepFigure`), or by
default theta (and, for simulated sweeps, the lifetime) against each swept key.
Like every writer of an output folder (`wsnsim.outputs`), `report` draws into a staging
folder and moves the figures in only over files the manifest lists, never through a link,
then lists them in the manifest.
"""

from __future__ import annotations

import shutil
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from wsnsim.config import Config, ConfigError, Range, Sweep, SweepFigure, validate
from wsnsim.grid import (
    WALL_TIME_COLUMNS,
    column_value,
    figure_name,
    figure_x,
    figures,
    read_sweep,
)
from wsnsim.outputs import (
    add_files,
    output_lock,
    owned_files,
    read_manifest,
    refuse_links,
    staging_folder,
    write_manifest,
)
from wsnsim.pipeline import load_plans
from wsnsim.plan import load_plan
from wsnsim.plots import (
    plot_alive,
    plot_energy_by_state,
    plot_schedule,
    plot_trajectories,
    plot_trajectory_overlay,
)
from wsnsim.plots_sweep import legend_label, plot_front, plot_lifetime, plot_theta, plot_uav_energy
from wsnsim.replicates import REPLICATE_FOLDER

__all__ = ["figure_name", "figures", "report"]


def _select(table: pd.DataFrame, where: Mapping[str, Any]) -> pd.DataFrame:
    """Rows whose swept values match `where` (numbers to 1e-9 relative)."""
    keep = pd.Series(True, index=table.index)
    for key, value in where.items():
        column = table[key]
        if isinstance(value, int | float) and pd.api.types.is_numeric_dtype(column):
            keep &= np.isclose(column.astype(float), value, rtol=1e-9, atol=0.0)
        else:
            keep &= column == column_value(value)
    return table[keep]


def _labels(data: pd.DataFrame, keys: list[str]) -> pd.Series:
    """Per row, a legend label of the swept keys that vary in `data` ("" when none does)."""
    varying = [k for k in keys if data[k].nunique() > 1]
    if not varying:
        return pd.Series("", index=data.index)
    return data.apply(lambda row: ", ".join(legend_label(k, row[k]) for k in varying), axis=1)


def _config_of(folder: Path) -> Config:
    """The config recorded in `folder`'s manifest (ConfigError when there is none)."""
    record = read_manifest(folder)
    config = record.get("config") if record else None
    if not isinstance(config, dict):
        raise ConfigError(f"{folder}: not a wsnsim output folder (no readable manifest.json)")
    return validate(config)


def _log_axis(axis: Range | tuple[Any, ...]) -> bool:
    """A log range, or a list of positive numbers spanning two decades or more."""
    if isinstance(axis, Range):
        return axis.log
    numbers = [v for v in axis if isinstance(v, int | float) and not isinstance(v, bool)]
    return len(numbers) == len(axis) and min(numbers) > 0 and max(numbers) >= 100 * min(numbers)


def _against(
    fig: SweepFigure, sweep: Sweep, table: pd.DataFrame, folder: Path, dest: Path
) -> list[Path]:
    """Theta, lifetime or UAV energy per scheme against one swept key (Fig. 2(a), 2(b))."""
    x, name = figure_x(fig, sweep), figure_name(fig, sweep)
    data = _select(table, fig.where)
    data = data.assign(series=_labels(data, [k for k in sweep.axes if k != x]))
    data = data.drop(columns=[c for c in WALL_TIME_COLUMNS if c in data])
    axis = sweep.axes[x]
    log_x, reverse_x = _log_axis(axis), isinstance(axis, Range) and axis.start > axis.stop
    csv, png = dest / f"{name}.csv", dest / f"{name}.png"
    data.to_csv(csv, index=False)
    drawers: dict[str, Callable[..., Path]] = {
        "theta": plot_theta,
        "lifetime": plot_lifetime,
        "uav_energy": plot_uav_energy,
    }
    draw = drawers[fig.kind]
    draw(data, x, png, log_x=log_x, reverse_x=reverse_x, title=fig.title)
    return [png, csv]


def _front(
    fig: SweepFigure, sweep: Sweep, table: pd.DataFrame, folder: Path, dest: Path
) -> list[Path]:
    """Theta against the UAV's energy per mission, swept over key `x` (the budget), one
    line per value of the other keys."""
    x, name = figure_x(fig, sweep), figure_name(fig, sweep)
    data = _select(table, fig.where)
    data = data.assign(series=_labels(data, [k for k in sweep.axes if k != x]))
    data = data.drop(columns=[c for c in WALL_TIME_COLUMNS if c in data])
    csv, png = dest / f"{name}.csv", dest / f"{name}.png"
    data.to_csv(csv, index=False)
    plot_front(data, png, title=fig.title)
    return [png, csv]


def _chosen(fig: SweepFigure, table: pd.DataFrame) -> pd.DataFrame:
    """The feasible rows of `fig.scheme` in the cells `fig.where` picks."""
    data = _select(table, fig.where)
    return data[(data["scheme"] == fig.scheme) & data["feasible"].astype(bool)]


def _trajectories(
    fig: SweepFigure, sweep: Sweep, table: pd.DataFrame, folder: Path, dest: Path
) -> list[Path]:
    """One scheme's trajectories of the chosen cells overlaid (Fig. 1(a) for several T)."""
    name = figure_name(fig, sweep)
    cells = _chosen(fig, table)
    if cells.empty:
        return []
    labels = _labels(cells, list(sweep.axes)).replace("", fig.scheme)
    tracks = pd.concat(
        [
            pd.read_csv(folder / "cells" / row.cell_id / fig.scheme / "trajectory.csv").assign(
                cell=row.cell, cell_id=row.cell_id, label=label
            )
            for row, label in zip(cells.itertuples(), labels, strict=True)
        ],
        ignore_index=True,
    )
    csv, png = dest / f"{name}.csv", dest / f"{name}.png"
    tracks.to_csv(csv, index=False)
    config = _config_of(folder / "cells" / cells["cell_id"].iloc[0])
    title = fig.title or f"UAV trajectories ({fig.scheme})"
    plot_trajectory_overlay(
        tracks,
        config.sensor_positions_m(),
        config.uav.starts_m()[0],
        config.uav.ends_m()[0],
        png,
        title,
    )
    return [png, csv]


def _schedule_rows(folder: Path) -> pd.DataFrame:
    """A scheme folder's schedule table; in a cell the previous release wrote (a sweep resumes
    with it), its `schedule.csv` of every pair, cut to the scheduled ones as written now."""
    old = folder / "schedule.csv"
    if (folder / "schedule.parquet").exists() or not old.exists():
        return pd.read_parquet(folder / "schedule.parquet")
    rows = pd.read_csv(old)
    return rows[(rows["x"] != 0) | (rows["blocks"] != 0)].reset_index(drop=True)


def _schedules(
    fig: SweepFigure, sweep: Sweep, table: pd.DataFrame, folder: Path, dest: Path
) -> list[Path]:
    """One scheme's wake-up schedule in each chosen cell (Fig. 1(b)), cell id added if several."""
    cells = _chosen(fig, table)
    paths = []
    for row in cells.itertuples():
        name = figure_name(fig, sweep) + (f"_{row.cell_id}" if len(cells) > 1 else "")
        d = folder / "cells" / row.cell_id / fig.scheme
        _schedule_rows(d).assign(cell=row.cell, cell_id=row.cell_id).to_csv(
            dest / f"{name}.csv", index=False
        )
        paths += [
            plot_schedule(load_plan(d / "plan.npz"), dest / f"{name}.png"),
            dest / f"{name}.csv",
        ]
    return paths


_DRAW = {
    "theta": _against,
    "lifetime": _against,
    "uav_energy": _against,
    "trajectories": _trajectories,
    "schedule": _schedules,
    "front": _front,
}


def report(folder: Path, lock: bool = True) -> list[Path]:
    """Redraw the figures of a sweep, run, plan or simulate folder from its saved tables.

    Nothing is planned or simulated again; returns the files written. Refused (OutputError)
    before drawing: a folder that is or holds a symbolic link, or another writer's; and,
    after drawing, a figure whose file there the manifest does not list. `lock=False`: the
    caller holds the folder's `output_lock` (a sweep, at its end).
    """
    folder = Path(folder)
    config = _config_of(folder)
    refuse_links(folder, "report")
    if not lock:
        return _report(folder, config)
    with output_lock(folder):
        return _report(folder, config)


def _report(folder: Path, config: Config) -> list[Path]:
    """Draw into a staging folder beside `folder`, then move the figures in."""
    tmp = staging_folder(folder)
    try:
        if config.sweep is None:
            _run_figures(folder, tmp)
        else:
            table = read_sweep(folder)
            for fig in figures(config.sweep):
                _DRAW[fig.kind](fig, config.sweep, table, folder, tmp)
        owned = owned_files(folder) or []  # the figures in `tmp`: each in every chosen format
        names = add_files(tmp, folder, owned)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    record = read_manifest(folder)
    if record is not None:  # the figures are wsnsim's files from now on
        record["files"] = sorted(set(owned) | set(names))
        write_manifest(folder, record)
    return [folder / name for name in names]


def _run_figures(folder: Path, dest: Path) -> list[Path]:
    """The figures `wsnsim plan --figures`/`simulate`/`run` draw, from the saved plans and
    rounds table of `folder`, into `dest`."""
    paths = []
    # every input read before the first figure is drawn: a broken one leaves nothing new
    plans = load_plans(folder) if any(folder.glob("*/plan.npz")) else None
    rounds = None
    if (folder / "rounds.parquet").exists():
        rounds = pd.read_parquet(folder / "rounds.parquet")
    if plans is not None:
        paths.append(plot_trajectories(plans, dest / "trajectories.png"))
        for plan in plans:
            if plan.feasible:
                (dest / plan.scheme).mkdir(exist_ok=True)
                paths.append(plot_schedule(plan, dest / plan.scheme / "schedule.png"))
    if rounds is not None:
        paths += [
            plot_alive(rounds, dest / "alive.png"),
            plot_energy_by_state(rounds, dest / "energy_by_state.png"),
        ]
    for sub in sorted(folder.glob(REPLICATE_FOLDER.format("*"))):  # run --replicates N
        if sub.is_dir():
            (dest / sub.name).mkdir()
            paths += _run_figures(sub, dest / sub.name)
    return paths
