"""The trajectory step of several UAVs: (P4) over their trajectories, with collision avoidance.

Node k's throughput ratio is the sum over the UAVs u of the single-UAV bound (13)-(16)
at u's current trajectory (`step.linearise` per UAV), so (P4) of U UAVs is the paper's
(P4) with the U trajectories stacked as one of U M points: the same node rows, square
cones and speed cones (`fast`), plus U pairs of end points and the separation rows.

Separation. With a = q_u - q_v, the UAVs are apart by at least d_min at every instant of
the linear flight between slot points m and m+1 when a(t) = (1 - t) a[m] + t a[m+1]
keeps ||a(t)|| >= d_min. At the current trajectories let a* be the point of the segment
[a^l[m], a^l[m+1]] nearest the origin and n = a* / ||a*||: then ||a(t)||^2 >=
2 a* . a(t) - ||a*||^2 (the first-order bound of the squared distance at a*, convex),
and the rows n . a[m] >= d_min, n . a[m+1] >= d_min (linear) keep the whole new segment
apart. The current trajectories satisfy them whenever they are apart themselves (a* is
the nearest point: n . a^l(t) >= ||a*|| >= d_min), so every iterate stays apart, in
continuous time, not only at the slot points. Lengths are in km inside the solver.
"""

from __future__ import annotations

import itertools
from dataclasses import replace
from typing import Any

import numpy as np

from wsnsim.planning.conic import Program
from wsnsim.planning.errors import PlanningError
from wsnsim.planning.fast import node_rows, speed_cones, square_cones
from wsnsim.planning.step import Linearised, linearise
from wsnsim.scenario import Scenario

__all__ = [
    "multi_rates",
    "multi_sca",
    "multi_step",
    "nearest_points",
    "separate",
    "separation_m",
]

_KM = 1000.0
_MARGIN = 1e-6  # separation rows are posed this much (relative) tighter than d_min


def multi_rates(scenario: Scenario, trajectories_m: np.ndarray) -> np.ndarray:
    """R_{k,u}[m] (K, U, M), bps/Hz, along the trajectories (U, M, 2) m."""
    return np.stack([scenario.rates(q) for q in trajectories_m], axis=1)


def nearest_points(a0: np.ndarray, a1: np.ndarray) -> np.ndarray:
    """The point of each segment [a0[i], a1[i]] nearest the origin, (N, 2) (a0, a1 (N, 2))."""
    d = a1 - a0
    dd = np.sum(d * d, axis=-1)
    with np.errstate(invalid="ignore", divide="ignore"):
        t = np.where(dd > 0, -np.sum(a0 * d, axis=-1) / dd, 0.0)
    return a0 + np.clip(t, 0.0, 1.0)[..., None] * d


def separation_m(trajectories_m: np.ndarray) -> float:
    """The least distance (m) between any two UAVs flying linearly between their slot points
    (U, M, 2); inf for one UAV."""
    best = np.inf
    for u, v in itertools.combinations(range(len(trajectories_m)), 2):
        a = trajectories_m[u] - trajectories_m[v]
        near = nearest_points(a[:-1], a[1:]) if len(a) > 1 else a
        best = min(best, float(np.linalg.norm(near, axis=-1).min()))
    return best


def _combined(
    scenario: Scenario, x: np.ndarray, trajectories_m: np.ndarray, moving: list[int]
) -> tuple[Linearised, np.ndarray]:
    """The bound of every node's ratio over the moving UAVs' support, the fixed UAVs'
    throughput in g; its entries index the moving UAVs' stacked slots (i * M + m).
    Returns (the bound over the nodes the moving UAVs serve, those nodes)."""
    s, m_n = scenario, scenario.slots
    parts = [linearise(s, x[:, u, :], trajectories_m[u]) for u in moving]
    fixed = [u for u in range(len(trajectories_m)) if u not in moving]
    g: np.ndarray = np.sum([p.g for p in parts], axis=0)
    for u in fixed:
        g = g + np.sum(x[:, u, :] * s.rates(trajectories_m[u]), axis=1) / s.required_bps_hz
    k_idx = np.concatenate([p.k_idx for p in parts])
    m_idx = np.concatenate([p.m_idx + i * m_n for i, p in enumerate(parts)])
    coef = np.concatenate([p.coef for p in parts])
    nodes = np.unique(k_idx)
    local = np.searchsorted(nodes, k_idx)
    return Linearised(local, m_idx, g[nodes], coef), nodes


