"""Records to tidy pandas tables, their columns, order and dtypes from the declaration
(`wsnsim.results.columns`).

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
from scipy import special

from wsnsim.energy.propulsion import uav_energy_j
from wsnsim.plan import Plan
from wsnsim.results.columns import (
    ENERGY_STATE_COLUMNS,
    ROUND_AOI,
    ROUND_SNAPSHOTS,
    ROUND_TALLIES,
    TABLES,
)
from wsnsim.results.schema import frame

__all__ = [
    "SimulationRecord",
    "backlog_growth",
    "delay_table",
    "lifetime_table",
    "merge_by_scheme",
    "nodes_table",
    "plan_summary",
    "replans_table",
    "rounds_table",
    "schedule_table",
    "simulation_summary",
    "trace_table",
    "trajectory_table",
    "uavs_table",
]

SECONDS_PER_DAY = 86400.0
OUTAGE_CONFIDENCE = 0.999  # of the binomial interval the realised outage rate is held to
STABILITY_CONFIDENCE = 0.95  # of the interval on the mean backlog growth per mission
STABILITY_BATCHES = 20  # batch means over this many batches of rounds (fewer rounds: each one)
DEATH_TIME_TOL_S = 1e-9  # a death this close to a round's start belongs to the round before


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
            "uav_energy_j": sum(uav_energy_j(p.config, q) for q in p.trajectories_m)
            if p.feasible
            else np.nan,
            "outer_iterations": p.outer_iterations,
            "converged": p.converged,
            "solve_s": p.solve_s,
            "solver_s": p.solver_s,
            "reason": p.reason,
        }
        for p in plans
    ]
    return frame(TABLES["plan_summary"], rows)


def trajectory_table(plan: Plan) -> pd.DataFrame:
    """`slot, time_s, x_m, y_m`: the UAV's ground position at the start of each slot (with
    several UAVs, one row per UAV and slot, the `uav` first)."""
    q, m = plan.trajectories_m, plan.slots
    df = frame(
        TABLES["trajectory"],
        {
            "uav": np.repeat(np.arange(len(q)), m),
            "slot": np.tile(np.arange(m), len(q)),
            "time_s": np.tile(plan.time_s, len(q)),
            "x_m": q[..., 0].ravel(),
            "y_m": q[..., 1].ravel(),
        },
    )
    return df if plan.n_uavs > 1 else df.drop(columns="uav")


def schedule_table(plan: Plan) -> pd.DataFrame:
    """`slot, node, x, blocks, rate_bps_hz`: one row per (slot, node) where the node is
    scheduled (x or blocks nonzero), by slot then node; every other pair is zero."""
    slot, node = np.nonzero(((plan.x != 0) | (plan.blocks != 0)).T)  # row-major: slot first
    columns = {
        "slot": slot,
        "node": node,
        "x": plan.x[node, slot],
        "blocks": plan.blocks[node, slot],
        "rate_bps_hz": plan.rate_bps_hz[node, slot],
        "uav": plan.serving_uav[node, slot],
    }
    df = frame(TABLES["schedule"], columns)
    return df if plan.n_uavs > 1 else df.drop(columns="uav")


# =========================================================================== simulation
# Tables of `wsnsim.sim.simulate`: one record per scheme, turned into
# `rounds` (scheme x round x node), `lifetime` and `summary` (one row per scheme).
# Every row repeats the run's parameters (`SIMULATION_PARAMETERS`).


@dataclass(frozen=True, eq=False)
class SimulationRecord:
    """What one scheme's simulation produced: R rounds of K nodes."""

    scheme: str
    feasible: bool
    reason: str
    params: dict[str, Any]  # SIMULATION_PARAMETERS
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
    death_cause: Sequence[str] = ()  # per node: "battery", "failure" or "" (alive)
    trace: dict[str, np.ndarray] | None = None  # the trace table's columns but the scheme
    # several UAVs: per UAV (U,) propulsion_j, battery_j (NaN: unlimited), depleted_missions,
    # depleted_s (the first depletion, NaN: never); None with one UAV
    uavs: dict[str, np.ndarray] | None = None


def _energy_j(r: SimulationRecord) -> np.ndarray:
    """(R, K) energy drawn per round and node, all radio states, J."""
    pr = r.per_round
    return sum((pr[c] for c in ENERGY_STATE_COLUMNS), np.zeros_like(pr[ENERGY_STATE_COLUMNS[0]]))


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
            "energy_j": _energy_j(r).ravel(),
        }
        cols |= {c: r.per_round[c].ravel() for c in ROUND_TALLIES + ROUND_SNAPSHOTS}
        cols |= {c: r.per_round[c].ravel() if c in r.per_round else np.nan for c in ROUND_AOI}
        frames.append(frame(TABLES["rounds"], cols | r.params))
    if not frames:
        return frame(TABLES["rounds"], [])
    return pd.concat(frames, ignore_index=True)


