"""The declarations of the closed loop's tables (`replans.csv`, `replan_nodes.csv`), apart
from the other run tables (`wsnsim.results.columns`, which includes them in TABLES)."""

from __future__ import annotations

from wsnsim.results.common import _FEASIBLE, _NODE, _REASON, _SCHEME
from wsnsim.results.schema import Column, Table, timing

__all__ = ["LOOP_TABLES"]

LOOP_TABLES = (
    Table(
        "replans",
        "`replans.csv`",
        "`wsnsim simulate`, `run` with the `adaptive` scheme",
        "per replan of the closed loop (wsnsim.adaptive)",
        (
            _SCHEME,
            Column("round", "Int64", "", "the first round (mission, from 1) the new plan flies"),
            Column(
                "trigger",
                "str",
                "",
                "why it replanned (`simulation.replan`): `every_missions`, `death`, "
                "`drift`, `start` (before the first mission: the nodes reported "
                "other than the full batteries the first design assumed), `backlog` "
                "(the queue the plan in force was sized to flush is delivered), `capacity`, "
                "`load`, `outage` (a test rejected what the plan assumed: wsnsim.estimators)",
            ),
            _FEASIBLE,
            Column("nodes_alive", "Int64", "", "nodes alive, and designed for, at the replan"),
            Column("theta_j", "float", "J", "the new design's relaxed max_k E_k"),
            Column("theta_block_j", "float", "J", "the new block schedule's max_k E_k"),
            timing("solve_s", "wall time of the replan"),
            _REASON,
            Column("evidence", "str", "", "what each rejection rests on (estimate, bounds)"),
            Column("confidence", "float", "", "the test's level, 1 - 0.01 / (n (n + 1))"),
        ),
        "An infeasible replan keeps the plan in force. Each plan flown is saved as "
        "`adaptive_plans/round_<r>/plan.npz`; what it estimated of each node is in "
        "`replan_nodes.csv`.",
        keys=("scheme", "round"),
    ),
    Table(
        "replan_nodes",
        "`replan_nodes.csv`",
        "`wsnsim simulate`, `run` with the `adaptive` scheme",
        "per (replan, node): what the closed loop estimated (wsnsim.estimators)",
        (
            _SCHEME,
            Column("round", "Int64", "", "the replan's `round` in `replans.csv`"),
            _NODE,
            Column("capacity_est_j", "float", "J", "capacity assumed (rated until rejected)"),
            Column("capacity_low_j", "float", "J", "its lower bound (drain against gauge)"),
            Column("capacity_high_j", "float", "J", "its upper bound (inf: gauge unmoved)"),
            Column("energy_est_j", "float", "J", "B_k the new plan is made for"),
            Column("load_est_bits", "float", "bit", "mean bits generated per period so far"),
            Column("load_ci_bits", "float", "bit", "half-width of its interval at 99 %"),
            Column("outage_est", "float", "", "blocks in outage / blocks sent so far"),
            Column("outage_low", "float", "", "Clopper-Pearson lower bound at `confidence`"),
            Column("outage_high", "float", "", "its upper bound"),
        ),
        keys=("scheme", "round", "node"),
    ),
)
