"""The bulk FIFO (wsnsim.sim.delay.LosslessFifo) against a packet-by-packet oracle, and
delay tracking leaving the simulated energy and bits alone."""

from __future__ import annotations

import math

import numpy as np
import pytest

from tests.conftest import PAPER_DEFAULTS
from wsnsim.config import load_config
from wsnsim.planning import plan_scheme
from wsnsim.scenario import build
from wsnsim.sim import delay
from wsnsim.sim.delay import LogHistogram, LosslessFifo
from wsnsim.simulation import simulate


def _scenario(seed: int):
    """Random rounds of packet batches and bursts on a lossless (ARQ) buffer: per round
    (arrival batch: sizes, generation times; bursts: bits carried per block, block ends)."""
    rng = np.random.default_rng(seed)
    rounds = []
    for r in range(rng.integers(3, 12)):
        n = int(rng.integers(0, 30))
        sizes = rng.choice([800.0, 1000.0, 2500.0], n)
        gens = np.sort(rng.random(n)) * 100.0 + 1000.0 * r
        bursts = []
        t = 1000.0 * r + 200.0
        for _ in range(rng.integers(0, 4)):
            blocks = int(rng.integers(1, 25))
            carried = rng.choice([0.0, 700.0, 1300.0], blocks)  # 0: a block in outage
            block_end = 0.5 + np.arange(blocks) * 0.25 + rng.random() * 0.1
            bursts.append((t, carried, block_end))
            t += 50.0
        rounds.append((sizes, gens, bursts))
    return rounds


def _oracle(rounds):
    """Packet by packet, in plain Python: a packet leaves with the first block after which
    all its bits have left. Per round, the age right after the collection (its last
    delivery less that packet's generation) and the peak age (the round's first delivery
    less the newest generation delivered by an earlier burst, as the UAV sees it)."""
    queue: list[list[float]] = []  # [bits left, generation time]
    delays, aoi, peak = [], {}, {}
    held, fresh = 0.0, -math.inf
    for r, (sizes, gens, bursts) in enumerate(rounds):
        for size, gen in zip(sizes.tolist(), gens.tolist(), strict=True):
            queue.append([size, gen])
            held += size
        for wake, carried, block_end in bursts:
            budget, seen = held, fresh  # seen: newest generation delivered before the burst
            for bits, end in zip(carried.tolist(), block_end.tolist(), strict=True):
                bits = min(bits, budget)
                budget -= bits
                while bits > 0 and queue:
                    take = min(bits, queue[0][0])
                    queue[0][0] -= take
                    bits -= take
                    if queue[0][0] <= 1e-9:
                        gen = queue.pop(0)[1]
                        delays.append(wake + end - gen)
                        if r not in peak and seen > -math.inf:
                            peak[r] = wake + end - seen
                        fresh = gen
                        aoi[r] = wake + end - gen
            held = budget
    return np.array(delays), aoi, peak


def _fly(rounds):
    fifo = LosslessFifo(LogHistogram())
    held = 0.0
    for r, (sizes, gens, bursts) in enumerate(rounds):
        fifo.arrive(np.cumsum(sizes), gens, held)
        held += float(sizes.sum())
        for wake, carried, block_end in bursts:
            taken = np.minimum(np.cumsum(carried), held)
            if taken[-1] > 0:
                fifo.depart(taken, block_end, wake, r, float(taken[-1]))
                held -= float(taken[-1])
    fifo.resolve()
    aoi = {int(k): v for ks, vs in fifo.aoi for k, v in zip(ks, vs, strict=True)}
    peak = {int(k): v for ks, vs in fifo.peak for k, v in zip(ks, vs, strict=True)}
    return fifo.histogram, aoi, peak


@pytest.mark.parametrize("window", [1 << 13, 7, 1])  # one resolution, or many in the run
@pytest.mark.parametrize("seed", range(12))
def test_bulk_fifo_equals_the_packet_by_packet_oracle(seed, window, monkeypatch):
    monkeypatch.setattr(delay, "RESOLVE_BLOCKS", window)
    rounds = _scenario(seed)
    want, want_aoi, want_peak = _oracle(rounds)
    got, aoi, peak = _fly(rounds)
    assert got.count == len(want)
    if len(want):
        assert got.sum == pytest.approx(want.sum(), rel=1e-12)
        assert (got.min, got.max) == (want.min(), want.max())
    assert aoi.keys() == want_aoi.keys() and peak.keys() == want_peak.keys()
    for r in want_aoi:
        assert aoi[r] == pytest.approx(want_aoi[r], rel=1e-12)
    for r in want_peak:
        assert peak[r] == pytest.approx(want_peak[r], rel=1e-12)


@pytest.mark.parametrize(
    "traffic",
    [
        ["traffic={model: poisson, rate_hz: 2.0, packet_bits: 8000, buffer_bits: 3.0e6}"],
        ["traffic.buffer_bits=4.0e6"],
    ],
)
def test_tracking_delays_changes_no_energy_or_bits(traffic):
    # before: with delays on, the buffer followed another sum of the same bits, and by
    # rounding a packet could be admitted or dropped differently
    base = [*traffic, "simulation.transmit=backlog", "simulation.missions=12"]
    on = load_config(str(PAPER_DEFAULTS), [*base, "simulation.delay=true"])
    plan = plan_scheme(build(on), "straight")
    with_delay = simulate(on, [plan]).rounds
    off = load_config(str(PAPER_DEFAULTS), [*base, "simulation.delay=false"])
    without = simulate(off, [plan]).rounds
    columns = [c for c in without.columns if "aoi" not in c]
    assert with_delay["bits_delivered"].sum() > 0
    assert with_delay[columns].equals(without[columns])