def trace_table(records: Iterable[SimulationRecord]) -> pd.DataFrame:
    """One row per (scheme, radio-state interval of a node), in the order they were booked."""
    frames = [
        frame(TABLES["trace"], {"scheme": r.scheme, **r.trace})
        for r in records
        if r.feasible and r.trace is not None
    ]
    if not frames:
        return frame(TABLES["trace"], [])
    return pd.concat(frames, ignore_index=True)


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
    return frame(TABLES["lifetime"], rows)


def _binom_ppf(q: float, n: int, p: float) -> float:
    """scipy.stats.binom.ppf (the smallest k with P(X <= k) >= q), imported only when a
    simulation is summarised: scipy.stats costs start-up time on every command."""
    from scipy import stats

    return float(stats.binom.ppf(q, n, p))


def _simulated(r: SimulationRecord) -> dict[str, object]:
    """The summary's columns a feasible scheme's simulation fills."""
    pr = r.per_round
    energy = _energy_j(r)
    whole = pr["alive"].astype(bool) & (r.round_s[:, None] >= r.params["period_s"])
    sent, outage = pr["blocks_sent"].sum(), pr["blocks_outage"].sum()
    eps = float(r.params["outage_target"])
    upper = _binom_ppf(OUTAGE_CONFIDENCE + (1 - OUTAGE_CONFIDENCE) / 2, sent, eps)
    generated = pr["bits_generated"].sum()
    nodes = range(pr["alive"].shape[1])
    growth = [backlog_growth(r, k)[0] for k in nodes]
    stable = [backlog_growth(r, k)[2] for k in nodes]
    return {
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
        "backlog_growth_max_bits": float(np.nanmax(growth)) if any(np.isfinite(growth)) else np.nan,
        "queues_stable": bool(all(stable)),
    }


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
            row |= _simulated(r)
        rows.append(row)
    return frame(TABLES["summary"], rows)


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


def _delays(r: SimulationRecord, k: int) -> dict[str, object]:
    """Node k's packet delay statistics and ages of information (none: not tracked)."""
    row: dict[str, object] = {}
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
    return row


def delay_table(records: Iterable[SimulationRecord]) -> pd.DataFrame:
    """Per (scheme, node): packet delay statistics, age of information, queue stability."""
    rows = []
    for r in records:
        if not r.feasible:
            continue
        for k in range(r.per_round["alive"].shape[1]):
            growth, half, stable = backlog_growth(r, k)
            row: dict[str, object] = {"scheme": r.scheme, "node": k, **_delays(r, k)}
            row |= {
                "backlog_growth_bits": growth,
                "backlog_growth_ci_bits": half,
                "queue_stable": stable,
            }
            rows.append(row | r.params)
    return frame(TABLES["delay"], rows)


def replans_table(rows: Iterable[dict[str, object]]) -> pd.DataFrame:
    """The closed loop's replans (wsnsim.adaptive), one row each."""
    return frame(TABLES["replans"], rows)


def merge_by_scheme(rows: pd.DataFrame, tables: Iterable[pd.DataFrame]) -> pd.DataFrame:
    """`rows` (one per scheme) with the columns of each of `tables` (one row per scheme, e.g.
    summary.csv's, lifetime.csv's) it lacks, merged on the scheme: each column once."""
    for extra in tables:
        new = [c for c in extra.columns if c not in rows.columns]  # scheme, seed, ... once
        rows = rows.merge(extra[["scheme", *new]], on="scheme", how="left")
    return rows


def uavs_table(records: Iterable[SimulationRecord]) -> pd.DataFrame:
    """Per (scheme, UAV) of a run with several UAVs: propulsion energy per mission, on-board
    energy, and the missions in which it ran out."""
    rows = [
        {"scheme": r.scheme, "uav": u, **{c: v[u] for c, v in r.uavs.items()}, **r.params}
        for r in records
        if r.feasible and r.uavs is not None
        for u in range(len(r.uavs["propulsion_j"]))
    ]
    return frame(TABLES["uavs"], rows)


def nodes_table(
    records: Iterable[SimulationRecord], nodes_m: np.ndarray, truth: dict[str, np.ndarray]
) -> pd.DataFrame:
    """Per (scheme, node): position (m), the world's truth (`truth`: capacity_planned_j,
    capacity_true_j, traffic_scale, failure_s, (K,) each) and the node's death."""
    rows = []
    failure = np.where(np.isfinite(truth["failure_s"]), truth["failure_s"], np.nan)
    for r in records:
        if not r.feasible:
            continue
        for k, (x, y) in enumerate(np.asarray(nodes_m, float).tolist()):
            t = float(r.death_s[k])
            row: dict[str, object] = {"scheme": r.scheme, "node": k, "x_m": x, "y_m": y}
            row |= {c: float(truth[c][k]) for c in ("capacity_planned_j", "capacity_true_j")}
            row |= {"traffic_scale": float(truth["traffic_scale"][k]), "failure_s": failure[k]}
            row |= {
                "death_round": _death_round(r, t),
                "death_s": t if np.isfinite(t) else np.nan,
                "death_cause": r.death_cause[k] if r.death_cause else "",
            }
            rows.append(row | r.params)
    return frame(TABLES["nodes"], rows)
