"""Flyable plans: the acceleration limit (issue 9) in every scheme and in (P4)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tests.conftest import paper_config
from wsnsim.planning import plan_scheme
from wsnsim.planning.trajectory import (
    accel_steps_m,
    flyable,
    flyable_projection,
    toward_straight,
)
from wsnsim.scenario import build

SMALL = {  # 2 SNs, 40 s: a few seconds per design
    "sensors.positions_m": [[-150.0, 120.0], [200.0, -80.0]],
    "sensors.data_bits": 2e6,
    "mission.duration_s": 40.0,
    "uav.start_m": [-400.0, 0.0],
    "uav.end_m": [400.0, 0.0],
    "planner.tolerance": 1e-4,
}


def _small(**extra):
    return build(paper_config(**(SMALL | extra)))


def test_accel_steps_by_hand():
    q = np.array([[0, 0], [1, 0], [3, 0], [3, 1]], dtype=float)
    # first step 1, then |3 - 2 + 0| = 1, |(3,1) - 2 (3,0) + (1,0)| = |(-2, 1)|, last step 1
    assert accel_steps_m(q) == pytest.approx([1.0, 1.0, np.sqrt(5.0), 1.0])


@pytest.mark.parametrize("a_max", [2.1, 2.5, 5.0, 100.0])
def test_straight_is_accelerate_cruise_decelerate(a_max):
    s = _small(**{"uav.max_accel_mps2": a_max})
    q = s.straight_trajectory()
    steps = np.linalg.norm(np.diff(q, axis=0), axis=1)
    ramp = a_max * s.slot_s**2
    assert np.array_equal(q[0], s.start_m) and np.array_equal(q[-1], s.end_m)
    assert steps.sum() == pytest.approx(800.0)
    assert accel_steps_m(q).max() <= ramp * (1 + 1e-9)
    assert steps.max() <= s.max_step_m * (1 + 1e-9)
    # independently: the cruise step c solving sum_m min(c, ramp m, ramp (n + 1 - m)) = 800
    n = s.slots - 1
    m = np.arange(1, n + 1)
    lo, hi = 0.0, s.max_step_m
    for _ in range(200):
        c = (lo + hi) / 2
        lo, hi = (c, hi) if np.minimum(c, ramp * np.minimum(m, n + 1 - m)).sum() < 800 else (lo, c)
    assert steps.max() == pytest.approx(lo, rel=1e-9)
    assert steps[0] == pytest.approx(min(ramp, lo)) and steps[-1] == pytest.approx(min(ramp, lo))


def test_unlimited_straight_is_the_papers_constant_speed():
    s = _small()
    q = s.straight_trajectory()
    want = np.linspace(0, 1, s.slots)[:, None] * (s.end_m - s.start_m) + s.start_m
    assert q == pytest.approx(want)


def test_too_short_for_the_acceleration_is_a_reason():
    # 800 m in 39.5 s from rest to rest needs a_max >= 4 * 800 / 39.5^2 ~ 2.05 m/s^2
    s = _small(**{"uav.max_accel_mps2": 1.5})
    reason = s.straight_infeasibility()
    assert reason and "800 m" in reason and "1.5 m/s^2" in reason
    for scheme in ("optimized", "straight"):
        plan = plan_scheme(s, scheme)
        assert not plan.feasible and plan.reason == reason
    assert plan_scheme(s, "static").feasible
    assert _small(**{"uav.max_accel_mps2": 2.2}).straight_infeasibility() is None


def test_projection_makes_a_tour_flyable():
    s = _small(**{"uav.max_accel_mps2": 3.0})
    tour = s.tour_trajectory()
    assert tour is not None and not flyable(s, tour)
    q = flyable_projection(s, tour)
    assert flyable(s, q)
    assert flyable_projection(s, q) is q


@pytest.mark.parametrize("start", ["straight", "tour"])
def test_optimized_plan_respects_the_limit(start):
    free = plan_scheme(_small(**{"planner.initial_trajectory": start}), "optimized")
    s = _small(**{"uav.max_accel_mps2": 3.0, "planner.initial_trajectory": start})
    plan = plan_scheme(s, "optimized")
    assert plan.feasible and free.feasible
    q = plan.trajectory_m
    assert accel_steps_m(q).max() <= 3.0 * s.slot_s**2 * (1 + 1e-6)
    assert flyable(s, q)
    assert not flyable(s, free.trajectory_m)  # the limit binds here
    assert np.all(np.diff(plan.theta_history_j) <= 0)
    assert free.theta_j <= plan.theta_j * (1 + 1e-6)  # a limit can only cost


def test_feasibility_phase_respects_the_limit():
    # straight flight cannot collect 30 Mbit from 700 m off its line: the feasibility
    # phase finds the start
    far = [[-150.0, 120.0], [100.0, 700.0]]
    s = _small(**{"uav.max_accel_mps2": 3.0, "sensors.data_bits": 3e7, "sensors.positions_m": far})
    assert not plan_scheme(s, "straight").feasible
    plan = plan_scheme(s, "optimized")
    assert plan.feasible and flyable(s, plan.trajectory_m)


@settings(max_examples=40, deadline=None)
@given(scale_m=st.floats(0.1, 200.0), seed=st.integers(0, 2**16))
def test_toward_straight_blends_by_the_convexity_bound(scale_m, seed):
    s = _small()
    base = s.straight_trajectory()  # constant speed, 800 m in 40 s: 40 % of V_max
    noise = np.random.default_rng(seed).normal(0.0, scale_m, base.shape)
    noise[[0, -1]] = 0.0  # q_0 and q_F stay
    q = base + noise
    out = toward_straight(s, q)
    assert flyable(s, out)
    step = lambda z: np.linalg.norm(np.diff(z, axis=0), axis=1).max() / s.max_step_m  # noqa: E731
    if step(q) <= 1.0:
        assert out is q
        return
    # lam q + (1 - lam) base with lam = slack / (slack + excess), by hand
    excess, slack = step(q) - 1.0, 1.0 - step(base)
    lam = slack / (slack + excess)
    np.testing.assert_allclose(out, lam * q + (1 - lam) * base, rtol=0, atol=1e-9)
    assert step(out) <= 1.0 + 1e-12


def test_toward_straight_needs_slack():
    # 400 m in 8 s at V_max 50 m/s: the straight flight has no slack to give
    s = _small(
        **{"mission.duration_s": 8.5, "uav.start_m": [-200.0, 0.0], "uav.end_m": [200.0, 0.0]}
    )
    q = s.straight_trajectory()
    q[1:-1, 1] += 1.0
    assert toward_straight(s, q) is None
    # with an acceleration limit the straight flight ramps at a_max: no slack there either
    s = _small(**{"uav.max_accel_mps2": 3.0})
    q = s.straight_trajectory()
    q[5, 1] += 5.0
    assert not flyable(s, q) and toward_straight(s, q) is None
