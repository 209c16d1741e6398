"""The Plan of each scheme for several UAVs (`uav.count` > 1), from the config's UAVs.

`optimized` is Algorithm 2 for U UAVs (`multi.plan_multi`), `straight` the UAVs' straight
flights, `static` one collector hovering above the centroid of each part of a k-means
partition of the nodes, `hover` fly-hover-communicate over the same kind of partition
(`hover.plan_hover`); the baselines with the schedule optimised by (P2) of U UAVs. Every
design keeps the UAVs `uav.min_separation_m` apart in continuous time (flying linearly
between slot points) and each UAV within its own `uav.battery_j`.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from wsnsim.plan import Plan
from wsnsim.planning.design import run_fields
from wsnsim.planning.errors import InfeasibleError, PlanningError
from wsnsim.planning.multi import (
    Ends,
    MultiDesign,
    kmeans_labels,
    multi_blocks,
    plan_multi,
    straight_flights,
)
from wsnsim.planning.multi_schedule import multi_schedule
from wsnsim.planning.multi_step import multi_rates, separation_m
from wsnsim.scenario import Scenario

__all__ = ["plan_several", "uav_ends"]


def uav_ends(scenario: Scenario) -> Ends:
    """Each UAV's start and end from the config, ((U, 2), (U, 2)) m."""
    uav = scenario.config.uav
    return np.array(uav.starts_m(), float), np.array(uav.ends_m(), float)


def _static_collectors(scenario: Scenario, ends: Ends) -> np.ndarray:
    """Each UAV hovering above the centroid of its part of a k-means partition of the
    nodes (at its start for an empty part), (U, M, 2) m."""
    labels = kmeans_labels(scenario, ends)
    points = [
        scenario.nodes_m[labels == u].mean(axis=0) if np.any(labels == u) else ends[0][u]
        for u in range(len(ends[0]))
    ]
    return np.repeat(np.array(points)[:, None, :], scenario.slots, axis=1)


def _baseline(scenario: Scenario, scheme: str, ends: Ends, d_min: float) -> MultiDesign:
    """The straight or static design with (P2) of U UAVs on its trajectories."""
    q = (
        straight_flights(scenario, ends)
        if scheme == "straight"
        else _static_collectors(scenario, ends)
    )
    gap = separation_m(q)
    if gap < d_min * (1 - 1e-9):
        raise InfeasibleError(
            f"the {scheme} UAVs come within {gap:.4g} m of each other, less than "
            f"uav.min_separation_m = {d_min:g}"
        )
    try:
        theta, x, seconds = multi_schedule(scenario, multi_rates(scenario, q))
    except InfeasibleError:
        raise InfeasibleError(f"(P2) is infeasible on the {scheme} trajectories") from None
    return MultiDesign(q, x, theta, d_min, start=scheme, converged=True, theta_history_j=[theta],
                       solver_s=seconds)  # fmt: skip


def _design(scenario: Scenario, scheme: str) -> MultiDesign:
    """The scheme's design of the config's UAVs. Raises PlanningError."""
    ends = uav_ends(scenario)
    d_min = scenario.config.uav.min_separation_m
    reason = scenario.infeasibility()
    if reason:
        raise InfeasibleError(reason)
    if scheme == "optimized":
        return plan_multi(scenario, *ends, d_min)
    if scheme == "hover":
        from wsnsim.planning.hover import plan_hover

        design = plan_hover(scenario, *ends, d_min)
        assert isinstance(design, MultiDesign)  # several UAVs
        return design
    if scheme in ("straight", "static"):
        return _baseline(scenario, scheme, ends, d_min)
    raise ValueError(f"scheme {scheme!r} is not planned for several UAVs")


def _check_batteries(scenario: Scenario, design: MultiDesign) -> None:
    """InfeasibleError where a UAV needs more propulsion energy than its `uav.battery_j`."""
    need = design.uav_energy_j(scenario)
    for u, battery in enumerate(scenario.config.uav.batteries_j()):
        if battery is not None and need[u] > battery:
            raise InfeasibleError(
                f"UAV {u} needs {need[u]:.6g} J of propulsion per mission, more than "
                f"uav.battery_j = {battery:.6g} J"
            )


def _uav_fields(
    scenario: Scenario, q: np.ndarray, x: np.ndarray, blocks: np.ndarray
) -> dict[str, Any]:
    """The Plan's arrays of U UAVs: the UAV-axis ones and the one-UAV views (`wsnsim.plan`)."""
    rates = multi_rates(scenario, q)
    serving = np.argmax(blocks, axis=1)  # UAV 0 where a node has no block
    return {
        "trajectory_m": q[0],
        "x": x.sum(axis=1),
        "blocks": blocks.sum(axis=1),
        "rate_bps_hz": np.take_along_axis(rates, serving[:, None], axis=1)[:, 0],
        "uav_trajectory_m": q,
        "uav_x": x,
        "uav_blocks": blocks,
        "uav_rate_bps_hz": rates,
    }


def plan_several(scenario: Scenario, scheme: str) -> Plan:
    """Design `scheme` for the config's U > 1 UAVs: its Plan, feasible or with the reason it
    is not (as `design.plan_scheme`)."""
    t0 = time.perf_counter()
    base: dict[str, Any] = {
        "scheme": scheme,
        "config": scenario.config,
        "lower_bound_j": scenario.lower_bound_j(),
    }
    try:
        d = _design(scenario, scheme)
        _check_batteries(scenario, d)
        blocks = multi_blocks(scenario, d)
    except (PlanningError, ValueError) as err:
        reason = str(err) if isinstance(err, PlanningError) else f"planner error ({err})"
        q = straight_flights(scenario, uav_ends(scenario))
        k, u, m = scenario.n_nodes, len(q), scenario.slots
        zeros = np.zeros((k, u, m))
        return Plan(**base, feasible=False, reason=reason, theta_j=np.nan, theta_block_j=np.nan,
                    converged=False, solve_s=time.perf_counter() - t0,
                    **_uav_fields(scenario, q, zeros, zeros.astype(np.int64)))  # fmt: skip
    energy = scenario.slot_energy_j * blocks.sum(axis=(1, 2)) / scenario.blocks_per_slot
    return Plan(
        **base,
        feasible=True,
        reason="",
        theta_j=float(np.max(scenario.slot_energy_j * d.x.sum(axis=(1, 2)))),
        theta_block_j=float(energy.max()),
        solve_s=time.perf_counter() - t0,
        **run_fields(d),
        **_uav_fields(scenario, d.trajectories_m, d.x, blocks.astype(np.int64)),
    )
