"""Records to tidy pandas tables; one declaration owns every output table's columns.

`columns` declares each table's columns once (name, dtype, unit, meaning, kind); `build`
turns planner and simulator records into those tables; `reference` writes docs/outputs.md
from the declaration (`python -m wsnsim.results docs/outputs.md`).
"""

from wsnsim.results.build import (
    DEATH_TIME_TOL_S,
    OUTAGE_CONFIDENCE,
    SECONDS_PER_DAY,
    STABILITY_BATCHES,
    STABILITY_CONFIDENCE,
    SimulationRecord,
    backlog_growth,
    delay_table,
    lifetime_table,
    nodes_table,
    plan_summary,
    replans_table,
    rounds_table,
    schedule_table,
    simulation_summary,
    trajectory_table,
)
from wsnsim.results.columns import (
    DELAY_COLUMNS,
    ENERGY_STATE_COLUMNS,
    LIFETIME_COLUMNS,
    NODES_COLUMNS,
    PLAN_SUMMARY_COLUMNS,
    REPLANS_COLUMNS,
    ROUND_AOI,
    ROUND_SNAPSHOTS,
    ROUND_TALLIES,
    ROUNDS_COLUMNS,
    SIMULATION_PARAMETERS,
    SIMULATION_SUMMARY_COLUMNS,
    SWEEP_INCLUDES,
    TABLES,
)
from wsnsim.results.reference import output_reference, write_output_reference
from wsnsim.results.schema import ALL, SIMULATED, Column, Table, frame

__all__ = [
    "ALL",
    "DEATH_TIME_TOL_S",
    "DELAY_COLUMNS",
    "ENERGY_STATE_COLUMNS",
    "LIFETIME_COLUMNS",
    "NODES_COLUMNS",
    "OUTAGE_CONFIDENCE",
    "PLAN_SUMMARY_COLUMNS",
    "REPLANS_COLUMNS",
    "ROUNDS_COLUMNS",
    "ROUND_AOI",
    "ROUND_SNAPSHOTS",
    "ROUND_TALLIES",
    "SECONDS_PER_DAY",
    "SIMULATED",
    "SIMULATION_PARAMETERS",
    "SIMULATION_SUMMARY_COLUMNS",
    "STABILITY_BATCHES",
    "STABILITY_CONFIDENCE",
    "SWEEP_INCLUDES",
    "TABLES",
    "Column",
    "SimulationRecord",
    "Table",
    "backlog_growth",
    "delay_table",
    "frame",
    "lifetime_table",
    "nodes_table",
    "output_reference",
    "plan_summary",
    "replans_table",
    "rounds_table",
    "schedule_table",
    "simulation_summary",
    "trajectory_table",
    "write_output_reference",
]
