"""The UAV: flies the plan mission after mission, waking and putting the SNs to sleep.

Its position in slot m is the plan's q[m] (the paper's discretisation); the
channel each block sees there is fixed per plan and lives in the bursts
(`wsnsim.sim.bursts`). Its propulsion energy is reported with the planner's
function (`wsnsim.energy.mission_energy_j`); with an on-board energy per mission
(`UavSpec.battery_j`) it is drained slot by slot in
every mission (recharged between missions) and, when it runs out, the UAV
sends no more wake-up beacons that mission (bursts under way finish).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Generator, Sequence
from dataclasses import dataclass
from itertools import groupby
from typing import Any, Protocol

import numpy as np
import simpy

from wsnsim.energy import mission_energy_j, slot_energy_j
from wsnsim.sim.bursts import Burst
from wsnsim.sim.node import Clock, Node
from wsnsim.sim.world import UavSpec

__all__ = ["Uav", "depletion_s", "fleet_orders", "plan_warnings", "uav_process"]


@dataclass(frozen=True)
class Uav:
    """The UAV's commands of one mission: (time after slot 0 in s, [(node, burst or -1)]).

    A burst index wakes that node for that burst; -1 tells it to sleep.
    `depleted_s`: when its on-board energy runs out, s after slot 0 (inf: never).
    """

    commands: tuple[tuple[float, tuple[tuple[int, int], ...]], ...]
    depleted_s: float = math.inf

    @classmethod
    def for_bursts(
        cls, bursts: Sequence[Burst], depleted_s: float = math.inf, uav: int | None = None
    ) -> Uav:
        """Beacons at each burst's wake-up and sleep commands at its end, in time order;
        with `uav`, only the commands that UAV sends (`Burst.uav`, `Burst.sleep_uav`).

        A node's bursts are numbered in time order, as in `Node.bursts`.
        """
        seen: dict[int, int] = {}
        actions = []
        for b in sorted(bursts, key=lambda b: b.wake_s):
            own = seen[b.node] = seen.get(b.node, -1) + 1
            if uav is None or b.uav == uav:
                actions.append((b.wake_s, 1, b.node, own))
            if uav is None or b.sleep_uav == uav:
                actions.append((b.end_s, 0, b.node, -1))
        actions.sort()  # at equal times, sleep commands go first
        commands = tuple(
            (t, tuple((node, burst) for _, _, node, burst in group))
            for t, group in groupby(actions, key=lambda a: a[0])
        )
        return cls(commands, depleted_s)


class Orders(Protocol):
    """The commands of the plan in force (a `Uav`, or a holder a new plan swaps)."""

    @property
    def commands(self) -> tuple[tuple[float, tuple[tuple[int, int], ...]], ...]: ...

    @property
    def depleted_s(self) -> float: ...


def depletion_s(uav: UavSpec, trajectory_m: np.ndarray) -> float:
    """When the on-board energy runs out along `trajectory_m`, s after slot 0 (inf: it lasts).

    Slot m's energy (`wsnsim.energy.slot_energy_j`) is spent at a constant rate
    over the slot.
    """
    battery = uav.battery_j
    if battery is None:
        return math.inf
    slot = uav.slot_s
    per_slot = slot_energy_j(uav.propulsion, trajectory_m, slot)
    spent = np.cumsum(per_slot)
    m = int(np.searchsorted(spent, battery, side="right"))
    if m >= len(spent):
        return math.inf
    before = spent[m - 1] if m else 0.0
    return float(slot * (m + (battery - before) / per_slot[m]))


def fleet_orders(
    fleet: Sequence[UavSpec], trajectories_m: np.ndarray, mission: Sequence[Burst]
) -> list[Uav]:
    """Each UAV's commands of a mission (U of them, trajectories (U, M, 2) m): one UAV
    sends every command; of several, each its own bursts' (`Uav.for_bursts`)."""
    if len(trajectories_m) == 1:
        return [Uav.for_bursts(mission, depletion_s(fleet[0], trajectories_m[0]))]
    return [
        Uav.for_bursts(mission, depletion_s(spec, q), u)
        for u, (spec, q) in enumerate(zip(fleet, trajectories_m, strict=True))
    ]


def plan_warnings(uav: UavSpec, trajectory_m: np.ndarray, rtol: float = 1e-6) -> str:
    """What a plan (made for another config) breaks of this UAV, "; "-joined, or "".

    Accelerations above `max_accel_mps2` (from rest to rest, as the planner poses
    them) and a mission needing more than `battery_j`; the messages name the config keys.
    """
    out = []
    a_max, battery = uav.max_accel_mps2, uav.battery_j
    if a_max is not None and len(trajectory_m) >= 2:
        q = np.vstack([trajectory_m[:1], trajectory_m, trajectory_m[-1:]])
        accel = np.linalg.norm(q[2:] - 2.0 * q[1:-1] + q[:-2], axis=1) / uav.slot_s**2
        over = accel > a_max * (1 + rtol)
        if over.any():
            out.append(
                f"the plan accelerates at up to {accel.max():.4g} m/s^2 in {int(over.sum())} "
                f"slots, more than uav.max_accel_mps2 = {a_max:g}"
            )
    if (
        battery is not None
        and (need := mission_energy_j(uav.propulsion, trajectory_m, uav.slot_s)) > battery
    ):
        out.append(
            f"the plan needs {need:.6g} J of propulsion per mission, more than "
            f"uav.battery_j = {battery:.6g} J"
        )
    return "; ".join(out)


def uav_process(
    env: simpy.Environment,
    uav: Orders,
    nodes: Sequence[Node],
    clock: Clock,
    start_round: Callable[[int], None],
    end_mission: Callable[[int], None],
    done: simpy.Event,
    on_depleted: Callable[[int, float], None] | None = None,
) -> Generator[simpy.Event, Any, None]:
    """Fly one mission per round until the clock says stop; then trigger `done`.

    `start_round(n)` books the round as the UAV sets off; `end_mission(n)` after
    its last command; `on_depleted(n, t)` when its energy runs out in mission n,
    t s after slot 0 (no wake-up beacon is sent after that in the mission).
    """
    n = 0
    while clock.flies(n):
        yield env.timeout(clock.round_start_s(n) - env.now)
        start_round(n)
        flying = True
        for t, group in uav.commands:
            if flying and t >= uav.depleted_s:
                yield env.timeout(clock.at_s(n, uav.depleted_s) - env.now)
                flying = False
                if on_depleted is not None:
                    on_depleted(n, uav.depleted_s)
            yield env.timeout(clock.at_s(n, t) - env.now)
            for k, burst in group:
                if burst < 0:
                    nodes[k].go_to_sleep()
                elif flying:
                    nodes[k].wake_up(burst)
        if flying and math.isfinite(uav.depleted_s):  # after the last command
            yield env.timeout(max(clock.at_s(n, uav.depleted_s) - env.now, 0.0))
            if on_depleted is not None:
                on_depleted(n, uav.depleted_s)
        end_mission(n)
        n += 1
    yield env.timeout(clock.round_start_s(n) - env.now)
    if not done.triggered:
        done.succeed()
