"""The declaration of every output table: each column once, with its dtype, unit, meaning,
the rows it applies to and how comparisons treat it.

The table builders (`wsnsim.results.build`) take their columns, order and dtypes from here,
docs/outputs.md is generated from here (`python -m wsnsim.results docs/outputs.md`), and
`wsnsim compare` reads each column's kind from here. A new column needs a `Column` here.
"""

from __future__ import annotations

from wsnsim.results.common import _FEASIBLE, _NODE, _REASON, _SCHEME
from wsnsim.results.loop_tables import LOOP_TABLES
from wsnsim.results.schema import SIMULATED, Column, Table, timing
from wsnsim.results.sweep_tables import SWEEP_TABLES
from wsnsim.results.trace_columns import trace_declaration

__all__ = [
    "DELAY_COLUMNS",
    "ENERGY_STATE_COLUMNS",
    "LIFETIME_COLUMNS",
    "NODES_COLUMNS",
    "PLAN_SUMMARY_COLUMNS",
    "REPLANS_COLUMNS",
    "REPLAN_NODES_COLUMNS",
    "ROUNDS_COLUMNS",
    "ROUND_AOI",
    "ROUND_SNAPSHOTS",
    "ROUND_TALLIES",
    "SIMULATION_PARAMETERS",
    "SIMULATION_SUMMARY_COLUMNS",
    "SWEEP_INCLUDES",
    "TABLES",
]


_UAV = Column(
    "uav",
    "int",
    "",
    "the UAV, numbered from 0 in the order of `uav.start_m`",
    "several UAVs only (`uav.count` > 1; no such column with one UAV)",
)


_PARAMETERS = (
    Column("seed", "int", "", "the scenario seed all random streams are spawned from"),
    Column(
        "outage_target",
        "float",
        "",
        "epsilon: the per-block outage probability the rates are set for",
    ),
    Column(
        "fading_planned", "str", "", "fading law the plan's rates were designed for (`link.fading`)"
    ),
    Column(
        "fading_real",
        "str",
        "",
        "fading law the simulator draws (`simulation.fading`, else planned)",
    ),
    Column(
        "arq", "bool", "", "True: bits of a block in outage stay buffered; False: they are lost"
    ),
    Column("battery", "str", "", "battery model: `linear`, `peukert` or `kibam`"),
    Column(
        "battery_capacity_j",
        "float",
        "J",
        "each node's rated battery capacity (`a,b,...`, one per node, when they differ)",
    ),
    Column(
        "radio_profile",
        "str",
        "",
        "radio power profile: `paper`, `cc2420`, `nrf24l01p`, `esp8266` or `custom`",
    ),
    Column("traffic", "str", "", "traffic model: `fixed` (S_k per mission) or `poisson`"),
    Column("period_s", "float", "s", "time from one mission's start to the next's"),
    Column(
        "transmit",
        "str",
        "",
        "`schedule`: every planned block is sent and paid for (the paper); `backlog`: a node "
        "sends only the bits it holds and sleeps once its buffer is empty",
    ),
)
_ENERGY_STATES = (  # energy per radio state (wsnsim.sim.radio_states.STATES), J
    Column(
        "energy_tx_j",
        "float",
        "J",
        "drawn while transmitting: P_k / PA efficiency + TX circuit power",
    ),
    Column(
        "energy_idle_j", "float", "J", "drawn awake inside a burst, between the node's own blocks"
    ),
    Column("energy_wakeup_j", "float", "J", "drawn by SLEEP -> TX transitions"),
    Column("energy_sleep_j", "float", "J", "drawn asleep: radio sleep plus the wake-up receiver"),
)
_TALLIES = (  # summed over a round, per node
    *_ENERGY_STATES,
    Column("bits_generated", "float", "bit", "new bits the node's traffic produced"),
    Column("bits_delivered", "float", "bit", "bits received by the UAV"),
    Column("bits_dropped", "float", "bit", "bits refused by a full buffer (`traffic.buffer_bits`)"),
    Column(
        "bits_lost", "float", "bit", "bits of blocks in outage without ARQ, and the buffer at death"
    ),
    Column(
        "blocks_scheduled", "int", "", "fading blocks the plan gives the node (its N_k[m] summed)"
    ),
    Column(
        "blocks_sent",
        "int",
        "",
        "blocks transmitted (fewer when the buffer empties or the node dies)",
    ),
    Column(
        "blocks_outage", "int", "", "sent blocks whose channel capacity fell below the planned rate"
    ),
)
_SNAPSHOTS = (  # at the round's end
    Column("backlog_bits", "float", "bit", "bits buffered at the round's end"),
    Column("battery_j", "float", "J", "charge left in the battery at the round's end"),
    Column(
        "battery_reported_j",
        "float",
        "J",
        "usable energy the node itself reports at the round's end: its state of charge "
        "estimate in whole percent x its rated capacity (wsnsim.energy.reported_energy_j)",
    ),
    Column("alive", "bool", "", "whether the node is alive at the round's end"),
)
_AOI = (  # age of information of the node's data at the UAV, s (NaN: nothing delivered)
    Column(
        "aoi_s",
        "float",
        "s",
        "age of information at the UAV right after the round's collection: its last "
        "delivery less the generation time of the newest bit delivered (NaN: none)",
        "`simulation.delay: true`",
    ),
    Column(
        "peak_aoi_s",
        "float",
        "s",
        "peak age of information just before the collection: the round's first "
        "delivery less the newest generation delivered before it (NaN: none)",
        "`simulation.delay: true`",
    ),
)

