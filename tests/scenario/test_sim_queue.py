"""Queue stability with fixed traffic and ARQ: without a margin the backlog grows by
S_k - (1 - eps) C_k a mission (C_k the plan's block capacity, eps S_k less the rounding
slack), within its confidence interval; with the quantile margin it stays bounded over
10,000 missions."""

from __future__ import annotations

import numpy as np
import pytest

from tests.conftest import PAPER_DEFAULTS
from wsnsim.config import load_config
from wsnsim.planning import plan_scheme
from wsnsim.scenario import build
from wsnsim.simulation import simulate

PAPER = str(PAPER_DEFAULTS)  # the paper scenario, simulator sections at their defaults
LONG = ["battery.capacity_j=1e9", "simulation.delay=false"]


@pytest.mark.slow
def test_without_margin_the_backlog_grows_at_the_outage_rate():
    config = load_config(PAPER, [*LONG, "simulation.missions=3000"])
    plan = plan_scheme(build(config), "optimized")
    result = simulate(config, [plan])
    eps, s_bits = config.link.outage_target, 1.0e7
    want = s_bits - (1 - eps) * plan.node_bits()  # each block gets through w.p. 1 - eps
    assert np.all(np.abs(want - eps * s_bits) < eps * s_bits * 0.3)  # eps S, less rounding
    d = result.delay.set_index("node")
    assert (np.abs(d["backlog_growth_bits"] - want) <= d["backlog_growth_ci_bits"] * 1.5).all()
    assert not d["queue_stable"].any() and not result.summary["queues_stable"].iloc[0]


@pytest.mark.slow
def test_with_the_quantile_margin_the_backlog_stays_bounded():
    config = load_config(PAPER, [*LONG, "simulation.missions=10000", "traffic.arq_margin=quantile"])
    plan = plan_scheme(build(config), "optimized")
    result = simulate(config, [plan])
    backlog = result.rounds.pivot(index="round", columns="node", values="backlog_bits")
    assert backlog.to_numpy().max() < 1.0e6  # a tenth of one mission's data, ever
    late = backlog.iloc[5000:].to_numpy()
    assert late.mean() < 5.0e4 and late.max() < 1.0e6
    assert result.delay["queue_stable"].all() and result.summary["queues_stable"].iloc[0]
