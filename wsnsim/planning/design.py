"""Algorithm 2 (alternating (P2) and Algorithm 1), its feasibility phase, and the baselines.

`plan_scheme(scenario, scheme)` returns a Plan for "optimized", "straight" or
"static"; an infeasible scheme is a Plan with `feasible=False` and a reason.
"""

from __future__ import annotations

import copy
import dataclasses
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np

from wsnsim.energy.propulsion import uav_energy_j
from wsnsim.plan import Plan
from wsnsim.planning.errors import InfeasibleError, PlanningError
from wsnsim.planning.feasibility import ITERATE_LP as _ITERATE_LP
from wsnsim.planning.feasibility import find_feasible_trajectory
from wsnsim.planning.schedule import (
    block_schedule,
    interior_schedule,
    solve_schedule,
    spread_schedule,
)
from wsnsim.planning.step import run_sca
from wsnsim.planning.ties import least_energy_of, least_energy_tie
from wsnsim.planning.trajectory import (
    flight_infeasibility,
    flyable,
    flyable_start,
    toward_straight,
    zigzag_trajectory,
)
from wsnsim.scenario import Scenario

__all__ = [
    "Design",
    "Progress",
    "find_feasible_trajectory",
    "lifetime_weights",
    "optimize",
    "plan_scheme",
]

Progress = Callable[[int, float], None]  # (outer iteration, theta J)
_SLOW = 1e-3  # an outer iteration lowering theta by less than this is extrapolated
# above this many (node, slot) pairs a line-search trial that the current schedule's pairs
# cannot serve ends the search (`_extrapolate`); at or below, where a proof takes ms, it
# is decided exactly (applied to every size, the rule lost up to 0.6 % on 3 of 147 designs)
_NEAR_PAIRS = 10_000
# The schedules Algorithm 2 steps from, in turn while the steps stall: the spread schedule
# (HiGHS's vertex of its LP), the (P2) optimum itself (other slots bind) and the spread
# LP's interior-point solution (Clarabel: inside its optimal face, each node spread over
# more slots). A fixed point from one is often none from another; Algorithm 2 stops only
# when every one stalls. The third costs about 10 % more time from the straight start and
# on random layouts never ended higher, at times much lower or feasible where the other
# two stalled below the data targets.
_STEP_SCHEDULES = ("spread", "vertex", "central")
# With `planner.first_steps: interior`, before those, while an outer iteration lowers
# theta by at least this fraction, the step is taken from an interior optimum of (P2)
# (`interior_schedule`, as the paper's interior-point solvers return): each node's time
# spread over all its good slots, so the step weighs every slot and moves the trajectory
# towards all nodes at once. The first steps choose the local optimum Algorithm 2 ends
# in, and neither choice is the better one on random layouts (`benchmarks/README.md`).
_FAST = 1e-2
# `planner.initial_trajectory: best` also runs the straight start with the other first
# steps on problems of at most this many (node, slot) pairs: on the first draw set (all of
# it below) 7 of 147 designs ended lower (3 by 7 to 14 %), none higher, for 27 % more
# time in all; on the second set, side by side with the run left out, 9 of 110 draws
# below it lower (4 by 1 to 8 %) for 34 % more of their time, while the 32 between 5,000
# and 10,000 pairs took 28 % more time, 7 more of them over 10 s, for one 0.26 % lower
_SECOND_STEPS = 5_000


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


