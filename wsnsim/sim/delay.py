"""Packet delay from the arrival and departure curves of a FIFO buffer, and its statistics.

A node's buffer is one FIFO line of bits. Packet i occupies the bits up to the
absolute position ``end_bits[i]`` (bits ever admitted before it and with it);
the departure curve of a burst is the position reached after each block. A
packet leaves when its last bit does, so its departure is the first block whose
cumulative position reaches its end, no Python object per packet. With ARQ no
bit is lost, and the curves are matched in bulk (`LosslessFifo`: one `searchsorted`
over thousands of blocks and packets, the same delays as burst by burst). Without
ARQ a block in outage loses the bits it takes; a packet that lost any bit is lost,
not delivered, and has no delay (`fifo_departures`, burst by burst).

Cost: the statistics are per packet (a search, a subtraction and a logarithmic bin
for each), so they cost in proportion to the packets delivered, next to the fading
draws' cost per block. On the paper scenario (1,250 packets of 8 kbit per node and
mission, 357 to 1,836 blocks) that is about as much again as the rest of a mission;
`simulation.delay` (off by default) turns it on.

Delays are kept in a logarithmic histogram (`LogHistogram`): count, mean, min
and max are exact; quantiles are exact to the bin, a relative error of at most
``2**-OCTAVE_BITS`` (0.2 %), in memory that does not grow with the number of packets.
A value's bin is read off its float64 bits (exponent and leading mantissa bits: each
octave cut into 2**OCTAVE_BITS equal bins), an integer shift instead of a logarithm.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = [
    "OCTAVE_BITS",
    "LogHistogram",
    "LosslessFifo",
    "fifo_departures",
]

OCTAVE_BITS = 9  # 512 bins per octave (about 1,700 per decade)
_SHIFT = 52 - OCTAVE_BITS  # float64 bits -> bin: sign 0, exponent, leading mantissa bits
LOW_S = 2.0**-20  # the first bin starts at about 1 us; shorter delays go into it
HIGH_S = 2.0**37  # the last ends at about 1.4e11 s; longer delays go into it
_LOW_KEY = int(np.float64(LOW_S).view(np.int64)) >> _SHIFT
N_BINS = (int(np.float64(HIGH_S).view(np.int64)) >> _SHIFT) - _LOW_KEY
BIT_TOL = 1e-6  # positions this close are the same bit
REBASE_BITS = (
    1e9  # positions are rebased to the head past this many bits (BIT_TOL stays resolvable)
)
RESOLVE_BLOCKS = 1 << 13  # a lossless FIFO resolves its departures at least this often (blocks)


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


class LosslessFifo:
    """A lossless (ARQ) FIFO buffer's arrival and departure curves, resolved in bulk.

    Arrivals are batches of packets (their ends on the arrival curve, their generation
    times); departures are the curve of bits taken after each block of a burst and the
    blocks' end times. Every `RESOLVE_BLOCKS` blocks (and on `resolve`) all pending packets
    are matched to the departure curve at once: packet i leaves with the first block whose
    position reaches its end, so its delay is that block's end less its generation time.
    Delays go to `histogram`; per round with a delivery, its age of information right
    after the collection (last delivery less its generation) and its peak (first delivery
    less the generation of the newest packet delivered before) go to `aoi` and `peak`. The same
    numbers as matching burst by burst, in a few vector operations per thousands of packets.
    """

    def __init__(self, histogram: LogHistogram) -> None:
        self.histogram = histogram
        self.base_bits = 0.0  # position of the next bit to leave (since the last rebase)
        self.fresh_gen_s = -math.inf  # generation time of the newest packet delivered
        self.aoi: list[tuple[np.ndarray, np.ndarray]] = []  # (rounds, aoi_s), later ones win
        self.peak: list[tuple[np.ndarray, np.ndarray]] = []  # (rounds, peak_aoi_s)
        self._peaked_round = -1  # the latest round whose peak is known
        self._ends: list[np.ndarray] = []  # queued packets, oldest first
        self._gens: list[np.ndarray] = []
        self._taken: list[np.ndarray] = []  # per burst: bits taken after each block
        self._bases: list[float] = []  # per burst: position before it
        self._block_end_s: list[np.ndarray] = []  # per burst: block ends after its wake-up, s
        self._wake_s: list[float] = []
        self._round: list[int] = []
        self._blocks = 0

    def arrive(self, ends_bits: np.ndarray, gen_s: np.ndarray, held_bits: float) -> None:
        """Packets joining a buffer that holds `held_bits`: ends from the batch start, bits."""
        if len(ends_bits):
            self._ends.append((self.base_bits + held_bits) + ends_bits)
            self._gens.append(gen_s)

    def depart(
        self,
        taken_bits: np.ndarray,
        block_end_s: np.ndarray,
        wake_s: float,
        round_index: int,
        total_bits: float,
    ) -> None:
        """A burst woken at `wake_s` (s) took `taken_bits` (non-decreasing, per block, from
        its start) by the block ends `block_end_s` (s after `wake_s`), `total_bits` in all."""
        self._taken.append(taken_bits)
        self._bases.append(self.base_bits)
        self._block_end_s.append(block_end_s)
        self._wake_s.append(wake_s)
        self._round.append(round_index)
        self._blocks += len(taken_bits)
        self.base_bits += total_bits
        if self._blocks >= RESOLVE_BLOCKS or self.base_bits > REBASE_BITS:
            self.resolve()

    def clear(self) -> None:
        """Drop the queued packets (the node died); departures so far are resolved first."""
        self.resolve()
        self._ends, self._gens = [], []

    def resolve(self) -> None:
        """Match the pending departures to the queued packets; rebase the positions."""
        if not self._taken or not self._ends:
            self._pending_done()
            return
        ends = np.concatenate(self._ends) if len(self._ends) > 1 else self._ends[0]
        gens = np.concatenate(self._gens) if len(self._gens) > 1 else self._gens[0]
        lengths = [len(t) for t in self._taken]
        position = np.concatenate(self._taken) + np.repeat(self._bases, lengths)
        times = np.concatenate(self._block_end_s) + np.repeat(self._wake_s, lengths)
        np.maximum.accumulate(position, out=position)  # monotone against rounding
        count = int(np.searchsorted(ends, position[-1] + BIT_TOL, side="right"))
        if count:
            last = np.cumsum(lengths) - 1  # each burst's last block
            if len(position) > count:  # more blocks than packets: place each packet
                block = np.searchsorted(position, ends[:count] - BIT_TOL, side="left")
                np.minimum(block, len(position) - 1, out=block)
                departure = times[block]
                end = np.searchsorted(block, last, side="right")
            else:  # count the packets done by each block
                done = np.searchsorted(ends[:count], position + BIT_TOL, side="right")
                per_block = np.empty_like(done)
                per_block[0] = done[0]
                np.subtract(done[1:], done[:-1], out=per_block[1:])
                departure = np.repeat(times, per_block)
                end = done[last]
            gen = gens[:count]
            self.histogram.add(departure - gen)
            # per burst that delivered: packets delivered before it and by its end
            start = np.empty_like(end)
            start[0] = 0
            start[1:] = end[:-1]
            got = end > start
            rounds, start, end = np.asarray(self._round)[got], start[got], end[got]
            first = np.r_[True, rounds[1:] != rounds[:-1]]  # a round's first delivering burst
            last = np.r_[rounds[1:] != rounds[:-1], True]
            s0 = start[first]
            before = gen[np.maximum(s0 - 1, 0)]  # newest generation delivered before
            before[s0 == 0] = self.fresh_gen_s
            peak = departure[s0] - before
            if not math.isfinite(before[0]):  # the node's first delivery: from its next burst
                peak[0] = math.nan
                if len(rounds) > 1 and not first[1]:
                    peak[0] = departure[start[1]] - gen[start[1] - 1]
            set_peak = np.isfinite(peak) & (rounds[first] != self._peaked_round)
            if set_peak.any():  # a round's peak is its first delivery after an earlier one
                self.peak.append((rounds[first][set_peak], peak[set_peak]))
                self._peaked_round = int(rounds[first][set_peak][-1])
            self.aoi.append((rounds[last], departure[end[last] - 1] - gen[end[last] - 1]))
            self.fresh_gen_s = float(gen[-1])
        self._ends, self._gens = [ends[count:]], [gens[count:]]
        self._pending_done()

    def _pending_done(self) -> None:
        """Forget the resolved departures; rebase the positions if they grew large."""
        self._taken, self._bases, self._block_end_s, self._wake_s, self._round = [], [], [], [], []
        self._blocks = 0
        if self.base_bits > REBASE_BITS:
            self._ends = [e - self.base_bits for e in self._ends]
            self.base_bits = 0.0


def _edges_s(bins: np.ndarray) -> np.ndarray:
    """The lower edges of bins `bins` (ints), s: the floats whose leading bits they are."""
    return np.left_shift(bins.astype(np.int64) + _LOW_KEY, _SHIFT).view(np.float64)


class LogHistogram:
    """Counts of positive values (s) in logarithmic bins, with exact count, sum, min, max.

    Values are binned in batches of at least `FLUSH_VALUES` (one pass of a few vector
    operations over many small additions); the statistics are read after a flush.
    """

    FLUSH_VALUES = 1 << 16

    def __init__(self) -> None:
        self.counts = np.zeros(N_BINS, np.int64)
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
        key = np.right_shift(v.view(np.int64), _SHIFT)  # negative values: below every bin
        key -= _LOW_KEY
        np.clip(key, 0, N_BINS - 1, out=key)
        self.counts += np.bincount(key, minlength=N_BINS)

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
        lo, hi = _edges_s(np.array([i, i + 1]))
        return min(max(0.5 * (lo + hi), self._min), self._max)

    @staticmethod
    def edges_s() -> np.ndarray:
        """Bin edges, s, (bins + 1,)."""
        return _edges_s(np.arange(N_BINS + 1))

    def histogram(self) -> np.ndarray:
        """Counts per bin (all values added so far)."""
        self._flush()
        return self.counts.copy()