def multi_step(
    scenario: Scenario,
    x: np.ndarray,
    trajectories_m: np.ndarray,
    ends_m: tuple[np.ndarray, np.ndarray],
    min_separation_m: float,
    moving: list[int] | None = None,
) -> tuple[float, np.ndarray, float]:
    """(P4) of the UAVs in `moving` (default all) for schedule x (K, U, M), the others
    held: (eta_lb, trajectories (U, M, 2) m, seconds).

    max eta s.t. eta <= node k's bound for every node the moving UAVs serve, each moving
    UAV from its start to its end (`ends_m` = (starts (U, 2), ends (U, 2)) m) within
    V_max, and the separation rows (module docstring) of every pair with a moving UAV.
    Raises PlanningError (the solver's failure included).
    """
    s, m_n = scenario, scenario.slots
    moving = list(range(len(trajectories_m))) if moving is None else moving
    lin, nodes = _combined(s, x, trajectories_m, moving)
    if not len(nodes):
        raise PlanningError("the moving UAVs serve no node")
    sub = replace(s, nodes_m=s.nodes_m[nodes])
    prog = Program()
    q = prog.var(2 * m_n * len(moving)).reshape(len(moving) * m_n, 2)
    used, pos = np.unique(lin.m_idx, return_inverse=True)
    sq = prog.var(len(used))
    eta = prog.var(1)
    starts, ends = ends_m
    for i, u in enumerate(moving):
        qi = q[i * m_n : (i + 1) * m_n]
        fixed = np.r_[starts[u], ends[u]][:, None] / _KM
        prog.add("zero", 4, 1, [(0, np.arange(4), qi[[0, 0, -1, -1], [0, 1, 0, 1]], -1.0)], fixed)
        speed_cones(prog, s, qi)
    node_rows(prog, sub, lin, q, sq[pos], eta)
    square_cones(prog, q[used], sq)
    _separation_rows(prog, trajectories_m, q, moving, min_separation_m, None)
    prog.objective = (eta, -np.ones(1))
    z, seconds = prog.solve("multi-UAV P4", refinements=(True,), certify=False)
    out = np.array(trajectories_m, float)
    for i, u in enumerate(moving):
        out[u] = z[q[i * m_n : (i + 1) * m_n]] * _KM
        out[u, 0], out[u, -1] = starts[u], ends[u]
    return float(z[eta[0]]), out, seconds


def _separation_rows(
    prog: Program,
    local_m: np.ndarray,
    q: np.ndarray,
    moving: list[int],
    min_separation_m: float,
    slack: np.ndarray | None,
) -> None:
    """n . (q_u[i] - q_v[i]) >= d_min (+ slack column, if given: >= slack instead) at both
    ends i of every segment of every pair with a moving UAV, n from `local_m` (U, M, 2) m
    (module docstring); q the moving UAVs' stacked (M, 2) columns (km)."""
    m_n = local_m.shape[1]
    where = {u: i for i, u in enumerate(moving)}
    target = 0.0 if slack is not None else min_separation_m * (1 + _MARGIN) / _KM
    for u, v in itertools.combinations(range(len(local_m)), 2):
        if u not in where and v not in where:
            continue
        a = local_m[u] - local_m[v]
        near = nearest_points(a[:-1], a[1:])
        norm = np.linalg.norm(near, axis=1, keepdims=True)
        # where the UAVs meet, any direction: the rows then push them apart along it
        n = np.where(norm > 1e-9, near / np.maximum(norm, 1e-9), [1.0, 0.0])
        for end in (0, 1):  # the segment's first and second point
            slots = np.arange(m_n - 1) + end
            const = np.full(m_n - 1, -target)
            terms: list[tuple[Any, ...]] = []
            for w, sign in ((u, 1.0), (v, -1.0)):
                if w in where:
                    cols = q[where[w] * m_n + slots]
                    terms += [(0, np.arange(m_n - 1), cols[:, d], sign * n[:, d]) for d in (0, 1)]
                else:
                    const += sign * np.sum(n * local_m[w, slots], axis=1) / _KM
            if slack is not None:
                terms.append((0, np.arange(m_n - 1), slack, -1.0))
            prog.add("nonneg", m_n - 1, 1, terms, const[:, None])


