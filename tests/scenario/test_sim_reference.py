"""The event-level simulator against a slow, obviously correct block-by-block reference.

The reference walks every fading block of every node in time order, draining
the battery segment by segment through the battery model's own API, and books
bits block by block. It shares only the conventions (where blocks sit in a
slot, when data arrives, which random stream draws what), not the code.
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

from tests.conftest import AFFINE_RADIO, PAPER_DEFAULTS
from wsnsim.channel import fading_law
from wsnsim.config import load_config
from wsnsim.energy import make_battery, reported_energy_j
from wsnsim.planning import plan_scheme
from wsnsim.results import ROUND_SNAPSHOTS, ROUND_TALLIES
from wsnsim.scenario import build
from wsnsim.world import simulate

PAPER = str(PAPER_DEFAULTS)  # the paper scenario, simulator sections at their defaults


def _block_layout(blocks: np.ndarray) -> list[list[tuple[int, int]]]:
    """Per node, its blocks in time order as (slot, index on the slot's block grid)."""
    k_nodes, m_slots = blocks.shape
    run_start = [[None] * m_slots for _ in range(k_nodes)]
    for k in range(k_nodes):
        for m in range(m_slots):
            if blocks[k, m] > 0:
                run_start[k][m] = m if m == 0 or blocks[k, m - 1] == 0 else run_start[k][m - 1]
    layout = [[] for _ in range(k_nodes)]
    for m in range(m_slots):
        nodes = sorted((run_start[k][m], k) for k in range(k_nodes) if blocks[k, m] > 0)
        pos = 0
        for _, k in nodes:
            for _ in range(blocks[k, m]):
                layout[k].append((m, pos))
                pos += 1
    return layout


def reference(config, plan) -> tuple[dict[str, np.ndarray], np.ndarray]:
    """Per-round tallies (rounds x nodes) and death times, one block at a time."""
    sc = build(config)
    radio = config.radio.values()
    sim = config.simulation
    battery = make_battery(**config.battery.model_dump())
    law = fading_law(sim.fading or config.link.fading)
    k_nodes, L, dt = sc.n_nodes, sc.blocks_per_slot, sc.slot_s
    tau = dt / L
    p_tx = sc.tx_power_w / radio["pa_efficiency"] + radio["tx_circuit_power_w"]
    p_idle, p_wake, w = radio["idle_power_w"], radio["wakeup_power_w"], radio["wakeup_s"]
    p_sleep = radio["sleep_power_w"] + radio["wakeup_receiver_power_w"]
    seeds = np.random.SeedSequence(config.seed, spawn_key=(1,)).spawn(k_nodes + 1)
    fading_rngs = [np.random.default_rng(s) for s in seeds[:k_nodes]]
    traffic_rng = np.random.default_rng(seeds[-1])
    traffic = config.traffic
    backlog = sim.transmit == "backlog"
    cap = math.inf if traffic.buffer_bits is None else traffic.buffer_bits
    layout = _block_layout(np.asarray(plan.blocks))

    state = [battery.initial() for _ in range(k_nodes)]
    t_last = [0.0] * k_nodes
    alive = [True] * k_nodes
    death = np.full(k_nodes, math.inf)
    buffer = [0.0] * k_nodes
    columns = ROUND_TALLIES + ROUND_SNAPSHOTS
    out = {c: np.zeros((sim.missions, k_nodes)) for c in columns}

    def run(k: int, n: int, power: float, duration: float, name: str) -> bool:
        """Draw `power` for `duration` from `t_last`; False if the battery empties first."""
        duration = max(duration, 0.0)  # clock rounding
        if power > 0 and (tte := battery.time_to_empty_s(state[k], power)) < duration:
            state[k] = battery.drain(state[k], power, tte)
            out[f"energy_{name}_j"][n, k] += power * tte
            alive[k], death[k] = False, t_last[k] + tte
            out["bits_lost"][n, k] += buffer[k]
            buffer[k] = 0.0
            return False
        state[k] = battery.drain(state[k], power, duration)
        out[f"energy_{name}_j"][n, k] += power * duration
        t_last[k] += duration
        return True

    gain = np.array(
        [
            [sc.ref_gain / (sc.altitude_m**2 + np.sum((q - w_k) ** 2)) for q in plan.trajectory_m]
            for w_k in sc.nodes_m
        ]
    )  # alpha = 2
    for n in range(sim.missions):
        t0 = n * sim.period_s
        for k in range(k_nodes):
            if alive[k] and n:
                run(k, n - 1, p_sleep, t0 - t_last[k], "sleep")
        if n:
            for k in range(k_nodes):
                out["backlog_bits"][n - 1, k] = buffer[k]
                out["battery_j"][n - 1, k] = battery.remaining_j(state[k])
                out["battery_reported_j"][n - 1, k] = reported_energy_j(battery, state[k])
                out["alive"][n - 1, k] = alive[k]
        if traffic.model == "poisson":
            packets = traffic_rng.poisson(traffic.rate_hz * sim.period_s, k_nodes)
        for k in range(k_nodes):
            if not alive[k]:
                continue
            if traffic.model == "fixed":
                new = sc.data_bits[k]
                admitted = min(new, cap - buffer[k])
            else:
                new = packets[k] * traffic.packet_bits
                room = (cap - buffer[k]) / traffic.packet_bits
                admitted = packets[k] if math.isinf(room) else min(packets[k], math.floor(room))
                admitted *= traffic.packet_bits
            buffer[k] += admitted
            out["bits_generated"][n, k] += new
            out["bits_dropped"][n, k] += new - admitted
            out["blocks_scheduled"][n, k] += len(layout[k])
            gains = law.sample(fading_rngs[k], len(layout[k]))
            previous_slot = None
            resting = False  # backlog mode: asleep for the rest of this burst
            for (m, pos), g in zip(layout[k], gains, strict=True):
                start = t0 + w + m * dt + pos * tau
                new_burst = previous_slot is None or m > previous_slot + 1
                if backlog and ((resting and not new_burst) or (new_burst and buffer[k] <= 0)):
                    resting = True
                    previous_slot = m
                    continue
                resting = False
                if new_burst:  # wake up
                    if not run(k, n, p_sleep, start - w - t_last[k], "sleep"):
                        break
                    if not run(k, n, p_wake, w, "wakeup"):
                        break
                elif not run(k, n, p_idle, start - t_last[k], "idle"):
                    break
                if not run(k, n, p_tx[k], tau, "tx"):
                    break
                previous_slot = m
                rate = plan.rate_bps_hz[k, m]
                capacity = math.log2(
                    1 + g * gain[k, m] * sc.tx_power_w[k] / (sc.noise_w * sc.snr_gap)
                )
                send = min(buffer[k], sc.bandwidth_hz * tau * rate)
                out["blocks_sent"][n, k] += 1
                if capacity >= rate:
                    out["bits_delivered"][n, k] += send
                    buffer[k] -= send
                else:
                    out["blocks_outage"][n, k] += 1
                    if not sim.arq:
                        out["bits_lost"][n, k] += send
                        buffer[k] -= send
                if backlog and buffer[k] <= 1e-6:  # empty: back to sleep after this block
                    buffer[k] = 0.0
                    resting = True
    end = sim.missions * sim.period_s
    for k in range(k_nodes):
        if alive[k]:
            run(k, sim.missions - 1, p_sleep, end - t_last[k], "sleep")
        out["backlog_bits"][-1, k] = buffer[k]
        out["battery_j"][-1, k] = battery.remaining_j(state[k])
        out["battery_reported_j"][-1, k] = reported_energy_j(battery, state[k])
        out["alive"][-1, k] = alive[k]
    return out, death


CASES = {
    "paper": [],
    "realistic-dying-noarq-poisson": [
        *AFFINE_RADIO,
        "radio.sleep_power_w=0.004",
        "battery.capacity_j=7.0",
        "simulation.arq=false",
        "simulation.period_s=400",
        "traffic.model=poisson",
        "traffic.rate_hz=4.0",
        "traffic.packet_bits=8000",
        "traffic.buffer_bits=1.2e7",
    ],
    "kibam-mismatch": [
        *AFFINE_RADIO,
        "battery.kind=kibam",
        "battery.capacity_j=9.0",
        "simulation.fading.model=rayleigh",
        "simulation.period_s=600",
    ],
    "peukert-nakagami": [
        *AFFINE_RADIO,
        "battery.kind=peukert",
        "battery.capacity_j=12.0",
        "simulation.fading={model: nakagami, m: 2.0}",
        "traffic.buffer_bits=1.5e7",
    ],
}


@pytest.fixture(scope="module")
def paper_plans():
    sc = build(load_config(PAPER))
    return {s: plan_scheme(sc, s) for s in ("straight", "static")}


BACKLOG_CASES = {  # loads the buffers empty in: each node's buffer runs dry in some bursts
    "poisson-light-arq": [
        *AFFINE_RADIO,
        "traffic={model: poisson, rate_hz: 0.1, packet_bits: 8000}",
    ],
    "poisson-noarq-dying": [
        *AFFINE_RADIO,
        "radio.sleep_power_w=0.004",
        "battery.capacity_j=5.0",
        "simulation.arq=false",
        "simulation.period_s=400",
        "traffic={model: poisson, rate_hz: 2.0, packet_bits: 8000}",
    ],
    "fixed-kibam-rayleigh": [
        *AFFINE_RADIO,
        "battery.kind=kibam",
        "battery.capacity_j=3.0",
        "sensors.data_bits=4.0e6",
        "simulation.fading.model=rayleigh",
        "simulation.period_s=600",
    ],
}
ALL_CASES = {
    **{f"{c}-schedule": [*v, "simulation.transmit=schedule"] for c, v in CASES.items()},
    **{f"{c}-backlog": [*v, "simulation.transmit=backlog"] for c, v in CASES.items()},
    **{f"{c}-backlog": [*v, "simulation.transmit=backlog"] for c, v in BACKLOG_CASES.items()},
}


@pytest.mark.parametrize("case", ALL_CASES)
@pytest.mark.parametrize("scheme", ["straight", "static"])
def test_simulator_equals_block_by_block_reference(case, scheme, paper_plans):
    config = load_config(PAPER, [*ALL_CASES[case], "simulation.missions=4"])
    plan = paper_plans[scheme]
    got = simulate(config, [plan])
    want, death = reference(config, plan)
    rounds = got.rounds
    for column, values in want.items():
        table = rounds.pivot(index="round", columns="node", values=column).to_numpy(float)
        np.testing.assert_allclose(table, values, rtol=1e-9, atol=1e-6, err_msg=column)
    life = got.lifetime.iloc[0]
    deaths = np.sort(death)
    for metric, t in (("fnd", deaths[0]), ("lnd", deaths[-1])):
        if math.isinf(t):
            assert pd.isna(life[f"{metric}_s"])
        else:
            assert life[f"{metric}_s"] == pytest.approx(t, rel=1e-12)
    if not case.startswith(("paper", "poisson-light")):
        assert not rounds["alive"].all()  # the case exercises deaths
    if case in {f"{c}-backlog" for c in BACKLOG_CASES}:  # and idle buffers
        assert (rounds["blocks_sent"] < rounds["blocks_scheduled"]).any()
