"""Records to tidy pandas tables. This module owns every output table's columns.

Tables are long: one row per (scheme, ...) with the scheme on every row, so
tables from many runs concatenate with `pandas.concat`.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np
import pandas as pd
from scipy import stats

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
    "ENERGY_STATE_COLUMNS",
    "LIFETIME_COLUMNS",
    "ROUNDS_COLUMNS",
    "SIMULATION_PARAMETERS",
    "SIMULATION_SUMMARY_COLUMNS",
    "SimulationRecord",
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

ROUNDS_COLUMNS = [
    "scheme",
    "round",  # 1, 2, ...
    "node",
    "time_s",  # the round's start
    "round_s",  # its simulated length: period_s, less for a last round cut short
    "energy_j",  # all radio states
    *ROUND_TALLIES,
    *ROUND_SNAPSHOTS,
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
    "reason",
    *[p for p in SIMULATION_PARAMETERS if p != "outage_target"],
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
        for c in ("blocks_scheduled", "blocks_sent", "blocks_outage"):
            cols[c] = cols[c].astype(np.int64)
        cols["alive"] = cols["alive"].astype(bool)
        frames.append(pd.DataFrame(cols | r.params, columns=ROUNDS_COLUMNS))
    if not frames:
        return pd.DataFrame(columns=ROUNDS_COLUMNS)
    return pd.concat(frames, ignore_index=True)


def _death_round(r: SimulationRecord, t: float) -> int | None:
    if not np.isfinite(t):
        return None
    return int(np.searchsorted(r.round_start_s, t, side="right"))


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
                "uav_depleted_missions": r.uav_depleted_missions,
                "uav_depleted_s": r.uav_depleted_s,
                "uav_warning": r.uav_warning,
            }
        rows.append(row)
    table = pd.DataFrame(rows, columns=SIMULATION_SUMMARY_COLUMNS)
    table["rounds"] = table["rounds"].astype("Int64")
    table["blocks_sent"] = table["blocks_sent"].astype("Int64")
    return table
