"""The trajectory step (P4) for a given schedule, and Algorithm 1 (successive convex steps).

With the lower bound (13)-(16) at the local point Q^l, node k's throughput is

    sum_m x_k[m] R^lb_k[m] = g_k + sum_m c_k[m] (2 w_k . q[m] - ||q[m]||^2)

where c_k[m] = x_k[m] I_k[m] >= 0 and g_k = sum_m x_k[m] (A_k[m] + I_k[m]
(||q^l[m] - w_k||^2 - ||w_k||^2)). Only the (k, m) with x_k[m] > 0 enter, so
(P4) is built on that support (a few per slot) with ||q[m]||^2 as an epigraph
variable: its size grows with M, not K M. Lengths are in km inside the solver.

`sca_step` is the one entry point; it chooses among three backends that pose the
same (P4):

- `fast`: Clarabel's own interface, the paper's constraints only (no acceleration
  limit, `planner.qcqp_solver` Clarabel);
- `budgeted`: Clarabel's own interface with the acceleration limit and the UAV energy
  budget (`trajectory.energy_bound_j`'s bound), where a budget is set;
- cvxpy (`planner.qcqp_solver`, then the other solvers): everything else, and the
  fallback of both. cvxpy's compilation costs more than the solve (and its DPP form of
  K x M parameter products runs out of memory at K=50, M=2000, so (P4) is built from
  constants at each step); its "inaccurate" answers sent whole steps to the slow
  fallback solver (minutes at K = 20, M = 800).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING, NamedTuple

import numpy as np
import scipy.sparse as sp

from wsnsim.energy.propulsion import uav_energy_j
from wsnsim.planning import budgeted, fast
from wsnsim.planning.errors import PlanningError, SolverError
from wsnsim.planning.solve import solve
from wsnsim.planning.trajectory import (
    MARGIN,
    energy_bound_j,
    flight_constraints,
    limited,
    solved_trajectory,
    solver_order,
    taylor_terms,
    within_limits,
)
from wsnsim.scenario import Scenario

if TYPE_CHECKING:
    import cvxpy as cp

__all__ = ["Linearised", "Step", "linearise", "run_sca", "sca_step"]

_KM = 1000.0
_BINDING = 1e-3  # a local point within this (relative) of the energy budget: the budget binds

# one (P4) solve for an energy limit (J, None: no budget): (eta_lb, Q^{l+1} (M, 2) m, seconds)
_Solve = Callable[[float | None], tuple[float, np.ndarray, float]]


class Linearised(NamedTuple):
    """The bound on every node's throughput ratio at Q^l over the support of x: node k's
    ratio >= g[k] + sum_j coef[j] (2 w_j . q[m_j] - ||q[m_j]||^2) over the entries j with
    k_idx[j] = k (w, q in km)."""

    k_idx: np.ndarray  # (J,) node of each support entry
    m_idx: np.ndarray  # (J,) slot of each support entry
    g: np.ndarray  # (K,) g_k / r_k
    coef: np.ndarray  # (J,) c_k[m] / r_k, per km^2


class Step(NamedTuple):
    """One trajectory step: its bound eta_lb, Q^{l+1} (M, 2) m, seconds in solvers, and
    whether the next step may try the paper's backend (`fast`) again."""

    eta_lb: float
    trajectory_m: np.ndarray
    seconds: float
    paper: bool


def linearise(scenario: Scenario, x: np.ndarray, trajectory_m: np.ndarray) -> Linearised:
    """The bound (13)-(16) at Q^l = trajectory_m (M, 2) m for schedule x (K, M)."""
    s = scenario
    k_idx, m_idx = np.nonzero(x > 0)
    a, i = taylor_terms(s, trajectory_m)
    a, i, xs = a[k_idx, m_idx], i[k_idx, m_idx], x[k_idx, m_idx]
    w = s.nodes_m[k_idx]
    d2 = np.sum((trajectory_m[m_idx] - w) ** 2, axis=1)
    req = s.required_bps_hz
    g = np.bincount(k_idx, xs * (a + i * (d2 - np.sum(w**2, axis=1))), minlength=s.n_nodes)
    return Linearised(k_idx, m_idx, g / req, xs * i * _KM**2 / req[k_idx])


def sca_step(
    scenario: Scenario, x: np.ndarray, trajectory_m: np.ndarray, paper: bool = True
) -> Step:
    """Solve (P4) at Q^l = trajectory_m for schedule x; every backend is chosen here.

    The paper's constraints only (`fast.applies`, and `paper`: Algorithm 1 passes False
    once that backend has failed in its run): `fast`, its answer kept when the UAV
    energy budget (if any) does not bind, i.e. Q^l is not within 0.1 % of the budget and
    the step stays inside it. Otherwise `_limited_step`. Raises PlanningError.
    """
    lin = linearise(scenario, x, trajectory_m)
    seconds = 0.0
    if paper and fast.applies(scenario):
        try:
            eta, q_new, seconds = fast.sca_step(scenario, lin)
        except SolverError:
            paper = False
        else:
            if not _budget_binds(scenario, trajectory_m) and _within_budget(scenario, q_new):
                return Step(eta, q_new, seconds, paper)
    eta, q_new, t = _limited_step(scenario, lin, trajectory_m)
    return Step(eta, q_new, seconds + t, paper)


def _budget_binds(scenario: Scenario, local_m: np.ndarray) -> bool:
    """Q^l already uses `planner.uav_energy_budget_j` to within 0.1 %."""
    budget = scenario.config.planner.uav_energy_budget_j
    return budget is not None and uav_energy_j(scenario.config, local_m) > budget * (1 - _BINDING)


