"""Replicates of one run (`wsnsim run CONFIG --replicates N`) and statistics over them.

Replicate r runs the config with the scenario seed `seed + r`, exactly as replicate r of a
sweep's cell does (`wsnsim.grid.expand`): the random layout (unless `sensors.random.seed`
fixes it), the fading draws and every other stream are spawned from that seed. The run's
folder holds

    replicate_<r>/     what `wsnsim run CONFIG --seed <seed + r>` writes: plans, tables, figures
    replicates.csv     one row per replicate and scheme: `replicate`, `seed`, then the columns
                       of plan_summary.csv, summary.csv and lifetime.csv (each once), as a
                       sweep's rows
    statistics.csv     per scheme over the replicates: n, n_feasible and every metric's mean,
                       std and 95 % Student-t interval (`wsnsim.stats`; wall times left out)
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

import pandas as pd

from wsnsim.config import MAX_SWEEP_CELLS, Config, ConfigError, Sweep
from wsnsim.grid import WALL_TIME_COLUMNS, Cell, expand

if TYPE_CHECKING:
    from wsnsim.plan import Plan
    from wsnsim.simulation import SimulationResult

__all__ = [
    "REPLICATES_TABLE",
    "REPLICATE_FOLDER",
    "STATISTICS_TABLE",
    "replicate_cells",
    "replicate_rows",
    "replicate_summary",
]

REPLICATE_FOLDER = "replicate_{}"
REPLICATES_TABLE = "replicates.csv"
STATISTICS_TABLE = "statistics.csv"  # a sweep's name too; not imported: no sweep machinery here


def replicate_cells(config: Config, n: int) -> list[Cell]:
    """The `n` replicates of `config` (each a `Cell`: its config with seed `seed + r`, and
    params `{"replicate": r, "seed": seed + r}`); ConfigError for a bad `n`."""
    if not 1 <= n <= MAX_SWEEP_CELLS:
        raise ConfigError(f"--replicates: must be an integer from 1 to {MAX_SWEEP_CELLS} (got {n})")
    return expand(config.model_copy(update={"sweep": Sweep(replicates=n, simulate=True)}))


def replicate_rows(
    cell: Cell, plans: Sequence[Plan], result: SimulationResult | None
) -> pd.DataFrame:
    """The replicate's rows of replicates.csv: one per scheme, `replicate` and `seed` first,
    then the plan summary's columns and (`result`: when simulated) the summary's and the
    lifetime table's (each column once)."""
    from wsnsim.results import merge_by_scheme, plan_summary

    rows = plan_summary(plans)
    rows = pd.concat([pd.DataFrame(cell.params, index=rows.index), rows], axis=1)
    if result is None:
        return rows
    return merge_by_scheme(rows, (result.summary, result.lifetime))


def replicate_summary(table: pd.DataFrame) -> pd.DataFrame:
    """statistics.csv from replicates.csv: per scheme, n, n_feasible and each metric's mean,
    std and 95 % interval over the feasible replicates (as a sweep's statistics table)."""
    from wsnsim.stats import replicate_statistics

    return replicate_statistics(table, [], skip=WALL_TIME_COLUMNS)
