"""Records to tidy pandas tables. This module owns every output table's columns.

Tables are long: one row per (scheme, ...) with the scheme on every row, so
tables from many runs concatenate with `pandas.concat`.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from scipy import special

from wsnsim.energy.propulsion import uav_energy_j
from wsnsim.plan import Plan

__all__ = ["PLAN_SUMMARY_COLUMNS", "plan_summary", "schedule_table", "trajectory_table"]

PLAN_SUMMARY_COLUMNS = [
    "scheme",
    "feasible",
    "theta_j",
    "theta_block_j",
    "lower_bound_j",
    "gap_to_bound",
    "uav_energy_j",  # propulsion energy of one mission (wsnsim.energy.uav_energy_j), J
    "outer_iterations",
    "converged",
    "solve_s",
    "solver_s",
    "reason",
]


def plan_summary(plans: Iterable[Plan]) -> pd.DataFrame:
    """One row per scheme: theta (relaxed and block level), lower bound, effort, reason."""
    rows = [
        {
            "scheme": p.scheme,
            "feasible": p.feasible,
            "theta_j": p.theta_j,
            "theta_block_j": p.theta_block_j,
            "lower_bound_j": p.lower_bound_j,
            "gap_to_bound": p.theta_j / p.lower_bound_j - 1.0,
            "uav_energy_j": uav_energy_j(p.config, p.trajectory_m) if p.feasible else np.nan,
            "outer_iterations": p.outer_iterations,
            "converged": p.converged,
            "solve_s": p.solve_s,
            "solver_s": p.solver_s,
            "reason": p.reason,
        }
        for p in plans
    ]
    return pd.DataFrame(rows, columns=PLAN_SUMMARY_COLUMNS)


def trajectory_table(plan: Plan) -> pd.DataFrame:
    """`slot, time_s, x_m, y_m`: the UAV's ground position at the start of each slot."""
    return pd.DataFrame(
        {
            "slot": np.arange(plan.slots),
            "time_s": plan.time_s,
            "x_m": plan.trajectory_m[:, 0],
            "y_m": plan.trajectory_m[:, 1],
        }
    )


def schedule_table(plan: Plan) -> pd.DataFrame:
    """`slot, node, x, blocks, rate_bps_hz`: one row per (slot, node), long format."""
    k, m = plan.x.shape
    return pd.DataFrame(
        {
            "slot": np.tile(np.arange(m), k),
            "node": np.repeat(np.arange(k), m),
            "x": plan.x.ravel(),
            "blocks": plan.blocks.ravel(),
            "rate_bps_hz": plan.rate_bps_hz.ravel(),
        }
    ).sort_values(["slot", "node"], ignore_index=True)


# =========================================================================== simulation
# Tables of `wsnsim.sim.simulate`: one record per scheme, turned into
# `rounds` (scheme x round x node), `lifetime` and `summary` (one row per scheme).
# Every row repeats the run's parameters (`SIMULATION_PARAMETERS`).

__all__ += [
    "DELAY_COLUMNS",
    "ENERGY_STATE_COLUMNS",
    "LIFETIME_COLUMNS",
    "REPLANS_COLUMNS",
    "ROUNDS_COLUMNS",
    "ROUND_AOI",
    "SIMULATION_PARAMETERS",
    "SIMULATION_SUMMARY_COLUMNS",
    "SimulationRecord",
    "delay_table",
    "lifetime_table",
    "rounds_table",
    "simulation_summary",
]

SECONDS_PER_DAY = 86400.0
OUTAGE_CONFIDENCE = 0.999  # of the binomial interval the realised outage rate is held to

SIMULATION_PARAMETERS = [
    "seed",
    "outage_target",
    "fading_planned",
    "fading_real",
    "arq",
    "battery",
    "battery_capacity_j",
    "radio_profile",
    "traffic",
    "period_s",
    "transmit",  # schedule: every planned block sent; backlog: only the bits held
]

