"""Fly-hover-communicate (Zeng, Xu and Zhang, IEEE TWC 2019), for one UAV or several.

Each UAV tours its nodes (nearest neighbour, then 2-opt, from its start to its end),
flies between them at V_max and hovers straight above each node k long enough to
collect S_k at R_k(H) while the others sleep; then it waits at its end. Every node
then spends exactly P_k S_k / (B R_k(H)): the design meets the lower bound whenever the
tour fits in T, and is infeasible otherwise (the reason says how long it needs). It
costs the UAV more propulsion energy than a design that flies past the nodes.

In slot m the UAV is at q[m] (the paper's discretisation): it arrives above node k in a
slot, stays there for the ceil(r_k / R_k(H)) slots node k needs (all of the last but the
remainder), and leaves in steps of at most D_max.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from wsnsim.energy.propulsion import uav_energy_j
from wsnsim.plan import Plan
from wsnsim.planning.errors import InfeasibleError, PlanningError
from wsnsim.planning.multi import MultiDesign, kmeans_labels, sector_labels
from wsnsim.planning.multi_step import separation_m
from wsnsim.planning.schedule import block_schedule
from wsnsim.planning.trajectory import flyable
from wsnsim.scenario import Scenario

__all__ = ["HoverDesign", "hover_flight", "hover_plan", "plan_hover", "tour_order"]


@dataclass(frozen=True)
class HoverDesign:
    """One UAV's fly-hover-communicate design: what a single-UAV Plan needs."""

    trajectory_m: np.ndarray  # (M, 2) q[m], m
    x: np.ndarray  # (K, M) relaxed schedule
    blocks: np.ndarray  # (K, M) int, whole fading blocks N_k[m]
    rate_bps_hz: np.ndarray  # (K, M) R_k[m]
    theta_j: float  # max_k E_k sum_m x_k[m], J (the lower bound)
    theta_block_j: float  # the same for the blocks, J
    uav_energy_j: float  # propulsion energy of the mission, J
    order: np.ndarray  # (K,) the nodes in the order visited
    tour_s: float  # slots the tour takes, times delta_t, s
    solve_s: float = 0.0  # wall time of the design, s


def tour_order(start_m: np.ndarray, points_m: np.ndarray, end_m: np.ndarray) -> np.ndarray:
    """An order of `points_m` (N, 2) for a short open path start -> points -> end (m):
    nearest neighbour, then 2-opt (each pass reverses the segment of largest gain) until
    no reversal shortens it. Returns (N,) indices."""
    n = len(points_m)
    visits: list[int] = []
    here, left = np.asarray(start_m, float), list(range(n))
    while left:
        k = min(left, key=lambda i: float(np.sum((points_m[i] - here) ** 2)))
        visits.append(k)
        left.remove(k)
        here = points_m[k]
    order = np.array(visits, int)
    if n < 2:
        return order
    i, j = np.triu_indices(n, 1)  # reverse path positions i..j (1-based among the points)
    for _ in range(50 * n):
        path = np.vstack([start_m, points_m[order], end_m])
        a, b, c, e = path[i], path[i + 1], path[j + 1], path[j + 2]
        gain = (
            np.linalg.norm(a - b, axis=1)
            + np.linalg.norm(c - e, axis=1)
            - np.linalg.norm(a - c, axis=1)
            - np.linalg.norm(b - e, axis=1)
        )
        best = int(np.argmax(gain))
        if gain[best] <= 1e-9:
            break
        order[i[best] : j[best] + 1] = order[i[best] : j[best] + 1][::-1]
    return order


def _leg(start: np.ndarray, end: np.ndarray, step_m: float) -> np.ndarray:
    """The points after `start` of a flight to `end` in equal steps of at most step_m, (n, 2)."""
    steps = int(np.ceil(np.linalg.norm(end - start) / step_m * (1 - 1e-12)))
    return start + np.arange(1, steps + 1)[:, None] / max(steps, 1) * (end - start)


