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
from wsnsim.simulation import simulate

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


class _Reference:
    """The reference's state, node by node: batteries, buffers and the round tallies."""

    def __init__(self, config, plan) -> None:
        sc = self.sc = build(config)
        radio = config.radio.values()
        self.config, self.plan, self.sim = config, plan, config.simulation
        self.battery = make_battery(**config.battery.model_dump())
        self.law = fading_law(self.sim.fading or config.link.fading)
        self.k_nodes, self.dt = sc.n_nodes, sc.slot_s
        self.tau = self.dt / sc.blocks_per_slot
        self.p_tx = sc.tx_power_w / radio["pa_efficiency"] + radio["tx_circuit_power_w"]
        self.p_idle, self.p_wake = radio["idle_power_w"], radio["wakeup_power_w"]
        self.w = radio["wakeup_s"]
        self.p_sleep = radio["sleep_power_w"] + radio["wakeup_receiver_power_w"]
        seeds = np.random.SeedSequence(config.seed, spawn_key=(1,)).spawn(self.k_nodes + 1)
        self.fading_rngs = [np.random.default_rng(s) for s in seeds[: self.k_nodes]]
        self.traffic_rng = np.random.default_rng(seeds[-1])
        traffic = config.traffic
        self.cap = math.inf if traffic.buffer_bits is None else traffic.buffer_bits
        self.layout = _block_layout(np.asarray(plan.blocks))
        self.state = [self.battery.initial() for _ in range(self.k_nodes)]
        self.t_last = [0.0] * self.k_nodes
        self.alive = [True] * self.k_nodes
        self.death = np.full(self.k_nodes, math.inf)
        self.buffer = [0.0] * self.k_nodes
        columns = ROUND_TALLIES + ROUND_SNAPSHOTS
        self.out = {c: np.zeros((self.sim.missions, self.k_nodes)) for c in columns}
        self.gain = np.array(
            [
                [
                    sc.ref_gain / (sc.altitude_m**2 + np.sum((q - w_k) ** 2))
                    for q in plan.trajectory_m
                ]
                for w_k in sc.nodes_m
            ]
        )  # alpha = 2

    def run(self, k: int, n: int, power: float, duration: float, name: str) -> bool:
        """Draw `power` for `duration` from `t_last`; False if the battery empties first."""
        battery, state, out = self.battery, self.state, self.out
        duration = max(duration, 0.0)  # clock rounding
        if power > 0 and (tte := battery.time_to_empty_s(state[k], power)) < duration:
            state[k] = battery.drain(state[k], power, tte)
            out[f"energy_{name}_j"][n, k] += power * tte
            self.alive[k], self.death[k] = False, self.t_last[k] + tte
            out["bits_lost"][n, k] += self.buffer[k]
            self.buffer[k] = 0.0
            return False
        state[k] = battery.drain(state[k], power, duration)
        out[f"energy_{name}_j"][n, k] += power * duration
        self.t_last[k] += duration
        return True

    def snapshot(self, n: int) -> None:
        """The end of round n: buffers, batteries, who lives."""
        for k in range(self.k_nodes):
            self.out["backlog_bits"][n, k] = self.buffer[k]
            self.out["battery_j"][n, k] = self.battery.remaining_j(self.state[k])
            self.out["battery_reported_j"][n, k] = reported_energy_j(self.battery, self.state[k])
            self.out["alive"][n, k] = self.alive[k]

    def arrive(self, n: int, k: int, packets) -> None:
        """Round n's data into node k's buffer (tail drop)."""
        traffic, out = self.config.traffic, self.out
        if traffic.model == "fixed":
            new = self.sc.data_bits[k]
            admitted = min(new, self.cap - self.buffer[k])
        else:
            new = packets[k] * traffic.packet_bits
            room = (self.cap - self.buffer[k]) / traffic.packet_bits
            admitted = packets[k] if math.isinf(room) else min(packets[k], math.floor(room))
            admitted *= traffic.packet_bits
        self.buffer[k] += admitted
        out["bits_generated"][n, k] += new
        out["bits_dropped"][n, k] += new - admitted
        out["blocks_scheduled"][n, k] += len(self.layout[k])

    def mission(self, n: int, k: int, t0: float) -> None:
        """Node k's blocks of mission n, one at a time, from the round start `t0`."""
        sc, out, buffer, w, tau = self.sc, self.out, self.buffer, self.w, self.tau
        backlog = self.sim.transmit == "backlog"
        gains = self.law.sample(self.fading_rngs[k], len(self.layout[k]))
        previous_slot = None
        resting = False  # backlog mode: asleep for the rest of this burst
        for (m, pos), g in zip(self.layout[k], gains, strict=True):
            start = t0 + w + m * self.dt + pos * tau
            new_burst = previous_slot is None or m > previous_slot + 1
            if backlog and ((resting and not new_burst) or (new_burst and buffer[k] <= 0)):
                resting = True
                previous_slot = m
                continue
            resting = False
            if new_burst:  # wake up
                if not self.run(k, n, self.p_sleep, start - w - self.t_last[k], "sleep"):
                    break
                if not self.run(k, n, self.p_wake, w, "wakeup"):
                    break
            elif not self.run(k, n, self.p_idle, start - self.t_last[k], "idle"):
                break
            if not self.run(k, n, self.p_tx[k], tau, "tx"):
                break
            previous_slot = m
            rate = self.plan.rate_bps_hz[k, m]
            capacity = math.log2(
                1 + g * self.gain[k, m] * sc.tx_power_w[k] / (sc.noise_w * sc.snr_gap)
            )
            send = min(buffer[k], sc.bandwidth_hz * tau * rate)
            out["blocks_sent"][n, k] += 1
            if capacity >= rate:
                out["bits_delivered"][n, k] += send
                buffer[k] -= send
            else:
                out["blocks_outage"][n, k] += 1
                if not self.sim.arq:
                    out["bits_lost"][n, k] += send
                    buffer[k] -= send
            if backlog and buffer[k] <= 1e-6:  # empty: back to sleep after this block
                buffer[k] = 0.0
                resting = True


def reference(config, plan) -> tuple[dict[str, np.ndarray], np.ndarray]:
    """Per-round tallies (rounds x nodes) and death times, one block at a time."""
    r = _Reference(config, plan)
    sim, traffic = config.simulation, config.traffic
    for n in range(sim.missions):
        t0 = n * sim.period_s
        for k in range(r.k_nodes):
            if r.alive[k] and n:
                r.run(k, n - 1, r.p_sleep, t0 - r.t_last[k], "sleep")
        if n:
            r.snapshot(n - 1)
        packets = None
        if traffic.model == "poisson":
            packets = r.traffic_rng.poisson(traffic.rate_hz * sim.period_s, r.k_nodes)
        for k in range(r.k_nodes):
            if r.alive[k]:
                r.arrive(n, k, packets)
                r.mission(n, k, t0)
    end = sim.missions * sim.period_s
    for k in range(r.k_nodes):
        if r.alive[k]:
            r.run(k, sim.missions - 1, r.p_sleep, end - r.t_last[k], "sleep")
    r.snapshot(sim.missions - 1)
    return r.out, r.death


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
