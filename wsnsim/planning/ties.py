"""Ties of Algorithm 2: among designs of the same theta, the least UAV propulsion energy.

(P1) has many optimal trajectories wherever the mission has time to spare (at T = 100 s
on the paper's layout every node is served from directly above, the lower bound, and the
flight between the hovers is free): which one Algorithm 2 ends on depends on its start,
so the UAV energy of a design, and the right end of a theta-energy front, would be
arbitrary. A last phase makes it the second objective: successive convex steps that
minimise the propulsion-energy bound (`budgeted.least_energy_step`) with every node's
throughput bound under the design's own schedule kept at its data target, so that the
schedule stays feasible and (P2) on the new trajectory costs no more than theta. A step
is kept while it lowers the true energy and (P2) stays within kappa (`planner.tolerance`)
of the design's theta: Algorithm 2's stop test does not tell designs closer than kappa
apart, so they are ties. The steps keep each node served in the slots the schedule
gives it, so the order and the times of the visits stay: among several starts' designs
the one of least energy is taken first (`least_energy_of`).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from wsnsim.energy.propulsion import uav_energy_j
from wsnsim.planning import budgeted
from wsnsim.planning.errors import PlanningError
from wsnsim.planning.schedule import solve_schedule
from wsnsim.planning.step import linearise
from wsnsim.planning.trajectory import flyable
from wsnsim.scenario import Scenario

if TYPE_CHECKING:
    from wsnsim.planning.design import Design

__all__ = ["least_energy_of", "least_energy_tie"]

# designs whose UAV energies are within this (relative) are equal in energy: a front's
# points are read to 0.1 %
_ENERGY_RTOL = 1e-3
# the phase stops once a step lowers the UAV energy by less than this (relative): each
# step costs a conic program about as large as a trajectory step's, and later ones creep
# (0.3 % more in all after the first step below 1 % on a random layout)
_STEP_RTOL = 1e-2
_MAX_STEPS = 40


def least_energy_of(scenario: Scenario, designs: list[Design]) -> Design:
    """Of the designs whose theta is within kappa (relative) of the lowest, the one of
    least UAV propulsion energy; energies within `_ENERGY_RTOL` of the least are equal,
    and the lowest theta of those wins."""
    low = min(d.theta_j for d in designs) * (1 + scenario.config.planner.tolerance)
    ties = [d for d in designs if d.theta_j <= low]
    if len(ties) == 1:
        return ties[0]
    energy = [uav_energy_j(scenario.config, d.trajectory_m) for d in ties]
    least = min(energy) * (1 + _ENERGY_RTOL)
    return min(
        (d for d, e in zip(ties, energy, strict=True) if e <= least), key=lambda d: d.theta_j
    )


def least_energy_tie(
    scenario: Scenario, d: Design, weights: np.ndarray | None, lp_solver: str
) -> None:
    """Lower d's UAV propulsion energy (J) with theta within kappa of its own, in place.

    Clarabel's interface only (`planner.qcqp_solver: clarabel`, the default); with an
    energy budget the steps only lower the energy, so a design within it stays so.
    """
    if scenario.config.planner.qcqp_solver != "clarabel":
        return
    cap = d.theta_j * (1 + scenario.config.planner.tolerance)
    energy = uav_energy_j(scenario.config, d.trajectory_m)
    for _ in range(_MAX_STEPS):
        lin = linearise(scenario, d.x, d.trajectory_m)
        try:
            q, t = budgeted.least_energy_step(scenario, d.trajectory_m, lin)
            d.solver_s += t
            e = uav_energy_j(scenario.config, q)
            if e >= energy or not flyable(scenario, q):
                return
            theta, x, t = solve_schedule(
                scenario, scenario.rates(q), lp_solver, weights, candidates=d.x > 0
            )
            d.solver_s += t
        except PlanningError:  # the last design kept is a tie already
            return
        if theta > cap:
            return
        done = (energy - e) / energy < _STEP_RTOL
        d.trajectory_m, d.x, d.theta_j, energy = q, x, theta, e
        if done:
            return