def _within_budget(scenario: Scenario, trajectory_m: np.ndarray) -> bool:
    """No budget, or the trajectory's true propulsion energy within it (by `MARGIN`)."""
    budget = scenario.config.planner.uav_energy_budget_j
    return budget is None or uav_energy_j(scenario.config, trajectory_m) <= budget * (1 - MARGIN)


def _limited_step(
    scenario: Scenario, lin: Linearised, local_m: np.ndarray
) -> tuple[float, np.ndarray, float]:
    """(P4) with every UAV limit: (eta_lb, Q^{l+1} (M, 2) m, seconds).

    With `planner.uav_energy_budget_j`, (P4) without the budget first, its answer kept
    when it is within the budget (so a budget that does not bind changes nothing), then
    (P4) with the budget; with the budget at once where it binds at Q^l. Through
    `budgeted` where a budget is set and Clarabel is the solver, cvxpy with the fallback
    solvers if that fails (and everywhere else).
    """
    s = scenario
    budget = s.config.planner.uav_energy_budget_j
    limits: tuple[float | None, ...] = (None,)
    if budget is not None:
        limits = (budget,) if _budget_binds(s, local_m) else (None, budget)
    if budget is not None and s.config.planner.qcqp_solver == "clarabel":
        try:
            return _over_limits(s, limits, lambda b: budgeted.sca_step(s, lin, local_m, b))
        except SolverError:
            pass
    return _over_limits(s, limits, _cvxpy_step(s, lin, local_m))


def _over_limits(
    scenario: Scenario, limits: tuple[float | None, ...], solve_one: _Solve
) -> tuple[float, np.ndarray, float]:
    """(P4) for each limit in turn until a step is within the budget (the last otherwise)."""
    seconds = 0.0
    for limit in limits:
        eta, q_new, t = solve_one(limit)
        seconds += t
        if _within_budget(scenario, q_new):
            break
    return eta, q_new, seconds


def _cvxpy_step(scenario: Scenario, lin: Linearised, local_m: np.ndarray) -> _Solve:
    """(P4) through cvxpy, one model for every limit (its solves warm-start each other)."""
    import cvxpy as cp

    s = scenario
    k_idx, m_idx = lin.k_idx, lin.m_idx
    # per-node sums of c_j u_j as one sparse (K x support) matrix, scaled by 1/r_k
    agg = sp.csr_array((lin.coef, (k_idx, np.arange(len(k_idx)))), shape=(s.n_nodes, len(k_idx)))
    q = cp.Variable((s.slots, 2), name="q_km")
    sq = cp.Variable(s.slots, name="sq_km2")  # >= ||q[m]||^2, tight where it matters
    eta = cp.Variable(name="eta_lb")
    w = s.nodes_m[k_idx]
    u = 2.0 * cp.sum(cp.multiply(w / _KM, q[m_idx]), axis=1) - sq[m_idx]
    p4 = [
        lin.g + agg @ u >= eta,  # (17)
        cp.sum(cp.square(q), axis=1) <= sq,
        *flight_constraints(s, q),
    ]

    def solve_one(limit: float | None) -> tuple[float, np.ndarray, float]:
        extra = [] if limit is None else _energy_budget(s, q, local_m, limit)
        seconds = solve(
            cp.Problem(cp.Maximize(eta), p4 + extra), solver_order(s.config.planner.qcqp_solver)
        )
        return float(np.asarray(eta.value)), solved_trajectory(s, q), seconds

    return solve_one


def _energy_budget(
    scenario: Scenario, q: cp.Variable, local_m: np.ndarray, budget_j: float
) -> list[cp.Constraint]:
    """`energy_bound_j` of q (M, 2) km, tight at `local_m`, within `budget_j` (J)."""
    energy, cons = energy_bound_j(scenario, q, local_m)
    return [*cons, energy / _KM <= budget_j * (1 - MARGIN) / _KM]  # in kJ, for the solver


def _eta(scenario: Scenario, x: np.ndarray, trajectory_m: np.ndarray) -> float:
    """min_k sum_m x_k[m] R_k[m] / r_k along a trajectory: the objective eta of (P3)."""
    return float(
        np.min(np.sum(x * scenario.rates(trajectory_m), axis=1) / scenario.required_bps_hz)
    )


def run_sca(
    scenario: Scenario,
    x: np.ndarray,
    trajectory_m: np.ndarray,
    tolerance: float,
    max_iterations: int,
) -> tuple[np.ndarray, list[float], float]:
    """Algorithm 1 from Q^0 = trajectory_m for fixed x: (Q, true eta per accepted step, s).

    Stops when the fractional increase of the true (P3) objective is below
    `tolerance`; a step is accepted only if it does not lower that objective
    (the SCA guarantee, kept against solver inaccuracy) and, with UAV limits,
    keeps them (the bound of the energy and the solvers' tolerances can let a
    step exceed them); where (P4) with those limits fails, the last accepted
    point is kept.
    """
    q = trajectory_m
    eta = _eta(scenario, x, q)
    history, seconds, paper = [], 0.0, True
    for _ in range(max_iterations):
        try:
            step = sca_step(scenario, x, q, paper)
        except PlanningError:
            if not limited(scenario):
                raise
            break
        paper, seconds = step.paper, seconds + step.seconds
        eta_new = _eta(scenario, x, step.trajectory_m)
        if eta_new < eta:
            break
        if limited(scenario) and not within_limits(scenario, step.trajectory_m):
            break
        gain = (eta_new - eta) / abs(eta) if eta else np.inf
        q, eta = step.trajectory_m, eta_new
        history.append(eta)
        if gain < tolerance:
            break
    return q, history, seconds