TABLES: dict[str, Table] = {
    t.key: t
    for t in (
        Table(
            "plan_summary",
            "`plan_summary.csv`",
            "`wsnsim plan`, `run`, `simulate` (without `--plan`)",
            "per scheme",
            (
                _SCHEME,
                _FEASIBLE,
                Column(
                    "theta_j",
                    "float",
                    "J",
                    "design energy theta: the largest over nodes of the radiated energy "
                    "P_k sum_m x_k[m] delta_t of the relaxed schedule (what the paper minimises)",
                ),
                Column(
                    "theta_block_j",
                    "float",
                    "J",
                    "theta of the whole-block schedule N_k[m] that the simulator flies",
                ),
                Column(
                    "lower_bound_j",
                    "float",
                    "J",
                    "max_k P_k S_k / (B R_k(d = H)): every node sending with the UAV overhead",
                ),
                Column("gap_to_bound", "float", "", "theta_j / lower_bound_j - 1"),
                Column(
                    "uav_energy_j",
                    "float",
                    "J",
                    "the UAV's propulsion energy of one mission on this trajectory: rotary-wing "
                    "power over every slot plus kinetic-energy gains, summed over several UAVs (NaN if "
                    "infeasible)",
                ),
                Column(
                    "outer_iterations",
                    "int",
                    "",
                    "outer iterations of Algorithm 2 (0 for the baselines)",
                    "optimized",
                ),
                Column(
                    "converged",
                    "bool",
                    "",
                    "Algorithm 2 met planner.tolerance within planner.max_outer_iterations "
                    "(True for the baselines)",
                ),
                timing("solve_s", "wall time of the scheme's whole design"),
                timing("solver_s", "the part of solve_s spent inside numerical solvers"),
                _REASON,
            ),
        ),
        Table(
            "trajectory",
            "`<scheme>/trajectory.csv`",
            "`wsnsim plan`, `run`",
            "per slot m (and UAV)",
            (
                _UAV,
                Column("slot", "int", "", "slot index m, from 0"),
                Column("time_s", "float", "s", "the slot's start, m delta_t"),
                Column(
                    "x_m", "float", "m", "UAV ground position q[m], x (static: the hover point)"
                ),
                Column("y_m", "float", "m", "UAV ground position q[m], y"),
            ),
            keys=("uav", "slot"),
        ),
        Table(
            "schedule",
            "`<scheme>/schedule.parquet`",
            "`wsnsim plan`, `run`",
            "per (slot, node) in which the node is scheduled (x or blocks nonzero), by slot "
            "then node; every pair not listed has x = 0 and blocks = 0 (its rate is in plan.npz)",
            (
                Column("slot", "int", "", "slot index m, from 0"),
                _NODE,
                Column(
                    "x",
                    "float",
                    "",
                    "relaxed schedule x_k[m] in [0, 1]: the share of slot m in which node k "
                    "is awake and transmitting (solution of (P2))",
                ),
                Column(
                    "blocks",
                    "int",
                    "",
                    "N_k[m]: whole fading blocks (of mission.blocks_per_slot) the node sends in "
                    "the slot; the block schedule the simulator flies",
                ),
                Column(
                    "rate_bps_hz",
                    "float",
                    "bit/s/Hz",
                    "designed rate R_k[m]: met with probability 1 - epsilon with the UAV at "
                    "q[m]; the node sends B R_k[m] bit/s (several UAVs: to the `uav` column's)",
                ),
                Column(
                    "uav",
                    "int",
                    "",
                    "the UAV the node sends most of the slot's blocks to, -1 where it sends "
                    "none (x and blocks are then the node's sums over the UAVs)",
                    "several UAVs only (`uav.count` > 1; no such column with one UAV)",
                ),
            ),
            keys=("slot", "node"),
        ),
        Table(
            "rounds",
            "`rounds.parquet`",
            "`wsnsim simulate`, `run`",
            "per (scheme, round, node); a round is one mission and the wait to the next",
            (
                _SCHEME,
                Column(
                    "round", "int", "", "mission number, from 1 (round r ends after r missions)"
                ),
                _NODE,
                Column("time_s", "float", "s", "the round's start, since the simulation's start"),
                Column(
                    "round_s",
                    "float",
                    "s",
                    "the round's simulated length: period_s, less for a last round cut short",
                ),
                Column("energy_j", "float", "J", "energy drawn in the round, all radio states"),
                *_TALLIES,
                *_SNAPSHOTS,
                *_AOI,
                *_PARAMETERS,
            ),
            "Only feasible schemes have rows.",
            keys=("scheme", "round", "node"),
        ),
        Table(
            "lifetime",
            "`lifetime.csv`",
            "`wsnsim simulate`, `run`",
            "per feasible scheme",
            (
                _SCHEME,
                *(
                    Column(
                        f"{m}_{unit}",
                        "Int64" if unit == "round" else "float",
                        u,
                        f"{what}: {how}; empty when not reached before the run stopped",
                    )
                    for unit, u, how in (
                        ("round", "", "the round in which it happened"),
                        ("days", "days", "time since the start"),
                        ("s", "s", "time since the start"),
                    )
                    for m, what in (
                        ("fnd", "first node dead"),
                        ("hnd", "half of the nodes (ceil(K / 2)) dead"),
                        ("lnd", "last node dead"),
                    )
                ),
                Column(
                    "first_dead_node",
                    "Int64",
                    "",
                    "the node that died first (numbered from 0); empty if none",
                ),
                *_PARAMETERS,
            ),
            "Lifetimes are only reached when the run goes on long enough "
            "(`simulation.until: all_dead`, or enough missions).",
        ),
        Table(
            "summary",
            "`summary.csv`",
            "`wsnsim simulate`, `run`",
            "per scheme",
            (
                _SCHEME,
                _FEASIBLE,
                Column("rounds", "Int64", "", "rounds simulated", SIMULATED),
                Column(
                    "theta_design_j",
                    "float",
                    "J",
                    "the plan's theta_block_j: its largest per-node radiated energy per mission",
                ),
                Column(
                    "energy_mean_j",
                    "float",
                    "J",
                    "energy drawn per node and whole round, mean over nodes and rounds "
                    "(rounds the node survives); compare with energy_max_j, not theta",
                    SIMULATED,
                ),
                Column(
                    "energy_max_j",
                    "float",
                    "J",
                    "the same, largest over nodes and rounds: the counterpart of theta "
                    "(equal to theta_design_j with the paper radio and no outage)",
                    SIMULATED,
                ),
                Column(
                    "energy_tx_max_j",
                    "float",
                    "J",
                    "largest TX-state energy per node and whole round",
                    SIMULATED,
                ),
                Column("delivery_ratio", "float", "", "bits delivered / bits generated", SIMULATED),
                Column(
                    "outage_rate",
                    "float",
                    "",
                    "realised: blocks in outage / blocks sent",
                    SIMULATED,
                ),
                Column("outage_target", "float", "", "epsilon, the rate the design allows"),
                Column(
                    "outage_upper",
                    "float",
                    "",
                    "99.9 % two-sided binomial bound on outage_rate if the true rate were epsilon",
                    SIMULATED,
                ),
                Column(
                    "outage_meets_target",
                    "bool",
                    "",
                    "outage_rate <= outage_upper: consistent with the design's epsilon",
                    SIMULATED,
                ),
                Column("blocks_sent", "Int64", "", "blocks transmitted by all nodes", SIMULATED),
                Column(
                    "uav_energy_j",
                    "float",
                    "J",
                    "the UAV's rotary-wing propulsion energy per mission, summed over several UAVs "
                    "(as in plan_summary)",
                    SIMULATED,
                ),
                Column(
                    "uav_depleted_missions",
                    "Int64",
                    "",
                    "missions in which `uav.battery_j` (of any of several UAVs) ran out before "
                    "the mission's end (0 without a UAV battery)",
                    SIMULATED,
                ),
                Column(
                    "uav_depleted_s",
                    "float",
                    "s",
                    "when a UAV battery first ran out, s after slot 0 of that mission "
                    "(NaN: it lasted)",
                    SIMULATED,
                ),
                Column(
                    "uav_warning",
                    "str",
                    "",
                    "what the plan breaks of the UAV's limits, e.g. `uav.max_accel_mps2` for a "
                    "plan made without it (empty: none)",
                    SIMULATED,
                ),
                Column(
                    "backlog_growth_max_bits",
                    "float",
                    "bit",
                    "the fastest-growing node's mean backlog growth per mission (delay.csv has "
                    "every node's, with its confidence interval)",
                    SIMULATED,
                ),
                Column(
                    "queues_stable",
                    "bool",
                    "",
                    "no node's backlog grows significantly (each node's growth minus the "
                    "half-width of its 95 % confidence interval <= 0)",
                    SIMULATED,
                ),
                _REASON,
                *(p for p in _PARAMETERS if p.name != "outage_target"),
            ),
        ),
        Table(
            "delay",
            "`delay.csv`",
            "`wsnsim simulate`, `run`",
            "per (feasible scheme, node)",
            (
                _SCHEME,
                _NODE,
                Column(
                    "packets_delivered", "Int64", "", "packets received by the UAV over the run"
                ),
                Column(
                    "delay_mean_s",
                    "float",
                    "s",
                    "generation-to-delivery delay of the delivered packets, FIFO, exact mean "
                    "(dropped and lost packets have no delay and are not counted)",
                ),
                Column("delay_p50_s", "float", "s", "its median (log histogram, within 0.23 %)"),
                Column("delay_p95_s", "float", "s", "its 95th percentile (within 0.23 %)"),
                Column("delay_p99_s", "float", "s", "its 99th percentile (within 0.23 %)"),
                Column("delay_max_s", "float", "s", "its largest value, exact"),
                Column(
                    "aoi_mean_s",
                    "float",
                    "s",
                    "age of information after a collection, mean over rounds",
                ),
                Column(
                    "peak_aoi_mean_s",
                    "float",
                    "s",
                    "peak age of information (rounds' peak_aoi_s), mean",
                ),
                Column("peak_aoi_max_s", "float", "s", "peak age of information, largest"),
                Column(
                    "backlog_growth_bits",
                    "float",
                    "bit",
                    "mean growth of the node's backlog per mission, over the whole rounds it lives",
                ),
                Column(
                    "backlog_growth_ci_bits",
                    "float",
                    "bit",
                    "half-width of the 95 % confidence interval of that mean (batch means)",
                ),
                Column(
                    "queue_stable",
                    "bool",
                    "",
                    "backlog_growth_bits - backlog_growth_ci_bits <= 0: no significant growth",
                ),
                *_PARAMETERS,
            ),
            "Delay statistics need `simulation.delay: true` (off by default, on in `configs/paper.yaml`; else empty).",
            keys=("scheme", "node"),
        ),
        *LOOP_TABLES,
        Table(
            "uavs",
            "`uavs.csv`",
            "`wsnsim simulate`, `run` with several UAVs (`uav.count` > 1; `summary.csv` sums them)",
            "per (scheme, UAV)",
            (
                _SCHEME,
                _UAV,
                Column("propulsion_j", "float", "J", "propulsion energy per mission"),
                Column("battery_j", "float", "J", "on-board energy per mission; empty: unlimited"),
                Column("depleted_missions", "int", "", "missions in which it ran out"),
                Column("depleted_s", "float", "s", "when it first ran out; empty: never"),
                *_PARAMETERS,
            ),
            keys=("scheme", "uav"),
        ),
        Table(
            "nodes",
            "`nodes.csv`",
            "`wsnsim simulate`, `run`",
            "per (feasible scheme, node): the world the node lived in and how it died",
            (
                _SCHEME,
                _NODE,
                Column("x_m", "float", "m", "the node's ground position, x"),
                Column("y_m", "float", "m", "the node's ground position, y"),
                Column("capacity_planned_j", "float", "J", "the rated `battery.capacity_j`"),
                Column("capacity_true_j", "float", "J", "the simulated battery's (true) capacity"),
                Column("traffic_scale", "float", "", "the load's multiple of the configured"),
                Column("failure_s", "float", "s", "hardware failure time; empty: never"),
                Column("death_round", "Int64", "", "round it died in; empty: alive at the end"),
                Column("death_s", "float", "s", "when it died; empty: alive at the end"),
                Column("death_cause", "str", "", "`battery` (ran empty) or `failure`"),
                *_PARAMETERS,
            ),
            keys=("scheme", "node"),
        ),
        trace_declaration(_SCHEME, _NODE),
        *SWEEP_TABLES,
    )
}

# the sweep table: its own columns, then those of these tables
SWEEP_INCLUDES = ("plan_summary", "summary", "lifetime")

# the column lists other modules use, derived from the declaration
SIMULATION_PARAMETERS = [c.name for c in _PARAMETERS]
ENERGY_STATE_COLUMNS = [c.name for c in _ENERGY_STATES]
ROUND_TALLIES = [c.name for c in _TALLIES]
ROUND_SNAPSHOTS = [c.name for c in _SNAPSHOTS]
ROUND_AOI = [c.name for c in _AOI]
PLAN_SUMMARY_COLUMNS = TABLES["plan_summary"].names()
ROUNDS_COLUMNS = TABLES["rounds"].names()
LIFETIME_COLUMNS = TABLES["lifetime"].names()
SIMULATION_SUMMARY_COLUMNS = TABLES["summary"].names()
DELAY_COLUMNS = TABLES["delay"].names()
REPLANS_COLUMNS = TABLES["replans"].names()
REPLAN_NODES_COLUMNS = TABLES["replan_nodes"].names()
NODES_COLUMNS = TABLES["nodes"].names()
