"""Records to tidy pandas tables. This module owns every output table's columns.

Tables are long: one row per (scheme, ...) with the scheme on every row, so
tables from many runs concatenate with `pandas.concat`.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import pandas as pd
from scipy import stats

from wsnsim.plan import Plan

__all__ = ["PLAN_SUMMARY_COLUMNS", "plan_summary", "schedule_table", "trajectory_table"]

PLAN_SUMMARY_COLUMNS = [
    "scheme",
    "feasible",
    "theta_j",
    "theta_block_j",
    "lower_bound_j",
    "gap_to_bound",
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
ROUND_SNAPSHOTS = ["backlog_bits", "battery_j", "alive"]  # at the round's end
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
    "backlog_growth_max_bits",  # the fastest-growing node's mean backlog growth per mission
    "queues_stable",  # no node's backlog grows significantly (delay.csv: per node)
    "reason",
    *[p for p in SIMULATION_PARAMETERS if p != "outage_target"],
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
            upper = stats.binom.ppf(OUTAGE_CONFIDENCE + (1 - OUTAGE_CONFIDENCE) / 2, sent, eps)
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
    half = float(stats.t.ppf(0.5 + STABILITY_CONFIDENCE / 2, len(steps) - 1)) * se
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
