"""The UAV: flies the plan mission after mission, waking and putting the SNs to sleep.

Its position in slot m is the plan's q[m] (the paper's discretisation); the
channel each block sees there is fixed per plan and lives in the bursts
(`wsnsim.sim.schedule`). Its propulsion energy is reported, not optimised.
"""

from __future__ import annotations

from collections.abc import Callable, Generator, Sequence
from dataclasses import dataclass
from itertools import groupby
from typing import Any

import numpy as np
import simpy

from wsnsim.config import Config
from wsnsim.energy import uav_energy_j
from wsnsim.sim.node import Clock, Node
from wsnsim.sim.schedule import Burst

__all__ = ["Uav", "propulsion_energy_j", "uav_process"]


@dataclass(frozen=True)
class Uav:
    """The UAV's commands of one mission: (time after slot 0 in s, [(node, burst or -1)]).

    A burst index wakes that node for that burst; -1 tells it to sleep.
    """

    commands: tuple[tuple[float, tuple[tuple[int, int], ...]], ...]

    @classmethod
    def for_bursts(cls, bursts: Sequence[Burst]) -> Uav:
        """Beacons at each burst's wake-up and sleep commands at its end, in time order.

        A node's bursts are numbered in time order, as in `Node.bursts`.
        """
        seen: dict[int, int] = {}
        actions = []
        for b in sorted(bursts, key=lambda b: b.wake_s):
            own = seen[b.node] = seen.get(b.node, -1) + 1
            actions += [(b.wake_s, 1, b.node, own), (b.end_s, 0, b.node, -1)]
        actions.sort()  # at equal times, sleep commands go first
        commands = tuple(
            (t, tuple((node, burst) for _, _, node, burst in group))
            for t, group in groupby(actions, key=lambda a: a[0])
        )
        return cls(commands)


def propulsion_energy_j(config: Config, trajectory_m: np.ndarray) -> float:
    """Rotary-wing propulsion energy of one mission along `trajectory_m` (M, 2), J.

    The planner's and the tables' function (`wsnsim.energy.uav_energy_j`).
    """
    return uav_energy_j(config, trajectory_m)


def uav_process(
    env: simpy.Environment,
    uav: Uav,
    nodes: Sequence[Node],
    clock: Clock,
    start_round: Callable[[int], None],
    end_mission: Callable[[int], None],
    done: simpy.Event,
) -> Generator[simpy.Event, Any, None]:
    """Fly one mission per round until the clock says stop; then trigger `done`.

    `start_round(n)` books the round as the UAV sets off; `end_mission(n)` after
    its last command.
    """
    n = 0
    while clock.flies(n):
        yield env.timeout(clock.round_start_s(n) - env.now)
        start_round(n)
        for t, group in uav.commands:
            yield env.timeout(clock.at_s(n, t) - env.now)
            for k, burst in group:
                if burst < 0:
                    nodes[k].go_to_sleep()
                else:
                    nodes[k].wake_up(burst)
        end_mission(n)
        n += 1
    yield env.timeout(clock.round_start_s(n) - env.now)
    if not done.triggered:
        done.succeed()
