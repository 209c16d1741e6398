"""Traffic end to end: energy follows the load (transmit: backlog), FIFO delay and age of
information against closed forms, data targets from the traffic model, edge cases."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import stats

from tests.conftest import AFFINE_RADIO, PAPER_DEFAULTS
from wsnsim.config import load_config
from wsnsim.planning import plan_scheme
from wsnsim.scenario import build
from wsnsim.sim.delay import LogHistogram, fifo_departures
from wsnsim.simulation import simulate
from wsnsim.targets import design_bits, poisson_quantile

PAPER = str(PAPER_DEFAULTS)  # the paper scenario, simulator sections at their defaults
PERIOD_S = 3600.0
ONE_NODE = [  # one SN under a hovering UAV, no fading in the real channel: no outage
    "sensors.positions_m=[[0.0, 0.0]]",
    "uav.start_m=[0.0, 0.0]",
    "uav.end_m=[0.0, 0.0]",
    "planner.schemes=[static]",
    "simulation.fading={model: none}",
    "simulation.delay=true",
]


def _one_node(extra: list[str]):
    config = load_config(PAPER, [*ONE_NODE, *extra])
    plan = plan_scheme(build(config), "static")
    return config, plan


def _block_departures(config, plan) -> tuple[np.ndarray, np.ndarray]:
    """By hand from the plan: end of each of the node's blocks after the round start (s),
    and the bits delivered by then (single node: its blocks start each slot)."""
    m = config.mission
    tau = m.slot_s / m.blocks_per_slot
    wake = config.radio.values()["wakeup_s"]
    ends, bits = [], []
    for slot in np.flatnonzero(plan.blocks[0]):
        n = int(plan.blocks[0, slot])
        ends += [wake + slot * m.slot_s + (i + 1) * tau for i in range(n)]
        bits += [config.link.bandwidth_hz * tau * plan.rate_bps_hz[0, slot]] * n
    return np.array(ends), np.cumsum(bits)


@pytest.mark.parametrize("transmit", ["schedule", "backlog"])
def test_deterministic_delay_is_the_closed_form(transmit):
    """Fixed traffic S sensed evenly over the period, no outage: packet i (its last bit at
    c_i) is generated P c_i / S into the period before its mission and leaves with the first
    block that brings the cumulative delivery to c_i, so its delay is
    P (1 - c_i / S) + t(c_i): uniform over one period, shifted by the node's place in the
    schedule."""
    s_bits, packet = 2.0e5, 1000.0
    config, plan = _one_node(
        [
            f"sensors.data_bits={s_bits}",
            f"traffic={{model: fixed, packet_bits: {packet}}}",
            "simulation.missions=30",
            f"simulation.transmit={transmit}",
        ]
    )
    result = simulate(config, [plan])
    ends, cum = _block_departures(config, plan)
    c = np.arange(1, int(s_bits / packet) + 1) * packet
    t_dep = ends[np.searchsorted(cum, c - 1e-6)]
    want = PERIOD_S * (1 - c / s_bits) + t_dep
    row = result.delay.iloc[0]
    assert row["packets_delivered"] == 30 * len(c)
    assert row["delay_mean_s"] == pytest.approx(want.mean(), rel=1e-12)
    assert row["delay_max_s"] == pytest.approx(want.max(), rel=1e-12)
    for q in (0.5, 0.95, 0.99):
        exact = np.quantile(want, q, method="inverted_cdf")
        assert row[f"delay_p{round(q * 100)}_s"] == pytest.approx(exact, rel=2.4e-3)
    # the shift: the first block's end; the spread: one period
    assert want.min() == pytest.approx(t_dep[-1], rel=1e-12)
    assert want.max() == pytest.approx(PERIOD_S * (1 - 1 / len(c)) + t_dep[0], rel=1e-12)
    # age of information: right after a collection, the last packet (made as the period
    # ended) is t(S) old; just before, the newest delivered is one period older
    rounds = result.rounds
    np.testing.assert_allclose(rounds["aoi_s"], t_dep[-1], rtol=0, atol=1e-8)
    np.testing.assert_allclose(
        rounds["peak_aoi_s"].iloc[1:], PERIOD_S + t_dep[0], rtol=0, atol=1e-8
    )
    assert math.isnan(rounds["peak_aoi_s"].iloc[0])  # nothing delivered before the first


def test_poisson_mean_delay_is_the_renewal_reward_formula():
    """Poisson arrivals over a deterministic cycle P, collected d after each cycle ends: the
    mean wait of an arrival is d + E[V^2] / (2 E[V]) = d + P / 2, for every packet fits
    the node's first block here."""
    config, plan = _one_node(
        [
            "sensors.data_bits=1.0e4",
            "traffic={model: poisson, rate_hz: 0.005555555555555556, packet_bits: 400}",
            "simulation.missions=400",
        ]
    )
    ends, cum = _block_departures(config, plan)
    assert cum[0] > 60 * 400  # 60 packets in one block: P(N > 60) ~ 1e-15 at mean 20
    result = simulate(config, [plan])
    row = result.delay.iloc[0]
    n = row["packets_delivered"]
    want = ends[0] + PERIOD_S / 2
    sigma = PERIOD_S / math.sqrt(12 * n)
    assert abs(row["delay_mean_s"] - want) < 3 * sigma, (row["delay_mean_s"], want, sigma)
    assert row["delay_max_s"] <= ends[0] + PERIOD_S


