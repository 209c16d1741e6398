"""A node's buffer: the bits it holds, the FIFO of its packets, their delays and the age
of information (`wsnsim.sim.delay` for the curves). No radio, no battery here."""

from __future__ import annotations

import math

import numpy as np

from wsnsim.sim.bursts import Burst
from wsnsim.sim.delay import REBASE_BITS, LogHistogram, LosslessFifo, fifo_departures
from wsnsim.sim.link import block_flow

__all__ = ["AOI_KEYS", "Queue"]

AOI_KEYS = ("aoi_s", "peak_aoi_s")  # per round: age after the collection, and just before it


class Queue:
    """One node's buffer (bits) and, with `track_delay`, its packets' delays (s).

    With ARQ no bit is lost, so the FIFO's curves are matched in bulk (`LosslessFifo`);
    without ARQ packet by packet at each burst (a packet that lost a bit is lost).
    """

    def __init__(self, arq: bool, track_delay: bool) -> None:
        self.arq, self.track_delay = arq, track_delay
        self.buffer_bits = 0.0
        self.round = -1  # the round in progress (rounds are booked from 0)
        self.delays = LogHistogram()  # delay of every delivered packet, s
        self.fifo = LosslessFifo(self.delays) if track_delay and arq else None
        self.aoi = dict.fromkeys(AOI_KEYS, math.nan)  # this round's (without ARQ)
        # without ARQ, the FIFO of packets: end of each, bits from `_base`; generation time, s
        self._base = 0.0  # bits taken from the buffer since the positions were last rebased
        self._end = np.zeros(0)
        self._gen = np.zeros(0)
        self._head_lost = False  # the head packet, partly sent, lost bits on the way
        self._fresh_gen_s = -math.inf  # generation time of the newest packet delivered

    def arrive(
        self, admitted_bits: float, packets: tuple[np.ndarray, np.ndarray] | None = None
    ) -> None:
        """A new round's data (and its packets: ends from the batch start, bits; generation
        times, s) joins the buffer."""
        self.round += 1
        if self.fifo is not None and packets is not None:
            self.fifo.arrive(packets[0], packets[1], self.buffer_bits)
        elif self.track_delay and packets is not None and len(packets[0]):
            ends = (self._base + self.buffer_bits) + packets[0]
            if len(self._end):
                self._end = np.concatenate([self._end, ends])
                self._gen = np.concatenate([self._gen, packets[1]])
            else:  # the arrays are never written in place, so they may be shared
                self._end, self._gen = ends, packets[1]
        self.buffer_bits += admitted_bits

    def depart(
        self, burst: Burst, success: np.ndarray, held_bits: float, t_wake_s: float, taken: float
    ) -> None:
        """The burst woken at `t_wake_s` (s) with `held_bits` buffered took `taken` bits in
        its first `len(success)` blocks (`success`: not in outage)."""
        if self.fifo is not None:
            if taken > 0.0:
                self._depart_lossless(self.fifo, burst, success, held_bits, t_wake_s, taken)
        elif self.track_delay and len(self._end):
            self._depart(burst, success, held_bits, t_wake_s, taken)
        self.buffer_bits -= taken

    def clear(self) -> float:
        """Empty the buffer (the node died); returns the bits it held."""
        lost, self.buffer_bits = self.buffer_bits, 0.0
        self._end, self._gen = np.zeros(0), np.zeros(0)
        if self.fifo is not None:
            self.fifo.clear()
        return lost

    def _depart_lossless(
        self,
        fifo: LosslessFifo,
        burst: Burst,
        success: np.ndarray,
        held_bits: float,
        t_wake_s: float,
        taken: float,
    ) -> None:
        """The burst's departure curve (ARQ): cumulative carried bits, capped by the buffer."""
        done = len(success)
        cum = np.cumsum(burst.block_bits[:done] * success)
        if cum[-1] > held_bits:
            cum = np.minimum(cum, held_bits)
        fifo.depart(cum, burst.block_end_s[:done], t_wake_s, self.round, taken)

    def _depart(
        self, burst: Burst, success: np.ndarray, held_bits: float, t_wake_s: float, taken: float
    ) -> None:
        """Without ARQ: delays of the packets the burst's blocks completed, and the age of
        information, burst by burst."""
        done = len(success)
        removed, delivered = block_flow(success, burst.block_bits[:done], held_bits, False)
        count, dep, lost, self._head_lost = fifo_departures(
            self._end,
            self._base,
            removed,
            delivered,
            t_wake_s + burst.block_end_s[:done],
            self._head_lost,
        )
        if count:
            gen = self._gen[:count]
            if lost.any():
                gen, dep = gen[~lost], dep[~lost]
            if len(gen):
                self.delays.add(dep - gen)
                aoi = self.aoi
                if math.isnan(aoi["peak_aoi_s"]) and self._fresh_gen_s > -math.inf:
                    aoi["peak_aoi_s"] = float(dep[0]) - self._fresh_gen_s
                self._fresh_gen_s = float(gen[-1])
                aoi["aoi_s"] = float(dep[-1]) - self._fresh_gen_s
            self._end, self._gen = self._end[count:], self._gen[count:]
        self._base += taken
        if self._base > REBASE_BITS:  # keep positions small enough for BIT_TOL
            self._end, self._base = self._end - self._base, 0.0
