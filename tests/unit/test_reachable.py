"""The reachable set of the UAV in each slot: lens distances and the rate bound on them."""

from __future__ import annotations

import numpy as np
import pytest

from tests.conftest import paper_config
from wsnsim.planning import plan_scheme
from wsnsim.planning.schedule import solve_throughput
from wsnsim.planning.trajectory import flyable, zigzag_trajectory
from wsnsim.scenario import build, lens_distance_m


@pytest.mark.parametrize(
    ("ra", "rb"), [(60.0, 60.0), (120.0, 30.0), (10.0, 95.0), (0.0, 100.0), (150.0, 10.0)]
)
def test_lens_distance_is_the_least_distance_to_a_dense_sample_of_the_lens(
    ra: float, rb: float
) -> None:
    a, b = np.array([0.0, 0.0]), np.array([100.0, 0.0])
    points = np.random.default_rng(1).uniform(-150.0, 250.0, (200, 2))
    d = lens_distance_m(points, a, np.array([ra]), b, np.array([rb]))[:, 0]
    step = 0.5
    xy = np.stack(np.meshgrid(np.arange(-160, 260, step), np.arange(-160, 160, step)), -1)
    grid = xy.reshape(-1, 2)
    grid = grid[(np.hypot(*(grid - a).T) <= ra) & (np.hypot(*(grid - b).T) <= rb)]
    if ra == 0.0:  # the lens is the point a itself, which the grid holds
        assert len(grid) == 1
    sampled = np.min(np.linalg.norm(points[:, None] - grid[None], axis=2), axis=1)
    # never above the true distance; within the grid's resolution of it
    assert np.all(d <= sampled + 1e-9)
    assert np.all(sampled - d <= step + 1e-9)


def test_no_flyable_trajectory_has_a_higher_rate() -> None:
    s = build(paper_config())
    bound = s.reachable_rates()
    flights = [s.straight_trajectory(), s.tour_trajectory(), zigzag_trajectory(s)]
    for q in flights:
        assert q is not None and flyable(s, q)
        assert np.all(s.rates(q) <= bound * (1 + 1e-12))
    # in the first slot the UAV is at q_0: the bound is the rate there
    assert np.allclose(bound[:, 0], s.rates(s.straight_trajectory())[:, 0], rtol=1e-8)


def test_a_mission_that_only_the_straight_flight_fits_is_refused_at_once() -> None:
    # T = 32.5 s: 64 steps of V_max delta_t = 25 m make exactly the 1,600 m from q_0 to q_F,
    # so the straight flight is the only flyable one, and 20 Mbit do not fit on it
    base = paper_config()
    cfg = base.model_copy(
        update={
            "mission": base.mission.model_copy(update={"duration_s": 32.5}),
            "sensors": base.sensors.model_copy(update={"data_bits": 20e6}),
        }
    )
    s = build(cfg)
    assert np.allclose(s.reachable_rates(), s.rates(s.straight_trajectory()), rtol=1e-6)
    eta, _, _ = solve_throughput(s, s.rates(s.straight_trajectory()))
    p = plan_scheme(s, "optimized")
    assert not p.feasible
    assert p.reason.startswith("no flight within V_max can meet the data targets")
    assert f"{eta:.4g} of them" in p.reason
