"""The event trace (`simulation.trace`): one row per radio-state interval of a node.

A node books its energy in two places, and the trace records there, with the very
numbers the round's tallies add: a sleep interval (`Node.settle`, `Node.expire`) is one
row; a burst (`Node.finish`) is one row per segment of its load (WAKEUP, TX, IDLE
between its own blocks, TX, ...), as far as it ran. A row's energy is the segment's
power times its length, the same product the tally sums; the bits a burst delivered
are on its last row, for the simulator books a burst's deliveries as it ends (with ARQ
or a buffer running dry, a block's share depends on the blocks before it). So per
(round, node) the trace's energies per state and its bits add up to the rounds table's:
bit for bit in the simulator's order (each burst's segments summed per state, that sum
added to the round's), and to float rounding (a few ulp) in any other order.

A burst's rows name the UAV whose beacon woke it (with several UAVs, a burst whose blocks
go to two UAVs is booked as one load: its first block's); a sleep row names none (-1).

Rows are kept in memory as one flat array of floats (9 a row, 72 bytes) and written
once at the end, like every other table; so a trace is bounded, to `MAX_TRACE_ROWS`
rows (a file one pandas session reads whole), and a longer run is refused: up front
from the plans (`estimate_rows`), and, as that estimate assumes nominal drains, again
while it runs (`TraceTooLarge`).
"""

from __future__ import annotations

import math
from array import array
from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np

from wsnsim.plan import Plan
from wsnsim.sim.bursts import bursts
from wsnsim.sim.radio_states import SLEEP, STATES
from wsnsim.sim.world import World

if TYPE_CHECKING:
    from wsnsim.sim.node import InFlight, Node

__all__ = ["MAX_TRACE_ROWS", "TRACE_FIELDS", "Trace", "TraceTooLarge", "estimate_rows"]

MAX_TRACE_ROWS = 2_000_000  # 144 MB of rows, about as much again as a DataFrame
TRACE_FIELDS = (
    "time_s",
    "round",
    "node",
    "uav",
    "state",
    "duration_s",
    "bits_delivered",
    "energy_j",
    "battery_j",
)
_WIDTH = len(TRACE_FIELDS)


class TraceTooLarge(ValueError):
    """The trace would exceed `MAX_TRACE_ROWS` rows."""


def _too_large(rows: float, where: str) -> TraceTooLarge:
    return TraceTooLarge(
        f"simulation.trace: {where} {rows:.3g} rows, more than {MAX_TRACE_ROWS:,}: trace "
        "fewer missions (simulation.missions or simulation.duration_s)"
    )


class Trace:
    """The rows of one plan's run (`TRACE_FIELDS`); `round` is the round open, from 1."""

    def __init__(self) -> None:
        self.values = array("d")
        self.round = 1
        self._max_values = MAX_TRACE_ROWS * _WIDTH

    def _check(self) -> None:
        if len(self.values) > self._max_values:
            raise _too_large(len(self.values) // _WIDTH, "the run has reached")

    def sleep(self, node: Node, start_s: float, duration_s: float, energy_j: float) -> None:
        """A sleep interval booked by `node` (its battery already drained): s, s, J."""
        self.values.extend(
            (
                start_s,
                self.round,
                node.index,
                -1,  # asleep: linked to no UAV
                SLEEP,
                duration_s,
                0.0,
                energy_j,
                node.battery.remaining_j(node.state),
            )
        )
        self._check()

    def burst(self, node: Node, flight: InFlight, ran_s: np.ndarray | None, bits: float) -> None:
        """The burst `flight` booked by `node`: each segment for `ran_s` s (None: whole),
        `bits` delivered on the last row."""
        plan = flight.plan
        load, state = plan.load, plan.burst.state
        if ran_s is None:
            ran_s, last = load.duration_s, len(state) - 1
        else:
            last = int(np.flatnonzero(ran_s > 0.0)[-1]) if np.any(ran_s > 0.0) else 0
        energy = (load.power_w * ran_s).tolist()
        battery, t0, start = node.battery, flight.t_wake_s, load.start_s.tolist()
        # the state after each segment; the model's closed forms evaluated at each segment's
        # end may differ by an ulp from the next, so held within [what it ends at, before]
        between = [
            battery.remaining_j(battery.drain_load(flight.state0, load, t)[0])
            for t in start[1 : last + 1]
        ]
        end = battery.remaining_j(node.state)
        before = battery.remaining_j(flight.state0)
        bounded = np.maximum(np.minimum.accumulate([before, *between]), end)
        held = [*bounded[1:].tolist(), end]
        for i in range(last + 1):
            self.values.extend(
                (
                    t0 + start[i],
                    self.round,
                    node.index,
                    plan.burst.uav,
                    int(state[i]),
                    float(ran_s[i]),
                    bits if i == last else 0.0,
                    energy[i],
                    held[i],
                )
            )
        self._check()

    def columns(self) -> dict[str, np.ndarray]:
        """`TRACE_FIELDS` -> its values, rows in the order they were booked (the state by
        name, `wsnsim.sim.radio_states.STATES`)."""
        rows = np.frombuffer(self.values, float).reshape(-1, _WIDTH)
        out = {name: rows[:, i].copy() for i, name in enumerate(TRACE_FIELDS)}
        for name in ("round", "node", "uav"):
            out[name] = out[name].astype(np.int64)
        out["state"] = np.asarray(STATES, object)[out["state"].astype(np.int64)]
        return out


def estimate_rows(world: World, plans: Sequence[Plan]) -> float:
    """Rows the trace of `plans` in `world` should have (inf: unbounded), from each node's
    segments per mission and the missions it lives, at nominal drains (no rate-capacity
    effect, no self-discharge); raises `TraceTooLarge` beyond `MAX_TRACE_ROWS`."""
    settings, radio, k = world.settings, world.radio, world.n_nodes
    limit = math.inf if settings.missions is None else float(settings.missions)
    if settings.duration_s is not None:
        limit = min(limit, math.ceil(settings.duration_s / settings.period_s))
    needed = {"first_dead": 1, "half_dead": (k + 1) // 2, "all_dead": k}.get(settings.until or "")
    total = 0.0
    for plan in plans:
        if not plan.feasible:
            continue
        per_mission, energy = np.ones(k), np.zeros(k)  # the round's closing sleep
        for b in bursts(plan, world.link, radio):
            powers = np.array([world.tx_draw_w[b.node], radio.idle_power_w, radio.wakeup_power_w])
            per_mission[b.node] += len(b.state) + 1  # its segments and the sleep before it
            energy[b.node] += float(powers[b.state] @ b.duration_s)
            energy[b.node] -= radio.asleep_power_w * float(b.duration_s.sum())
        energy += radio.asleep_power_w * settings.period_s
        held = np.array([bt.remaining_j(bt.initial()) for bt in world.batteries])
        with np.errstate(divide="ignore"):
            lives = np.where(energy > 0, np.ceil(held / energy), math.inf)
        missions = np.minimum(lives, limit)
        if needed is not None:  # the run stops at this many deaths
            missions = np.minimum(missions, np.sort(lives)[needed - 1])
        total += float(per_mission @ missions) if np.all(np.isfinite(missions)) else math.inf
    if total > MAX_TRACE_ROWS:
        raise _too_large(total, "the run would write about")
    return total
