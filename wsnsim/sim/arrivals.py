"""Data generation into the nodes' buffers, once per round.

The data a node senses during a period is handed to its radio buffer at the
start of the next mission (at time 0 for the first): the paper's fixed S_k
bits, or a Poisson number of packets. Whatever does not fit the buffer is
dropped (tail drop: the latest packets of the period); what a mission does not
collect waits for the next. No data arrives while a mission is under way.

For the delay statistics each packet also has a generation time in the period
before its hand-over: fixed traffic is sensed at a constant rate (S_k bits
spread evenly over the period, cut into packets of `packet_bits`, the last one
shorter), Poisson packets at uniform order statistics of the period (drawn from
their own stream, so the counts are those of a run without delays).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

__all__ = ["Arrivals", "TrafficSource"]


@dataclass(frozen=True)
class Arrivals:
    """One round's new data per node, (K,) bits each, and the admitted packets."""

    generated: np.ndarray
    admitted: np.ndarray
    dropped: np.ndarray
    # per node: (end of each admitted packet, bits from the batch start; its generation time, s)
    packets: list[tuple[np.ndarray, np.ndarray]] | None = None


@dataclass(frozen=True)
class TrafficSource:
    """Per-round arrivals: fixed bits (`packets_per_round is None`) or Poisson packets."""

    data_bits: np.ndarray  # (K,) fixed bits per round, or the packet size (broadcast)
    # Poisson mean lambda * period_s, one for all or (K,) one per node; None: fixed traffic
    packets_per_round: float | np.ndarray | None
    buffer_bits: float  # capacity of each node's buffer (inf: unbounded)
    packet_bits: float = 8000.0  # packet size (fixed traffic: for the delay statistics only)
    period_s: float = 3600.0

    def arrive(
        self,
        rng: np.random.Generator,
        backlog_bits: np.ndarray,
        start_s: float = 0.0,
        times_rng: np.random.Generator | None = None,
    ) -> Arrivals:
        """New data for buffers holding `backlog_bits` (K,), handed over at `start_s`.

        Draws from `rng` only if Poisson. With `times_rng` the admitted packets and
        their generation times (in [start_s - period_s, start_s)) come too.
        """
        free = self.buffer_bits - backlog_bits
        t0 = start_s - self.period_s
        packets = None
        if self.packets_per_round is None:
            generated = self.data_bits.copy()
            admitted = np.minimum(generated, free)
            if times_rng is not None:
                packets = [
                    self._fixed_packets(s, a, t0)
                    for s, a in zip(generated.tolist(), admitted.tolist(), strict=True)
                ]
        else:
            counts = rng.poisson(self.packets_per_round, len(backlog_bits))
            generated = counts * self.data_bits
            kept = np.minimum(counts, np.floor(free / self.data_bits)).astype(np.int64)
            admitted = kept * self.data_bits
            if times_rng is not None:
                packets = []
                for n, a, size in zip(counts.tolist(), kept.tolist(), self.data_bits, strict=False):
                    times = np.sort(times_rng.random(n))[:a] * self.period_s + t0
                    packets.append((np.arange(1, a + 1) * size, times))
        return Arrivals(generated, admitted, generated - admitted, packets)

    def _fixed_packets(
        self, generated: float, admitted: float, t0: float
    ) -> tuple[np.ndarray, np.ndarray]:
        """S bits sensed evenly over the period, cut into packets; the first `admitted` kept."""
        ends, offsets = _packet_grid(self.packet_bits, self.period_s, generated, admitted)
        return ends, t0 + offsets


@functools.lru_cache(maxsize=256)
def _packet_grid(
    packet_bits: float, period_s: float, generated: float, admitted: float
) -> tuple[np.ndarray, np.ndarray]:
    """Packet ends (bits) and generation times after the period start (s) of fixed traffic:
    the same every round with the same load, so made once (read only: never written to)."""
    n = math.ceil(admitted / packet_bits - 1e-9) if admitted > 0 else 0
    ends = np.minimum(np.arange(1, n + 1) * packet_bits, admitted)
    offsets = period_s * ends / generated
    ends.flags.writeable = offsets.flags.writeable = False
    return ends, offsets
