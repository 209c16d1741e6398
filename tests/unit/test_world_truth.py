"""The world unlike the plan: true capacities, traffic scale, hardware failures, nodes.csv."""

from __future__ import annotations

import numpy as np
import pandas as pd

from tests.conftest import PAPER_DEFAULTS
from wsnsim.config import load_config
from wsnsim.planning import plan_scheme
from wsnsim.scenario import build
from wsnsim.sim import write_simulation
from wsnsim.simulation import SECONDS_PER_YEAR, build_world, draw_truth, simulate

PAPER = str(PAPER_DEFAULTS)


def test_at_the_defaults_the_world_is_the_planned_one():
    config = load_config(PAPER)
    truth = draw_truth(config)
    np.testing.assert_array_equal(truth.capacity_true_j, truth.capacity_planned_j)
    np.testing.assert_array_equal(truth.traffic_scale, 1.0)
    assert np.isinf(truth.failure_s).all()


def test_true_capacities_are_clipped_seeded_and_in_the_batteries():
    config = load_config(PAPER, ["simulation.capacity_spread=2.0", "sensors.random={count: 40}"])
    truth = draw_truth(config)
    factor = truth.capacity_true_j / truth.capacity_planned_j
    assert factor.min() == 0.3 and factor.max() == 1.7  # a spread of 2 hits both clips
    again = draw_truth(config)
    np.testing.assert_array_equal(again.capacity_true_j, truth.capacity_true_j)
    other = draw_truth(load_config(PAPER, ["simulation.capacity_spread=2.0", "seed=7"]))
    assert not np.array_equal(other.capacity_true_j[:4], truth.capacity_true_j[:4])
    world = build_world(config)
    np.testing.assert_allclose([b.capacity_j for b in world.batteries], truth.capacity_true_j)


def test_the_truth_moves_no_other_draw():
    """The fading and traffic draws of a run are those of a run without the keys."""
    base = ["simulation.missions=3", "traffic={model: poisson, rate_hz: 0.3}"]
    config = load_config(PAPER, base)
    plan = plan_scheme(build(config), "static")
    a = simulate(config, [plan]).rounds
    b = simulate(load_config(PAPER, [*base, "simulation.capacity_spread=0.1"]), [plan]).rounds
    for col in ("bits_generated", "blocks_outage", "blocks_sent"):
        np.testing.assert_array_equal(a[col], b[col])


def test_traffic_scale_multiplies_the_offered_load():
    config = load_config(
        PAPER, ["simulation.missions=2", "simulation.traffic_scale=[1.5, 1, 1, 0.5]"]
    )
    rounds = simulate(config, [plan_scheme(build(config), "static")]).rounds
    first = rounds[rounds["round"] == 1].set_index("node")["bits_generated"]
    np.testing.assert_allclose(first.to_numpy(), np.array([1.5, 1, 1, 0.5]) * 1.0e7)


def test_a_failed_node_is_dead_at_its_failure_time_and_nodes_csv_says_so(tmp_path):
    config = load_config(
        PAPER,
        [
            "simulation.missions=null",
            "simulation.until=all_dead",
            "battery.capacity_j=100.0",
            "simulation.failures_per_year=300",
        ],
    )
    truth = draw_truth(config)
    np.testing.assert_array_equal(np.isfinite(truth.failure_s), True)
    assert truth.failure_s.mean() < 4 * SECONDS_PER_YEAR / 300
    result = simulate(config, [plan_scheme(build(config), "static")])
    nodes = result.nodes.set_index("node")
    failed = nodes["death_cause"] == "failure"
    assert failed.any()
    np.testing.assert_allclose(nodes.loc[failed, "death_s"], nodes.loc[failed, "failure_s"])
    assert (nodes.loc[~failed, "death_s"] < nodes.loc[~failed, "failure_s"]).all()
    write_simulation(result, tmp_path)
    csv = pd.read_csv(tmp_path / "nodes.csv")
    assert list(csv["node"]) == [0, 1, 2, 3]
    np.testing.assert_allclose(csv["capacity_true_j"], truth.capacity_true_j)
    np.testing.assert_allclose(csv[["x_m", "y_m"]], config.sensor_positions_m())