def optimize(
    scenario: Scenario,
    start_m: np.ndarray | None = None,
    progress: Progress | None = None,
    weights: np.ndarray | None = None,
) -> Design:
    """Algorithm 2 from `start_m` (default: `planner.initial_trajectory`), with a feasibility phase.

    Where (P2) is infeasible on the start, the feasibility phase
    (`find_feasible_trajectory`) finds a trajectory it can serve first.

    Stopping rule: the paper's (fractional decrease of theta below kappa) *and*
    a stationarity check: the last trajectory step raised the throughput ratio
    eta of the current schedule by less than kappa. Since
    theta^{r+1} <= theta^r / eta^r, eta^r - 1 < kappa means no further
    block-coordinate step can lower theta by more than that fraction: the
    design is at a fixed point of Algorithm 2, not stopped by a lull in theta; a
    stall of the step from the spread schedule is confirmed by one from each other
    schedule of `_STEP_SCHEDULES`.
    It also stops once theta is within kappa of `theta_floor_j` (the lower
    bound): a global optimum, certified without another outer iteration.

    `weights` w_k (K,) weigh each node's energy in (P2) (see `solve_schedule`):
    None is the paper's objective; `lifetime_weights(B)` the lifetime one.
    """
    cfg = scenario.config.planner
    if start_m is None and cfg.initial_trajectory == "best":
        d = _best_of_starts(scenario, progress, weights)
    else:
        start_m = _default_start(scenario) if start_m is None else start_m
        d = _algorithm2(scenario, start_m, progress, weights, cfg.first_steps)
    if cfg.tie_break == "uav_energy":
        least_energy_tie(scenario, d, weights, _ITERATE_LP)
    if cfg.lp_solver != _ITERATE_LP:  # the plan's (P2), by the chosen solver
        d.theta_j, d.x, t = solve_schedule(
            scenario, scenario.rates(d.trajectory_m), cfg.lp_solver, weights, candidates=d.x > 0
        )
        d.solver_s += t
    return d


def _algorithm2(
    scenario: Scenario,
    start_m: np.ndarray,
    progress: Progress | None,
    weights: np.ndarray | None,
    first_steps: str = "spread",
) -> Design:
    """Algorithm 2 from `start_m` with its iterates' LP (`_ITERATE_LP`), no tie-break;
    `first_steps` as `planner.first_steps`."""
    d = _first_design(scenario, start_m, weights)
    _iterate(scenario, d, progress, weights, interior=first_steps == "interior")
    return d


def _relaxed_design(scenario: Scenario, start_m: np.ndarray) -> tuple[np.ndarray, float]:
    """Algorithm 2 from `start_m` for the feasibility phase's homotopy: (trajectory, s)."""
    d = _algorithm2(scenario, start_m, None, None, scenario.config.planner.first_steps)
    return d.trajectory_m, d.solver_s


def _default_start(scenario: Scenario) -> np.ndarray:
    """The start `planner.initial_trajectory` names (but "best"), (M, 2) m: the tour falls
    back on the straight flight where it does not fit in T."""
    start = scenario.config.planner.initial_trajectory
    if start == "zigzag":
        return zigzag_trajectory(scenario)
    tour = scenario.tour_trajectory() if start == "tour" else None
    return scenario.straight_trajectory() if tour is None else tour


def _best_of_starts(
    scenario: Scenario, progress: Progress | None, weights: np.ndarray | None
) -> Design:
    """The best of the designs from the tour, the straight flight and the widest zigzag
    (each with `planner.first_steps`) and, on problems of at most `_SECOND_STEPS` (node,
    slot) pairs, the straight flight with the other first steps, with the seconds of all
    of them; stops early once one is on the lower bound. With `planner.tie_break:
    uav_energy` the straight flight still runs then, and among the designs whose theta
    ties with the lowest the one of least UAV propulsion energy wins."""
    # the tour first: where it fits it often ends on the lower bound, and then no other
    # start can do better (with the paper's objective); but on the bound the designs tie
    # and the straight start's often flies on less energy
    cfg = scenario.config.planner
    ties = cfg.tie_break == "uav_energy"
    tour = scenario.tour_trajectory()
    straight = scenario.straight_trajectory()
    starts = [] if tour is None else [tour]
    runs = [(q0, cfg.first_steps) for q0 in [*starts, straight, zigzag_trajectory(scenario)]]
    if scenario.n_nodes * scenario.slots <= _SECOND_STEPS:
        runs.append((straight, "interior" if cfg.first_steps == "spread" else "spread"))
    bound = scenario.lower_bound_j() * (1 + 1e-4) if weights is None else -np.inf
    # the first start's verdict on feasibility stands; a further start that (P2) cannot
    # serve gets its own feasibility phase too: from it the design can end much lower
    designs: list[Design] = []
    seconds = 0.0
    # iterate 0 of each start, None where (P2) and its feasibility phase fail there: the
    # two straight runs share it, so that phase runs (or fails) once
    firsts: dict[int, Design | None] = {}
    for q0, steps in runs:
        if designs and min(d.theta_j for d in designs) <= bound and not (ties and q0 is straight):
            break
        if id(q0) not in firsts:
            try:
                first: Design | None = _first_design(scenario, q0, weights)
            except InfeasibleError:
                if not designs:
                    raise
                first = None
            firsts[id(q0)] = first
            seconds += 0.0 if first is None else first.solver_s
        if (first := firsts[id(q0)]) is None:
            continue
        d = dataclasses.replace(copy.deepcopy(first), solver_s=0.0)
        try:
            _iterate(scenario, d, progress, weights, interior=steps == "interior")
        except InfeasibleError:
            if not designs:
                raise
            continue
        seconds += d.solver_s
        # the other first steps' design only where it is lower by more than kappa, not a
        # tie won by rounding (that would change the trajectory for nothing)
        if steps == cfg.first_steps or d.theta_j < min(e.theta_j for e in designs) * (
            1 - cfg.tolerance
        ):
            designs.append(d)
    best = least_energy_of(scenario, designs) if ties else min(designs, key=lambda d: d.theta_j)
    best.solver_s = seconds
    return best


