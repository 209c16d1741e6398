"""The UAV energy front on random small layouts (hypothesis): monotone, flyable, within budget."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from tests.conftest import paper_config
from wsnsim.energy import uav_energy_j
from wsnsim.planning import plan_scheme
from wsnsim.planning.trajectory import accel_steps_m, least_energy_trajectory
from wsnsim.scenario import Scenario, build

layouts = st.fixed_dictionaries(
    {
        "count": st.integers(1, 3),
        "seed": st.integers(0, 10_000),
        "accel": st.sampled_from([None, 4.0]),
        "data_bits": st.sampled_from([1e6, 2e6]),
    }
)


def budget_front(s: Scenario, budgets_j: list[float]) -> list:
    """The optimised plans for growing UAV energy budgets (J), each started from the last
    feasible one: still flyable and within the larger budget, so theta never rises along
    the front (Algorithm 2 never raises theta from its start)."""
    plans, start = [], None
    for budget in sorted(budgets_j):
        planner = s.config.planner.model_copy(update={"uav_energy_budget_j": budget})
        config = s.config.model_copy(update={"planner": planner})
        plan = plan_scheme(dataclasses.replace(s, config=config), "optimized", start_m=start)
        if plan.feasible:
            start = np.array(plan.trajectory_m)
        plans.append(plan)
    return plans


@pytest.mark.slow
@settings(max_examples=3, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(layouts)
def test_front_is_monotone_and_every_plan_flyable_within_budget(p: dict) -> None:
    s = build(
        paper_config(
            **{
                "sensors.random": {"count": p["count"], "side_m": 600.0, "seed": p["seed"]},
                "sensors.data_bits": p["data_bits"],
                "mission.duration_s": 20.0,
                "uav.start_m": [-200.0, 0.0],
                "uav.end_m": [200.0, 0.0],
                "uav.max_accel_mps2": p["accel"],
                "planner.tolerance": 1e-3,
                "planner.max_outer_iterations": 40,
            }
        )
    )
    free = plan_scheme(s, "optimized")
    if not free.feasible:
        return
    _, least = least_energy_trajectory(s)
    top = uav_energy_j(s.config, free.trajectory_m)
    budgets = [least * 1.01, max((least + top) / 2, least * 1.05), max(top, least) * 1.1]
    plans = budget_front(s, budgets)
    thetas = [pl.theta_j for pl in plans if pl.feasible]
    assert np.all(np.diff(thetas) <= 1e-9 * max(thetas, default=1.0))
    for budget, plan in zip(budgets, plans, strict=True):
        if not plan.feasible:
            continue
        q = plan.trajectory_m
        assert np.array_equal(q[0], s.start_m) and np.array_equal(q[-1], s.end_m)
        assert np.linalg.norm(np.diff(q, axis=0), axis=1).max() <= s.max_step_m * (1 + 1e-6)
        if p["accel"] is not None:
            assert accel_steps_m(q).max() <= p["accel"] * s.slot_s**2 * (1 + 1e-6)
        assert uav_energy_j(s.config, q) <= budget + 1e-3
        # never below the bound; not "never below the free design": both are local optima
        # of a nonconvex problem, and the budgeted chain, warm-started, can end lower
        assert plan.theta_j >= s.lower_bound_j() * (1 - 1e-9)
        assert np.all(np.diff(plan.theta_history_j) <= 0)
