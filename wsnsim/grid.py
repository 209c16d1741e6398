"""A sweep's grid and table: the cells of a config's sweep section, their ids, and the columns
of the sweep table (light: the figures in `wsnsim.report` read it without the sweep machinery).
"""

from __future__ import annotations

import hashlib
import itertools
import json
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import pandas as pd

from wsnsim.config import (
    Config,
    ConfigError,
    Sweep,
    SweepFigure,
    apply_overrides,
    check_simulation,
    validate,
)

__all__ = [
    "CELL_COLUMNS",
    "WALL_TIME_COLUMNS",
    "Cell",
    "column_value",
    "deterministic",
    "expand",
    "figure_name",
    "figure_x",
    "figures",
    "read_sweep",
    "sweep_of",
]

CELL_COLUMNS = ["cell", "cell_id", "replicate", "seed"]
"""Columns naming a row's cell; the swept keys follow `cell_id` (in axis order)."""

WALL_TIME_COLUMNS = ["solve_s", "solver_s"]
"""Columns that measure wall time: they vary from run to run, everything else must not."""


@dataclass(frozen=True)
class Cell:
    """One point of a sweep's grid."""

    index: int  # position in grid order (axes in config order, last fastest, then replicate)
    id: str  # hash of the resolved config: the cell's folder name
    params: dict[str, Any]  # swept key -> value (lists as JSON text), then replicate and seed
    config: Config  # the resolved config, without a sweep section


def sweep_of(config: Config) -> Sweep:
    """The config's sweep section (ConfigError when it has none)."""
    if config.sweep is None:
        raise ConfigError("sweep: the config has no sweep section")
    return config.sweep


def column_value(value: Any) -> Any:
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
    sweep = sweep_of(config)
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
            if sweep.simulate:
                check_simulation(cell_config)
        except ConfigError as err:
            where = ", ".join(f"{k}={v!r}" for k, v in overrides)
            raise ConfigError(f"sweep cell {where}: {err}") from None
        params = {k: column_value(v) for k, v in zip(keys, values, strict=True)}
        params |= {"replicate": replicate, "seed": cell_config.seed}
        cells.append(Cell(index, _cell_id(cell_config), params, cell_config))
    if len({c.id for c in cells}) != len(cells):
        raise ConfigError("sweep.axes: two cells resolve to the same config")
    return cells


def read_sweep(folder: Path) -> pd.DataFrame:
    """The sweep table `wsnsim.sweep.run_sweep` wrote into `folder`."""
    path = Path(folder) / "sweep.parquet"
    if not path.is_file():
        raise ConfigError(f"{folder}: no sweep table (sweep.parquet) there")
    return pd.read_parquet(path)


def deterministic(table: pd.DataFrame, drop: Iterable[str] = WALL_TIME_COLUMNS) -> pd.DataFrame:
    """The table without its wall-time columns: equal for equal sweeps however they ran."""
    return table.drop(columns=[c for c in drop if c in table.columns])


# --------------------------------------------------------------------------- figures
# what a sweep draws follows from its config alone: named here, drawn by wsnsim.report
def figures(sweep: Sweep) -> list[SweepFigure]:
    """The sweep's figures: as configured, or theta (and lifetime) against each swept key."""
    if sweep.figures is not None:
        return list(sweep.figures)
    kinds: tuple[Literal["theta", "lifetime"], ...] = ("theta",)
    if sweep.simulate:
        kinds = ("theta", "lifetime")
    return [SweepFigure(kind=kind, x=key) for key in sweep.axes for kind in kinds]


def figure_x(fig: SweepFigure, sweep: Sweep) -> str:
    """The swept key a figure is drawn against: its `x`, or the first axis."""
    return fig.x or next(iter(sweep.axes))


def figure_name(fig: SweepFigure, sweep: Sweep) -> str:
    """File stem of a figure: its name, or `<kind>_<x>` (`theta_data_bits`)."""
    if fig.name:
        return fig.name
    if fig.kind in ("theta", "lifetime", "uav_energy", "front"):
        return f"{fig.kind}_{figure_x(fig, sweep).rsplit('.', 1)[-1]}"
    return f"{fig.kind}_{fig.scheme}"