def _first_design(scenario: Scenario, start_m: np.ndarray, weights: np.ndarray | None) -> Design:
    """(P2) on the start made flyable, through the feasibility phase where (P2) is
    infeasible there: Algorithm 2's iterate 0."""
    q = flyable_start(scenario, start_m, scenario.config.planner.qcqp_solver)
    seconds = 0.0
    try:
        theta, x, t = solve_schedule(scenario, scenario.rates(q), _ITERATE_LP, weights)
        seconds += t
    except InfeasibleError:
        q, t = find_feasible_trajectory(scenario, q, _relaxed_design)
        theta, x, t2 = solve_schedule(scenario, scenario.rates(q), _ITERATE_LP, weights)
        seconds += t + t2
    return Design(q, x, theta, converged=False, theta_history_j=[theta], solver_s=seconds)


def _iterate(
    scenario: Scenario,
    d: Design,
    progress: Progress | None,
    weights: np.ndarray | None,
    interior: bool = False,
) -> np.ndarray:
    """Algorithm 2's outer iterations on `d`, in place, until the stopping rule of
    `optimize` or `planner.max_outer_iterations`; returns the rates along its trajectory.
    `interior`: the first steps from `interior_schedule` (`planner.first_steps`)."""
    cfg = scenario.config.planner
    tol = cfg.tolerance
    rates = scenario.rates(d.trajectory_m)
    recent: list[np.ndarray] = []
    if progress:
        progress(0, d.theta_j)
    floor_j = theta_floor_j(scenario, weights) * (1 + tol)
    schedule = -1 if interior else 0  # the step's: -1 interior, else of _STEP_SCHEDULES
    for r in range(1, cfg.max_outer_iterations + 1):
        if d.theta_j <= floor_j:  # on the lower bound: a global optimum, nothing left to gain
            d.converged = True
            break
        name = "interior" if schedule < 0 else _STEP_SCHEDULES[schedule]
        q_new, step_gain, rates_new, theta, x = _block_step(scenario, d, rates, weights, r, name)
        if theta > d.theta_j:  # solver noise: the next iteration would repeat this one exactly
            d.theta_history_j.append(d.theta_j)
            if schedule < 0:  # the interior optimum is inexact to that noise: spread next
                schedule = 0
                continue
            d.converged = True
            break
        decrease = (d.theta_j - theta) / d.theta_j
        recent = [*recent[-7:], d.trajectory_m]  # the trajectories before the last 8 steps
        d.trajectory_m, d.x, d.theta_j, rates = q_new, x, theta, rates_new
        if tol <= decrease < _SLOW:  # a creep: a line search along the last steps
            rates = _line_search(scenario, d, recent, rates, weights)
            decrease = (d.theta_history_j[-1] - d.theta_j) / d.theta_history_j[-1]
        d.theta_history_j.append(d.theta_j)
        if progress:
            progress(r, d.theta_j)
        if schedule < 0:
            schedule = -1 if decrease >= _FAST else 0
            continue
        stalled = decrease < tol and step_gain < tol
        if stalled and schedule == len(_STEP_SCHEDULES) - 1:
            d.converged = True
            break
        # a stalled step from the spread schedule is not yet a fixed point of Algorithm 2:
        # one step from each other schedule of the optimal face decides
        schedule = schedule + 1 if stalled else 0
    return rates


