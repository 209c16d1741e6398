"""Properties of the planner on random small layouts (hypothesis)."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from tests.conftest import paper_config
from wsnsim.planning import plan_scheme
from wsnsim.planning.errors import InfeasibleError
from wsnsim.planning.schedule import block_schedule
from wsnsim.scenario import build

layouts = st.fixed_dictionaries(
    {
        "count": st.integers(1, 3),
        "seed": st.integers(0, 10_000),
        "side_m": st.sampled_from([600.0, 1000.0]),
        "duration_s": st.sampled_from([20.0, 30.0]),
        "data_bits": st.sampled_from([1e6, 3e6]),
        "first_steps": st.sampled_from(["spread", "interior"]),
    }
)


def _scenario(p: dict):
    cfg = paper_config(
        **{
            "sensors.random": {"count": p["count"], "side_m": p["side_m"], "seed": p["seed"]},
            "sensors.data_bits": p["data_bits"],
            "mission.duration_s": p["duration_s"],
            "uav.start_m": [-400.0, 0.0],
            "uav.end_m": [400.0, 0.0],
            "planner.tolerance": 1e-3,
            "planner.first_steps": p.get("first_steps", "spread"),
        }
    )
    return build(cfg)


@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(layouts)
def test_optimized_plan_properties(p: dict) -> None:
    s = _scenario(p)
    opt = plan_scheme(s, "optimized")
    straight = plan_scheme(s, "straight")
    if s.infeasibility():
        assert not opt.feasible and not straight.feasible
        return
    if not opt.feasible:  # only when even the max-min throughput design cannot reach 1
        assert not straight.feasible
        return
    assert opt.theta_j >= opt.lower_bound_j * (1 - 1e-6)
    if straight.feasible:
        assert opt.theta_j <= straight.theta_j * (1 + 1e-6)
    q = opt.trajectory_m
    assert np.array_equal(q[0], s.start_m) and np.array_equal(q[-1], s.end_m)
    assert np.linalg.norm(np.diff(q, axis=0), axis=1).max() <= s.max_step_m * (1 + 1e-6)
    assert np.all(np.diff(opt.theta_history_j) <= 0)
    for plan in (opt, straight):
        if plan.feasible:
            assert plan.blocks.min() >= 0
            assert np.all(plan.blocks.sum(axis=0) <= s.blocks_per_slot)
            assert np.all(plan.node_bits() >= s.data_bits * (1 - 1e-9))


def _any_block_schedule(rates: np.ndarray, required: np.ndarray, blocks: int) -> bool:
    """Brute force: is there an integer N (K, M), 0 <= N, sum_k N <= L, meeting every target?"""
    k_n, m_n = rates.shape
    # every way of splitting one slot's L blocks among the K nodes (some may stay free)
    splits = [c for c in itertools.product(range(blocks + 1), repeat=k_n) if sum(c) <= blocks]
    for choice in itertools.product(splits, repeat=m_n):
        n = np.array(choice).T  # (K, M)
        if np.all((n * rates).sum(axis=1) >= required * blocks * (1 - 1e-9)):
            return True
    return False


@settings(max_examples=40, deadline=None)
@given(
    st.lists(st.integers(1, 4), min_size=4, max_size=4),
    st.lists(st.integers(0, 3), min_size=4, max_size=4),
)
def test_block_schedule_exists_exactly_when_an_integer_schedule_does(
    rate_list: list[int], share_list: list[int]
) -> None:
    # K = 2 nodes, M = 2 slots, L = 3 blocks: x fills every slot (the case greedy rounding
    # cannot repair); targets are what x delivers, so the relaxed design is exactly tight
    blocks = 3
    rates = np.array(rate_list, float).reshape(2, 2)
    share = np.array(share_list, float).reshape(2, 2) + 0.5
    x = share / share.sum(axis=0)
    required = (x * rates).sum(axis=1)
    exists = _any_block_schedule(rates, required, blocks)
    if exists:
        n = block_schedule(x, rates, required, blocks)
        assert n.min() >= 0 and np.all(n.sum(axis=0) <= blocks)
        assert np.all((n * rates).sum(axis=1) >= required * blocks * (1 - 1e-9))
    else:
        with pytest.raises(InfeasibleError, match="no whole-block schedule"):
            block_schedule(x, rates, required, blocks)