ENERGY_STATE_COLUMNS = [  # energy per radio state (wsnsim.sim.radio.STATES), J
    "energy_tx_j",
    "energy_idle_j",
    "energy_wakeup_j",
    "energy_sleep_j",
]
ROUND_TALLIES = [  # summed over a round, per node
    *ENERGY_STATE_COLUMNS,
    "bits_generated",
    "bits_delivered",
    "bits_dropped",  # buffer overflow
    "bits_lost",  # outage without ARQ, and the buffer at death
    "blocks_scheduled",
    "blocks_sent",
    "blocks_outage",
]
ROUND_SNAPSHOTS = ["backlog_bits", "battery_j", "battery_reported_j", "alive"]  # round's end
ROUND_AOI = [  # age of information of the node's data at the UAV, s (NaN: nothing delivered)
    "aoi_s",  # right after the round's collection: its last delivery less the newest generation
    "peak_aoi_s",  # just before it: its first delivery less the newest generation delivered before
]

ROUNDS_COLUMNS = [
    "scheme",
    "round",  # 1, 2, ...
    "node",
    "time_s",  # the round's start
    "round_s",  # its simulated length: period_s, less for a last round cut short
    "energy_j",  # all radio states
    *ROUND_TALLIES,
    *ROUND_SNAPSHOTS,
    *ROUND_AOI,
    *SIMULATION_PARAMETERS,
]

LIFETIME_COLUMNS = [
    "scheme",
    "fnd_round",  # round in which the first node died (<NA>: not reached)
    "hnd_round",  # ... half of the nodes (ceil(K / 2)) were dead
    "lnd_round",  # ... the last node died
    "fnd_days",  # the same as times since the start, days (NaN: not reached)
    "hnd_days",
    "lnd_days",
    "fnd_s",  # and in seconds
    "hnd_s",
    "lnd_s",
    "first_dead_node",
    *SIMULATION_PARAMETERS,
]

SIMULATION_SUMMARY_COLUMNS = [
    "scheme",
    "feasible",
    "rounds",
    "theta_design_j",  # the plan's block-level theta: its max per-node TX energy per mission
    "energy_mean_j",  # per node and whole round (nodes alive at its end)
    "energy_max_j",
    "energy_tx_max_j",
    "delivery_ratio",  # delivered / generated bits
    "outage_rate",  # realised: blocks in outage / blocks sent
    "outage_target",
    "outage_upper",  # 99.9 % binomial bound on outage_rate if it were outage_target
    "outage_meets_target",  # outage_rate <= outage_upper
    "blocks_sent",
    "uav_energy_j",  # rotary-wing propulsion energy per mission
    "uav_depleted_missions",  # missions in which uav.battery_j ran out before the end
    "uav_depleted_s",  # when it ran out, s after slot 0 (NaN: it lasted)
    "uav_warning",  # e.g. the plan breaks uav.max_accel_mps2 ("" if none)
    "backlog_growth_max_bits",  # the fastest-growing node's mean backlog growth per mission
    "queues_stable",  # no node's backlog grows significantly (delay.csv: per node)
    "reason",
    *[p for p in SIMULATION_PARAMETERS if p != "outage_target"],
]

REPLANS_COLUMNS = [  # wsnsim.adaptive: one row per replan of the closed loop
    "scheme",
    "round",
    "trigger",
    "feasible",
    "nodes_alive",
    "theta_j",
    "theta_block_j",
    "solve_s",
    "reason",
]

STABILITY_CONFIDENCE = 0.95  # of the interval on the mean backlog growth per mission
STABILITY_BATCHES = 20  # batch means over this many batches of rounds (fewer rounds: each one)
DELAY_COLUMNS = [
    "scheme",
    "node",
    "packets_delivered",
    "delay_mean_s",  # generation to delivery of each delivered packet (FIFO), exact
    "delay_p50_s",  # quantiles: to within 0.23 % (log histogram, wsnsim.sim.delay)
    "delay_p95_s",
    "delay_p99_s",
    "delay_max_s",  # exact
    "aoi_mean_s",  # age of information right after a collection, mean over rounds
    "peak_aoi_mean_s",  # just before a collection (rounds' peak_aoi_s), mean
    "peak_aoi_max_s",  # and largest
    "backlog_growth_bits",  # mean growth of the backlog per mission (whole rounds alive)
    "backlog_growth_ci_bits",  # half-width of its 95 % confidence interval (batch means)
    "queue_stable",  # growth - half-width <= 0: no significant growth
    *SIMULATION_PARAMETERS,
]