def _block_step(
    scenario: Scenario, d: Design, rates: np.ndarray, weights: np.ndarray | None, r: int,
    schedule: str = "spread",
) -> tuple[np.ndarray, float, np.ndarray, float, np.ndarray]:  # fmt: skip
    """Outer iteration r's trajectory step (Algorithm 1 from the `schedule`: "interior" or
    one of `_STEP_SCHEDULES`) and (P2) after it: (trajectory, the step's own gain:
    last eta over eta before the step, less 1 (the spread schedule starts above 1 by its
    margin, no gain), rates along it, theta, x); `d` records the etas and the seconds."""
    cfg = scenario.config.planner
    x_step, t0 = d.x, 0.0
    if schedule == "interior":
        x_step, t0 = interior_schedule(scenario, rates, weights, support=d.x > 0)
    elif schedule != "vertex":
        lp = _ITERATE_LP if schedule == "spread" else "clarabel"
        try:
            x_step, t0 = spread_schedule(scenario, rates, d.theta_j, weights, lp, support=d.x > 0)
        except PlanningError:
            pass
    q_new, etas, t = run_sca(scenario, x_step, d.trajectory_m, cfg.tolerance, cfg.trajectory_steps)
    d.eta_history += etas
    d.eta_outer += [r] * len(etas)
    eta0 = float(np.min((x_step * rates).sum(axis=1) / scenario.required_bps_hz))
    gain = etas[-1] / eta0 - 1.0 if etas and eta0 > 0 else 0.0
    rates_new = scenario.rates(q_new)
    theta, x, t2 = solve_schedule(scenario, rates_new, _ITERATE_LP, weights, candidates=d.x > 0)
    d.solver_s += t + t0 + t2
    return q_new, gain, rates_new, theta, x


def _line_search(
    scenario: Scenario,
    d: Design,
    recent: list[np.ndarray],
    rates: np.ndarray,
    weights: np.ndarray | None,
) -> np.ndarray:
    """`_extrapolate` along the last 8 steps (from `recent[0]`), else along the last one;
    returns the rates along d's trajectory (`rates` where it did not move)."""
    anchors = (recent[0], recent[-1]) if len(recent) > 1 else (recent[0],)
    for q_old in anchors:
        t_ext, moved = _extrapolate(scenario, d, q_old, weights)
        d.solver_s += t_ext
        if moved:
            return scenario.rates(d.trajectory_m)
    return rates


