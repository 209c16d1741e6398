"""Several UAVs collecting together: Algorithm 2 for U UAVs (Wu, Zeng and Zhang, IEEE TWC 2018).

Each UAV u flies from its own start to its own end at altitude H within V_max, on its
own channel of bandwidth B; the schedule x_{k,u}[m] (`multi_schedule`) lets a UAV hear
one node at a time and a node send to one UAV at a time, and the UAVs keep at least
d_min apart in continuous time (`multi_step`). Algorithm 2 alternates (P2) over x and
the trajectory step over all UAVs (jointly, or one UAV after the other), as for one UAV;
the lower bound max_k P_k S_k / (B R_k(H)) is unchanged. `plan_multi` runs it from the
straight flights and from two partitions of the nodes (k-means, angular sectors), each
part's UAV starting from today's single-UAV design of its part, and keeps the best.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field, replace

import numpy as np

from wsnsim.energy.propulsion import uav_energy_j
from wsnsim.planning.design import optimize
from wsnsim.planning.errors import InfeasibleError, PlanningError
from wsnsim.planning.multi_schedule import multi_schedule, multi_spread, multi_throughput
from wsnsim.planning.multi_step import multi_rates, multi_sca, separate, separation_m
from wsnsim.planning.schedule import block_schedule
from wsnsim.scenario import Scenario

__all__ = [
    "MultiDesign",
    "kmeans_labels",
    "multi_blocks",
    "optimize_multi",
    "partition_start",
    "plan_multi",
    "sector_labels",
    "straight_flights",
]

Progress = Callable[[int, float], None]  # (outer iteration, theta J)
Ends = tuple[np.ndarray, np.ndarray]  # (starts (U, 2), ends (U, 2)), m


@dataclass
class MultiDesign:
    """A design of U UAVs: trajectories (U, M, 2) m, schedule x (K, U, M), theta J."""

    trajectories_m: np.ndarray
    x: np.ndarray
    theta_j: float
    min_separation_m: float
    start: str = ""  # the starting point it came from
    converged: bool = False
    theta_history_j: list[float] = field(default_factory=list)
    eta_history: list[float] = field(default_factory=list)
    eta_outer: list[int] = field(default_factory=list)  # the outer iteration of each eta
    solver_s: float = 0.0
    solve_s: float = 0.0

    @property
    def n_uavs(self) -> int:
        """U."""
        return len(self.trajectories_m)

    @property
    def serving_uav(self) -> np.ndarray:
        """The UAV each node sends to in each slot, (K, M) int; -1 where it sleeps (the
        one with the larger share where a node splits a slot)."""
        awake = self.x.sum(axis=1) > 1e-9
        return np.where(awake, np.argmax(self.x, axis=1), -1)

    def rates_bps_hz(self, scenario: Scenario) -> np.ndarray:
        """R_{k,u}[m] (K, U, M) along the trajectories, bps/Hz."""
        return multi_rates(scenario, self.trajectories_m)

    def node_energy_j(self, scenario: Scenario) -> np.ndarray:
        """Radiated energy of each node, E_k sum_{u,m} x_{k,u}[m], (K,) J."""
        return scenario.slot_energy_j * self.x.sum(axis=(1, 2))

    def uav_energy_j(self, scenario: Scenario) -> np.ndarray:
        """Propulsion energy of each UAV per mission (`uav_energy_j`), (U,) J."""
        return np.array([uav_energy_j(scenario.config, q) for q in self.trajectories_m])

    def separation_m(self) -> float:
        """The least distance between two UAVs, flying linearly between slot points, m."""
        return separation_m(self.trajectories_m)


def multi_blocks(scenario: Scenario, design: MultiDesign) -> np.ndarray:
    """Whole fading blocks N_{k,u}[m] (K, U, M) int of a design, every data target met:
    `block_schedule` over the U M (UAV, slot) pairs, each holding at most L blocks. Raises
    InfeasibleError where that leaves a node more than L blocks in one slot over the UAVs
    (it can only where a node's share of a slot is split between UAVs)."""
    k_n, u_n, m_n = design.x.shape
    rates = design.rates_bps_hz(scenario)
    flat = block_schedule(
        design.x.reshape(k_n, -1),
        rates.reshape(k_n, -1),
        scenario.required_bps_hz,
        scenario.blocks_per_slot,
    ).reshape(k_n, u_n, m_n)
    if flat.sum(axis=1).max(initial=0) > scenario.blocks_per_slot:
        raise InfeasibleError(
            "the whole-block schedule gives a node more than "
            f"{scenario.blocks_per_slot} blocks in one slot over the UAVs"
        )
    return flat


def _checked_ends(
    scenario: Scenario, starts_m: np.ndarray, ends_m: np.ndarray, min_separation_m: float
) -> Ends:
    """(starts, ends) as (U, 2) arrays; ValueError naming what is wrong, InfeasibleError
    where a UAV cannot reach its end in T."""
    starts, ends = np.asarray(starts_m, float), np.asarray(ends_m, float)
    if starts.ndim != 2 or starts.shape[1] != 2 or ends.shape != starts.shape or not len(starts):
        raise ValueError("starts_m and ends_m must both be (U, 2) arrays of points, m, U >= 1")
    if not (np.isfinite(min_separation_m) and min_separation_m >= 0):
        raise ValueError("min_separation_m must be finite and >= 0")
    cfg = scenario.config
    if cfg.uav.max_accel_mps2 is not None or cfg.planner.uav_energy_budget_j is not None:
        raise ValueError(
            "several UAVs are planned without uav.max_accel_mps2 and "
            "planner.uav_energy_budget_j: set both to null"
        )
    for name, pts in (("starts", starts), ("ends", ends)):
        if len(pts) > 1 and separation_m(pts[:, None, :]) < min_separation_m:
            raise ValueError(f"two UAVs' {name} are closer than min_separation_m")
    reach = scenario.max_step_m * (scenario.slots - 1)
    far = np.linalg.norm(ends - starts, axis=1)
    if np.any(far > reach * (1 + 1e-12)):
        u = int(np.argmax(far - reach))
        raise InfeasibleError(f"UAV {u} cannot fly its {far[u]:.6g} m to its end in T")
    return starts, ends


def _uav(scenario: Scenario, ends: Ends, u: int, nodes: np.ndarray | None = None) -> Scenario:
    """The single-UAV scenario of UAV u (its start and end), over `nodes` (default all)."""
    s = replace(scenario, start_m=ends[0][u], end_m=ends[1][u])
    if nodes is None:
        return s
    return replace(s, nodes_m=s.nodes_m[nodes], tx_power_w=s.tx_power_w[nodes],
                   data_bits=s.data_bits[nodes])  # fmt: skip


def straight_flights(scenario: Scenario, ends: Ends) -> np.ndarray:
    """Each UAV's straight flight from its start to its end at constant speed, (U, M, 2) m."""
    return np.stack([_uav(scenario, ends, u).straight_trajectory() for u in range(len(ends[0]))])


def kmeans_labels(scenario: Scenario, ends: Ends, iterations: int = 100) -> np.ndarray:
    """The nodes in U clusters by Lloyd's k-means from the UAVs' path midpoints, (K,) int
    (each cluster then goes to a UAV by `_assign`)."""
    w = scenario.nodes_m
    centres = 0.5 * (ends[0] + ends[1])
    labels = np.zeros(len(w), int)
    for _ in range(iterations):
        labels_new = np.argmin(np.sum((w[:, None] - centres[None]) ** 2, axis=-1), axis=1)
        for c in range(len(centres)):  # an empty cluster takes the node farthest from its own
            if not np.any(labels_new == c):
                far = np.sum((w - centres[labels_new]) ** 2, axis=1)
                far[np.bincount(labels_new, minlength=len(centres))[labels_new] <= 1] = -1
                labels_new[int(np.argmax(far))] = c
        centres = np.array([w[labels_new == c].mean(axis=0) for c in range(len(centres))])
        if np.array_equal(labels_new, labels):
            break
        labels = labels_new
    return _assign(scenario, ends, labels)


def sector_labels(scenario: Scenario, ends: Ends) -> np.ndarray:
    """The nodes in U angular sectors of equal counts around their centroid, (K,) int,
    the sectors cut at the widest angular gap (then `_assign`)."""
    w = scenario.nodes_m - scenario.nodes_m.mean(axis=0)
    angle = np.arctan2(w[:, 1], w[:, 0])
    order = np.argsort(angle, kind="stable")
    gaps = np.diff(np.r_[angle[order], angle[order[0]] + 2 * np.pi])
    order = np.roll(order, -(int(np.argmax(gaps)) + 1))
    labels = np.empty(len(w), int)
    labels[order] = np.arange(len(w)) * len(ends[0]) // len(w)
    return _assign(scenario, ends, labels)


def _assign(scenario: Scenario, ends: Ends, labels: np.ndarray) -> np.ndarray:
    """Relabel clusters so that cluster u goes to UAV u, the one-to-one assignment of least
    total detour ||start_u - c|| + ||c - end_u|| over the cluster centroids c."""
    from scipy.optimize import linear_sum_assignment

    u_n = len(ends[0])
    centres = np.array(
        [
            scenario.nodes_m[labels == c].mean(axis=0) if np.any(labels == c) else ends[0][c]
            for c in range(u_n)
        ]
    )
    cost = np.linalg.norm(centres[:, None] - ends[0][None], axis=-1)
    cost += np.linalg.norm(centres[:, None] - ends[1][None], axis=-1)
    clusters, uavs = linear_sum_assignment(cost)
    to_uav = np.empty(u_n, int)
    to_uav[clusters] = uavs
    return to_uav[labels]


def partition_start(scenario: Scenario, ends: Ends, labels: np.ndarray) -> tuple[np.ndarray, float]:
    """Each UAV's single-UAV design (`optimize`) over its part of the nodes, the straight
    flight for an empty part or one it cannot serve: (U, M, 2) m, seconds in solvers."""
    out, seconds = [], 0.0
    for u in range(len(ends[0])):
        nodes = np.flatnonzero(labels == u)
        sub = _uav(scenario, ends, u, nodes)
        q = sub.straight_trajectory()
        if len(nodes):
            try:
                d = optimize(sub)
                q, seconds = d.trajectory_m, seconds + d.solver_s
            except PlanningError:
                pass
        out.append(q)
    return np.stack(out), seconds


def _feasible(
    scenario: Scenario, q: np.ndarray, ends: Ends, d_min: float
) -> tuple[np.ndarray, float]:
    """Trajectories (U, M, 2) on which (P2) of U UAVs is feasible, from q, and seconds: the
    max-min throughput LP and Algorithm 1 alternated until eta >= 1. Raises
    InfeasibleError when eta stops growing below 1."""
    cfg = scenario.config.planner
    seconds, eta_prev = 0.0, 0.0
    for _ in range(cfg.max_outer_iterations):
        eta, x, t = multi_throughput(scenario, multi_rates(scenario, q))
        seconds += t
        if eta >= 1.0 + 1e-6:
            return q, seconds
        if eta_prev and (eta - eta_prev) / eta_prev < max(cfg.tolerance, 1e-3):
            break
        eta_prev = eta
        q, _, t = multi_sca(scenario, x, q, ends, d_min, cfg.tolerance, cfg.max_inner_iterations)
        seconds += t
    raise InfeasibleError(
        f"the max-min throughput of the {len(q)} UAVs stalls at {eta:.4g} of the data targets"
    )


def off_ends(x: np.ndarray, rates: np.ndarray) -> np.ndarray:
    """The trajectory step's schedule (K, U, M): each share of a UAV's first and last slot
    moved to the neighbouring slot, scaled to the same throughput there.

    A UAV's first and last points are fixed, so a node served only there holds the step's
    eta at its current ratio whatever the trajectory does (a node next to a start, at the
    bottleneck theta, stalls Algorithm 2 at once); from the neighbouring slot the step can
    fly to it. Only the step sees this x: the slot rows do not enter (P4).
    """
    if x.shape[-1] < 3:
        return x
    x = np.array(x, float)
    for end, near in ((0, 1), (-1, -2)):
        with np.errstate(divide="ignore", invalid="ignore"):
            moved = np.where(
                rates[..., near] > 0, x[..., end] * rates[..., end] / rates[..., near], 0
            )
        x[..., near] += moved
        x[..., end] = 0.0
    return x


def optimize_multi(
    scenario: Scenario,
    start_m: np.ndarray,
    ends: Ends,
    min_separation_m: float,
    per_uav: bool = False,
    progress: Progress | None = None,
) -> MultiDesign:
    """Algorithm 2 for U UAVs from the trajectories `start_m` (U, M, 2) m, first moved
    `min_separation_m` apart (`separate`) and, where (P2) cannot serve them, to where it
    can (`_feasible`). `per_uav`: the trajectory step moves one UAV after the other
    instead of all at once. Stops as `design.optimize` does: theta within the tolerance
    of the lower bound, or an outer iteration that lowers neither theta nor the step's eta
    by the tolerance. Raises PlanningError."""
    s, cfg, d_min = scenario, scenario.config.planner, min_separation_m
    q = separate(s, start_m, ends, d_min)
    try:
        theta, x, t = multi_schedule(s, multi_rates(s, q))
    except InfeasibleError:
        q, t0 = _feasible(s, q, ends, d_min)
        theta, x, t = multi_schedule(s, multi_rates(s, q))
        t += t0
    d = MultiDesign(q, x, theta, d_min, theta_history_j=[theta], solver_s=t)
    floor_j = s.lower_bound_j() * (1 + cfg.tolerance)
    if progress:
        progress(0, theta)
    rates = multi_rates(s, q)
    for r in range(1, cfg.max_outer_iterations + 1):
        if d.theta_j <= floor_j:
            d.converged = True
            break
        try:
            x_step, t0 = multi_spread(s, rates, d.theta_j)
        except PlanningError:
            x_step, t0 = d.x, 0.0
        x_step = off_ends(x_step, rates)
        q_new, etas, t = multi_sca(
            s, x_step, d.trajectories_m, ends, d_min, cfg.tolerance, cfg.trajectory_steps, per_uav
        )
        rates_new = multi_rates(s, q_new)
        theta, x, t2 = multi_schedule(s, rates_new, candidates=d.x > 0)
        d.solver_s += t0 + t + t2
        d.eta_history += etas
        d.eta_outer += [r] * len(etas)
        # theta rose: solver noise, or the step's x (`off_ends`) was no (P2) schedule on the
        # new trajectories; either way the last design is kept, so theta never rises
        if theta > d.theta_j:
            d.converged = True
            break
        decrease = (d.theta_j - theta) / d.theta_j
        step_gain = etas[-1] - 1.0 if etas else 0.0
        d.trajectories_m, d.x, d.theta_j, rates = q_new, x, theta, rates_new
        d.theta_history_j.append(theta)
        if progress:
            progress(r, theta)
        if decrease < cfg.tolerance and step_gain < cfg.tolerance:
            d.converged = True
            break
    return d


def plan_multi(
    scenario: Scenario,
    starts_m: np.ndarray,
    ends_m: np.ndarray,
    min_separation_m: float,
    steps: tuple[str, ...] = ("joint", "per UAV"),
    progress: Progress | None = None,
) -> MultiDesign:
    """The best design of U UAVs (`optimize_multi`) from the straight flights and from the
    k-means and angular-sector partitions of the nodes (each part's UAV from its
    single-UAV design), each with the trajectory steps in `steps` ("joint": all UAVs at
    once, "per UAV": one after the other; neither is better on every scenario); stops
    once one is on the lower bound.

    `starts_m`, `ends_m` (U, 2) m: each UAV's start and end, pairwise at least
    `min_separation_m` (m) apart. Raises ValueError on bad input, InfeasibleError
    (PlanningError) when no start leads to a feasible design.
    """
    t_wall = time.perf_counter()
    s = scenario
    ends = _checked_ends(s, starts_m, ends_m, min_separation_m)
    if not steps or not set(steps) <= {"joint", "per UAV"}:
        raise ValueError('steps must name one or both of "joint" and "per UAV"')
    reason = s.infeasibility()
    if reason:
        raise InfeasibleError(reason)
    if len(ends[0]) == 1:  # one UAV: the two steps are the same
        steps = steps[:1]
    bound = s.lower_bound_j() * (1 + 1e-4)
    designs: list[MultiDesign] = []
    failures: list[str] = []
    seconds = 0.0
    for name, q0, t in _starts(s, ends):
        seconds += t
        for step in steps:
            try:
                d = optimize_multi(s, q0, ends, min_separation_m, step == "per UAV", progress)
            except PlanningError as err:
                failures.append(f"from {name}, {step}: {err}")
                continue
            d.start = f"{name}, {step}"
            designs.append(d)
            if d.theta_j <= bound:
                break
        if designs and min(d.theta_j for d in designs) <= bound:
            break
    if not designs:
        raise InfeasibleError("no feasible design of the UAVs (" + "; ".join(failures) + ")")
    best = min(designs, key=lambda d: d.theta_j)
    best.solver_s = seconds + sum(d.solver_s for d in designs)
    best.solve_s = time.perf_counter() - t_wall
    return best


def _starts(scenario: Scenario, ends: Ends) -> Iterator[tuple[str, np.ndarray, float]]:
    """The starting trajectories of `plan_multi`, lazily: (name, (U, M, 2) m, seconds in
    solvers to make it); a partition equal to an earlier one is skipped."""
    yield "straight", straight_flights(scenario, ends), 0.0
    seen: list[np.ndarray] = []
    for name, split in (("k-means", kmeans_labels), ("sectors", sector_labels)):
        labels = split(scenario, ends)
        if any(np.array_equal(labels, other) for other in seen):
            continue
        seen.append(labels)
        yield (name, *partition_start(scenario, ends, labels))
