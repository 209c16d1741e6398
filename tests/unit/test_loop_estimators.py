"""The closed loop's estimators against closed forms, and the loop where the plan is wrong."""

from __future__ import annotations

import math
import subprocess
import sys

import numpy as np
import pandas as pd
import pytest

from tests.conftest import PAPER
from wsnsim.adaptive import simulate_closed_loop
from wsnsim.channel import fading_law
from wsnsim.config import load_config
from wsnsim.energy import make_battery, reported_energy_j
from wsnsim.estimators import (
    CONFIDENCE,
    FUEL_GAUGE_RESOLUTION,
    capacity_bounds,
    load_rejects,
    margin_bits,
    outage_bounds,
    spent_confidence,
)
from wsnsim.planning import plan_scheme
from wsnsim.scenario import build
from wsnsim.targets import target_bits

CAPACITY = "configs/loop_capacity.yaml"


def test_the_spent_confidences_sum_to_the_stated_one():
    n = np.arange(1, 200_001)
    assert np.sum(1 - spent_confidence(n)) == pytest.approx(1 - CONFIDENCE, rel=1e-4)
    assert spent_confidence(1) == pytest.approx(1 - (1 - CONFIDENCE) / 2)


@pytest.mark.parametrize("capacity_j", [12.0, 36.45, 61.3])
def test_capacity_bounds_hold_and_close_in_on_a_linear_battery(capacity_j):
    """Drained mission by mission at 0.3 J (and a little sleep), the gauge's bounds always
    hold the true capacity, and once the gauge has fallen far their midpoint is within a
    gauge step (resolution x capacity) of it."""
    battery = make_battery(kind="linear", capacity_j=capacity_j, initial_soc=1.0)
    state, used = battery.initial(), 0.0
    lo_all, hi_all = 0.0, math.inf
    for _ in range(int(0.9 * capacity_j / 0.31)):
        state = battery.drain(state, 0.3, 1.0)
        state = battery.drain(state, 1e-5 / 3600, 3600.0)
        used += 0.3 + 1e-5
        soc = reported_energy_j(battery, state) / capacity_j
        lo, hi = capacity_bounds(np.array([used]), np.ones(1), np.array([soc]), 0.01)
        assert lo[0] <= capacity_j < hi[0]
        lo_all, hi_all = max(lo_all, lo[0]), min(hi_all, hi[0])
    assert abs((lo_all + hi_all) / 2 - capacity_j) <= FUEL_GAUGE_RESOLUTION * capacity_j


def test_the_loop_learns_each_true_capacity_within_a_gauge_step():
    config = load_config(CAPACITY, ["planner.schemes=[adaptive]"])
    result, loops = simulate_closed_loop(config, [plan_scheme(build(config), "adaptive")])
    truth = result.nodes.set_index("node")["capacity_true_j"].to_numpy()
    est = loops["adaptive"].estimates
    assert np.all(np.abs(est.capacity_j() - truth) <= FUEL_GAUGE_RESOLUTION * truth)
    assert np.all((est.cap_lo <= truth) & (truth < est.cap_hi))
    replans = result.replans
    assert (replans["trigger"] == "capacity").sum() >= 1
    first = replans[replans["trigger"] == "capacity"].iloc[0]
    assert "capacity in [" in first["evidence"] and "assumed 36.45 J" in first["evidence"]


def test_the_outage_bounds_cover_the_analytic_outage_as_often_as_stated():
    """Rician K = 10 planned at eps = 1 %, real Rayleigh: a block fails with probability
    F_rayleigh(F_rician^-1(eps)); 400 seeded missions of 2000 blocks."""
    planned, real = _law("{model: rician, k_factor: 10.0}"), _law("{model: rayleigh}")
    threshold = planned.ppf(0.01)
    p = float(real.cdf(threshold))
    confidence = 0.95
    covered = 0
    for seed in range(400):
        fails = np.count_nonzero(real.sample(np.random.default_rng(seed), 2000) < threshold)
        lo, hi = outage_bounds(np.array([fails]), np.array([2000]), confidence)
        covered += bool(lo[0] <= p <= hi[0])
    # Clopper-Pearson is conservative; 400 runs have a standard error of 1.1 %
    assert covered / 400 >= confidence - 0.02


