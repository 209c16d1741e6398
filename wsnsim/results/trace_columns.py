"""The declaration of the event trace (`trace.parquet`, `simulation.trace`), apart from the
other tables (`wsnsim.results.columns`), which include it in TABLES with their own scheme
and node columns."""

from __future__ import annotations

from wsnsim.results.schema import Column, Table

__all__ = ["trace_declaration"]


def trace_declaration(scheme: Column, node: Column) -> Table:
    """The trace table, its scheme and node columns those of the other tables."""
    return Table(
        "trace",
        "`trace.parquet`",
        "`wsnsim simulate`, `run` with `simulation.trace: true`",
        "per (feasible scheme, radio-state interval of a node), in the order booked",
        (
            scheme,
            Column("round", "int", "", "the round (mission, from 1) it is booked in"),
            node,
            Column(
                "uav",
                "int",
                "",
                "the UAV whose beacon woke the burst, from 0 (a burst to two UAVs: its first "
                "block's); -1 while asleep",
            ),
            Column("time_s", "float", "s", "the state is entered, since the simulation's start"),
            Column(
                "state",
                "str",
                "",
                "radio state (wsnsim.sim.radio_states): `sleep`, `wakeup` (the beacon heard, "
                "SLEEP -> TX), `tx`, `idle` (awake between the node's own blocks)",
            ),
            Column(
                "duration_s",
                "float",
                "s",
                "time in the state (where the node died in it: up to its death)",
            ),
            Column("energy_j", "float", "J", "drawn in the interval: its power x duration_s"),
            Column(
                "bits_delivered",
                "float",
                "bit",
                "bits the UAV received from the burst, on its last row (the simulator books "
                "a burst's deliveries as it ends); 0 on the others",
            ),
            Column("battery_j", "float", "J", "charge left in the battery after the interval"),
        ),
        "Per (scheme, round, node) energy_j summed per state is the rounds table's "
        "`energy_<state>_j`, and bits_delivered its `bits_delivered`: bit for bit in the "
        "simulator's order (a burst's rows summed per state, then added to the round's), "
        "to float rounding (a few ulp) in any other. A node's last row of a round ends "
        "at the rounds table's `battery_j`. At most `wsnsim.sim.trace.MAX_TRACE_ROWS` "
        "(2,000,000) rows: a run beyond is refused, up front from the plans.",
        keys=("scheme", "round", "node"),  # rows of a node in a round: in order
    )
