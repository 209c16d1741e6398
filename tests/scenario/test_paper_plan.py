"""Scenario regression: the paper's Section IV design on configs/paper.yaml."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from tests.conftest import paper_config
from wsnsim.pipeline import make_plans
from wsnsim.results import plan_summary
from wsnsim.testing import assert_frame_matches

GOLDEN = Path(__file__).resolve().parents[1] / "scenarios" / "paper_plan_summary.csv"
COMPARED = ["theta_j", "theta_block_j", "lower_bound_j"]


@pytest.fixture(scope="module")
def plans():
    return {p.scheme: p for p in make_plans(paper_config())}


def test_paper_values(plans) -> None:
    opt, straight, static = plans["optimized"], plans["straight"], plans["static"]
    assert opt.lower_bound_j == pytest.approx(0.1781, abs=1e-4)
    assert opt.theta_j >= opt.lower_bound_j * (1 - 1e-9)
    assert opt.theta_j <= opt.lower_bound_j * 1.005
    assert straight.theta_j == pytest.approx(0.6638, rel=1e-3)
    assert static.theta_j == pytest.approx(1.1199, rel=1e-3)
    assert opt.theta_j <= straight.theta_j <= static.theta_j
    assert opt.converged


def test_theta_never_increases_and_history_is_recorded(plans) -> None:
    opt = plans["optimized"]
    h = opt.theta_history_j
    assert len(h) == opt.outer_iterations + 1 and h[-1] == opt.theta_j
    assert np.all(np.diff(h) <= 0)
    assert h[0] == pytest.approx(plans["straight"].theta_j, rel=1e-6)  # starts from straight flight
    assert len(opt.eta_history) >= opt.outer_iterations
    assert np.all(np.diff(opt.eta_outer) >= 0)


def test_plans_obey_the_mission(plans) -> None:
    for plan in plans.values():
        cfg = plan.config
        q = plan.trajectory_m
        if plan.scheme != "static":
            assert np.array_equal(q[0], cfg.uav.start_m) and np.array_equal(q[-1], cfg.uav.end_m)
            steps = np.linalg.norm(np.diff(q, axis=0), axis=1)
            assert steps.max() <= cfg.uav.max_speed_mps * cfg.mission.slot_s * (1 + 1e-6)
        assert np.all(plan.blocks.sum(axis=0) <= cfg.mission.blocks_per_slot)
        assert np.all(plan.node_bits() >= cfg.per_node("data_bits") * (1 - 1e-9))
        assert plan.theta_block_j == pytest.approx(plan.node_energy_j().max())
        # rounding to whole blocks costs little with L = 100
        assert plan.theta_j * (1 - 1e-6) <= plan.theta_block_j <= plan.theta_j * 1.01


def test_matches_golden_table(plans) -> None:
    got = plan_summary(plans.values())
    golden = pd.read_csv(GOLDEN)
    assert list(golden.columns) == ["scheme", *COMPARED]
    for scheme, rtol in (("straight", 1e-6), ("static", 1e-6), ("optimized", 2e-3)):
        assert_frame_matches(
            got[got["scheme"] == scheme],
            golden[golden["scheme"] == scheme],
            "plan_summary",
            rtol=rtol,
            atol=0.0,
            subset=True,  # the golden keeps theta and the bound
        )


def test_feasibility_phase_rescues_a_straight_infeasible_case() -> None:
    plans = {p.scheme: p for p in make_plans(paper_config(**{"sensors.data_bits": 50e6}))}
    assert plans["optimized"].feasible
    assert plans["optimized"].theta_j >= plans["optimized"].lower_bound_j
    for scheme in ("straight", "static"):
        assert not plans[scheme].feasible and "infeasible" in plans[scheme].reason


@pytest.mark.parametrize(("duration", "before_j"), [(40.0, 0.43577), (50.0, 0.33523)])
def test_tight_missions_converge_fast_with_every_lp_solver(
    duration: float, before_j: float
) -> None:
    # issue 12: T = 40 and 50 s took 169 and 241 outer iterations to reach before_j; issue
    # 11: with HiGHS Algorithm 2 stopped after 2-3 iterations (vertex schedules) far above
    thetas = {}
    for lp in ("highs", "piqp", "clarabel"):
        plan = make_plans(
            paper_config(
                **{
                    "mission.duration_s": duration,
                    "planner.lp_solver": lp,
                    "planner.schemes": ["optimized"],
                }
            )
        )[0]
        assert plan.feasible and plan.converged
        assert plan.outer_iterations <= 20
        thetas[lp] = plan.theta_j
    assert max(thetas.values()) <= before_j
    assert max(thetas.values()) <= min(thetas.values()) * (1 + 1e-3)
