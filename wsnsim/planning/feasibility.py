"""The feasibility phase: a trajectory on which (P2) can meet every data target.

Max-min throughput design (alternating its LP and Algorithm 1's trajectory step) from
several starts, then a homotopy on the data targets; Algorithm 2 hands over its start
when (P2) is infeasible there (`design._first_design`).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import replace

import numpy as np

from wsnsim.planning.errors import InfeasibleError
from wsnsim.planning.schedule import solve_throughput, throughput_bound
from wsnsim.planning.step import run_sca
from wsnsim.planning.trajectory import flyable_start, zigzag_trajectory
from wsnsim.scenario import Scenario

__all__ = ["ITERATE_LP", "RelaxedDesign", "find_feasible_trajectory"]

# The LP solver of every iterate of the feasibility phase and Algorithm 2. (P2) is
# degenerate (many x reach the optimal theta): simplex returns a vertex, interior-point
# solvers a point near the centre of the optimal face, and the trajectory step follows
# whichever x it is given into a different local optimum (1 % and more apart on 11 of 146
# random scenarios); decisions on theta at a solver's 1e-7 tolerance add their own forks.
# HiGHS (dual simplex) is deterministic and moves only with the data, so every iterate
# is its; `planner.lp_solver` solves (P2) on the final trajectory: the theta and schedule
# of the plan. The design's trajectory is then the same whichever solver is chosen.
ITERATE_LP = "highs"
_STALL = 1e-3  # relative progress per iteration below which the alternation stalls
# Algorithm 2 from a trajectory on a scenario with relaxed targets: (its trajectory, s)
RelaxedDesign = Callable[[Scenario, np.ndarray], tuple[np.ndarray, float]]


def _feasible_from(
    scenario: Scenario, start_m: np.ndarray
) -> tuple[np.ndarray, float, float, bool]:
    """Max-min throughput alternation from one start: (last trajectory, its eta, seconds,
    whether (P2) is feasible on it)."""
    cfg = scenario.config.planner
    # a start whose eta grows by less than 0.1 % an iteration has stalled: a crawl at that
    # pace rarely reaches 1, and the next start or the homotopy is a better use of time
    tol = max(cfg.tolerance, _STALL)
    q, seconds, eta_prev, eta = start_m, 0.0, 0.0, 0.0
    for _ in range(cfg.max_outer_iterations):
        eta, x, t = solve_throughput(scenario, scenario.rates(q), ITERATE_LP, spread=True)
        seconds += t
        # a margin so that (P2) is comfortably feasible on the returned trajectory
        if eta >= 1.0 + 1e-6:
            return q, eta, seconds, True
        if eta_prev and (eta - eta_prev) / eta_prev < tol:
            break
        eta_prev = eta
        q, _, t = run_sca(scenario, x, q, tol, cfg.max_inner_iterations)
        seconds += t
    return q, eta, seconds, False


def _feasible_by_relaxed_targets(
    scenario: Scenario, start_m: np.ndarray, design: RelaxedDesign, rounds: int = 12
) -> tuple[np.ndarray | None, float, float]:
    """Homotopy on the data targets: (trajectory or None, best eta, s).

    Where the max-min throughput alternation stalls at eta < 1, the targets
    scaled by eta are feasible: Algorithm 2 on them (`design`) minimises the energy,
    which pulls the UAV towards every SN at once (not only the bottleneck),
    and the max-min throughput of the full targets on its trajectory is
    measured again; repeated while eta grows.
    """
    cfg = scenario.config.planner
    # each round's design needs no tight convergence: only its trajectory is kept
    planner = cfg.model_copy(update={"tolerance": max(cfg.tolerance, _STALL)})
    loose = scenario.config.model_copy(update={"planner": planner})
    q, seconds = start_m, 0.0
    eta, _, t = solve_throughput(scenario, scenario.rates(q), ITERATE_LP)
    seconds += t
    for _ in range(rounds):
        if eta >= 1.0 + 1e-6:
            return q, eta, seconds
        relaxed = replace(scenario, config=loose, data_bits=scenario.data_bits * (eta * (1 - 1e-3)))
        q_new, t = design(relaxed, q)
        seconds += t
        eta_new, _, t = solve_throughput(scenario, scenario.rates(q_new), ITERATE_LP)
        seconds += t
        if eta_new <= eta * (1 + _STALL):
            break
        q, eta = q_new, eta_new
    return (q if eta >= 1.0 + 1e-6 else None), eta, seconds


def find_feasible_trajectory(
    scenario: Scenario, start_m: np.ndarray, design: RelaxedDesign
) -> tuple[np.ndarray, float]:
    """Feasibility phase: a trajectory on which (P2) is feasible, and seconds in solvers.

    From each start in turn (`start_m`, the tour over every SN when it fits,
    the widest zigzag that fits), alternate the max-min throughput LP and
    Algorithm 1 until eta >= 1. Such an alternation can stall at a local
    optimum below 1 from one start and reach 1 from another: only when every
    start stalls is the scenario reported infeasible (InfeasibleError), with
    the best eta reached; before that, a homotopy on the data targets runs
    `design` (Algorithm 2 from a trajectory: (trajectory, s)) on relaxed ones.
    At once infeasible where even the rates at the closest point the UAV can
    reach in each slot (`Scenario.reachable_rates`) cannot meet them.
    """
    bound, seconds = throughput_bound(scenario, scenario.reachable_rates())
    if bound < 1.0 - 1e-9:
        raise InfeasibleError(
            "no flight within V_max can meet the data targets: even served from the closest "
            f"point the UAV can reach in each slot, the nodes get at most {bound:.4g} of them"
        )
    starts = [("the given start", start_m)]
    tour = scenario.tour_trajectory()
    if tour is not None:
        starts.append(("the tour", tour))
    starts.append(("the widest zigzag", zigzag_trajectory(scenario)))
    reached, best = [], (-np.inf, start_m)
    for name, q0 in starts:
        q0 = flyable_start(scenario, q0, scenario.config.planner.qcqp_solver)
        q, eta, t, ok = _feasible_from(scenario, q0)
        seconds += t
        if ok:
            return q, seconds
        reached.append(f"{eta:.4g} from {name}")
        best = max(best, (eta, q), key=lambda b: b[0])
    relaxed, eta, t = _feasible_by_relaxed_targets(scenario, best[1], design)
    seconds += t
    if relaxed is not None:
        return relaxed, seconds
    reached.append(f"{eta:.4g} with relaxed targets")
    raise InfeasibleError(
        "the max-min throughput design stalls below the data targets from every start ("
        + ", ".join(reached)
        + "): no feasible trajectory found (the up-front bounds do not rule one out)"
    )
