"""configs/lifetime.yaml: the optimised design outlives the straight flight, which outlives the
static collector, on every lifetime metric."""

import pytest

from wsnsim.config import load_config
from wsnsim.planning import plan_scheme
from wsnsim.scenario import build
from wsnsim.simulation import simulate


@pytest.mark.slow
def test_lifetime_ranks_optimized_straight_static():
    config = load_config("configs/lifetime.yaml")
    sc = build(config)
    result = simulate(config, [plan_scheme(sc, s) for s in config.planner.schemes])
    life = result.lifetime.set_index("scheme")
    for metric in ("fnd_round", "hnd_round", "lnd_round", "fnd_days", "lnd_days"):
        assert (
            life.loc["optimized", metric]
            > life.loc["straight", metric]
            > life.loc["static", metric]
        )
    assert result.rounds["alive"].groupby(result.rounds["scheme"]).last().eq(False).all()
    summary = result.summary.set_index("scheme")
    assert summary["outage_meets_target"].all()