@dataclass(frozen=True, eq=False)
class SimulationRecord:
    """What one scheme's simulation produced: R rounds of K nodes."""

    scheme: str
    feasible: bool
    reason: str
    params: dict[str, object]  # SIMULATION_PARAMETERS
    per_round: dict[str, np.ndarray]  # ROUND_TALLIES and ROUND_SNAPSHOTS, (R, K) each
    round_start_s: np.ndarray  # (R,)
    round_s: np.ndarray  # (R,)
    death_s: np.ndarray  # (K,) when each node died, inf if it did not
    theta_design_j: float
    uav_energy_j: float
    uav_depleted_missions: int = 0
    uav_depleted_s: float = float("nan")
    uav_warning: str = ""
    delays: Sequence[Any] | None = None  # per node, a wsnsim.sim.delay.LogHistogram


def rounds_table(records: Iterable[SimulationRecord]) -> pd.DataFrame:
    """One row per (scheme, round, node)."""
    frames = []
    for r in records:
        if not r.feasible:
            continue
        n_rounds, k = r.per_round["alive"].shape
        cols: dict[str, object] = {
            "scheme": r.scheme,
            "round": np.repeat(np.arange(1, n_rounds + 1), k),
            "node": np.tile(np.arange(k), n_rounds),
            "time_s": np.repeat(r.round_start_s, k),
            "round_s": np.repeat(r.round_s, k),
            "energy_j": sum(
                r.per_round[c] for c in ROUND_TALLIES if c.startswith("energy_")
            ).ravel(),
        }
        cols |= {c: r.per_round[c].ravel() for c in ROUND_TALLIES + ROUND_SNAPSHOTS}
        cols |= {c: r.per_round[c].ravel() if c in r.per_round else np.nan for c in ROUND_AOI}
        for c in ("blocks_scheduled", "blocks_sent", "blocks_outage"):
            cols[c] = cols[c].astype(np.int64)
        cols["alive"] = cols["alive"].astype(bool)
        frames.append(pd.DataFrame(cols | r.params, columns=ROUNDS_COLUMNS))
    if not frames:
        return pd.DataFrame(columns=ROUNDS_COLUMNS)
    return pd.concat(frames, ignore_index=True)


DEATH_TIME_TOL_S = 1e-9  # a death this close to a round's start belongs to the round before


def _death_round(r: SimulationRecord, t: float) -> int | None:
    """The round whose energy emptied the battery: a death at the very instant a round
    starts is the previous round's (the node takes no part in the new one)."""
    if not np.isfinite(t):
        return None
    return max(1, int(np.searchsorted(r.round_start_s, t - DEATH_TIME_TOL_S, side="right")))


