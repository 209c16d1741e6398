"""Algorithm 2 (alternating (P2) and Algorithm 1), its feasibility phase, and the baselines.

`plan_scheme(scenario, scheme)` returns a Plan for "optimized", "straight" or
"static"; an infeasible scheme is a Plan with `feasible=False` and a reason.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from wsnsim.plan import Plan
from wsnsim.planning.errors import InfeasibleError, PlanningError
from wsnsim.planning.schedule import block_schedule, solve_schedule, solve_throughput
from wsnsim.planning.trajectory import flyable_start, run_sca
from wsnsim.scenario import Scenario

__all__ = ["Design", "Progress", "lifetime_weights", "optimize", "plan_scheme"]

Progress = Callable[[int, float], None]  # (outer iteration, theta J)


@dataclass
class Design:
    """The state of a design run: trajectory, schedule and history."""

    trajectory_m: np.ndarray
    x: np.ndarray
    theta_j: float
    converged: bool = True
    theta_history_j: list[float] = field(default_factory=list)
    eta_history: list[float] = field(default_factory=list)
    eta_outer: list[int] = field(default_factory=list)
    solver_s: float = 0.0


def find_feasible_trajectory(scenario: Scenario, start_m: np.ndarray) -> tuple[np.ndarray, float]:
    """Feasibility phase: alternate the max-min throughput LP and Algorithm 1 until eta >= 1.

    Returns (a trajectory on which (P2) is feasible, seconds in solvers); raises
    InfeasibleError if the max-min throughput design stalls below 1.
    """
    cfg = scenario.config.planner
    q, seconds, eta_prev = start_m, 0.0, 0.0
    for _ in range(cfg.max_outer_iterations):
        eta, x, t = solve_throughput(scenario, scenario.rates(q), cfg.lp_solver)
        seconds += t
        # a margin so that (P2) is comfortably feasible on the returned trajectory
        if eta >= 1.0 + 1e-6:
            return q, seconds
        if eta_prev and (eta - eta_prev) / eta_prev < cfg.tolerance:
            break
        eta_prev = eta
        q, _, t = run_sca(scenario, x, q, cfg.tolerance, cfg.max_inner_iterations, cfg.qcqp_solver)
        seconds += t
    raise InfeasibleError(
        f"the max-min throughput design reaches only {eta:.4g} of the data targets "
        "(a local optimum): no feasible trajectory found"
    )


def optimize(
    scenario: Scenario,
    start_m: np.ndarray | None = None,
    progress: Progress | None = None,
    weights: np.ndarray | None = None,
) -> Design:
    """Algorithm 2 from `start_m` (default: `planner.initial_trajectory`), with a feasibility phase.

    Stopping rule: the paper's (fractional decrease of theta below kappa) *and*
    a stationarity check: the last trajectory step raised the throughput ratio
    eta of the current schedule by less than kappa. Since
    theta^{r+1} <= theta^r / eta^r, eta^r - 1 < kappa means no further
    block-coordinate step can lower theta by more than that fraction: the
    design is at a fixed point of Algorithm 2, not stopped by a lull in theta.

    `weights` w_k (K,) weigh each node's energy in (P2) (see `solve_schedule`):
    None is the paper's objective; `lifetime_weights(B)` the lifetime one.
    """
    cfg = scenario.config.planner
    tol = cfg.tolerance
    if start_m is None:
        tour = scenario.tour_trajectory() if cfg.initial_trajectory != "straight" else None
        straight = scenario.straight_trajectory()
        if cfg.initial_trajectory == "best" and tour is not None:
            designs = [optimize(scenario, q0, progress, weights) for q0 in (straight, tour)]
            best = min(designs, key=lambda d: d.theta_j)
            best.solver_s = sum(d.solver_s for d in designs)
            return best
        start_m = straight if tour is None else tour
    q = flyable_start(scenario, start_m, cfg.qcqp_solver)  # uav limits (issue 9)
    seconds = 0.0
    try:
        theta, x, t = solve_schedule(scenario, scenario.rates(q), cfg.lp_solver, weights)
        seconds += t
    except InfeasibleError:
        q, t = find_feasible_trajectory(scenario, q)
        theta, x, t2 = solve_schedule(scenario, scenario.rates(q), cfg.lp_solver, weights)
        seconds += t + t2
    d = Design(q, x, theta, converged=False, theta_history_j=[theta], solver_s=seconds)
    if progress:
        progress(0, theta)
    for r in range(1, cfg.max_outer_iterations + 1):
        q_new, etas, t = run_sca(
            scenario, d.x, d.trajectory_m, tol, cfg.max_inner_iterations, cfg.qcqp_solver
        )
        d.eta_history += etas
        d.eta_outer += [r] * len(etas)
        theta, x, t2 = solve_schedule(scenario, scenario.rates(q_new), cfg.lp_solver, weights)
        d.solver_s += t + t2
        step_gain = etas[-1] - 1.0 if etas else 0.0
        decrease = (d.theta_j - theta) / d.theta_j
        if theta <= d.theta_j:  # keep theta non-increasing even against solver noise
            d.trajectory_m, d.x, d.theta_j = q_new, x, theta
        d.theta_history_j.append(d.theta_j)
        if progress:
            progress(r, d.theta_j)
        if decrease < tol and step_gain < tol:
            d.converged = True
            break
    return d


def _lp_on(scenario: Scenario, trajectory_m: np.ndarray) -> Design:
    rates = scenario.rates(trajectory_m)
    theta, x, t = solve_schedule(scenario, rates, scenario.config.planner.lp_solver)
    return Design(trajectory_m, x, theta, theta_history_j=[theta], solver_s=t)


def lifetime_weights(battery_j: np.ndarray) -> np.ndarray:
    """(P2) weights w_k = max_j B_j / B_k of the lifetime objective min max_k E_k / B_k, (K,).

    `battery_j` B_k: each node's usable energy, J (> 0). Equal batteries give
    w = 1, the paper's objective.
    """
    b = np.asarray(battery_j, float)
    if b.ndim != 1 or not np.all(np.isfinite(b)) or np.any(b <= 0):
        raise ValueError("battery_j must be one finite positive energy (J) per node")
    return b.max() / b


def plan_scheme(
    scenario: Scenario,
    scheme: str,
    progress: Progress | None = None,
    battery_j: np.ndarray | None = None,
    objective: str | None = None,
) -> Plan:
    """Design one scheme and return its Plan (feasible or with the reason it is not).

    The optimised design uses `objective` (default `planner.objective`):
    "energy" is the paper's min max_k E_k, "lifetime" min max_k E_k / B_k with
    B_k = `battery_j` (K,), J, the nodes' remaining usable energy (default: the
    configured `battery.capacity_j`). Scheme "adaptive" is the optimised design
    with the lifetime objective (the closed loop calls it with the state's B_k).
    Straight and static keep the paper's objective whatever is asked.
    """
    t0 = time.perf_counter()
    trajectories = {"straight": scenario.straight_trajectory, "static": scenario.static_trajectory}
    if scheme not in ("optimized", "adaptive") and scheme not in trajectories:
        raise ValueError(f"unknown scheme {scheme!r}")
    objective = objective or scenario.config.planner.objective
    weights = None
    if scheme == "adaptive" or (scheme == "optimized" and objective == "lifetime"):
        if battery_j is None:
            battery_j = np.broadcast_to(
                np.asarray(scenario.config.battery.capacity_j, float), scenario.n_nodes
            )
        weights = lifetime_weights(np.asarray(battery_j, float).reshape(-1))
        if len(weights) != scenario.n_nodes:
            raise ValueError(f"battery_j has {len(weights)} values for {scenario.n_nodes} nodes")
    base = dict(scheme=scheme, config=scenario.config, lower_bound_j=scenario.lower_bound_j())
    reason = scenario.infeasibility() or (scheme != "static" and scenario.straight_infeasibility())
    try:
        if reason:
            raise InfeasibleError(reason)
        if scheme in ("optimized", "adaptive"):
            d = optimize(scenario, progress=progress, weights=weights)
        else:
            try:
                d = _lp_on(scenario, trajectories[scheme]())
            except InfeasibleError:
                raise InfeasibleError(f"(P2) is infeasible on the {scheme} trajectory") from None
        rates = scenario.rates(d.trajectory_m)
        blocks = block_schedule(
            d.x,
            rates,
            scenario.required_bps_hz,
            scenario.blocks_per_slot,
            weights=scenario.slot_energy_j * (1.0 if weights is None else weights),
        )
    except PlanningError as err:
        return _failed(scenario, scheme, base, str(err), t0)
    except Exception as err:  # one scheme's failure must not take the others down
        return _failed(scenario, scheme, base, f"planner error ({type(err).__name__}: {err})", t0)
    energy = scenario.slot_energy_j * blocks.sum(axis=1) / scenario.blocks_per_slot
    return Plan(
        **base,
        feasible=True,
        reason="",
        trajectory_m=d.trajectory_m,
        x=d.x,
        blocks=blocks,
        rate_bps_hz=rates,
        # the relaxed design's max_k E_k, J, whatever the objective (= d.theta_j for "energy")
        theta_j=float(np.max(scenario.slot_energy_j * d.x.sum(axis=1)))
        if weights is not None
        else d.theta_j,
        theta_block_j=float(energy.max()),
        converged=d.converged,
        outer_iterations=len(d.theta_history_j) - 1,
        theta_history_j=np.asarray(d.theta_history_j),
        eta_history=np.asarray(d.eta_history),
        eta_outer=np.asarray(d.eta_outer, dtype=np.int64),
        solve_s=time.perf_counter() - t0,
        solver_s=d.solver_s,
    )


def _failed(scenario: Scenario, scheme: str, base: dict, reason: str, t0: float) -> Plan:
    """The Plan of a scheme that could not be designed: feasible=False and the reason."""
    k, m = scenario.n_nodes, scenario.slots
    trajectories = {"straight": scenario.straight_trajectory, "static": scenario.static_trajectory}
    fallback = trajectories.get(scheme, scenario.straight_trajectory)()
    return Plan(
        **base,
        feasible=False,
        reason=reason,
        trajectory_m=fallback,
        x=np.zeros((k, m)),
        blocks=np.zeros((k, m), np.int64),
        rate_bps_hz=scenario.rates(fallback),
        theta_j=np.nan,
        theta_block_j=np.nan,
        converged=False,
        solve_s=time.perf_counter() - t0,
    )
