"""The simulated world: everything a run reads, built once (`wsnsim.simulation.build_world`).

Pure, frozen data in SI units: the nodes and the link budget the bursts are laid out
with, the radio and its power per state, one battery model per node, the traffic
source, the real fading law, the UAV and the run's settings, and the parameter labels
the tables repeat on every row. The simulator reads only this (and the plans).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from wsnsim.channel import FadingLaw
from wsnsim.energy import BatteryModel, PropulsionModel
from wsnsim.sim.arrivals import TrafficSource
from wsnsim.sim.radio_states import RadioProfile

__all__ = ["Link", "Settings", "Truth", "UavSpec", "World"]


@dataclass(frozen=True, eq=False)
class Link:
    """The nodes and the link budget: K nodes, M slots of L fading blocks each."""

    nodes_m: np.ndarray  # (K, 2) SN ground positions w_k, m
    tx_power_w: np.ndarray  # (K,) radiated power P_k, W
    altitude_m: float  # H
    ref_gain: float  # beta_0, linear
    exponent: float  # alpha
    noise_w: float  # sigma^2, W
    snr_gap: float  # Gamma, linear
    bandwidth_hz: float  # B
    slot_s: float  # delta_t
    blocks_per_slot: int  # L
    slots: int  # M

    @property
    def n_nodes(self) -> int:
        """K."""
        return len(self.nodes_m)


@dataclass(frozen=True, eq=False)
class UavSpec:
    """The UAV's propulsion (rotary wing), slot length (s), on-board energy per mission (J,
    None: unlimited) and acceleration limit (m/s^2, None: none)."""

    propulsion: PropulsionModel
    slot_s: float
    battery_j: float | None = None
    max_accel_mps2: float | None = None


@dataclass(frozen=True)
class Settings:
    """How a run goes: transmit mode, ARQ, delay statistics and when it stops."""

    transmit: str = "schedule"  # every planned block ("schedule") or only the bits held
    arq: bool = True  # outage bits stay buffered (True) or are lost
    delay: bool = False  # per-packet delay and age of information
    trace: bool = False  # one row per radio-state interval of every node (wsnsim.sim.trace)
    period_s: float = 3600.0  # one mission starts every period_s
    missions: int | None = 1  # no mission from this round on; None: unlimited
    until: str | None = None  # stop at the first, half or all deaths ("first_dead", ...)
    duration_s: float | None = None  # stop at this simulated time, s


@dataclass(frozen=True, eq=False)
class Truth:
    """Where the world differs from what the planner is told, per node (K,) each: the
    rated capacity the planner assumes and the one the battery has, J, the traffic's
    multiple of the configured load, and when the node's hardware fails, s (inf: never)."""

    capacity_planned_j: np.ndarray
    capacity_true_j: np.ndarray
    traffic_scale: np.ndarray
    failure_s: np.ndarray


@dataclass(frozen=True, eq=False)
class World:
    """What a simulation reads: K nodes, their radio, batteries and traffic, the channel's
    real fading law, the UAV, the settings, and `params` (column -> the value every row of
    the tables repeats: seed, fading, ARQ, battery, radio, traffic, period, transmit)."""

    seed: int  # numpy SeedSequence entropy of the run's random streams
    link: Link
    radio: RadioProfile
    tx_draw_w: np.ndarray  # (K,) power each node draws while transmitting, W
    batteries: tuple[BatteryModel[Any], ...]  # one per node (equal nodes may share one)
    traffic: TrafficSource
    fading: FadingLaw  # the real law of |rho|^2 (the planner may assume another)
    uav: UavSpec  # the one UAV, or UAV 0 of several
    settings: Settings
    params: Mapping[str, object]
    # the truth the planner is not told (wsnsim.simulation.Truth): None, the world as planned
    truth: Truth | None = None
    uavs: tuple[UavSpec, ...] = ()  # every UAV when there are several (), else just `uav`

    @property
    def fleet(self) -> tuple[UavSpec, ...]:
        """Every UAV's spec, U of them."""
        return self.uavs or (self.uav,)

    @property
    def n_nodes(self) -> int:
        """K."""
        return self.link.n_nodes