def _extrapolate(
    scenario: Scenario, d: Design, q_old: np.ndarray, weights: np.ndarray | None
) -> tuple[float, bool]:
    """Line search from q_old through the current trajectory q, in place: d takes the
    flyable q_old + 2^j (q - q_old), j = 1, 2, ..., 10, while its (P2) theta keeps falling.

    Algorithm 2 can creep along a valley: each outer iteration moves the trajectory a
    few cm in the same direction (successive steps at cosine 0.99999), lowering theta
    by a near-constant 2e-5, for thousands of iterations (until `max_outer_iterations`
    on some random layouts). Each trial costs one
    (P2) and is kept only where its theta is lower: theta stays non-increasing. Where
    V_max binds, the straight extrapolation leaves it at second order, so each trial is
    pulled towards the straight flight just enough to fly (`toward_straight`).
    Returns (seconds in solvers, whether d moved).
    """
    cfg = scenario.config.planner
    budget = cfg.uav_energy_budget_j
    step, seconds, moved = d.trajectory_m - q_old, 0.0, False
    near = scenario.n_nodes * scenario.slots > _NEAR_PAIRS
    for j in range(1, 11):
        q = toward_straight(scenario, q_old + 2.0**j * step)  # V_max binds: second order
        if q is None or not flyable(scenario, q):
            break
        if budget is not None and uav_energy_j(scenario.config, q) > budget:
            break
        try:
            # a trial the current schedule's pairs (and each node's best slots) cannot
            # serve has most likely overshot; on a large problem it ends the search there,
            # as proving that no schedule at all can costs more than the rest of the search
            theta, x, t = solve_schedule(
                scenario, scenario.rates(q), _ITERATE_LP, weights, candidates=d.x > 0, near=near
            )
        except InfeasibleError:
            break
        seconds += t
        if theta >= d.theta_j * (1 - 1e-6):
            break
        d.trajectory_m, d.x, d.theta_j = q, x, theta
        moved = True
    return seconds, moved


def theta_floor_j(scenario: Scenario, weights: np.ndarray | None = None) -> float:
    """max_k w_k P_k S_k / (B R_k(d=H)), J: no trajectory and schedule reach a lower
    (weighted) theta (`Scenario.node_lower_bounds_j`)."""
    w = 1.0 if weights is None else np.asarray(weights, float)
    return float(np.max(w * scenario.node_lower_bounds_j()))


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


def _unbudgeted(scenario: Scenario) -> Scenario:
    """The baselines are not designed for `planner.uav_energy_budget_j`."""
    planner = scenario.config.planner.model_copy(update={"uav_energy_budget_j": None})
    config = scenario.config.model_copy(update={"planner": planner})
    return dataclasses.replace(scenario, config=config)


def _check_battery(scenario: Scenario, trajectory_m: np.ndarray) -> None:
    """InfeasibleError when a mission needs more propulsion energy than `uav.battery_j`."""
    battery = scenario.config.uav.batteries_j()[0]
    need = uav_energy_j(scenario.config, trajectory_m)
    if battery is not None and need > battery:
        raise InfeasibleError(
            f"the plan needs {need:.6g} J of propulsion per mission, more than "
            f"uav.battery_j = {battery:.6g} J"
        )


def plan_scheme(
    scenario: Scenario,
    scheme: str,
    progress: Progress | None = None,
    battery_j: np.ndarray | None = None,
    objective: str | None = None,
    start_m: np.ndarray | None = None,
) -> Plan:
    """Design one scheme and return its Plan (feasible or with the reason it is not).

    The optimised design uses `objective` (default `planner.objective`):
    "energy" is the paper's min max_k E_k, "lifetime" min max_k E_k / B_k with
    B_k = `battery_j` (K,), J, the nodes' remaining usable energy (default: the
    configured `battery.capacity_j` times `battery.initial_soc`). Scheme "adaptive" is
    the optimised design with the lifetime objective (the closed loop calls it with the
    state's B_k). Straight and static keep the paper's objective whatever is asked.
    `start_m`: the optimised scheme's starting trajectory (default as `optimize`).
    """
    if scenario.config.uav.count > 1:
        from wsnsim.planning.multi_plan import plan_several

        return plan_several(scenario, scheme)
    if scheme == "hover":  # fly-hover-communicate: a tour, no optimisation
        from wsnsim.planning.hover import hover_plan

        return hover_plan(scenario)
    t0 = time.perf_counter()
    if scheme not in ("optimized", "adaptive", *_BASELINES):
        raise ValueError(f"unknown scheme {scheme!r}")
    weights = _weights(scenario, scheme, battery_j, objective)
    reason = _up_front_reason(scenario, scheme)
    try:
        if reason:
            raise InfeasibleError(reason)
        d = _design(scenario, scheme, start_m, progress, weights)
        _check_battery(scenario, d.trajectory_m)
        rates = scenario.rates(d.trajectory_m)
        blocks = block_schedule(
            d.x,
            rates,
            scenario.required_bps_hz,
            scenario.blocks_per_slot,
            weights=scenario.slot_energy_j * (1.0 if weights is None else weights),
        )
    except PlanningError as err:
        return _failed(scenario, scheme, str(err), t0)
    except Exception as err:  # one scheme's failure must not take the others down
        return _failed(scenario, scheme, f"planner error ({type(err).__name__}: {err})", t0)
    energy = scenario.slot_energy_j * blocks.sum(axis=1) / scenario.blocks_per_slot
    return Plan(
        **_base(scenario, scheme),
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
        solve_s=time.perf_counter() - t0,
        **run_fields(d),
    )


