"""The checks only a simulation needs: `wsnsim plan` validates what planning needs (the
`Config` model); `simulate`, `run`, a simulating sweep and every world the simulator builds
(`wsnsim.simulation.build_world`) also call `check_simulation`, before anything is planned or
simulated."""

from __future__ import annotations

import math

from wsnsim.config.base import (
    MAX_MISSION_PACKETS,
    MAX_NODE_MISSIONS,
    MAX_PERIOD_SLOTS,
    MAX_POISSON_MEAN,
    MAX_SLOT_BLOCKS,
    ConfigError,
)
from wsnsim.config.errors import bounded
from wsnsim.config.root import Config

__all__ = ["check_simulation"]


def check_simulation(config: Config) -> Config:
    """`config` if it can be simulated within the limits, else raise a one-line ConfigError:
    missions that do not overlap, a radio that runs the link, draws and rounds that fit in
    memory, a run bounded only by deaths that ends, the packets of a mission in memory."""
    for problem in (_timing, _radio_runs_link, _resources, _never_ends, _packets):
        message = problem(config)
        if message:
            raise ConfigError(bounded(message))
    return config


def _timing(config: Config) -> str | None:
    """The wake-up fits in a slot, and one mission ends before the next begins."""
    wakeup_s = config.radio.values()["wakeup_s"]
    if wakeup_s >= config.mission.slot_s:
        return "radio.wakeup_s must be shorter than mission.slot_s"
    if config.simulation.period_s < config.mission.duration_s + wakeup_s:
        return (
            "simulation.period_s must be >= mission.duration_s + radio.wakeup_s "
            "(missions may not overlap)"
        )
    return None


def _radio_runs_link(config: Config) -> str | None:
    """A datasheet radio must transmit the link's powers at its bandwidth and best rate."""
    sheet = config.radio.datasheet()
    if sheet is None:
        return None
    from wsnsim.energy.radios import link_problem

    power = config.per_node("tx_power_w")
    problem = link_problem(sheet, power, config.link.bandwidth_hz, config.peak_rates_bps_hz())
    if problem is None:
        return None
    return f"{problem[0]}: {problem[1]} (radio.profile: {sheet.name})"


def _resources(config: Config) -> str | None:
    """The fading draws of a mission, the timing resolution and the rounds table fit."""
    mission, sim, k = config.mission, config.simulation, config.sensors.count
    limits = (
        (mission.slots * mission.blocks_per_slot, MAX_SLOT_BLOCKS,
         "config: mission slots x blocks_per_slot"),
        (sim.period_s / mission.slot_s, MAX_PERIOD_SLOTS, "simulation.period_s / mission.slot_s"),
    )  # fmt: skip
    for value, limit, what in limits:
        if value > limit:
            return f"{what} is {value:.3g}; at most {limit:.3g}"
    bounds = (sim.missions, sim.duration_s and math.ceil(sim.duration_s / sim.period_s))
    missions = [n for n in bounds if n]
    if missions and k * min(missions) > MAX_NODE_MISSIONS:
        return (
            f"config: simulation: {min(missions)} missions x {k} sensors is "
            f"{k * min(missions):.3g} node-rounds; at most {MAX_NODE_MISSIONS:.3g} "
            "(simulation.missions, duration_s)"
        )
    return None


def _never_ends(config: Config) -> str | None:
    """A run bounded only by deaths must end within MAX_NODE_MISSIONS node-rounds."""
    sim = config.simulation
    if sim.until is None or sim.missions is not None or sim.duration_s is not None:
        return None
    missions = config.missions_to_deaths()
    k = config.sensors.count
    if missions * k <= MAX_NODE_MISSIONS:
        return None
    return (
        f"simulation.until: {sim.until} can take up to {missions:.3g} missions (battery "
        "capacity over the least energy a node can spend per mission), more than "
        f"{MAX_NODE_MISSIONS // k} for {k} nodes: bound the run with simulation.missions "
        "or simulation.duration_s"
    )


def _packets(config: Config) -> str | None:
    """With delays, every packet of a mission is held in memory; Poisson counts are drawn by
    numpy, whose sampler takes means up to about 9.2e18."""
    from wsnsim.targets import mission_packets

    t, k = config.traffic, config.sensors.count
    if t.model == "poisson" and t.rate_hz * config.simulation.period_s > MAX_POISSON_MEAN:
        return (
            f"traffic.rate_hz: {t.rate_hz:.3g} /s x simulation.period_s is "
            f"{t.rate_hz * config.simulation.period_s:.3g} packets per node and mission on "
            f"average; at most {MAX_POISSON_MEAN:.3g}"
        )
    if not config.simulation.delay:
        return None  # no per-packet work: the buffers hold bits
    total = float(mission_packets(config).sum())
    if total <= MAX_MISSION_PACKETS:
        return None
    if t.model == "fixed":
        key, what = "traffic.packet_bits", "sensors.data_bits / traffic.packet_bits"
        fix = "raise traffic.packet_bits"
    else:
        key, what = "traffic.rate_hz", "rate_hz x simulation.period_s, its 1 - 1e-9 quantile"
        fix = "lower traffic.rate_hz"
    return (
        f"{key}: {total:.3g} packets in one mission ({k} nodes x {what}) with simulation.delay; "
        f"at most {MAX_MISSION_PACKETS:.3g} (each packet's delay is tracked in memory): "
        f"{fix} or set simulation.delay: false"
    )
