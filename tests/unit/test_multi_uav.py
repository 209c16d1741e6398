"""Several UAVs: (P2) of U UAVs against cvxpy, the separation bound, Algorithm 2 for U UAVs."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from tests.conftest import paper_config
from wsnsim.planning.design import optimize
from wsnsim.planning.errors import InfeasibleError
from wsnsim.planning.multi import multi_blocks, plan_multi, straight_flights
from wsnsim.planning.multi_schedule import multi_schedule, multi_spread, multi_throughput
from wsnsim.planning.multi_step import nearest_points, separate, separation_m
from wsnsim.planning.schedule import solve_schedule
from wsnsim.scenario import build

PAIR = (np.array([[-800.0, 100.0], [-800.0, -100.0]]), np.array([[800.0, 100.0], [800.0, -100.0]]))


@pytest.fixture(scope="module")
def paper40():
    return build(paper_config(**{"mission.duration_s": 40.0}))


def _small(k: int, m: int):
    """A scenario of k paper-like nodes and m slots (its rates are drawn by the tests)."""
    s = build(paper_config())
    nodes = np.resize(s.nodes_m, (k, 2))
    return replace(s, slots=m, nodes_m=nodes, tx_power_w=np.resize(s.tx_power_w, k) * (1 + np.arange(k)),
                   data_bits=np.resize(s.data_bits, k) / 40)  # fmt: skip


def _cvxpy_p2(s, rates: np.ndarray) -> float:
    """(P2) of U UAVs over every triple, written independently in cvxpy."""
    import cvxpy as cp

    k_n, u_n, m_n = rates.shape
    x = [cp.Variable((u_n, m_n), nonneg=True) for _ in range(k_n)]
    theta = cp.Variable()
    cons = []
    for k in range(k_n):
        cons += [s.slot_energy_j[k] * cp.sum(x[k]) <= theta]
        cons += [cp.sum(cp.multiply(rates[k], x[k])) >= s.required_bps_hz[k]]
        cons += [cp.sum(x[k], axis=0) <= 1]  # a node sends to one UAV at a time
    cons += [sum(x[k] for k in range(k_n)) <= 1]  # a UAV hears one node at a time
    cp.Problem(cp.Minimize(theta), cons).solve(solver="CLARABEL")
    return float(theta.value)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_multi_p2_matches_an_independent_cvxpy_formulation(seed: int) -> None:
    s = _small(3, 12)
    rng = np.random.default_rng(seed)
    # one node far better heard than the others: it competes for the same slots on both UAVs
    rates = rng.uniform(0.2, 2.0, (3, 2, 12)) * np.array([4.0, 1.0, 1.0])[:, None, None]
    theta, x, _ = multi_schedule(s, rates)
    assert theta == pytest.approx(_cvxpy_p2(s, rates), rel=1e-6)
    assert np.all(x.sum(axis=0) <= 1 + 1e-7)  # per UAV and slot
    assert np.all(x.sum(axis=1) <= 1 + 1e-7)  # per node and slot
    got = np.sum(x * rates, axis=(1, 2))
    assert np.all(got >= s.required_bps_hz * (1 - 1e-6))
    assert np.max(s.slot_energy_j * x.sum(axis=(1, 2))) == pytest.approx(theta, rel=1e-6)


def test_a_node_sends_to_one_uav_at_a_time() -> None:
    # one node, two UAVs, two slots at rate 1: at most 2 slot-rates, whatever the UAVs
    s = _small(1, 2)
    rates = np.ones((1, 2, 2))
    for need, feasible in ((1.9, True), (2.1, False)):
        t = replace(s, data_bits=np.array([need * s.bandwidth_hz * s.slot_s]))
        if feasible:
            theta, x, _ = multi_schedule(t, rates)
            assert np.all(x.sum(axis=1) <= 1 + 1e-9)
            assert theta == pytest.approx(t.slot_energy_j[0] * need, rel=1e-7)
        else:
            with pytest.raises(InfeasibleError):
                multi_schedule(t, rates)
    assert multi_throughput(s, rates)[0] == pytest.approx(2.0 / s.required_bps_hz[0], rel=1e-7)


def test_one_uav_lp_is_the_single_uav_lp(paper40) -> None:
    s = paper40
    rates = s.rates(s.straight_trajectory())
    theta1, _, _ = solve_schedule(s, rates)
    theta, _, _ = multi_schedule(s, rates[:, None, :])
    assert theta == pytest.approx(theta1, rel=1e-9)
    spread, _ = multi_spread(s, rates[:, None, :], theta)  # an optimum of (P2) at theta
    ratio = np.sum(spread * rates[:, None, :], axis=(1, 2)) / s.required_bps_hz
    assert np.all(ratio >= 1 - 1e-6)
    assert np.max(s.slot_energy_j * spread.sum(axis=(1, 2))) <= theta * (1 + 2e-6)


@given(
    a0=st.tuples(st.floats(-500, 500), st.floats(-500, 500)),
    a1=st.tuples(st.floats(-500, 500), st.floats(-500, 500)),
    along=st.tuples(st.floats(-2000, 2000), st.floats(-2000, 2000)),
    beyond=st.tuples(st.floats(0, 1000), st.floats(0, 1000)),
    share=st.floats(0.0, 1.0),
)
def test_the_separation_rows_imply_the_true_separation(a0, a1, along, beyond, share) -> None:
    # the rows at the current segment [a0, a1] (relative positions of two UAVs, m) with
    # d_min at most its least distance; any new segment that meets them stays apart
    a0, a1 = np.array([a0]), np.array([a1])
    near = nearest_points(a0, a1)[0]
    dist = float(np.linalg.norm(near))
    if dist < 1e-3:
        return
    n = near / dist
    d_min = share * dist
    # the current segment meets its own rows (exact at the nearest point)
    assert n @ a0[0] >= d_min - 1e-9 and n @ a1[0] >= d_min - 1e-9
    perp = np.array([-n[1], n[0]])
    b0 = n * (d_min + beyond[0]) + perp * along[0]
    b1 = n * (d_min + beyond[1]) + perp * along[1]
    t = np.linspace(0.0, 1.0, 2001)[:, None]
    assert np.linalg.norm((1 - t) * b0 + t * b1, axis=1).min() >= d_min * (1 - 1e-9) - 1e-9
    got = separation_m(np.stack([np.array([b0, b1]), np.zeros((2, 2))]))
    assert got == pytest.approx(np.linalg.norm(nearest_points(b0[None], b1[None])), abs=1e-9)


def _dense_separation(q: np.ndarray, per_slot: int = 50) -> float:
    """Least distance between the UAVs sampled along the linear flights, m (independent of
    `separation_m`)."""
    t = np.linspace(0.0, 1.0, per_slot, endpoint=False)[None, :, None]
    path = q[:, :-1, None, :] * (1 - t) + q[:, 1:, None, :] * t  # (U, M-1, per_slot, 2)
    return float(np.linalg.norm(path[0] - path[1], axis=-1).min())


def test_two_uavs_on_the_paper_layout_reach_the_bound_apart(paper40) -> None:
    s = paper40
    d_min = 150.0
    d = plan_multi(s, *PAIR, d_min)
    assert d.theta_j <= s.lower_bound_j() * 1.01
    assert d.trajectories_m.shape == (2, s.slots, 2)
    assert _dense_separation(d.trajectories_m) >= d_min * (1 - 1e-6)
    steps = np.linalg.norm(np.diff(d.trajectories_m, axis=1), axis=-1)
    assert steps.max() <= s.max_step_m * (1 + 1e-6)
    np.testing.assert_allclose(d.trajectories_m[:, 0], PAIR[0], atol=1e-9)
    np.testing.assert_allclose(d.trajectories_m[:, -1], PAIR[1], atol=1e-9)
    # each node has its own UAV: the top two nodes the top UAV's, found without being told
    served = [set(d.serving_uav[k][d.serving_uav[k] >= 0].tolist()) for k in range(4)]
    assert served == [{0}, {1}, {0}, {1}]
    assert np.all(np.diff(d.theta_history_j) <= 1e-12)
    # the trajectory steps' throughput ratios, each with its outer iteration (1, 2, ...)
    assert len(d.eta_history) == len(d.eta_outer) > 0
    assert set(d.eta_outer) <= set(range(1, len(d.theta_history_j) + 1))
    assert np.all(np.diff(d.eta_outer) >= 0)
    blocks = multi_blocks(s, d)  # whole blocks: every target met, every slot row kept
    got = np.sum(blocks * d.rates_bps_hz(s), axis=(1, 2))
    assert np.all(got >= s.required_bps_hz * s.blocks_per_slot * (1 - 1e-9))
    assert blocks.sum(axis=0).max() <= s.blocks_per_slot
    assert blocks.sum(axis=1).max() <= s.blocks_per_slot


def test_one_uav_through_the_multi_code_is_todays_design(paper40) -> None:
    s = paper40
    single = optimize(s)
    d = plan_multi(s, s.start_m[None], s.end_m[None], 0.0)
    assert d.theta_j == pytest.approx(single.theta_j, rel=1e-4)
    assert d.theta_j > 2 * s.lower_bound_j()  # the case where one UAV is above the bound


def test_uavs_far_apart_are_two_single_designs() -> None:
    # the config (one UAV from q_0 to q_F) could reach none of these nodes and is refused:
    # the layout goes into the scenario, which is what the multi-UAV planner reads
    far = np.array([[-500.0, 3400.0], [400.0, 2650.0], [-400.0, -2600.0], [500.0, -3300.0]])
    base = replace(build(paper_config(**{"mission.duration_s": 42.0})), nodes_m=far)
    starts = np.array([[-1000.0, 3000.0], [-1000.0, -3000.0]])
    ends = np.array([[1000.0, 3000.0], [1000.0, -3000.0]])
    d = plan_multi(base, starts, ends, 100.0)
    singles = []
    for u, nodes in enumerate(([0, 1], [2, 3])):
        sub = replace(base, nodes_m=base.nodes_m[nodes], tx_power_w=base.tx_power_w[nodes],
                      data_bits=base.data_bits[nodes], start_m=starts[u], end_m=ends[u])  # fmt: skip
        singles.append(optimize(sub).theta_j)
    assert max(singles) > base.lower_bound_j() * 1.05  # above the bound: a real design
    assert d.theta_j == pytest.approx(max(singles), rel=1e-3)


def test_bad_starts_are_named(paper40) -> None:
    with pytest.raises(ValueError, match="starts"):
        plan_multi(paper40, np.zeros((2, 2)), PAIR[1], 10.0)
    with pytest.raises(ValueError, match="min_separation_m"):
        plan_multi(paper40, *PAIR, -1.0)
    with pytest.raises(ValueError, match=r"\(U, 2\)"):
        plan_multi(paper40, PAIR[0], PAIR[1][:1], 10.0)
    with pytest.raises(ValueError, match="steps"):
        plan_multi(paper40, *PAIR, 10.0, steps=("sideways",))


def test_crossing_flights_are_moved_apart_before_the_design() -> None:
    # the straight flights meet at the origin half-way: the start is separated first
    s = build(paper_config(**{"mission.duration_s": 60.0}))
    ends = (np.array([[-800.0, 0.0], [0.0, -800.0]]), np.array([[800.0, 0.0], [0.0, 800.0]]))
    q0 = straight_flights(s, ends)
    assert separation_m(q0) == pytest.approx(0.0, abs=1e-9)
    q = separate(s, q0, ends, 100.0)
    assert _dense_separation(q) >= 100.0 * (1 - 1e-6)
    assert np.linalg.norm(np.diff(q, axis=1), axis=-1).max() <= s.max_step_m * (1 + 1e-6)
    d = plan_multi(s, *ends, 100.0)
    assert _dense_separation(d.trajectories_m) >= 100.0 * (1 - 1e-6)
    assert d.theta_j <= s.lower_bound_j() * 1.01