def lifetime_table(records: Iterable[SimulationRecord]) -> pd.DataFrame:
    """Per scheme: first, half and last node dead, in rounds and days."""
    rows = []
    for r in records:
        if not r.feasible:
            continue
        deaths = np.sort(r.death_s)
        picks = {"fnd": deaths[0], "hnd": deaths[(len(deaths) + 1) // 2 - 1], "lnd": deaths[-1]}
        row: dict[str, object] = {"scheme": r.scheme}
        row |= {f"{m}_round": _death_round(r, t) for m, t in picks.items()}
        row |= {
            f"{m}_days": t / SECONDS_PER_DAY if np.isfinite(t) else np.nan for m, t in picks.items()
        }
        row |= {f"{m}_s": t if np.isfinite(t) else np.nan for m, t in picks.items()}
        row["first_dead_node"] = int(np.argmin(r.death_s)) if np.isfinite(deaths[0]) else None
        rows.append(row | r.params)
    table = pd.DataFrame(rows, columns=LIFETIME_COLUMNS)
    for c in ("fnd_round", "hnd_round", "lnd_round", "first_dead_node"):
        table[c] = table[c].astype("Int64")
    return table


def _binom_ppf(q: float, n: int, p: float) -> float:
    """scipy.stats.binom.ppf (the smallest k with P(X <= k) >= q), imported only when a
    simulation is summarised: scipy.stats costs start-up time on every command."""
    from scipy import stats

    return float(stats.binom.ppf(q, n, p))


def simulation_summary(records: Iterable[SimulationRecord]) -> pd.DataFrame:
    """Per scheme: designed versus realised energy and outage, delivery, UAV energy."""
    rows = []
    for r in records:
        row: dict[str, object] = {
            "scheme": r.scheme,
            "feasible": r.feasible,
            "reason": r.reason,
            "outage_target": r.params["outage_target"],
        }
        row |= {p: v for p, v in r.params.items() if p != "outage_target"}
        if r.feasible:
            pr = r.per_round
            energy = sum(pr[c] for c in ROUND_TALLIES if c.startswith("energy_"))
            whole = pr["alive"].astype(bool) & (r.round_s[:, None] >= r.params["period_s"])
            sent, outage = pr["blocks_sent"].sum(), pr["blocks_outage"].sum()
            eps = float(r.params["outage_target"])
            upper = _binom_ppf(OUTAGE_CONFIDENCE + (1 - OUTAGE_CONFIDENCE) / 2, sent, eps)
            generated = pr["bits_generated"].sum()
            row |= {
                "rounds": len(r.round_start_s),
                "theta_design_j": r.theta_design_j,
                "energy_mean_j": energy[whole].mean() if whole.any() else np.nan,
                "energy_max_j": energy[whole].max() if whole.any() else np.nan,
                "energy_tx_max_j": pr["energy_tx_j"][whole].max() if whole.any() else np.nan,
                "delivery_ratio": pr["bits_delivered"].sum() / generated if generated else np.nan,
                "outage_rate": outage / sent if sent else np.nan,
                "outage_upper": upper / sent if sent else np.nan,
                "outage_meets_target": bool(sent and outage <= upper),
                "blocks_sent": int(sent),
                "uav_energy_j": r.uav_energy_j,
                "uav_depleted_missions": r.uav_depleted_missions,
                "uav_depleted_s": r.uav_depleted_s,
                "uav_warning": r.uav_warning,
            }
            growth = [backlog_growth(r, k)[0] for k in range(pr["alive"].shape[1])]
            stable = [backlog_growth(r, k)[2] for k in range(pr["alive"].shape[1])]
            row["backlog_growth_max_bits"] = (
                float(np.nanmax(growth)) if any(np.isfinite(growth)) else np.nan
            )
            row["queues_stable"] = bool(all(stable))
        rows.append(row)
    table = pd.DataFrame(rows, columns=SIMULATION_SUMMARY_COLUMNS)
    table["rounds"] = table["rounds"].astype("Int64")
    table["blocks_sent"] = table["blocks_sent"].astype("Int64")
    return table


def backlog_growth(r: SimulationRecord, node: int) -> tuple[float, float, bool]:
    """Mean backlog growth per mission of one node, the half-width of its confidence
    interval (bits), and whether it is stable (no significant growth).

    Over the whole rounds at whose end the node lives; increments from the empty
    buffer at the start. Batch means over `STABILITY_BATCHES` batches (the increments
    of a stable queue are correlated); with fewer rounds than twice that, the
    increments themselves. NaN with fewer than two rounds.
    """
    pr = r.per_round
    keep = pr["alive"][:, node].astype(bool) & (r.round_s >= float(r.params["period_s"]) - 1e-9)
    n = int(np.argmin(keep)) if not keep.all() else len(keep)  # the leading run of such rounds
    if n < 2:
        return math.nan, math.nan, True
    steps = np.diff(np.r_[0.0, pr["backlog_bits"][:n, node]])
    if n >= 2 * STABILITY_BATCHES:
        size = n // STABILITY_BATCHES
        steps = steps[n - size * STABILITY_BATCHES :].reshape(STABILITY_BATCHES, size).mean(axis=1)
    mean = float(steps.mean())
    se = float(steps.std(ddof=1)) / math.sqrt(len(steps))
    half = float(special.stdtrit(len(steps) - 1, 0.5 + STABILITY_CONFIDENCE / 2)) * se
    return mean, half, bool(mean - half <= 0.0)


def delay_table(records: Iterable[SimulationRecord]) -> pd.DataFrame:
    """Per (scheme, node): packet delay statistics, age of information, queue stability."""
    rows = []
    for r in records:
        if not r.feasible:
            continue
        k_nodes = r.per_round["alive"].shape[1]
        for k in range(k_nodes):
            row: dict[str, object] = {"scheme": r.scheme, "node": k}
            h = r.delays[k] if r.delays is not None else None
            if h is not None:
                row |= {
                    "packets_delivered": h.count,
                    "delay_mean_s": h.mean,
                    "delay_p50_s": h.quantile(0.50),
                    "delay_p95_s": h.quantile(0.95),
                    "delay_p99_s": h.quantile(0.99),
                    "delay_max_s": h.max if h.count else np.nan,
                }
            aoi = r.per_round.get("aoi_s")
            peak = r.per_round.get("peak_aoi_s")
            with np.errstate(all="ignore"):
                if aoi is not None and np.isfinite(aoi[:, k]).any():
                    row["aoi_mean_s"] = float(np.nanmean(aoi[:, k]))
                if peak is not None and np.isfinite(peak[:, k]).any():
                    row["peak_aoi_mean_s"] = float(np.nanmean(peak[:, k]))
                    row["peak_aoi_max_s"] = float(np.nanmax(peak[:, k]))
            growth, half, stable = backlog_growth(r, k)
            row |= {
                "backlog_growth_bits": growth,
                "backlog_growth_ci_bits": half,
                "queue_stable": stable,
            }
            rows.append(row | r.params)
    table = pd.DataFrame(rows, columns=DELAY_COLUMNS)
    table["packets_delivered"] = table["packets_delivered"].astype("Int64")
    return table


# =========================================================================== column reference
# What every column of every output table means, in one registry: docs/outputs.md is
# generated from it (`python -m wsnsim.results docs/outputs.md`) and tests check that it
# covers exactly the columns the tables produce. A new column needs a `Column` here.

__all__ += ["TABLES", "Column", "Table", "output_reference", "write_output_reference"]

ALL = "every scheme"
SIMULATED = "every feasible scheme (simulated runs)"


@dataclass(frozen=True)
class Column:
    """One column: name, unit ("" when it has none), meaning, which rows it applies to."""

    name: str
    unit: str
    meaning: str
    applies: str = ALL


@dataclass(frozen=True)
class Table:
    """One output table: where it is written, what a row is, its columns in order."""

    key: str
    files: str
    written_by: str
    row: str
    columns: tuple[Column, ...]
    note: str = ""

    def names(self) -> list[str]:
        return [c.name for c in self.columns]


_SCHEME = Column("scheme", "", "`optimized` (Algorithm 2), `straight` or `static` (baselines)")
_FEASIBLE = Column(
    "feasible", "", "whether the planner found a plan meeting every node's data target"
)
_REASON = Column(
    "reason", "", "why the scheme is infeasible or failed; empty when feasible", "infeasible rows"
)
_NODE = Column(
    "node",
    "",
    "sensor node, numbered from 0 in the order of `sensors.positions_m` (node k is the paper's SN k+1)",
)

_PARAMETERS = (
    Column("seed", "", "the scenario seed all random streams are spawned from"),
    Column("outage_target", "", "epsilon: the per-block outage probability the rates are set for"),
    Column("fading_planned", "", "fading law the plan's rates were designed for (`link.fading`)"),
    Column("fading_real", "", "fading law the simulator draws (`simulation.fading`, else planned)"),
    Column("arq", "", "True: bits of a block in outage stay buffered; False: they are lost"),
    Column("battery", "", "battery model: `linear`, `peukert` or `kibam`"),
    Column(
        "battery_capacity_j",
        "J",
        "each node's rated battery capacity (`a,b,...`, one per node, when they differ)",
    ),
    Column(
        "radio_profile",
        "",
        "radio power profile: `paper`, `cc2420`, `nrf24l01p`, `esp8266` or `custom`",
    ),
    Column("traffic", "", "traffic model: `fixed` (S_k per mission) or `poisson`"),
    Column("period_s", "s", "time from one mission's start to the next's"),
    Column(
        "transmit",
        "",
        "`schedule`: every planned block is sent and paid for (the paper); `backlog`: a node "
        "sends only the bits it holds and sleeps once its buffer is empty",
    ),
)
_ENERGY_STATES = {
    "energy_tx_j": "drawn while transmitting: P_k / PA efficiency + TX circuit power",
    "energy_idle_j": "drawn awake inside a burst, between the node's own blocks",
    "energy_wakeup_j": "drawn by SLEEP -> TX transitions",
    "energy_sleep_j": "drawn asleep: radio sleep plus the wake-up receiver",
}
_TALLIES = {
    "bits_generated": ("bit", "new bits the node's traffic produced"),
    "bits_delivered": ("bit", "bits received by the UAV"),
    "bits_dropped": ("bit", "bits refused by a full buffer (`traffic.buffer_bits`)"),
    "bits_lost": ("bit", "bits of blocks in outage without ARQ, and the buffer at death"),
    "blocks_scheduled": ("", "fading blocks the plan gives the node (its N_k[m] summed)"),
    "blocks_sent": ("", "blocks transmitted (fewer when the buffer empties or the node dies)"),
    "blocks_outage": ("", "sent blocks whose channel capacity fell below the planned rate"),
}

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
                    "J",
                    "design energy theta: the largest over nodes of the radiated energy "
                    "P_k sum_m x_k[m] delta_t of the relaxed schedule (what the paper minimises)",
                ),
                Column(
                    "theta_block_j",
                    "J",
                    "theta of the whole-block schedule N_k[m] that the simulator flies",
                ),
                Column(
                    "lower_bound_j",
                    "J",
                    "max_k P_k S_k / (B R_k(d = H)): every node sending with the UAV overhead",
                ),
                Column("gap_to_bound", "", "theta_j / lower_bound_j - 1"),
                Column(
                    "uav_energy_j",
                    "J",
                    "the UAV's propulsion energy of one mission on this trajectory: rotary-wing "
                    "power over every slot plus kinetic-energy gains (NaN if infeasible)",
                ),
                Column(
                    "outer_iterations",
                    "",
                    "outer iterations of Algorithm 2 (0 for the baselines)",
                    "optimized",
                ),
                Column(
                    "converged",
                    "",
                    "Algorithm 2 met planner.tolerance within planner.max_outer_iterations "
                    "(True for the baselines)",
                ),
                Column("solve_s", "s", "wall time of the scheme's whole design"),
                Column("solver_s", "s", "the part of solve_s spent inside numerical solvers"),
                _REASON,
            ),
        ),
        Table(
            "trajectory",
            "`<scheme>/trajectory.csv`",
            "`wsnsim plan`, `run`",
            "per slot m",
            (
                Column("slot", "", "slot index m, from 0"),
                Column("time_s", "s", "the slot's start, m delta_t"),
                Column("x_m", "m", "UAV ground position q[m], x (static: the hover point)"),
                Column("y_m", "m", "UAV ground position q[m], y"),
            ),
        ),
        Table(
            "schedule",
            "`<scheme>/schedule.csv`",
            "`wsnsim plan`, `run`",
            "per (slot, node)",
            (
                Column("slot", "", "slot index m, from 0"),
                _NODE,
                Column(
                    "x",
                    "",
                    "relaxed schedule x_k[m] in [0, 1]: the share of slot m in which node k "
                    "is awake and transmitting (solution of (P2))",
                ),
                Column(
                    "blocks",
                    "",
                    "N_k[m]: whole fading blocks (of mission.blocks_per_slot) the node sends in "
                    "the slot; the block schedule the simulator flies",
                ),
                Column(
                    "rate_bps_hz",
                    "bit/s/Hz",
                    "designed rate R_k[m]: met with probability 1 - epsilon with the UAV at "
                    "q[m]; the node sends B R_k[m] bit/s",
                ),
            ),
        ),
        Table(
            "rounds",
            "`rounds.parquet`",
            "`wsnsim simulate`, `run`",
            "per (scheme, round, node); a round is one mission and the wait to the next",
            (
                _SCHEME,
                Column("round", "", "mission number, from 1 (round r ends after r missions)"),
                _NODE,
                Column("time_s", "s", "the round's start, since the simulation's start"),
                Column(
                    "round_s",
                    "s",
                    "the round's simulated length: period_s, less for a last round cut short",
                ),
                Column("energy_j", "J", "energy drawn in the round, all radio states"),
                *(Column(c, "J", m) for c, m in _ENERGY_STATES.items()),
                *(Column(c, u, m) for c, (u, m) in _TALLIES.items()),
                Column("backlog_bits", "bit", "bits buffered at the round's end"),
                Column("battery_j", "J", "charge left in the battery at the round's end"),
                Column(
                    "battery_reported_j",
                    "J",
                    "usable energy the node itself reports at the round's end: its state of "
                    "charge estimate in whole percent (wsnsim.energy.reported_energy_j)",
                ),
                Column("alive", "", "whether the node is alive at the round's end"),
                Column(
                    "aoi_s",
                    "s",
                    "age of information at the UAV right after the round's collection: its last "
                    "delivery less the generation time of the newest bit delivered (NaN: none)",
                    "`simulation.delay: true`",
                ),
                Column(
                    "peak_aoi_s",
                    "s",
                    "peak age of information just before the collection: the round's first "
                    "delivery less the newest generation delivered before it (NaN: none)",
                    "`simulation.delay: true`",
                ),
                *_PARAMETERS,
            ),
            "Only feasible schemes have rows.",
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
                Column("rounds", "", "rounds simulated", SIMULATED),
                Column(
                    "theta_design_j",
                    "J",
                    "the plan's theta_block_j: its largest per-node radiated energy per mission",
                ),
                Column(
                    "energy_mean_j",
                    "J",
                    "energy drawn per node and whole round, mean over nodes and rounds "
                    "(rounds the node survives); compare with energy_max_j, not theta",
                    SIMULATED,
                ),
                Column(
                    "energy_max_j",
                    "J",
                    "the same, largest over nodes and rounds: the counterpart of theta "
                    "(equal to theta_design_j with the paper radio and no outage)",
                    SIMULATED,
                ),
                Column(
                    "energy_tx_max_j",
                    "J",
                    "largest TX-state energy per node and whole round",
                    SIMULATED,
                ),
                Column("delivery_ratio", "", "bits delivered / bits generated", SIMULATED),
                Column("outage_rate", "", "realised: blocks in outage / blocks sent", SIMULATED),
                Column("outage_target", "", "epsilon, the rate the design allows"),
                Column(
                    "outage_upper",
                    "",
                    "99.9 % two-sided binomial bound on outage_rate if the true rate were epsilon",
                    SIMULATED,
                ),
                Column(
                    "outage_meets_target",
                    "",
                    "outage_rate <= outage_upper: consistent with the design's epsilon",
                    SIMULATED,
                ),
                Column("blocks_sent", "", "blocks transmitted by all nodes", SIMULATED),
                Column(
                    "uav_energy_j",
                    "J",
                    "the UAV's rotary-wing propulsion energy per mission (as in plan_summary)",
                    SIMULATED,
                ),
                Column(
                    "uav_depleted_missions",
                    "",
                    "missions in which `uav.battery_j` ran out before the mission's end "
                    "(0 without a UAV battery)",
                    SIMULATED,
                ),
                Column(
                    "uav_depleted_s",
                    "s",
                    "when the UAV battery first ran out, s after slot 0 of that mission "
                    "(NaN: it lasted)",
                    SIMULATED,
                ),
                Column(
                    "uav_warning",
                    "",
                    "what the plan breaks of the UAV's limits, e.g. `uav.max_accel_mps2` for a "
                    "plan made without it (empty: none)",
                    SIMULATED,
                ),
                Column(
                    "backlog_growth_max_bits",
                    "bit",
                    "the fastest-growing node's mean backlog growth per mission (delay.csv has "
                    "every node's, with its confidence interval)",
                    SIMULATED,
                ),
                Column(
                    "queues_stable",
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
                Column("packets_delivered", "", "packets received by the UAV over the run"),
                Column(
                    "delay_mean_s",
                    "s",
                    "generation-to-delivery delay of the delivered packets, FIFO, exact mean "
                    "(dropped and lost packets have no delay and are not counted)",
                ),
                Column("delay_p50_s", "s", "its median (log histogram, within 0.23 %)"),
                Column("delay_p95_s", "s", "its 95th percentile (within 0.23 %)"),
                Column("delay_p99_s", "s", "its 99th percentile (within 0.23 %)"),
                Column("delay_max_s", "s", "its largest value, exact"),
                Column(
                    "aoi_mean_s", "s", "age of information after a collection, mean over rounds"
                ),
                Column(
                    "peak_aoi_mean_s", "s", "peak age of information (rounds' peak_aoi_s), mean"
                ),
                Column("peak_aoi_max_s", "s", "peak age of information, largest"),
                Column(
                    "backlog_growth_bits",
                    "bit",
                    "mean growth of the node's backlog per mission, over the whole rounds it lives",
                ),
                Column(
                    "backlog_growth_ci_bits",
                    "bit",
                    "half-width of the 95 % confidence interval of that mean (batch means)",
                ),
                Column(
                    "queue_stable",
                    "",
                    "backlog_growth_bits - backlog_growth_ci_bits <= 0: no significant growth",
                ),
                *_PARAMETERS,
            ),
            "Delay statistics need `simulation.delay: true` (off by default, on in `configs/paper.yaml`; else empty).",
        ),
        Table(
            "replans",
            "`replans.csv`",
            "`wsnsim simulate`, `run` with the `adaptive` scheme",
            "per replan of the closed loop (wsnsim.adaptive)",
            (
                _SCHEME,
                Column("round", "", "the first round (mission, from 1) the new plan flies"),
                Column(
                    "trigger",
                    "",
                    "why it replanned (`simulation.replan`): `every_missions`, `death`, "
                    "`drift`, `start` (before the first mission: the nodes reported "
                    "other than the full batteries the first design assumed) or `backlog` "
                    "(the queue the plan in force was sized to flush is delivered)",
                ),
                _FEASIBLE,
                Column("nodes_alive", "", "nodes alive, and designed for, at the replan"),
                Column("theta_j", "J", "the new design's relaxed max_k E_k"),
                Column("theta_block_j", "J", "the new block schedule's max_k E_k"),
                Column("solve_s", "s", "wall time of the replan"),
                _REASON,
            ),
            "An infeasible replan keeps the plan in force. Each plan flown is saved as "
            "`adaptive_plans/round_<r>/plan.npz`.",
        ),
        Table(
            "sweep",
            "`sweep.parquet`, `sweep.csv`",
            "`wsnsim sweep`",
            "per (cell, scheme); a cell is one point of the grid and one replicate",
            (
                Column("cell", "", "the cell's index in grid order, from 0"),
                Column("cell_id", "", "the cell's folder under `cells/` (a hash of its config)"),
                Column(
                    "<swept key>",
                    "the key's",
                    "one column per key of `sweep.axes`, named by the dotted key "
                    "(`sensors.data_bits`), in the config's unit",
                ),
                Column("replicate", "", "replicate number, from 0 (`sweep.replicates`)"),
                Column("seed", "", "the cell's seed: the config's seed + replicate"),
            ),
            "Then every column of `plan_summary.csv`; with `sweep.simulate`, also those of "
            "`summary.csv` and `lifetime.csv` (each column once). The figures' data "
            "(`<figure>.csv` next to each `<figure>.png`) are these rows with a `series` "
            "column (the legend label of the other swept keys); trajectory and schedule "
            "figures' data are `trajectory.csv`/`schedule.csv` rows with `cell`, `cell_id` "
            "(and `label`, the legend entry).",
        ),
    )
}

