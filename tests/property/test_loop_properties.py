"""The closed loop never schedules a dead node, whatever the world does to the nodes."""

from __future__ import annotations

from functools import partial

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from tests.conftest import PAPER_DEFAULTS
from wsnsim.adaptive import AdaptiveLoop, replan
from wsnsim.config import load_config
from wsnsim.planning import plan_scheme
from wsnsim.scenario import build
from wsnsim.simulation import simulate

FAST = partial(replan, scheme="static")  # the loop's machinery with a quick LP design


@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    spread=st.floats(0.0, 0.8),
    failures=st.sampled_from([0.0, 20.0, 200.0]),
    seed=st.integers(0, 10_000),
    scale=st.sampled_from(["1", "[1.5, 1, 0.7, 1]"]),
    fading=st.sampled_from(["null", "{model: rayleigh}"]),
    kind=st.sampled_from(["linear", "kibam"]),
)
def test_the_loop_never_schedules_a_dead_node(spread, failures, seed, scale, fading, kind):
    config = load_config(
        str(PAPER_DEFAULTS),
        [
            f"seed={seed}",
            "battery.capacity_j=3.0",
            "simulation.missions=null",
            "simulation.until=all_dead",
            f"simulation.capacity_spread={spread}",
            f"simulation.failures_per_year={failures}",
            f"simulation.traffic_scale={scale}",
            f"simulation.fading={fading}",
            "simulation.arq=true",
            f"battery.kind={kind}",
        ],
    )
    plan = plan_scheme(build(config), "static")
    plan = plan.__class__(**{**plan.__dict__, "scheme": "adaptive"})
    loop = AdaptiveLoop(config, plan, planner=FAST)
    result = simulate(config, [plan], controllers={"adaptive": loop})
    died = result.nodes.set_index("node")["death_round"]
    for first, flown in loop.flown:
        for k, d in died.items():
            if d == d and d is not None and d < first:  # dead before the plan flew
                assert flown.blocks[k].sum() == 0, (k, d, first)
    rounds = result.rounds
    late = rounds[rounds["round"] > rounds["node"].map(died).fillna(10**9)]
    assert (late["blocks_scheduled"] == 0).all() and (late["energy_j"] == 0).all()