def multi_sca(
    scenario: Scenario,
    x: np.ndarray,
    trajectories_m: np.ndarray,
    ends_m: tuple[np.ndarray, np.ndarray],
    min_separation_m: float,
    tolerance: float,
    max_iterations: int,
    per_uav: bool = False,
) -> tuple[np.ndarray, list[float], float]:
    """Algorithm 1 for U UAVs from `trajectories_m` (U, M, 2) for fixed x (K, U, M):
    (trajectories, true eta per accepted step, seconds). All UAVs move in each step, or
    with `per_uav` one after the other (each step a pass over the UAVs). A step is kept
    only if it does not lower the true eta and keeps the separation."""
    s = scenario
    q = np.array(trajectories_m, float)
    eta = _eta(s, x, q)
    history, seconds = [], 0.0
    for _ in range(max_iterations):
        q_new = q
        try:
            for group in [[u] for u in range(len(q))] if per_uav else [None]:
                if group is not None and not np.any(x[:, group[0], :] > 0):
                    continue
                _, q_new, t = multi_step(s, x, q_new, ends_m, min_separation_m, group)
                seconds += t
        except PlanningError:
            break
        eta_new = _eta(s, x, q_new)
        if eta_new < eta or separation_m(q_new) < min_separation_m * (1 - 1e-9):
            break
        gain = (eta_new - eta) / abs(eta) if eta else np.inf
        q, eta = q_new, eta_new
        history.append(eta)
        if gain < tolerance:
            break
    return q, history, seconds


def _eta(scenario: Scenario, x: np.ndarray, trajectories_m: np.ndarray) -> float:
    """min_k sum_{u,m} x_{k,u}[m] R_{k,u}[m] / r_k: the true objective of (P3)."""
    got = np.sum(x * multi_rates(scenario, trajectories_m), axis=(1, 2))
    return float(np.min(got / scenario.required_bps_hz))


def separate(
    scenario: Scenario,
    trajectories_m: np.ndarray,
    ends_m: tuple[np.ndarray, np.ndarray],
    min_separation_m: float,
    max_iterations: int = 30,
) -> np.ndarray:
    """Trajectories (U, M, 2) m apart by d_min in continuous time, from `trajectories_m`
    (themselves when they are): successive steps that raise the least separation s (the
    same rows, with s for d_min, capped at d_min) and otherwise stay near the given
    trajectories. Raises PlanningError when the separation stops growing below d_min."""
    q = np.array(trajectories_m, float)
    sep = separation_m(q)
    for _ in range(max_iterations):
        if sep >= min_separation_m * (1 - 1e-9):
            return q
        q_new = _separation_step(scenario, q, trajectories_m, ends_m, min_separation_m)
        sep_new = separation_m(q_new)
        if sep_new <= sep * (1 + 1e-4):
            break
        q, sep = q_new, sep_new
    if sep >= min_separation_m * (1 - 1e-9):
        return q
    raise PlanningError(
        f"the UAVs' trajectories come within {sep:.4g} m of each other and could not be "
        f"moved {min_separation_m:g} m apart"
    )


def _separation_step(
    scenario: Scenario,
    local_m: np.ndarray,
    target_m: np.ndarray,
    ends_m: tuple[np.ndarray, np.ndarray],
    min_separation_m: float,
) -> np.ndarray:
    """One step of `separate`: max s - (a small weight) sum_m ||q_u[m] - target_u[m]||
    s.t. the separation rows at `local_m` with s, s <= d_min (1 + 1e-3), flight limits."""
    s, m_n, u_n = scenario, scenario.slots, len(local_m)
    prog = Program()
    q = prog.var(2 * m_n * u_n).reshape(u_n * m_n, 2)
    dist = prog.var(u_n * m_n)
    sep = prog.var(1)
    starts, ends = ends_m
    for u in range(u_n):
        qu = q[u * m_n : (u + 1) * m_n]
        fixed = np.r_[starts[u], ends[u]][:, None] / _KM
        prog.add("zero", 4, 1, [(0, np.arange(4), qu[[0, 0, -1, -1], [0, 1, 0, 1]], -1.0)], fixed)
        speed_cones(prog, s, qu)
    i = np.arange(u_n * m_n)
    target = target_m.reshape(-1, 2) / _KM
    terms = [(0, i, dist, 1.0), (1, i, q[:, 0], -1.0), (2, i, q[:, 1], -1.0)]
    prog.add("soc", u_n * m_n, 3, terms, np.column_stack([np.zeros(len(i)), target]))
    cap = min_separation_m * (1 + 1e-3) / _KM
    prog.add("nonneg", 1, 1, [(0, 0, sep, -1.0)], np.full((1, 1), cap))
    _separation_rows(prog, local_m, q, list(range(u_n)), min_separation_m, sep)
    weight = 1e-3 / (u_n * m_n)
    prog.objective = (np.r_[sep, dist], np.r_[-1.0, np.full(len(dist), weight)])
    z, _ = prog.solve("UAV separation", refinements=(True,), certify=False)
    out = (z[q] * _KM).reshape(u_n, m_n, 2)
    out[:, 0], out[:, -1] = starts, ends
    return out
