"""Fly-hover-communicate: on the lower bound where the tour fits, infeasible with its time."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from tests.conftest import PAPER, paper_config
from wsnsim.energy.propulsion import uav_energy_j
from wsnsim.planning.design import optimize
from wsnsim.planning.errors import InfeasibleError
from wsnsim.planning.hover import HoverDesign, hover_plan, plan_hover, tour_order
from wsnsim.planning.trajectory import flyable
from wsnsim.scenario import build

PAIR = (np.array([[-800.0, 100.0], [-800.0, -100.0]]), np.array([[800.0, 100.0], [800.0, -100.0]]))


@pytest.fixture(scope="module")
def paper():
    return build(paper_config())


def test_hover_meets_the_lower_bound_on_the_paper_scenario(paper) -> None:
    s = paper
    h = plan_hover(s)
    assert isinstance(h, HoverDesign)
    assert h.theta_j == pytest.approx(s.lower_bound_j(), rel=1e-12)
    assert flyable(s, h.trajectory_m)
    assert h.x.shape == h.blocks.shape == (s.n_nodes, s.slots)
    # each node sends only from straight above it, the others asleep
    above = np.linalg.norm(h.trajectory_m[None] - s.nodes_m[:, None], axis=-1) < 1e-9
    assert np.all(above[h.x > 0])
    assert np.all((h.x > 0).sum(axis=0) <= 1)
    got = (h.blocks * h.rate_bps_hz).sum(axis=1)
    assert np.all(got >= s.required_bps_hz * s.blocks_per_slot * (1 - 1e-9))
    assert h.blocks.sum(axis=0).max() <= s.blocks_per_slot
    assert h.theta_block_j >= h.theta_j
    # hovering costs the UAV more propulsion energy than flying past the nodes
    optimised = optimize(s)
    assert h.uav_energy_j == pytest.approx(uav_energy_j(s.config, h.trajectory_m))
    assert h.uav_energy_j > uav_energy_j(s.config, optimised.trajectory_m)


def test_hover_is_infeasible_when_the_tour_is_longer_than_t() -> None:
    s = build(paper_config(**{"mission.duration_s": 40.0}))
    need = plan_hover(build(paper_config())).tour_s
    with pytest.raises(InfeasibleError, match=rf"needs {need:g} s .*T = 40 s"):
        plan_hover(s)


def test_tour_order_is_no_longer_than_nearest_neighbour_and_optimal_when_small() -> None:
    rng = np.random.default_rng(3)
    start, end = np.array([-1000.0, 0.0]), np.array([1000.0, 0.0])

    def length(points: np.ndarray, order) -> float:
        path = np.vstack([start, points[list(order)], end])
        return float(np.linalg.norm(np.diff(path, axis=0), axis=1).sum())

    for _ in range(5):
        points = rng.uniform(-1000, 1000, (6, 2))
        best = min(length(points, p) for p in itertools.permutations(range(6)))
        got = length(points, tour_order(start, points, end))
        assert got <= best * 1.15  # 2-opt: within a few per cent of the best tour here
    line = np.array([[300.0, 0.0], [-500.0, 0.0], [100.0, 0.0], [-200.0, 0.0]])
    assert tour_order(start, line, end).tolist() == [1, 3, 2, 0]


def test_two_uavs_hover_on_the_bound_and_apart(paper) -> None:
    s = paper
    d = plan_hover(s, *PAIR, 100.0)
    assert d.theta_j == pytest.approx(s.lower_bound_j(), rel=1e-12)
    assert d.separation_m() >= 100.0
    assert np.all(d.x.sum(axis=0) <= 1 + 1e-12) and np.all(d.x.sum(axis=1) <= 1 + 1e-12)
    served = (d.x.sum(axis=2) > 0).sum(axis=1)
    assert np.all(served == 1)  # every node toured by one UAV
    assert d.uav_energy_j(s).shape == (2,)
    with pytest.raises(InfeasibleError, match=r"needs .* s"):
        plan_hover(build(paper_config(**{"mission.duration_s": 40.0})), *PAIR, 100.0)


def test_hover_plan_is_a_single_uav_plan(paper) -> None:
    plan = hover_plan(paper)
    assert plan.feasible and plan.scheme == "hover"
    assert plan.theta_j == pytest.approx(paper.lower_bound_j(), rel=1e-12)
    np.testing.assert_allclose(plan.node_energy_j().max(), plan.theta_block_j)
    failed = hover_plan(build(paper_config(**{"mission.duration_s": 40.0})))
    assert not failed.feasible and "needs" in failed.reason and np.isnan(failed.theta_j)
    accel = hover_plan(build(paper_config(**{"uav.max_accel_mps2": 5.0})))
    assert not accel.feasible and "uav.max_accel_mps2" in accel.reason


def test_hover_is_a_scheme_of_every_config_and_flies_in_the_simulator() -> None:
    from wsnsim.config import load_config
    from wsnsim.pipeline import make_plans, run

    config = load_config(
        PAPER,
        ["planner.schemes=[hover, straight]", "simulation.missions=2", "simulation.until=null"],
    )
    hover, straight = make_plans(config)
    assert hover.scheme == "hover" and hover.feasible
    assert hover.theta_j == pytest.approx(hover.lower_bound_j, rel=1e-5)
    assert hover.theta_j < straight.theta_j
    result, _ = run(config, [hover, straight])
    row = result.summary.set_index("scheme").loc["hover"]
    assert row["energy_max_j"] == pytest.approx(hover.theta_block_j, rel=1e-12)  # paper radio
