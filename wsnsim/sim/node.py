"""A sensor node: battery, buffer and radio state, driven by the UAV's commands and its timers.

The node knows its wake-up schedule (the UAV announces it over the downlink,
Section II of the paper), so while asleep it sets a timer for its own death only
when that comes before its next beacon: SimPy cannot cancel a timeout, and stale
ones would pile up over a long lifetime run. A burst is worked out in one go when
the beacon arrives (vectorised over its blocks) and booked when the UAV says sleep,
or cut short at the node's death or when its buffer empties.

No SimPy process per node. The UAV's process hands its commands to the node
(`wake_up`, `go_to_sleep`), which acts on them at once; the node's own moments (death
while asleep, the end of a burst on its own timer) are timeouts with a callback. A
process per node cost two more events per burst (resuming it at the beacon and at the
sleep command), half of all events of a mission, for the same tables.

Simultaneous events. A command is heard only in the phase that expects it (a beacon
while asleep, the sleep command while awake on the UAV's timing) and ignored
otherwise: a dead node, or a node that is already running out its burst on its own
timer (it empties at the same instant as the sleep command), simply does not listen.
A timer set for an earlier phase is stale and does nothing. Death is idempotent, and
every action checks that the node still lives, so a death at the same instant as a
beacon, a sleep command or a mission start gives the same tables whichever SimPy
processes first. A battery left with less than `EMPTY_RTOL` of its
capacity (rounding after a whole number of missions) counts as empty at the end
of the burst that drained it; a death within `TIME_TOL_S` of a block's end
completes that block.

Transmit modes (`simulation.transmit`). `schedule` (the paper): every planned
block is sent and paid for, empty or not. `backlog`: the node sends what its
buffer holds when the burst begins, block by block in schedule order (with ARQ
until every bit got through), and goes back to sleep as soon as the block that
empties its buffer ends; a node with an empty buffer does not wake at all (its
wake-up receiver hears the beacon, the node stays asleep). A block is a
fixed-length frame: the last one is padded, not shortened (the node learns of an
outage only after a block, so with ARQ it cannot size a retransmission either).
The blocks it leaves stay unused: the UAV keeps to the plan, so no other node
takes them, and the node draws sleep power through them.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
import simpy

from wsnsim.channel import FadingLaw
from wsnsim.energy import BatteryModel
from wsnsim.sim.battery import Load, drain, empties_within, make_load
from wsnsim.sim.delay import (
    BIT_TOL,
    REBASE_BITS,
    LogHistogram,
    LosslessFifo,
    fifo_departures,
)
from wsnsim.sim.link import block_flow, deliver
from wsnsim.sim.radio import STATES, RadioProfile
from wsnsim.sim.schedule import Burst

__all__ = ["EMPTY_RTOL", "TALLIES", "TIME_TOL_S", "Clock", "Node"]

EMPTY_RTOL = 1e-9  # a battery holding less than this fraction of its capacity is empty
TIME_TOL_S = 1e-9  # events this close together are simultaneous, s

_ENERGY_KEYS = tuple(f"energy_{s}_j" for s in STATES)
TALLIES = (
    *_ENERGY_KEYS,
    "bits_generated",
    "bits_delivered",
    "bits_dropped",
    "bits_lost",
    "blocks_scheduled",
    "blocks_sent",
    "blocks_outage",
)
AOI_KEYS = ("aoi_s", "peak_aoi_s")  # per round: age after the collection, and just before it


@dataclass(frozen=True)
class Clock:
    """When rounds and missions happen, s. Round n starts at n period_s; its mission's
    slot 0 begins `lead_s` (the wake-up time) later, so the first wake-up fits."""

    period_s: float
    lead_s: float
    missions: int | None  # no mission from this round on; None: unlimited

    def round_start_s(self, n: int) -> float:
        return n * self.period_s

    def at_s(self, n: int, after_slot0_s: float) -> float:
        """Time of a moment of mission n given after its slot 0 starts, s.

        Computed as round start plus a non-negative offset, so times never run backwards.
        """
        return n * self.period_s + (self.lead_s + after_slot0_s)

    def flies(self, n: int) -> bool:
        return self.missions is None or n < self.missions


@dataclass(frozen=True, eq=False)
class _BurstLoad:
    """A burst with the node's load for it: segment powers, and energy per radio state (J)."""

    burst: Burst
    load: Load
    energy_j: np.ndarray  # (len(STATES),)
    capacity_bits: float  # what all its blocks carry together
    cum_bits: np.ndarray  # (n,) cumulative bits its blocks carry, all in success