def hover_flight(
    scenario: Scenario, nodes: np.ndarray, start_m: np.ndarray, end_m: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """One UAV's tour over `nodes` (indices) from start_m to end_m: (q (n, 2) m, x (K, n),
    order), n the slots it needs (may exceed M); the UAV waits at end_m once there."""
    s = scenario
    need = s.required_bps_hz / s.overhead_rates()  # slots of node k from straight above
    order = np.asarray(nodes, int)[tour_order(start_m, s.nodes_m[nodes], end_m)]
    points, shares = [np.asarray(start_m, float)[None]], [np.zeros((s.n_nodes, 1))]
    here = np.asarray(start_m, float)
    for k in order:
        fly = _leg(here, s.nodes_m[k], s.max_step_m)
        whole = max(int(np.ceil(need[k] * (1 - 1e-12))), 1)
        share = np.zeros((s.n_nodes, len(fly) - (len(fly) > 0) + whole))
        share[k, -whole:] = 1.0
        share[k, -1] = need[k] - (whole - 1)
        if len(fly):
            fly = fly[:-1]  # its last point is the node, the first hover slot
        points += [fly, np.repeat(s.nodes_m[k][None], whole, axis=0)]
        shares.append(share)
        here = s.nodes_m[k]
    fly = _leg(here, np.asarray(end_m, float), s.max_step_m)
    points.append(fly)
    shares.append(np.zeros((s.n_nodes, len(fly))))
    q = np.vstack(points)
    return q, np.hstack(shares), order


def _fit(
    scenario: Scenario, q: np.ndarray, x: np.ndarray, uav: str
) -> tuple[np.ndarray, np.ndarray]:
    """The tour padded to M slots (waiting at its end), or InfeasibleError saying how long
    it needs."""
    s = scenario
    n = len(q)
    if n > s.slots:
        length = float(np.linalg.norm(np.diff(q, axis=0), axis=1).sum())
        hover = float(x.sum() * s.slot_s)
        raise InfeasibleError(
            f"the fly-hover tour{uav} needs {n * s.slot_s:.6g} s ({n} slots of {s.slot_s:g} s: "
            f"{length:.6g} m at V_max = {s.max_step_m / s.slot_s:g} m/s and {hover:.6g} s "
            f"hovering), more than the mission's T = {s.slots * s.slot_s:.6g} s"
        )
    pad = s.slots - n
    return np.vstack([q, np.repeat(q[-1:], pad, axis=0)]), np.hstack([x, np.zeros((len(x), pad))])


def _single(scenario: Scenario, t0: float) -> HoverDesign:
    """The fly-hover design of the scenario's one UAV."""
    s = scenario
    q, x, order = hover_flight(s, np.arange(s.n_nodes), s.start_m, s.end_m)
    tour_s = len(q) * s.slot_s
    q, x = _fit(s, q, x, "")
    rates = s.rates(q)
    blocks = block_schedule(x, rates, s.required_bps_hz, s.blocks_per_slot)
    energy = s.slot_energy_j * blocks.sum(axis=1) / s.blocks_per_slot
    return HoverDesign(
        trajectory_m=q,
        x=x,
        blocks=blocks,
        rate_bps_hz=rates,
        theta_j=float(np.max(s.slot_energy_j * x.sum(axis=1))),
        theta_block_j=float(energy.max()),
        uav_energy_j=uav_energy_j(s.config, q),
        order=order,
        tour_s=tour_s,
        solve_s=time.perf_counter() - t0,
    )


def plan_hover(
    scenario: Scenario,
    starts_m: np.ndarray | None = None,
    ends_m: np.ndarray | None = None,
    min_separation_m: float = 0.0,
) -> HoverDesign | MultiDesign:
    """Fly-hover-communicate: a HoverDesign for the scenario's one UAV (no starts given, or
    one), a MultiDesign for U > 1 UAVs (`starts_m`, `ends_m` (U, 2) m).

    With several UAVs the nodes are split by k-means and by angular sectors (as
    `plan_multi`), each UAV touring its part; kept: the split whose longest tour is the
    shortest among those that fit in T and keep the UAVs `min_separation_m` apart in
    continuous time. Raises InfeasibleError with the reason (the tour's length in time).
    """
    t0 = time.perf_counter()
    reason = scenario.infeasibility()
    if reason:
        raise InfeasibleError(reason)
    if starts_m is None or len(np.asarray(starts_m)) == 1:
        s = scenario
        if starts_m is not None:
            s = replace(s, start_m=np.asarray(starts_m, float)[0])
            s = replace(s, end_m=np.asarray(ends_m, float)[0])
        return _single(s, t0)
    return _several(scenario, np.asarray(starts_m, float), np.asarray(ends_m, float),
                    min_separation_m, t0)  # fmt: skip


def _several(
    scenario: Scenario, starts: np.ndarray, ends: np.ndarray, d_min: float, t0: float
) -> MultiDesign:
    """`plan_hover` for U > 1 UAVs."""
    s, u_n = scenario, len(starts)
    best, reasons = None, []
    for name, split in (("k-means", kmeans_labels), ("sectors", sector_labels)):
        labels = split(s, (starts, ends))
        tours = [
            hover_flight(s, np.flatnonzero(labels == u), starts[u], ends[u]) for u in range(u_n)
        ]
        longest = max(len(q) for q, _, _ in tours)
        try:
            fitted = [_fit(s, q, x, f" of UAV {u}") for u, (q, x, _) in enumerate(tours)]
        except InfeasibleError as err:
            reasons.append(f"{name}: {err}")
            continue
        q = np.stack([f[0] for f in fitted])
        gap = separation_m(q)
        if gap < d_min:
            reasons.append(f"{name}: two UAVs come within {gap:.4g} m of each other")
            continue
        if best is None or longest < best[0]:
            x = np.stack([f[1] for f in fitted], axis=1)
            theta = float(np.max(s.slot_energy_j * x.sum(axis=(1, 2))))
            best = (longest, MultiDesign(q, x, theta, d_min, start=f"{name} hover", converged=True))
    if best is None:
        raise InfeasibleError("no fly-hover split fits (" + "; ".join(reasons) + ")")
    best[1].theta_history_j.append(best[1].theta_j)
    best[1].solve_s = time.perf_counter() - t0
    return best[1]


def hover_plan(scenario: Scenario) -> Plan:
    """The Plan of scheme "hover" for the scenario's one UAV: feasible, or with the reason
    it is not (the tour longer than T, a mission above `uav.battery_j`, or stops too
    abrupt for `uav.max_accel_mps2`). Like the other baselines it is not designed for
    `planner.uav_energy_budget_j`."""
    t0 = time.perf_counter()
    s = scenario
    base: dict[str, Any] = {
        "scheme": "hover",
        "config": s.config,
        "lower_bound_j": s.lower_bound_j(),
    }
    try:
        h = plan_hover(s)
        assert isinstance(h, HoverDesign)  # one UAV
        if not flyable(s, h.trajectory_m):
            raise InfeasibleError(
                "the fly-hover tour stops and starts above each node at once: not flyable "
                "within uav.max_accel_mps2"
            )
        battery = s.config.uav.batteries_j()[0]
        if battery is not None and h.uav_energy_j > battery:
            raise InfeasibleError(
                f"the fly-hover tour needs {h.uav_energy_j:.6g} J of propulsion per mission, "
                f"more than uav.battery_j = {battery:.6g} J"
            )
    except PlanningError as err:
        fallback = s.straight_trajectory()
        k, m = s.n_nodes, s.slots
        return Plan(**base, feasible=False, reason=str(err), trajectory_m=fallback,
                    x=np.zeros((k, m)), blocks=np.zeros((k, m), np.int64),
                    rate_bps_hz=s.rates(fallback), theta_j=np.nan, theta_block_j=np.nan,
                    converged=False, solve_s=time.perf_counter() - t0)  # fmt: skip
    return Plan(
        **base,
        feasible=True,
        reason="",
        trajectory_m=h.trajectory_m,
        x=h.x,
        blocks=h.blocks,
        rate_bps_hz=h.rate_bps_hz,
        theta_j=h.theta_j,
        theta_block_j=h.theta_block_j,
        converged=True,
        theta_history_j=np.array([h.theta_j]),
        solve_s=time.perf_counter() - t0,
    )
