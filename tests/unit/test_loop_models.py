"""The closed loop's model-based estimates against closed forms: capacity from a battery
model's own drain, the Rician factor and the outage target from the outage evidence, the
other nodes spared a heavier node's load, and the per-node table of the estimates."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest
from scipy.optimize import minimize_scalar

from wsnsim.adaptive import CAP_TOLERANCE, simulate_closed_loop
from wsnsim.channel import RayleighFading, RicianFading
from wsnsim.config import load_config
from wsnsim.energy import make_battery, reported_energy_j
from wsnsim.estimators import (
    EPS_GRID,
    FUEL_GAUGE_RESOLUTION,
    ModelDrain,
    capacity_bounds,
    goodput_eps,
    rician_k,
)
from wsnsim.planning import plan_scheme
from wsnsim.results import TABLES
from wsnsim.scenario import build

RATED_J = 36.45
POWERS_W = np.array([0.1, 0.02, 0.05, 1e-5])  # TX, idle, wake-up, asleep
BURST_S = np.array([3.0, 1.0, 0.01])  # TX, idle, wake-up, per one-hour round


@pytest.mark.parametrize(
    ("kind", "extra"),
    [("peukert", {}), ("kibam", {}), ("linear", {"self_discharge_per_month": 0.05})],
)
@pytest.mark.parametrize("capacity_j", [20.0, 36.45, 55.0])
def test_a_models_own_drain_bounds_its_capacity_and_closes_in_within_a_gauge_step(
    kind, extra, capacity_j
):
    """A battery of the configured model but another capacity, drained round by round as
    metered: the gauge's bounds from the model drained at the rated capacity always hold
    the true capacity, and once the gauge has fallen far their midpoint is within a gauge
    step of it (Peukert's rate effect, KiBaM's wells and self-discharge, which the metered
    energy alone misses)."""
    true = make_battery(kind, capacity_j=capacity_j, **extra)
    drain = ModelDrain([make_battery(kind, capacity_j=RATED_J, **extra)], POWERS_W[None], 3600.0)
    t = np.append(BURST_S, 3600.0 - BURST_S.sum())
    state, lo_all, hi_all, used = true.initial(), 0.0, math.inf, 0.0
    while True:
        for i in (2, 0, 1, 3):  # wake-up, TX, idle, asleep
            state = true.drain(state, POWERS_W[i], t[i])
        drain.drain((POWERS_W * t)[None])
        used += float(POWERS_W @ t)
        soc = reported_energy_j(true, state) / capacity_j
        if soc < 0.05:
            break
        a, b = drain.affine()
        lo, hi = capacity_bounds(b, a, np.array([soc]), FUEL_GAUGE_RESOLUTION)
        assert lo[0] <= capacity_j < hi[0]
        lo_all, hi_all = max(lo_all, lo[0]), min(hi_all, hi[0])
    assert abs((lo_all + hi_all) / 2 - capacity_j) <= FUEL_GAUGE_RESOLUTION * capacity_j
    if kind == "peukert":  # the metered energy alone misses the rate effect by far
        assert used / (1.0 - soc) < 0.7 * capacity_j


@pytest.mark.parametrize("k_factor", [0.0, 0.7, 3.0, 10.0, 40.0])
def test_the_rician_factor_is_recovered_from_the_outage_at_a_threshold(k_factor):
    threshold = float(RicianFading(10.0).ppf(0.01))
    outage = float(RicianFading(k_factor).cdf(threshold))
    assert rician_k(outage, threshold) == pytest.approx(k_factor, abs=1e-6)
    # worse than Rayleigh is Rayleigh: the family's end
    assert rician_k(min(1.0, 1.5 * float(RayleighFading().cdf(threshold))), threshold) == 0.0


@pytest.mark.parametrize("snr_db", [5.0, 12.0, 23.0])
def test_the_goodput_target_maximises_the_bits_a_block_delivers(snr_db):
    """Rayleigh: (1 - eps) log2(1 - ln(1 - eps) snr) has one maximum; the grid's is within
    a grid step of it."""
    snr = 10 ** (snr_db / 10)

    def bits(eps):
        return -(1 - eps) * np.log2(1 - np.log1p(-eps) * snr)

    best = minimize_scalar(bits, bounds=(1e-4, 0.6), method="bounded", options={"xatol": 1e-7})
    eps = goodput_eps(RayleighFading(), np.array([snr]), np.array([1]))
    assert abs(eps - best.x) <= EPS_GRID[1] - EPS_GRID[0]


def test_a_rayleigh_channel_is_fitted_and_flown_at_its_best_target():
    config = load_config(
        "configs/loop_channel.yaml",
        ["planner.schemes=[adaptive]", "simulation.missions=30", "simulation.until=null"],
    )
    result, loops = simulate_closed_loop(config, [plan_scheme(build(config), "adaptive")])
    est = loops["adaptive"].estimates
    assert est.fading == {"model": "rician", "k_factor": 0.0}
    # the rates the loop flies deliver more per block than the planned law's under Rayleigh
    first, last = loops["adaptive"].flown[0][1], loops["adaptive"].flown[-1][1]
    threshold = float(RicianFading(10.0).ppf(0.01))
    snr = np.expm1(np.log(2.0) * first.rate_bps_hz) / threshold
    eps = goodput_eps(RayleighFading(), snr, first.blocks)
    assert 0.2 < eps < 0.6 and est.design_eps > 0.2
    assert last.rate_bps_hz.max() > first.rate_bps_hz.max()
    assert result.delay.set_index("node")["queue_stable"].all()


def test_a_heavier_node_carries_its_load_and_the_others_keep_their_energy():
    config = load_config(
        "configs/loop_traffic.yaml",
        ["planner.schemes=[adaptive]", "simulation.missions=40", "simulation.until=null"],
    )
    result, loops = simulate_closed_loop(config, [plan_scheme(build(config), "adaptive")])
    loop = loops["adaptive"]
    caps = loop._cap_j
    assert caps is not None and np.isnan(caps[0]) and np.all(caps[1:] > 0)
    for _, plan in loop.flown[1:]:
        assert np.all(plan.node_energy_j()[1:] <= caps[1:] * (1 + CAP_TOLERANCE))
    assert result.delay.set_index("node").loc[0, "queue_stable"]


def test_replan_nodes_is_one_numeric_row_per_replan_and_node():
    config = load_config(
        "configs/loop_traffic.yaml", ["planner.schemes=[adaptive]", "simulation.missions=30"]
    )
    result, _ = simulate_closed_loop(config, [plan_scheme(build(config), "adaptive")])
    rows, per = result.replans, result.replan_nodes
    assert list(per.columns) == TABLES["replan_nodes"].names()
    assert len(per) == 4 * len(rows) and len(rows) >= 1
    assert set(per["round"]) == set(rows["round"])
    numeric = [c for c in per.columns if c not in ("scheme",)]
    assert all(pd.api.types.is_numeric_dtype(per[c]) for c in numeric)
    load = per[(per["round"] == rows["round"].iloc[0]) & (per["node"] == 0)]
    assert load["load_est_bits"].iloc[0] > 1.3e7  # node 0 senses 1.5 x 10 Mbit a period