def test_energy_falls_with_the_load_and_empty_buffers_cost_nothing():
    """Backlog mode on the paper layout: TX energy rises with the Poisson rate; at a tiny
    rate most bursts find an empty buffer and draw nothing; schedule mode pays every block."""
    sc = build(load_config(PAPER))
    plan = plan_scheme(sc, "static")
    full = 10.0e6 / (PERIOD_S * 8000.0)  # the rate that fills S_k per period
    tx = []
    for share in (0.0003, 0.1, 0.5, 1.0):
        config = load_config(
            PAPER,
            [
                f"traffic={{model: poisson, rate_hz: {share * full!r}}}",
                "simulation.missions=5",
                "simulation.delay=false",
            ],
        )
        rounds = simulate(config, [plan]).rounds
        tx.append(rounds["energy_tx_j"].sum())
        if share < 0.001:
            idle = rounds["bits_generated"] == 0
            assert idle.any() and (rounds.loc[idle, "blocks_sent"] == 0).all()
    assert np.all(np.diff(tx) > 0)
    schedule = load_config(PAPER, ["simulation.missions=5", "simulation.transmit=schedule"])
    paid = simulate(schedule, [plan]).rounds["energy_tx_j"].sum()
    assert paid == pytest.approx(5 * plan.node_energy_j().sum(), rel=1e-12)
    assert tx[0] < 0.01 * paid


def test_full_buffer_drops_and_death_with_data_in_flight_conserve_bits():
    config = load_config(
        PAPER,
        [
            "traffic={model: poisson, rate_hz: 0.5, packet_bits: 8000, buffer_bits: 1.2e7}",
            *AFFINE_RADIO,  # drawing power in every state
            "battery.capacity_j=4.0",
            "simulation.arq=false",
            "simulation.missions=6",
        ],
    )
    plan = plan_scheme(build(config), "straight")
    r = simulate(config, [plan]).rounds
    assert r["bits_dropped"].sum() > 0 and not r["alive"].all()
    flow = r["bits_generated"] - r["bits_dropped"] - r["bits_delivered"] - r["bits_lost"]
    change = r["backlog_bits"] - r.groupby("node")["backlog_bits"].shift(fill_value=0.0)
    np.testing.assert_allclose(flow, change, atol=1e-3)