class Node:
    """One SN's state and this round's tallies (`TALLIES`, J, bits, blocks)."""

    def __init__(
        self,
        index: int,
        bursts: list[Burst],
        battery: BatteryModel[Any],
        radio: RadioProfile,
        tx_power_w: float,
        law: FadingLaw,
        rng: np.random.Generator,
        arq: bool,
        clock: Clock,
        on_death: Callable[[Node], None],
        transmit: str = "schedule",
        track_delay: bool = False,
    ) -> None:
        self.index = index
        self.transmit, self.track_delay = transmit, track_delay
        self.battery, self.law, self.rng, self.arq, self.clock = battery, law, rng, arq, clock
        self.on_death = on_death
        self._powers = np.array([tx_power_w, radio.idle_power_w, radio.wakeup_power_w, 0.0])
        self.set_bursts(bursts)
        self.asleep_power_w = radio.asleep_power_w

        self.state = battery.initial()
        self.alive, self.awake = True, False
        self.death_s = math.inf
        self.t_last = 0.0  # battery and tallies are settled up to here, s
        self.buffer_bits = 0.0
        self.tally = dict.fromkeys(TALLIES, 0.0)
        self.env: simpy.Environment | None = None  # set by `start`
        self._listening = False  # awake until the UAV's sleep command
        self._timer: object | None = None  # the phase whose timer is live (others are stale)
        # the burst in progress
        self._current: _BurstLoad | None = None
        self._t_wake = 0.0
        self._state0: Any = None
        self._end_state: Any = None
        self._success = np.zeros(0, bool)
        self._success_all = np.zeros(0, bool)  # this mission's blocks not in outage, in order
        self._cum: np.ndarray | None = None  # the burst's cumulative carried bits, if worked out
        self._buffer0 = 0.0
        self._empty_s = math.inf  # when the battery empties, s after the wake-up
        self._stop_s: float | None = None  # backlog mode: the buffer is empty then, s after
        self._stop_blocks = 0  # blocks (the last maybe in part) sent by then
        # FIFO of packets: end of each, bits from `_q_base`; generation time, s
        self._q_base = 0.0  # bits taken from the buffer since the positions were last rebased
        self._q_end = np.zeros(0)
        self._q_gen = np.zeros(0)
        self._head_lost = False  # the head packet, partly sent, lost bits on the way
        self._fresh_gen_s = -math.inf  # generation time of the newest packet delivered
        self.delays = LogHistogram()  # delay of every delivered packet, s
        # with ARQ no bit is lost: the FIFO's curves are matched in bulk (no-ARQ: per burst)
        self.fifo = LosslessFifo(self.delays) if track_delay and arq else None
        self.round = -1  # the round in progress (rounds are booked from 0)
        self.aoi = dict.fromkeys(AOI_KEYS, math.nan)  # this round's

    # --------------------------------------------------------------- schedule
    def set_bursts(self, bursts: list[Burst]) -> None:
        """The node's bursts of each mission (a new plan's: only between missions)."""
        self.bursts: list[_BurstLoad] = []
        for b in bursts:
            load = make_load(self.battery, self._powers[b.state], b.duration_s)
            energy = np.bincount(
                b.state, weights=load.power_w * b.duration_s, minlength=len(STATES)
            )
            cum = np.cumsum(b.block_bits)
            self.bursts.append(_BurstLoad(b, load, energy, float(b.block_bits.sum()), cum))
        self.blocks_per_mission = sum(b.blocks for b in bursts)
        # one threshold per block of a mission, in block order: one comparison per mission
        self._threshold = (
            np.concatenate([p.burst.threshold for p in self.bursts]) if self.bursts else np.zeros(0)
        )

    def next_beacon_s(self, now: float) -> float:
        """Time of the next beacon after `now`, s (inf: none comes)."""
        n = int(now // self.clock.period_s)
        for r in (n, n + 1):
            if not self.clock.flies(r):
                return math.inf
            for p in self.bursts:
                t = self.clock.at_s(r, p.burst.wake_s)
                if t > now:
                    return t
        return math.inf

    def start_round(
        self,
        admitted_bits: float,
        generated_bits: float,
        dropped_bits: float,
        packets: tuple[np.ndarray, np.ndarray] | None = None,
    ) -> None:
        """New data in the buffer (and its packets: ends from the batch start, generation
        times) and this mission's fading draws."""
        self.round += 1
        if self.fifo is not None and packets is not None:
            self.fifo.arrive(packets[0], packets[1], self.buffer_bits)
        elif self.track_delay and packets is not None and len(packets[0]):
            ends = (self._q_base + self.buffer_bits) + packets[0]
            if len(self._q_end):
                self._q_end = np.concatenate([self._q_end, ends])
                self._q_gen = np.concatenate([self._q_gen, packets[1]])
            else:  # the arrays are never written in place, so they may be shared
                self._q_end, self._q_gen = ends, packets[1]
        self.buffer_bits += admitted_bits
        tally = self.tally
        tally["bits_generated"] += generated_bits
        tally["bits_dropped"] += dropped_bits
        tally["blocks_scheduled"] += self.blocks_per_mission
        # which blocks of the mission get through: one comparison for all its bursts
        self._success_all = self.law.sample(self.rng, self.blocks_per_mission) >= self._threshold

    # --------------------------------------------------------------- sleep
    def settle(self, now: float) -> None:
        """Book the sleep since the last state change (the node is asleep)."""
        dt = now - self.t_last
        t_empty = empties_within(self.battery, self.state, self.asleep_power_w, dt + TIME_TOL_S)
        if t_empty < math.inf:  # empty now (or within rounding of now): dead before what comes
            self.expire()
            return
        self.state = self.battery.drain(self.state, self.asleep_power_w, dt)
        self.tally["energy_sleep_j"] += self.asleep_power_w * dt
        self.t_last = now

    def expire(self) -> None:
        """Sleep until the battery is empty, and die then."""
        t_empty = self.battery.time_to_empty_s(self.state, self.asleep_power_w)
        self.state = self.battery.drain(self.state, self.asleep_power_w, t_empty)
        self.tally["energy_sleep_j"] += self.asleep_power_w * t_empty
        self.die(self.t_last + t_empty)

    # --------------------------------------------------------------- commands and timers
    def start(self, env: simpy.Environment) -> None:
        """Begin the node's life in `env`, asleep until its first beacon."""
        self.env = env
        self._sleep_until_beacon()

    def _sleep_until_beacon(self) -> None:
        """Asleep: a timer for the node's death if the battery empties before its next beacon
        (a new plan may bring a beacon before then: the beacon is heard all the same)."""
        self._timer = None
        if not self.alive:
            return
        now = self.env.now
        horizon = self.next_beacon_s(now) - now
        t_empty = empties_within(self.battery, self.state, self.asleep_power_w, horizon)
        if t_empty < horizon:
            self._set_timer(t_empty, self._death_due)

    def _set_timer(self, delay_s: float, action: Callable[[], None]) -> None:
        """Run `action` in `delay_s` s, unless the phase it was set in has ended by then."""
        phase = self._timer = object()

        def fire(_: simpy.Event) -> None:
            if phase is self._timer and self.alive:  # else stale
                self._timer = None
                action()

        self.env.timeout(delay_s).callbacks.append(fire)

    def _death_due(self) -> None:
        if not self.awake:
            self.expire()

    def _burst_ends(self) -> None:
        self.end_burst(self.env.now)
        self._sleep_until_beacon()

    def wake_up(self, burst_index: int) -> None:
        """The UAV's beacon for burst `burst_index` (heard only by a live node asleep)."""
        if not self.alive or self.awake:
            return
        self._timer = None
        ends_in = self.wake(self.env.now, burst_index)
        if not self.awake:  # dead, or nothing to send
            self._sleep_until_beacon()
        elif ends_in is None:
            self._listening = True
        else:  # the sleep command, if it comes then, is not heard
            self._set_timer(ends_in, self._burst_ends)

    def go_to_sleep(self) -> None:
        """The UAV's sleep command at the end of a burst (heard only by a node awaiting it)."""
        if self.alive and self._listening:
            self._listening = False
            self.finish(self.env.now)
            self._sleep_until_beacon()

    # --------------------------------------------------------------- bursts

    def wake(self, now: float, burst_index: int) -> float | None:
        """Work out the whole burst (outages, deliveries, battery) at its beacon.

        Returns when the burst ends on its own, s from now: the battery empties, or
        (backlog mode) the buffer does; None: at the UAV's sleep command. The node is
        left asleep (returns None) if it is dead or, in backlog mode, has nothing to send.
        """
        self.settle(now)
        if not self.alive:
            return None
        plan = self.bursts[burst_index]
        b = plan.burst
        success = self._success_all[b.first_block : b.first_block + b.blocks]
        stop_s, stop_blocks, cum = None, b.blocks, None
        buffer = self.buffer_bits
        if self.transmit == "backlog" and buffer < plan.capacity_bits + BIT_TOL:
            if buffer <= BIT_TOL:
                return None
            cum = np.cumsum(b.block_bits * success) if self.arq else plan.cum_bits
            n = int(np.searchsorted(cum, buffer - BIT_TOL, side="left"))
            if n < b.blocks - 1:
                stop_s, stop_blocks = float(b.block_end_s[n]), n + 1
        self.awake, self._current, self._t_wake, self._state0 = True, plan, now, self.state
        self._success, self._buffer0, self._cum = success, buffer, cum
        self._stop_s, self._stop_blocks = stop_s, stop_blocks
        end_s = float(plan.load.end_s[-1]) if stop_s is None else stop_s
        self._end_state, self._empty_s = drain(self.battery, self.state, plan.load, end_s)
        if end_s - TIME_TOL_S <= self._empty_s < math.inf or (
            self._empty_s == math.inf and self._holds_nothing(self._end_state)
        ):
            self._empty_s = end_s  # empty as the burst ends: the burst completes
        if self._empty_s < math.inf:
            return self._empty_s
        return stop_s

    def _holds_nothing(self, state: Any) -> bool:
        """Less than `EMPTY_RTOL` of the capacity left: empty but for rounding."""
        return self.battery.remaining_j(state) <= EMPTY_RTOL * self.battery.capacity_j

    def end_burst(self, now: float) -> None:
        """The burst ends on its own timer: the battery is empty, or the buffer is."""
        if self._empty_s < math.inf:
            self.die_in_burst()
        else:
            self.finish(now)

    def die_in_burst(self) -> None:
        """The battery empties mid-burst: the blocks done count, the rest is not sent."""
        t = self._t_wake + self._empty_s
        self.finish(t, self._empty_s)
        self.die(t)

    def stop(self, now: float) -> None:
        """Book everything up to `now`, the end of the run."""
        if self.awake:
            self.finish(now, now - self._t_wake)
        elif self.alive:
            self.settle(now)

    def finish(self, now: float, elapsed_s: float | None = None) -> None:
        """Book the burst: all of it, or its first `elapsed_s` s (death, end of the run)."""
        plan = self._current
        b, load = plan.burst, plan.load
        stop = self._stop_s
        if elapsed_s is None and stop is None:
            energy, done, self.state = plan.energy_j, b.blocks, self._end_state
            elapsed = float(load.end_s[-1])
        else:
            elapsed = (
                stop if elapsed_s is None else min(elapsed_s, math.inf if stop is None else stop)
            )
            if elapsed_s is None:
                self.state = self._end_state
            else:
                self.state, _ = drain(self.battery, self._state0, load, elapsed)
            overlap = np.clip(elapsed - load.start_s, 0.0, load.duration_s)
            energy = np.bincount(b.state, weights=load.power_w * overlap, minlength=len(STATES))
            if stop is not None and elapsed >= stop - TIME_TOL_S:
                done = self._stop_blocks
            else:
                done = int(np.searchsorted(b.block_end_s, elapsed + TIME_TOL_S, side="right"))
        tally = self.tally
        for key, e in zip(_ENERGY_KEYS, energy.tolist(), strict=True):
            tally[key] += e
        if done:
            success = self._success[:done]
            got, taken = deliver(success, b.block_bits, self._buffer0, self.arq, done)
            if self.fifo is not None:
                if taken > 0.0:
                    self._depart_lossless(plan, done, taken)
            elif self.track_delay and len(self._q_end):
                self._depart(plan, done, taken)
            self.buffer_bits -= taken
            tally["bits_delivered"] += got
            tally["bits_lost"] += taken - got
            tally["blocks_sent"] += done
            tally["blocks_outage"] += done - int(np.count_nonzero(success))
        self.awake, self._current, self.t_last = False, None, now

    def _depart_lossless(self, plan: _BurstLoad, done: int, taken: float) -> None:
        """The burst's departure curve (ARQ): cumulative carried bits, capped by the buffer."""
        b = plan.burst
        cum = self._cum
        cum = np.cumsum(b.block_bits[:done] * self._success[:done]) if cum is None else cum[:done]
        if cum[-1] > self._buffer0:
            cum = np.minimum(cum, self._buffer0)
        self.fifo.depart(cum, b.block_end_s[:done], self._t_wake, self.round, taken)

    def _depart(self, plan: _BurstLoad, done: int, taken: float) -> None:
        """Without ARQ: delays of the packets the burst's first `done` blocks completed (a
        packet that lost a bit is lost), and the age of information, burst by burst."""
        b = plan.burst
        removed, delivered = block_flow(
            self._success[:done], b.block_bits[:done], self._buffer0, False
        )
        count, dep, lost, self._head_lost = fifo_departures(
            self._q_end,
            self._q_base,
            removed,
            delivered,
            self._t_wake + b.block_end_s[:done],
            self._head_lost,
        )
        if count:
            gen = self._q_gen[:count]
            if lost.any():
                gen, dep = gen[~lost], dep[~lost]
            if len(gen):
                self.delays.add(dep - gen)
                aoi = self.aoi
                if math.isnan(aoi["peak_aoi_s"]) and self._fresh_gen_s > -math.inf:
                    aoi["peak_aoi_s"] = float(dep[0]) - self._fresh_gen_s
                self._fresh_gen_s = float(gen[-1])
                aoi["aoi_s"] = float(dep[-1]) - self._fresh_gen_s
            self._q_end, self._q_gen = self._q_end[count:], self._q_gen[count:]
        self._q_base += taken
        if self._q_base > REBASE_BITS:  # keep positions small enough for BIT_TOL
            self._q_end, self._q_base = self._q_end - self._q_base, 0.0

    def die(self, t: float) -> None:
        """The battery is empty at `t`: buffered data is lost, the node is gone (once)."""
        if not self.alive:
            return
        self._listening, self._timer = False, None
        self.tally["bits_lost"] += self.buffer_bits
        self.buffer_bits = 0.0
        self._q_end, self._q_gen = np.zeros(0), np.zeros(0)
        if self.fifo is not None:
            self.fifo.clear()
        self.alive, self.awake, self.death_s, self.t_last = False, False, t, t
        self.on_death(self)
