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
sleep command), half of all events of a mission, for the same tables. The node is in one
`Phase` at a time; the burst in flight is one frozen `InFlight` record, and the buffer
with its delay bookkeeping is the node's `Queue` (`wsnsim.sim.queue`).

Simultaneous events. A command is heard only in the phase that expects it (a beacon
while asleep, the sleep command while awake on the UAV's timing) and ignored
otherwise: a dead node, or a node that is already running out its burst on its own
timer (it empties at the same instant as the sleep command), simply does not listen.
A timer set for an earlier phase is stale and does nothing. Death is idempotent, and
every action checks that the node still lives, so a death at the same instant as a
beacon, a sleep command or a mission start gives the same tables whichever SimPy
processes first. A battery its model reckons empty as a burst ends
(`wsnsim.energy.BatteryModel.drain_load`) dies at the end of that burst; a death
within `TIME_TOL_S` of a block's end completes that block.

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

import enum
import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
import simpy

from wsnsim.channel import FadingLaw
from wsnsim.energy import BatteryModel
from wsnsim.energy.load import Load
from wsnsim.sim.bursts import Burst
from wsnsim.sim.delay import BIT_TOL
from wsnsim.sim.link import deliver
from wsnsim.sim.queue import AOI_KEYS, Queue
from wsnsim.sim.radio_states import STATES, RadioProfile

if TYPE_CHECKING:
    from wsnsim.sim.trace import Trace

__all__ = ["AOI_KEYS", "TALLIES", "TIME_TOL_S", "Clock", "InFlight", "Node", "Phase"]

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


class Phase(enum.Enum):
    """What a node is doing, and so which command or timer it heeds."""

    ASLEEP = "asleep"  # hears beacons; a timer may be set for its death
    LISTENING = "listening"  # in a burst, until the UAV's sleep command
    TIMED = "timed"  # in a burst that ends on its own timer (battery or buffer empty)
    DEAD = "dead"


_AWAKE = (Phase.LISTENING, Phase.TIMED)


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
    energy_j: list[float]  # per radio state (STATES)
    capacity_bits: float  # what all its blocks carry together
    cum_bits: np.ndarray  # (n,) cumulative bits its blocks carry, all in success


@dataclass(frozen=True, eq=False, slots=True)
class InFlight:
    """The burst under way, worked out at its beacon."""

    plan: _BurstLoad
    t_wake_s: float  # its beacon, s
    state0: Any  # the battery before it
    end_state: Any  # the battery at its end (or when it empties)
    success: np.ndarray  # (n,) its blocks not in outage
    held_bits: float  # the buffer as it began
    empty_s: float  # when the battery empties, s after the wake-up (inf: it lasts)
    stop_s: float | None  # backlog mode: the buffer is empty then, s after the wake-up
    stop_blocks: int  # blocks (the last maybe in part) sent by then


class Node:
    """One SN's phase, battery and this round's tallies (`TALLIES`, J, bits, blocks); its
    buffer is `queue`."""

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
        self.transmit = transmit
        self.battery, self.law, self.rng, self.arq, self.clock = battery, law, rng, arq, clock
        self.on_death = on_death
        self._powers = np.array([tx_power_w, radio.idle_power_w, radio.wakeup_power_w, 0.0])
        self.set_bursts(bursts)
        self.asleep_power_w = radio.asleep_power_w
        self.queue = Queue(arq, track_delay)
        self.state = battery.initial()
        self.phase = Phase.ASLEEP
        # phases entered so far (each change counts one): a timer set in an earlier one is stale
        self._entries = 0
        self.death_s = math.inf
        self.death_cause = ""  # "battery" or "failure" once dead
        self.t_last = 0.0  # battery and tallies are settled up to here, s
        self.tally = dict.fromkeys(TALLIES, 0.0)
        self.env: simpy.Environment  # set by `start`
        self.flight: InFlight | None = None
        self._success_all = np.zeros(0, bool)  # this mission's blocks not in outage, in order
        self.trace: Trace | None = None  # records every booking when set (simulation.trace)

    @property
    def alive(self) -> bool:
        return self.phase is not Phase.DEAD

    @property
    def awake(self) -> bool:
        return self.phase in _AWAKE

    # --------------------------------------------------------------- schedule
    def set_bursts(self, bursts: list[Burst]) -> None:
        """The node's bursts of each mission (a new plan's: only between missions)."""
        self.bursts: list[_BurstLoad] = []
        for b in bursts:
            load = self.battery.load(self._powers[b.state], b.duration_s)
            energy = np.bincount(
                b.state, weights=load.power_w * b.duration_s, minlength=len(STATES)
            )
            cum = np.cumsum(b.block_bits)
            self.bursts.append(_BurstLoad(b, load, energy.tolist(), float(b.block_bits.sum()), cum))
        # beacons s after the round start, in time order (Clock.at_s less n period_s)
        self._wake_offsets = [self.clock.lead_s + b.wake_s for b in bursts]
        self.blocks_per_mission = sum(b.blocks for b in bursts)
        # one threshold per block of a mission, in block order: one comparison per mission
        self._threshold = (
            np.concatenate([p.burst.threshold for p in self.bursts]) if self.bursts else np.zeros(0)
        )

    def next_beacon_s(self, now: float) -> float:
        """Time of the next beacon after `now`, s (inf: none comes)."""
        clock = self.clock
        n = int(now // clock.period_s)
        for r in (n, n + 1):
            if not clock.flies(r):
                return math.inf
            start = r * clock.period_s
            for offset in self._wake_offsets:
                if start + offset > now:
                    return start + offset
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
        self.queue.arrive(admitted_bits, packets)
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
        p = self.asleep_power_w
        if self.battery.empties_within(self.state, p, dt + TIME_TOL_S) < math.inf:
            self.expire()  # empty now (or within rounding of now): dead before what comes
            return
        self.state = self.battery.drain(self.state, p, dt)
        energy = p * dt
        self.tally["energy_sleep_j"] += energy
        if self.trace is not None:
            self.trace.sleep(self, self.t_last, dt, energy)
        self.t_last = now

    def expire(self) -> None:
        """Sleep until the battery is empty, and die then."""
        t_empty = self.battery.time_to_empty_s(self.state, self.asleep_power_w)
        self.state = self.battery.drain(self.state, self.asleep_power_w, t_empty)
        energy = self.asleep_power_w * t_empty
        self.tally["energy_sleep_j"] += energy
        if self.trace is not None:
            self.trace.sleep(self, self.t_last, t_empty, energy)
        self.die(self.t_last + t_empty)

    # --------------------------------------------------------------- commands and timers
    def start(self, env: simpy.Environment) -> None:
        """Begin the node's life in `env`, asleep until its first beacon."""
        self.env = env
        self._sleep_until_beacon()

    def _sleep_until_beacon(self) -> None:
        """Asleep: a timer for the node's death if the battery empties before its next beacon
        (a new plan may bring a beacon before then: the beacon is heard all the same)."""
        if self.phase is Phase.DEAD:
            return
        self.phase, self._entries = Phase.ASLEEP, self._entries + 1
        now = self.env.now
        horizon = self.next_beacon_s(now) - now
        t_empty = self.battery.empties_within(self.state, self.asleep_power_w, horizon)
        if t_empty < horizon:
            self._set_timer(t_empty, self._death_due)

    def _set_timer(self, delay_s: float, action: Callable[[], None]) -> None:
        """Run `action` in `delay_s` s, unless the phase it was set in has ended by then."""
        entry = self._entries

        def fire(_: simpy.Event) -> None:
            if entry == self._entries and self.phase is not Phase.DEAD:  # else stale
                action()

        self.env.timeout(delay_s).callbacks.append(fire)

    def _death_due(self) -> None:
        if self.phase is Phase.ASLEEP:
            self.expire()

    def _burst_ends(self) -> None:
        self.end_burst(self.env.now)
        self._sleep_until_beacon()

    def wake_up(self, burst_index: int) -> None:
        """The UAV's beacon for burst `burst_index` (heard only by a live node asleep)."""
        if self.phase is not Phase.ASLEEP:
            return
        ends_in = self.wake(self.env.now, burst_index)
        if self.flight is None:  # dead, or nothing to send
            self._sleep_until_beacon()
        elif ends_in is None:
            self.phase, self._entries = Phase.LISTENING, self._entries + 1
        else:  # the sleep command, if it comes then, is not heard
            self.phase, self._entries = Phase.TIMED, self._entries + 1
            self._set_timer(ends_in, self._burst_ends)

    def go_to_sleep(self) -> None:
        """The UAV's sleep command at the end of a burst (heard only by a node awaiting it)."""
        if self.phase is Phase.LISTENING:
            self.finish(self.env.now)
            self._sleep_until_beacon()

    # --------------------------------------------------------------- bursts
    def wake(self, now: float, burst_index: int) -> float | None:
        """Work out the whole burst (outages, deliveries, battery) at its beacon: `flight`.

        Returns when the burst ends on its own, s from now: the battery empties, or
        (backlog mode) the buffer does; None: at the UAV's sleep command. No burst starts
        (`flight` stays None) if the node is dead or, in backlog mode, has nothing to send.
        """
        self.settle(now)
        if self.phase is Phase.DEAD:
            return None
        plan = self.bursts[burst_index]
        b = plan.burst
        success = self._success_all[b.first_block : b.first_block + b.blocks]
        stop_s, stop_blocks = None, b.blocks
        held = self.queue.buffer_bits
        if self.transmit == "backlog" and held < plan.capacity_bits + BIT_TOL:
            if held <= BIT_TOL:
                return None
            cum = np.cumsum(b.block_bits * success) if self.arq else plan.cum_bits
            n = int(np.searchsorted(cum, held - BIT_TOL, side="left"))
            if n < b.blocks - 1:
                stop_s, stop_blocks = float(b.block_end_s[n]), n + 1
        end_s = plan.load.total_s if stop_s is None else stop_s
        end_state, empty_s = self.battery.drain_load(self.state, plan.load, end_s)
        if end_s - TIME_TOL_S <= empty_s < math.inf:
            empty_s = end_s  # empty as the burst ends: the burst completes
        self.flight = InFlight(
            plan, now, self.state, end_state, success, held, empty_s, stop_s, stop_blocks
        )
        if empty_s < math.inf:
            return empty_s
        return stop_s

    def end_burst(self, now: float) -> None:
        """The burst ends on its own timer: the battery is empty, or the buffer is."""
        assert self.flight is not None
        if self.flight.empty_s < math.inf:
            self.die_in_burst()
        else:
            self.finish(now)

    def die_in_burst(self) -> None:
        """The battery empties mid-burst: the blocks done count, the rest is not sent."""
        f = self.flight
        assert f is not None
        t = f.t_wake_s + f.empty_s
        self.finish(t, f.empty_s)
        self.die(t)

    def stop(self, now: float) -> None:
        """Book everything up to `now`, the end of the run."""
        if self.flight is not None:
            self.finish(now, now - self.flight.t_wake_s)
            self.phase, self._entries = Phase.ASLEEP, self._entries + 1
        elif self.phase is not Phase.DEAD:
            self.settle(now)

    def finish(self, now: float, elapsed_s: float | None = None) -> None:
        """Book the burst: all of it, or its first `elapsed_s` s (death, end of the run)."""
        f = self.flight
        assert f is not None
        plan = f.plan
        b, load = plan.burst, plan.load
        stop = f.stop_s
        overlap = None  # each segment's time booked, s (None: all of it)
        if elapsed_s is None and stop is None:
            energy, done, self.state = plan.energy_j, b.blocks, f.end_state
        else:
            if elapsed_s is not None:
                elapsed = elapsed_s if stop is None else min(elapsed_s, stop)
                self.state, _ = self.battery.drain_load(f.state0, load, elapsed)
            else:  # the buffer emptied
                assert stop is not None
                elapsed, self.state = stop, f.end_state
            overlap = np.clip(elapsed - load.start_s, 0.0, load.duration_s)
            energy = np.bincount(
                b.state, weights=load.power_w * overlap, minlength=len(STATES)
            ).tolist()
            if stop is not None and elapsed >= stop - TIME_TOL_S:
                done = f.stop_blocks
            else:
                done = int(np.searchsorted(b.block_end_s, elapsed + TIME_TOL_S, side="right"))
        tally, got = self.tally, 0.0
        for key, e in zip(_ENERGY_KEYS, energy, strict=True):
            tally[key] += e
        if done:
            success = f.success[:done]
            got, taken = deliver(success, b.block_bits, f.held_bits, self.arq, done)
            self.queue.depart(b, success, f.held_bits, f.t_wake_s, taken)
            tally["bits_delivered"] += got
            tally["bits_lost"] += taken - got
            tally["blocks_sent"] += done
            tally["blocks_outage"] += done - int(np.count_nonzero(success))
        if self.trace is not None:
            self.trace.burst(self, f, overlap, got)
        self.flight, self.t_last = None, now

    def fail(self, now: float) -> None:
        """The hardware fails at `now` (not the battery): a burst under way stops there
        (the blocks done count), and the node is dead."""
        if self.phase is Phase.DEAD:
            return
        if self.flight is not None:
            self.finish(now, now - self.flight.t_wake_s)
        else:
            self.settle(now)
        self.die(now, "failure")

    def die(self, t: float, cause: str = "battery") -> None:
        """The node is gone at `t` (the battery is empty, or `cause`): buffered data is
        lost (once)."""
        if self.phase is Phase.DEAD:
            return
        self.death_cause = cause
        self.phase, self._entries = Phase.DEAD, self._entries + 1
        self.tally["bits_lost"] += self.queue.clear()
        self.death_s, self.t_last = t, t
        self.on_death(self)
