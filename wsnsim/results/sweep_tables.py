"""The declarations of the sweep tables (`sweep.parquet`, `statistics.csv`), apart from
those of a single run's tables (`wsnsim.results.columns`), which include them in TABLES."""

from __future__ import annotations

from wsnsim.results.schema import Column, Table

__all__ = ["SWEEP_TABLES"]

SWEEP_TABLES = (
    Table(
        "sweep",
        "`sweep.parquet`, `sweep.csv`",
        "`wsnsim sweep`",
        "per (cell, scheme); a cell is one point of the grid and one replicate",
        (
            Column("cell", "int", "", "the cell's index in grid order, from 0"),
            Column("cell_id", "str", "", "the cell's folder under `cells/` (a hash of its config)"),
            Column(
                "<swept key>",
                "float",
                "the key's",
                "one column per key of `sweep.axes`, named by the dotted key "
                "(`sensors.data_bits`), in the config's unit",
            ),
            Column("replicate", "int", "", "replicate number, from 0 (`sweep.replicates`)"),
            Column("seed", "int", "", "the cell's seed: the config's seed + replicate"),
        ),
        "Then every column of `plan_summary.csv`; with `sweep.simulate`, also those of "
        "`summary.csv` and `lifetime.csv` (each column once). The figures' data "
        "(`<figure>.csv` next to each `<figure>.png`) are these rows with a `series` "
        "column (the legend label of the other swept keys); trajectory and schedule "
        "figures' data are `trajectory.csv`/`schedule.parquet` rows with `cell`, `cell_id` "
        "(and `label`, the legend entry).",
        keys=("cell", "scheme"),
    ),
    Table(
        "statistics",
        "`statistics.csv`",
        "`wsnsim sweep` with `sweep.replicates` > 1; `wsnsim run --replicates N`",
        "per swept point (a run: per scheme) and scheme, over its replicates",
        (
            Column(
                "<swept key>",
                "float",
                "the key's",
                "one column per key of `sweep.axes`, as in `sweep.csv` (none for a run)",
            ),
            Column("scheme", "str", "", "the scheme"),
            Column("n", "int", "", "replicates run at this point"),
            Column(
                "n_feasible",
                "int",
                "",
                "of them feasible: the statistics are over these only (an infeasible "
                "design has no energy or lifetime), so n_feasible < n says the mean "
                "leaves replicates out",
            ),
            Column(
                "<metric>_mean",
                "float",
                "the metric's",
                "mean over the feasible replicates, for every numeric column of "
                "`sweep.csv` but ids, seeds and wall times",
            ),
            Column("<metric>_std", "float", "the metric's", "sample standard deviation"),
            Column(
                "<metric>_ci_low",
                "float",
                "the metric's",
                "95 % confidence interval of the mean, Student t with n_feasible - 1 "
                "degrees of freedom (NaN with one feasible replicate)",
            ),
            Column("<metric>_ci_high", "float", "the metric's", "its upper end"),
        ),
        "Sweep figures draw these means with their intervals and ring a mean that "
        "leaves infeasible replicates out. `wsnsim run --replicates N` computes it from "
        "`replicates.csv`: one row per replicate and scheme, `replicate` and `seed` (the "
        "config's seed + replicate) first, then the columns of `plan_summary.csv`, "
        "`summary.csv` and `lifetime.csv` (each once), as the sweep table's; each "
        "replicate's own tables and figures are in `replicate_<r>/`.",
        keys=("scheme",),
    ),
)