class _Run(Protocol):
    """What a design run records of its convergence (`Design`, `multi.MultiDesign`)."""

    converged: bool
    theta_history_j: list[float]
    eta_history: list[float]
    eta_outer: list[int]
    solver_s: float


def run_fields(d: _Run) -> dict[str, Any]:
    """The Plan fields of a design run's convergence and its seconds in solvers."""
    return {
        "converged": d.converged,
        "outer_iterations": len(d.theta_history_j) - 1,
        "theta_history_j": np.asarray(d.theta_history_j),
        "eta_history": np.asarray(d.eta_history),
        "eta_outer": np.asarray(d.eta_outer, dtype=np.int64),
        "solver_s": d.solver_s,
    }


_BASELINES = ("straight", "static")


def _weights(
    scenario: Scenario, scheme: str, battery_j: np.ndarray | None, objective: str | None
) -> np.ndarray | None:
    """The (P2) weights of the scheme's objective (`plan_scheme`), None for the paper's."""
    objective = objective or scenario.config.planner.objective
    if not (scheme == "adaptive" or (scheme == "optimized" and objective == "lifetime")):
        return None
    if battery_j is None:  # the stored energy at the start: capacity x initial charge
        bat, k = scenario.config.battery, scenario.n_nodes
        battery_j = bat.per_node("capacity_j", k) * bat.per_node("initial_soc", k)
    weights = lifetime_weights(np.asarray(battery_j, float).reshape(-1))
    if len(weights) != scenario.n_nodes:
        raise ValueError(f"battery_j has {len(weights)} values for {scenario.n_nodes} nodes")
    return weights


def _up_front_reason(scenario: Scenario, scheme: str) -> str | None:
    """Why the scheme is infeasible before any design: the nodes' hover times, or no
    flight within the UAV's limits (and, for the optimised schemes, its budget)."""
    reason = scenario.infeasibility()
    if not reason and scheme != "static":
        flight = scenario if scheme not in _BASELINES else _unbudgeted(scenario)
        reason = flight_infeasibility(flight, scenario.config.planner.qcqp_solver)
    return reason


def _design(
    scenario: Scenario,
    scheme: str,
    start_m: np.ndarray | None,
    progress: Progress | None,
    weights: np.ndarray | None,
) -> Design:
    """The scheme's design; InfeasibleError where (P2) is infeasible on a baseline."""
    if scheme not in _BASELINES:
        return optimize(scenario, start_m, progress=progress, weights=weights)
    try:
        return _lp_on(scenario, _baseline_trajectory(scenario, scheme))
    except InfeasibleError:
        raise InfeasibleError(f"(P2) is infeasible on the {scheme} trajectory") from None


def _baseline_trajectory(scenario: Scenario, scheme: str) -> np.ndarray:
    """The static hover for "static", the straight flight otherwise, (M, 2) m."""
    return scenario.static_trajectory() if scheme == "static" else scenario.straight_trajectory()


def _base(scenario: Scenario, scheme: str) -> dict[str, Any]:
    """The Plan fields every outcome shares."""
    return {"scheme": scheme, "config": scenario.config, "lower_bound_j": scenario.lower_bound_j()}


def _failed(scenario: Scenario, scheme: str, reason: str, t0: float) -> Plan:
    """The Plan of a scheme that could not be designed: feasible=False and the reason."""
    k, m = scenario.n_nodes, scenario.slots
    fallback = _baseline_trajectory(scenario, scheme)
    return Plan(
        **_base(scenario, scheme),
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
