"""The checks only a simulation needs: `wsnsim plan` validates what planning needs (the
`Config` model); `simulate`, `run` and a simulating sweep also call `check_simulation`,
before anything is planned or simulated."""

from __future__ import annotations

from wsnsim.config.base import (
    MAX_MISSION_PACKETS,
    MAX_NODE_MISSIONS,
    MAX_POISSON_MEAN,
    ConfigError,
)
from wsnsim.config.errors import bounded
from wsnsim.config.root import Config

__all__ = ["check_simulation"]


def check_simulation(config: Config) -> Config:
    """`config` if it can be simulated within the limits, else raise a one-line ConfigError:
    a run bounded only by deaths must end, and the packets of a mission must fit in memory."""
    for problem in (_never_ends, _packets):
        message = problem(config)
        if message:
            raise ConfigError(bounded(message))
    return config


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
