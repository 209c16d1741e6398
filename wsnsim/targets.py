"""Data targets for the planner from the traffic model: what (P2) designs each node to send.

Pure functions of the config (no SimPy, no cvxpy). `traffic.design` picks the
per-period amount: sensors.data_bits as given, the mean generated per period, or
a quantile of it; with ARQ, `traffic.arq_margin` adds room for outages so that
the queue stays stable:

- `mean`: S / (1 - eps). A block gets through with probability 1 - eps, so one
  mission delivers S on average: zero drift, the queue is only null-recurrent
  (its backlog wanders like a random walk, about sqrt(missions) blocks).
- `quantile`: the least C with P(delivered >= S) >= q under the normal
  approximation to the block outages. A mission of blocks carrying c_j bits
  (sum c_j = C) delivers D = sum c_j 1[no outage], E D = (1 - eps) C and
  Var D = eps (1 - eps) sum c_j^2 <= eps (1 - eps) C c_max, with c_max the most a
  block can carry (from directly above, B delta_t / L R_k(d = H)). Then
  (1 - eps) C - z sqrt(eps (1 - eps) C c_max) = S, a quadratic in sqrt(C).
  The drift is negative and the backlog stays bounded.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np
from scipy.special import ndtri, pdtr

if TYPE_CHECKING:  # for the annotations only: the config's own checks use this module
    from wsnsim.config import Config
    from wsnsim.scenario import Scenario

__all__ = [
    "design_bits",
    "mission_packets",
    "per_period_bits",
    "poisson_quantile",
    "target_bits",
]


def poisson_quantile(q: float, mean: float) -> int:
    """Least n with P(N <= n) >= q for N ~ Poisson(mean), by bisection (O(log mean) steps,
    so a huge mean costs no memory)."""
    sd = math.sqrt(mean)
    lo, hi = max(0, int(mean - 10 * sd - 10)), int(mean + 10 * sd + 19)
    while lo < hi:
        mid = (lo + hi) // 2
        if pdtr(mid, mean) >= q:
            hi = mid
        else:
            lo = mid + 1
    return lo


def mission_packets(config: Config, tail: float = 1e-9) -> np.ndarray:
    """Packets each node generates in one period (the most, but for probability `tail` for
    Poisson traffic), (K,): fixed traffic cuts what its buffer admits of sensors.data_bits
    into traffic.packet_bits; Poisson traffic draws every packet, admitted or not."""
    t = config.traffic
    if t.model == "fixed":
        data = config.per_node("data_bits")
        if t.buffer_bits is not None:
            data = np.minimum(data, t.buffer_bits)
        return np.ceil(data / t.packet_bits)
    mean = t.rate_hz * config.simulation.period_s
    return np.full(config.sensors.count, float(poisson_quantile(1.0 - tail, mean)))


def per_period_bits(config: Config) -> np.ndarray:
    """The per-period amount `traffic.design` asks for, bits, (K,)."""
    t = config.traffic
    data = config.per_node("data_bits")
    if t.design == "data_bits" or t.model == "fixed":
        return data
    mean = t.rate_hz * config.simulation.period_s
    packets = mean if t.design == "mean" else poisson_quantile(t.design_quantile, mean)
    return np.full(config.sensors.count, packets * t.packet_bits)


def design_bits(config: Config, scenario: Scenario) -> np.ndarray:
    """The S_k the planner designs for, bits, (K,): the per-period amount with the ARQ margin.

    `scenario` gives the largest bits a block can carry per node (its overhead rate).
    Without ARQ no margin applies: an outage loses its bits whatever is planned.
    """
    return target_bits(config, scenario.overhead_rates())


def target_bits(config: Config, peak_rate_bps_hz: np.ndarray) -> np.ndarray:
    """`design_bits` from each node's overhead rate R_k(d = H) (bps/Hz, (K,)), bits, (K,)."""
    base = per_period_bits(config)
    t, eps = config.traffic, config.link.outage_target
    if not config.simulation.arq or t.arq_margin == "none":
        return base
    if t.arq_margin == "mean":
        return base / (1.0 - eps)
    mission = config.mission
    block_max = (
        config.link.bandwidth_hz * mission.slot_s / mission.blocks_per_slot * peak_rate_bps_hz
    )
    a = float(ndtri(t.arq_quantile)) * np.sqrt(eps * (1.0 - eps) * block_max)
    root = (a + np.sqrt(a * a + 4.0 * (1.0 - eps) * base)) / (2.0 * (1.0 - eps))
    return root * root
