"""The sensors-versus-UAV energy front: the optimised plan for a growing UAV energy budget.

Each budget's Algorithm 2 starts from the previous (smaller) budget's plan, which
is still flyable and within the larger budget, so theta never rises along the
front (Algorithm 2 never raises theta from its start); independent designs, as
a sweep over `planner.uav_energy_budget_j` runs them, need not be monotone.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Iterable

import numpy as np

from wsnsim.plan import Plan
from wsnsim.planning.design import plan_scheme
from wsnsim.scenario import Scenario

__all__ = ["budget_front", "with_budget"]


def with_budget(scenario: Scenario, budget_j: float | None) -> Scenario:
    """`scenario` with `planner.uav_energy_budget_j = budget_j` (J; None: no budget)."""
    planner = scenario.config.planner.model_copy(update={"uav_energy_budget_j": budget_j})
    return dataclasses.replace(
        scenario, config=scenario.config.model_copy(update={"planner": planner})
    )


def budget_front(scenario: Scenario, budgets_j: Iterable[float]) -> list[Plan]:
    """The optimised plans for the budgets (J) in increasing order, warm-started in turn.

    An infeasible budget (below the least energy of any flight, or a design that
    cannot meet the data targets) is a Plan with its reason; the next budget
    starts afresh from `planner.initial_trajectory`.
    """
    plans: list[Plan] = []
    start: np.ndarray | None = None
    for budget in sorted(budgets_j):
        plan = plan_scheme(with_budget(scenario, budget), "optimized", start_m=start)
        if plan.feasible:
            start = np.array(plan.trajectory_m)
        plans.append(plan)
    return plans
