"""Conservation laws of the simulator under random radios, batteries, traffic and stops."""

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from tests.conftest import PAPER_DEFAULTS
from wsnsim.config import load_config
from wsnsim.planning import plan_scheme
from wsnsim.scenario import build
from wsnsim.simulation import simulate

PAPER = str(PAPER_DEFAULTS)  # the paper scenario, simulator sections at their defaults
PLANS = {}


def _plan(scheme: str):
    if scheme not in PLANS:
        PLANS[scheme] = plan_scheme(build(load_config(PAPER)), scheme)
    return PLANS[scheme]


overrides = st.fixed_dictionaries(
    {
        "seed": st.integers(0, 2**31),
        "radio.profile": st.sampled_from(["paper", "custom"]),
        "battery.kind": st.sampled_from(["linear", "peukert", "kibam"]),
        "battery.capacity_j": st.floats(0.5, 30.0),
        "simulation.arq": st.booleans(),
        "simulation.transmit": st.sampled_from(["schedule", "backlog"]),
        "simulation.missions": st.integers(1, 4),
        "simulation.period_s": st.floats(101.0, 5000.0),
        "simulation.fading": st.sampled_from(
            ["{model: rician, k_factor: 10}", "{model: rayleigh}"]
        ),
        "traffic": st.sampled_from(
            [
                "{model: fixed}",
                "{model: fixed, buffer_bits: 1.5e7}",
                "{model: poisson, rate_hz: 2.0, packet_bits: 16000, buffer_bits: 2.0e7}",
                "{model: poisson, rate_hz: 0.3, packet_bits: 8000, buffer_bits: 1.0e6}",
            ]
        ),
    }
)


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(overrides, st.sampled_from(["straight", "static"]))
def test_energy_bits_and_blocks_are_conserved(over, scheme):
    items = [f"{k}={v}" for k, v in over.items()]
    if over["radio.profile"] == "custom":  # an affine radio drawing power in every state
        items += [
            "radio.pa_efficiency=0.425",
            "radio.tx_circuit_power_w=0.0884",
            "radio.idle_power_w=0.00462",
            "radio.sleep_power_w=0.002",
            "radio.wakeup_s=0.000194",
            "radio.wakeup_power_w=0.062",
        ]
    config = load_config(PAPER, items)
    result = simulate(config, [_plan(scheme)])
    r = result.rounds
    by_node = r.groupby("node")
    last = r[r["round"] == r["round"].max()].set_index("node")

    # bits, per node and round: generated = dropped + delivered + lost + backlog change
    flow = r["bits_generated"] - r["bits_dropped"] - r["bits_delivered"] - r["bits_lost"]
    change = r["backlog_bits"] - r.groupby("node")["backlog_bits"].shift(fill_value=0.0)
    np.testing.assert_allclose(flow, change, rtol=1e-9, atol=1e-3)
    assert (r["backlog_bits"] >= -1e-6).all()
    # blocks
    assert (r["blocks_outage"] <= r["blocks_sent"]).all()
    assert (r["blocks_sent"] <= r["blocks_scheduled"]).all()
    # energy: a linear battery holds what was not drawn; any battery only loses charge
    if config.battery.kind == "linear":
        drawn = by_node["energy_j"].sum()
        np.testing.assert_allclose(drawn + last["battery_j"], config.battery.capacity_j, rtol=1e-9)
    assert (by_node["battery_j"].diff().dropna() <= 1e-9).all()
    # the dead stay dead, draw nothing and hold nothing
    alive = r.pivot(index="round", columns="node", values="alive").to_numpy()
    assert (np.diff(alive.astype(int), axis=0) <= 0).all()
    was_dead = r.merge(
        r.assign(round=r["round"] + 1)[["round", "node", "alive"]],
        on=["round", "node"],
        suffixes=("", "_before"),
    )
    gone = was_dead[~was_dead["alive_before"]]
    assert (gone["energy_j"] == 0).all() and (gone["backlog_bits"] == 0).all()
    deaths = result.lifetime.iloc[0][["fnd_s", "hnd_s", "lnd_s"]].astype(float).to_numpy()
    reached = deaths[~np.isnan(deaths)]
    assert (np.diff(reached) >= 0).all() and not np.isnan(deaths[: len(reached)]).any()
    assert r["alive"].all() == (len(reached) == 0)


@pytest.mark.parametrize("scheme", ["straight", "static"])
def test_arq_never_delivers_less(scheme):
    base = [
        "simulation.missions=3",
        "simulation.fading={model: rayleigh}",
        "traffic.buffer_bits=3e7",
    ]
    with_arq = simulate(load_config(PAPER, base), [_plan(scheme)]).rounds
    without = simulate(load_config(PAPER, [*base, "simulation.arq=false"]), [_plan(scheme)]).rounds
    assert with_arq["bits_delivered"].sum() > without["bits_delivered"].sum()
    assert with_arq["bits_lost"].sum() == 0 < without["bits_lost"].sum()