def test_fifo_departures_by_hand():
    # packets end at 3, 5, 9 bits; blocks take 4, 4, 4 bits at t = 1, 2, 3; block 2 lost
    count, dep, lost, head_lost = fifo_departures(
        np.array([3.0, 5.0, 9.0]),
        0.0,
        np.array([4.0, 4.0, 4.0]),
        np.array([4.0, 0.0, 4.0]),
        np.array([1.0, 2.0, 3.0]),
    )
    assert count == 3
    np.testing.assert_array_equal(dep, [1.0, 2.0, 3.0])
    np.testing.assert_array_equal(lost, [False, True, True])  # bits 4..8 lost: packets 2, 3
    # a partly sent head packet keeps its loss for the next burst
    count, dep, lost, head_lost = fifo_departures(
        np.array([10.0]), 0.0, np.array([4.0]), np.array([0.0]), np.array([1.0])
    )
    assert count == 0 and head_lost
    count, _, lost, _ = fifo_departures(
        np.array([6.0]), 4.0, np.array([4.0]), np.array([4.0]), np.array([2.0]), head_lost
    )
    assert count == 1 and lost[0]


def test_log_histogram_quantiles():
    rng = np.random.default_rng(1)
    values = rng.exponential(100.0, 100_000)
    h = LogHistogram()
    for chunk in np.array_split(values, 7):
        h.add(chunk)
    assert h.count == len(values) and h.mean == pytest.approx(values.mean(), rel=1e-12)
    assert h.max == values.max()
    for q in (0.5, 0.95, 0.99):
        assert h.quantile(q) == pytest.approx(np.quantile(values, q), rel=2.4e-3)


def test_design_targets():
    base = load_config(PAPER)
    sc = build(base)
    np.testing.assert_array_equal(sc.data_bits, 1.0e7)  # the paper's S_k by default
    eps = base.link.outage_target
    mean = build(load_config(PAPER, ["traffic.arq_margin=mean"]))
    np.testing.assert_allclose(mean.data_bits, 1.0e7 / (1 - eps))
    # quantile: (1 - eps) C - z sqrt(eps (1 - eps) C c_max) = S, solved for C
    q = build(load_config(PAPER, ["traffic.arq_margin=quantile", "traffic.arq_quantile=0.99"]))
    c_max = sc.bandwidth_hz * sc.slot_s / sc.blocks_per_slot * sc.overhead_rates()
    z = stats.norm.ppf(0.99)
    c = q.data_bits
    np.testing.assert_allclose(
        (1 - eps) * c - z * np.sqrt(eps * (1 - eps) * c * c_max), 1.0e7, rtol=1e-12
    )
    # no ARQ: no margin
    off = load_config(PAPER, ["traffic.arq_margin=quantile", "simulation.arq=false"])
    np.testing.assert_array_equal(build(off).data_bits, 1.0e7)
    # Poisson: the mean or a quantile of the packets per period
    lam = 0.25
    poisson = f"traffic={{model: poisson, rate_hz: {lam}, packet_bits: 8000, design: mean}}"
    np.testing.assert_allclose(build(load_config(PAPER, [poisson])).data_bits, lam * 3600 * 8000)
    quant = load_config(PAPER, [poisson.replace("mean}", "quantile, design_quantile: 0.9}")])
    n = stats.poisson.ppf(0.9, lam * 3600)
    np.testing.assert_allclose(design_bits(quant, build(quant)), n * 8000)
    assert poisson_quantile(0.9, 900.0) == stats.poisson.ppf(0.9, 900.0)


def test_lifetime_load_config_sweeps_a_tenth_half_and_full_load():
    config = load_config("configs/lifetime_load.yaml")
    full = 10.0e6 / (config.simulation.period_s * config.traffic.packet_bits)
    rates = np.array(config.sweep.axes["traffic.rate_hz"])
    np.testing.assert_allclose(rates / full, [0.1, 0.5, 1.0], rtol=1e-12)
    assert config.simulation.transmit == "backlog" and config.traffic.model == "poisson"