def _law(spec):
    return fading_law(load_config(PAPER, [f"link.fading={spec}"]).link.fading)


def test_the_load_test_rejects_a_fixed_load_at_once_and_a_true_poisson_load_rarely():
    one = np.ones(1)
    assert load_rejects(one, 1.5e7 * one, 1.0e7 * one, 0 * one, 0.99 * one)[0]
    assert not load_rejects(one, 1.0e7 * one, 1.0e7 * one, 0 * one, 0.99 * one)[0]
    # Poisson packets at the assumed mean: over 200 seeded runs of 150 missions, the spent
    # confidence keeps the share of runs ever rejected below 1 - CONFIDENCE (plus noise)
    packet, mean_packets = 8000.0, 1250.0
    rejected_runs = 0
    for seed in range(200):
        counts = np.random.default_rng(seed).poisson(mean_packets, 150) * packet
        n = np.arange(1, 151)
        means = np.cumsum(counts) / n
        assumed = np.full(150, mean_packets * packet)
        hit = load_rejects(n, means, assumed, assumed * packet, spent_confidence(n))
        rejected_runs += bool(hit.any())
    assert rejected_runs / 200 <= (1 - CONFIDENCE) + 0.02


def test_the_margin_for_an_outage_rate_is_the_traffic_modules_at_eps():
    config = load_config(PAPER, ["traffic.arq_margin=quantile"])
    peak = build(config).overhead_rates()
    eps = np.full(4, config.link.outage_target)
    np.testing.assert_allclose(
        margin_bits(config, config.per_node("data_bits"), eps, peak), target_bits(config, peak)
    )


def _tables(result):
    out = {n: getattr(result, n) for n in ("rounds", "lifetime", "summary", "delay", "nodes")}
    out["replans"] = result.replans.drop(columns=["solve_s"])
    out["replan_nodes"] = result.replan_nodes
    return out


def test_a_closed_loop_with_estimator_replans_is_deterministic_bit_for_bit():
    config = load_config(
        "configs/loop_channel.yaml", ["simulation.until=first_dead", "planner.schemes=[adaptive]"]
    )
    runs = [
        simulate_closed_loop(config, [plan_scheme(build(config), "adaptive")])[0] for _ in range(2)
    ]
    assert (runs[0].replans["trigger"] == "outage").any()
    a, b = (_tables(r) for r in runs)
    for name in a:
        pd.testing.assert_frame_equal(a[name], b[name], check_exact=True)


def test_more_load_than_planned_is_estimated_and_carried():
    config = load_config(
        "configs/loop_traffic.yaml", ["simulation.missions=30", "simulation.until=null"]
    )
    sc = build(config)
    plans = [plan_scheme(sc, "optimized"), plan_scheme(sc, "adaptive")]
    result, _ = simulate_closed_loop(config, plans)
    stable = result.delay.set_index(["scheme", "node"])["queue_stable"]
    assert not stable[("optimized", 0)] and stable[("adaptive", 0)]
    load = result.replans[result.replans["trigger"] == "load"]
    assert len(load) >= 1 and load.iloc[0]["evidence"].startswith("node 0 load")


@pytest.mark.parametrize(
    "setting",
    [
        "simulation.capacity_spread=-1",
        "simulation.traffic_scale=0",
        "simulation.traffic_scale=[1.5, 1.0]",
        "simulation.failures_per_year=-2",
    ],
)
def test_bad_values_of_the_world_keys_are_one_line_and_exit_2(tmp_path, setting):
    args = ["run", str(PAPER), "--out", str(tmp_path / "o"), "-q"]
    args += ["--set", "simulation.missions=1", "--set", setting]
    r = subprocess.run(
        [sys.executable, "-m", "wsnsim.cli", *args],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 2 and "Traceback" not in r.stderr, r.stderr
    assert r.stderr.count("\n") == 1 and setting.split("=")[0] in r.stderr