# the sweep table: its own columns, then those of these tables
SWEEP_INCLUDES = ("plan_summary", "summary", "lifetime")

_PREAMBLE = """\
# Output reference

Every column of every table wsnsim writes: its meaning, unit and the rows it applies
to. Generated from `wsnsim.results.TABLES` (`python -m wsnsim.results docs/outputs.md`);
a test keeps both in step with the tables the code produces.

Nodes are numbered from 0 everywhere (tables and figures): the same index as in
`sensors.positions_m`, per-node config lists and the `Plan`'s arrays, so a table's
`node` can index them directly. The paper's SN k is node k - 1. Slots and sweep
cells also count from 0; rounds (missions) count from 1, so round r is the state after
r missions. Units are SI (J, s, m, bit) unless a column says otherwise; an empty unit
means a count, a ratio, a flag or text. Empty cells (`<NA>`, NaN) mean "does not apply
or was not reached".
"""


def output_reference() -> str:
    """docs/outputs.md: one section per table with a column table (Markdown)."""
    parts = [_PREAMBLE]
    for t in TABLES.values():
        parts.append(f"\n## {t.files}\n\nWritten by {t.written_by}; one row {t.row}.\n")
        if t.note:
            parts.append(f"\n{t.note}\n")
        parts.append("\n| column | unit | meaning | applies to |\n|---|---|---|---|\n")
        for c in t.columns:
            parts.append(f"| `{c.name}` | {c.unit or '–'} | {c.meaning} | {c.applies} |\n")
    return "".join(parts)


def write_output_reference(path: str | Path) -> Path:
    """Write `output_reference()` to `path`."""
    path = Path(path)
    path.write_text(output_reference())
    return path


if __name__ == "__main__":
    import sys

    write_output_reference(sys.argv[1] if len(sys.argv) > 1 else "docs/outputs.md")
