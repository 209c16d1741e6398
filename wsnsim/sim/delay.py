"""Packet delay from the arrival and departure curves of a FIFO buffer, and its statistics.

A node's buffer is one FIFO line of bits. Packet i occupies the bits up to the
absolute position ``end_bits[i]`` (bits ever admitted before it and with it);
the departure curve of a burst is the position reached after each block. A
packet leaves when its last bit does, so its departure is the first block whose
cumulative position reaches its end: one `searchsorted` per burst, no Python
object per packet. Without ARQ a block in outage loses the bits it takes; a
packet that lost any bit is lost, not delivered, and has no delay.

Delays are kept in a logarithmic histogram (`LogHistogram`): count, mean, min
and max are exact; quantiles are exact to the bin, a relative error of at most
``10**(1/BINS_PER_DECADE) - 1`` (0.23 %), in memory that does not grow with the
number of packets.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["BINS_PER_DECADE", "LogHistogram", "fifo_departures", "fifo_departures_lossless"]

BINS_PER_DECADE = 1000
LOG10_LOW = -6.0  # the first bin starts at 1 us; shorter delays go into it
DECADES = 17  # up to 1e11 s
BIT_TOL = 1e-6  # positions this close are the same bit


def fifo_departures_lossless(
    end_bits: np.ndarray, position_bits: np.ndarray
) -> tuple[int, np.ndarray]:
    """The packets a lossless burst (ARQ) completes, in FIFO order, and the block each leaves in.

    end_bits: (n,) increasing absolute position of each queued packet's last bit.
    position_bits: (b,) non-decreasing absolute position of the next bit to leave after
    each block (the departure curve). Returns (count, block index (count,)): a packet
    leaves with the first block whose position reaches its end.
    """
    blocks = len(position_bits)
    count = int(np.searchsorted(end_bits, position_bits[-1] + BIT_TOL, side="right"))
    if blocks < count:  # fewer blocks than packets: count the packets done after each block
        done = np.searchsorted(end_bits[:count], position_bits + BIT_TOL, side="right")
        return count, np.repeat(np.arange(blocks), np.diff(done, prepend=0))
    block = np.searchsorted(position_bits, end_bits[:count] - BIT_TOL, side="left")
    return count, np.minimum(block, blocks - 1)


def fifo_departures(
    end_bits: np.ndarray,
    head_bits: float,
    removed_bits: np.ndarray,
    delivered_bits: np.ndarray,
    time_s: np.ndarray,
    head_lost: bool = False,
) -> tuple[int, np.ndarray, np.ndarray, bool]:
    """The packets one burst completes, in FIFO order.

    end_bits: (n,) increasing absolute position of each queued packet's last bit.
    head_bits: position of the next bit to leave, before the burst. removed_bits,
    delivered_bits, time_s: (b,) per block, bits taken from the buffer, bits that
    arrived, and the time they arrived, s. head_lost: the first queued packet already
    lost bits in an earlier burst. Pass `delivered_bits is removed_bits` for a lossless
    burst (ARQ) to skip the loss bookkeeping.

    Returns (count, departure_s (count,), lost (count,) bool, whether the packet now
    at the head, if partly sent, has lost bits).
    """
    if len(removed_bits) == 0:
        return 0, np.zeros(0), np.zeros(0, bool), head_lost
    cum = head_bits + np.cumsum(removed_bits)
    count = int(np.searchsorted(end_bits, cum[-1] + BIT_TOL, side="right"))
    ends = end_bits[:count]
    block = np.minimum(np.searchsorted(cum, ends - BIT_TOL, side="left"), len(cum) - 1)
    departure = time_s[block]
    lossy = None if delivered_bits is removed_bits else removed_bits - delivered_bits
    if lossy is None or not np.any(lossy > BIT_TOL):
        lost = np.zeros(count, bool)
        if count:
            lost[0] = head_lost
        return count, departure, lost, head_lost and count == 0
    position = np.r_[head_bits, cum]
    lost_bits = np.r_[0.0, np.cumsum(lossy)]
    starts = np.maximum(np.r_[head_bits, ends[:-1]], head_bits)
    lost = np.interp(ends, position, lost_bits) - np.interp(starts, position, lost_bits) > BIT_TOL
    if count:
        lost[0] |= head_lost
    partial_start = max(float(ends[-1]) if count else head_bits, head_bits)
    partial = float(np.interp(cum[-1], position, lost_bits)) - float(
        np.interp(partial_start, position, lost_bits)
    )
    new_head_lost = partial > BIT_TOL or (head_lost and count == 0)
    return count, departure, lost, new_head_lost


class LogHistogram:
    """Counts of positive values (s) in logarithmic bins, with exact count, sum, min, max.

    Values are binned in batches of at least `FLUSH_VALUES` (one pass of a few vector
    operations over many small additions); the statistics are read after a flush.
    """

    FLUSH_VALUES = 1 << 16

    def __init__(self) -> None:
        self.counts = np.zeros(BINS_PER_DECADE * DECADES, np.int64)
        self.count = 0
        self._sum = 0.0
        self._min = math.inf
        self._max = -math.inf
        self._pending: list[np.ndarray] = []
        self._pending_n = 0

    def add(self, values: np.ndarray) -> None:
        if len(values) == 0:
            return
        self.count += len(values)
        self._pending.append(values)
        self._pending_n += len(values)
        if self._pending_n >= self.FLUSH_VALUES:
            self._flush()

    def _flush(self) -> None:
        if not self._pending:
            return
        v = np.concatenate(self._pending) if len(self._pending) > 1 else self._pending[0]
        self._pending, self._pending_n = [], 0
        self._sum += float(v.sum())
        self._min = min(self._min, float(v.min()))
        self._max = max(self._max, float(v.max()))
        idx = np.floor((np.log10(np.maximum(v, 1e-300)) - LOG10_LOW) * BINS_PER_DECADE)
        idx = np.clip(idx, 0, len(self.counts) - 1).astype(np.int64)
        self.counts += np.bincount(idx, minlength=len(self.counts))

    @property
    def sum(self) -> float:
        self._flush()
        return self._sum

    @property
    def min(self) -> float:
        self._flush()
        return self._min

    @property
    def max(self) -> float:
        self._flush()
        return self._max

    @property
    def mean(self) -> float:
        return self.sum / self.count if self.count else math.nan

    def quantile(self, q: float) -> float:
        """The q-quantile (0 <= q <= 1): the centre of the bin holding it, within [min, max]."""
        if not self.count:
            return math.nan
        self._flush()
        rank = max(1, math.ceil(q * self.count))
        i = int(np.searchsorted(np.cumsum(self.counts), rank))
        centre = 10.0 ** (LOG10_LOW + (i + 0.5) / BINS_PER_DECADE)
        return min(max(centre, self._min), self._max)

    def edges_s(self) -> np.ndarray:
        """Bin edges, s, (bins + 1,)."""
        return 10.0 ** (LOG10_LOW + np.arange(len(self.counts) + 1) / BINS_PER_DECADE)

    def histogram(self) -> np.ndarray:
        """Counts per bin (all values added so far)."""
        self._flush()
        return self.counts.copy()
