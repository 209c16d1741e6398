"""The simulated world built once from a config, and the config-level `simulate`.

`build_world` reads every section the simulator needs (the scenario's numbers, radio,
battery, traffic, the real fading law, the UAV, simulation settings) into one frozen
`wsnsim.sim.World`; the simulator reads only that and the plans, never the config.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np

from wsnsim.channel import fading_law
from wsnsim.config import Battery, Config, ConfigError, Radio, check_simulation
from wsnsim.energy import BatteryModel, RotaryWing, make_battery
from wsnsim.plan import Plan
from wsnsim.scenario import build
from wsnsim.sim.arrivals import TrafficSource
from wsnsim.sim.engine import Controller, SimulationResult
from wsnsim.sim.engine import simulate as simulate_world
from wsnsim.sim.radio_states import RadioProfile
from wsnsim.sim.trace import TraceTooLarge, estimate_rows
from wsnsim.sim.world import Link, Settings, Truth, UavSpec, World

__all__ = [
    "build_world",
    "check_plan",
    "draw_truth",
    "fading_label",
    "node_batteries",
    "plan_params",
    "radio_profile",
    "simulate",
    "traffic_source",
]

TRUTH_SPAWN_KEY = (2,)  # the layout draws from (0,), the simulator's streams from (1,)
CAPACITY_FACTOR_RANGE = (0.3, 1.7)  # the true capacity's factor is clipped to this
SECONDS_PER_YEAR = 365.25 * 86400.0


def simulate(
    config: Config,
    plans: Sequence[Plan],
    progress: Callable[[int], None] | None = None,
    controllers: Mapping[str, Controller] | None = None,
    world: World | None = None,
) -> SimulationResult:
    """Execute each feasible plan under `config` (`wsnsim.sim.simulate` in its world).

    Plans made for another mission are refused (ConfigError), those a controller hands in
    too. `progress` and `controllers` as in `wsnsim.sim.simulate`; the `adaptive` scheme
    needs its closed loop (`wsnsim.adaptive.simulate_closed_loop`). `world`: the one
    `build_world(config)` made, if already built.
    """
    world = build_world(config) if world is None else world
    for plan in plans:
        if plan.feasible:
            check_plan(config, plan)
    checked = {s: _checking(config, c) for s, c in (controllers or {}).items()}
    try:
        if world.settings.trace:
            estimate_rows(world, plans)
        return simulate_world(world, plans, progress, checked, plan_params(plans))
    except TraceTooLarge as err:
        raise ConfigError(str(err)) from None


def _checking(config: Config, controller: Controller) -> Controller:
    def ask(report: Any) -> Plan | None:
        fresh = controller(report)
        if fresh is not None:
            check_plan(config, fresh)
        return fresh

    return ask


def check_plan(config: Config, plan: Plan) -> None:
    """Refuse (ConfigError) a plan made for other nodes, slots or fading blocks."""
    m, k, slots = plan.config.mission, config.sensors.count, config.mission.slots
    if plan.blocks.shape != (k, slots) or (
        (m.slot_s, m.blocks_per_slot) != (config.mission.slot_s, config.mission.blocks_per_slot)
    ):
        raise ConfigError(
            f"--plan: plan {plan.scheme!r} was made for another scenario: "
            f"{plan.blocks.shape} nodes x slots, slot_s {m.slot_s}, blocks_per_slot "
            f"{m.blocks_per_slot}; the config has {(k, slots)}, "
            f"{config.mission.slot_s}, {config.mission.blocks_per_slot}"
        )


def plan_params(plans: Sequence[Plan]) -> dict[str, dict[str, object]]:
    """Per scheme, the labels of its plan the tables repeat: the fading it was made for."""
    return {p.scheme: {"fading_planned": fading_label(p.config.link.fading)} for p in plans}


def draw_truth(config: Config) -> Truth:
    """The world the planner is not told, per node: true capacity (battery.capacity_j times
    a clipped normal factor, `simulation.capacity_spread`), traffic scale and hardware
    failure time (exponential at `simulation.failures_per_year`), drawn once from the seed.

    Its own streams (spawn key (2,)): no other draw moves, whatever these keys are.
    """
    sim, k = config.simulation, config.sensors.count
    if isinstance(sim.traffic_scale, tuple) and len(sim.traffic_scale) != k:
        raise ConfigError(
            f"simulation.traffic_scale: {len(sim.traffic_scale)} values for {k} nodes "
            "(give one value, or one per node)"
        )
    scale = np.broadcast_to(np.asarray(sim.traffic_scale, float), (k,)).copy()
    capacity_seed, failure_seed = np.random.SeedSequence(
        config.seed, spawn_key=TRUTH_SPAWN_KEY
    ).spawn(2)
    z = np.random.default_rng(capacity_seed).standard_normal(k)
    factor = np.clip(1.0 + sim.capacity_spread * z, *CAPACITY_FACTOR_RANGE)
    planned = config.battery.per_node("capacity_j", k)
    failure = np.full(k, np.inf)
    if sim.failures_per_year > 0:
        mean_s = SECONDS_PER_YEAR / sim.failures_per_year
        failure = np.random.default_rng(failure_seed).exponential(mean_s, k)
    return Truth(planned, planned * factor, scale, failure)


def build_world(config: Config) -> World:
    """Everything a simulation of `config` reads, built once (random streams are spawned
    from `config.seed` per run, by the simulator). The planner's nominal values meet the
    truth here (`draw_truth`): the batteries hold the true capacities, the traffic is
    scaled, failures are scheduled."""
    check_simulation(config)  # what `wsnsim plan` does not check, for every caller
    scenario = build(config)
    truth = draw_truth(config)
    radio = radio_profile(config.radio)
    sim, u = config.simulation, config.uav
    propulsion = RotaryWing(**u.propulsion.model_dump())
    uavs = tuple(
        UavSpec(propulsion, config.mission.slot_s, b, u.max_accel_mps2) for b in u.batteries_j()
    )
    link = Link(
        nodes_m=scenario.nodes_m,
        tx_power_w=scenario.tx_power_w,
        altitude_m=scenario.altitude_m,
        ref_gain=scenario.ref_gain,
        exponent=scenario.exponent,
        noise_w=scenario.noise_w,
        snr_gap=scenario.snr_gap,
        bandwidth_hz=scenario.bandwidth_hz,
        slot_s=scenario.slot_s,
        blocks_per_slot=scenario.blocks_per_slot,
        slots=scenario.slots,
    )
    return World(
        seed=config.seed,
        link=link,
        radio=radio,
        tx_draw_w=radio.tx_power_w(scenario.tx_power_w),
        batteries=tuple(node_batteries(config.battery, scenario.n_nodes, truth.capacity_true_j)),
        traffic=traffic_source(config, truth.traffic_scale),
        fading=fading_law(sim.fading or config.link.fading),
        uav=uavs[0],
        uavs=uavs if u.count > 1 else (),
        settings=Settings(
            transmit=sim.transmit,
            arq=sim.arq,
            delay=sim.delay,
            trace=sim.trace,
            period_s=sim.period_s,
            missions=sim.missions,
            until=sim.until,
            duration_s=sim.duration_s,
        ),
        params=_params(config),
        truth=truth,
    )


def _params(config: Config) -> dict[str, object]:
    """The labels every table row repeats (`fading_planned`: the config's own; a plan made
    for another gets its own, `plan_params`)."""
    return {
        "seed": config.seed,
        "outage_target": config.link.outage_target,
        "fading_planned": fading_label(config.link.fading),
        "fading_real": fading_label(config.simulation.fading or config.link.fading),
        "arq": config.simulation.arq,
        "battery": config.battery.kind,
        "battery_capacity_j": _capacity_label(config.battery.capacity_j),
        "radio_profile": config.radio.profile,
        "traffic": config.traffic.model,
        "period_s": config.simulation.period_s,
        "transmit": config.simulation.transmit,
    }


def fading_label(spec: Any) -> str:
    """A fading section as text, e.g. `rician(k=10)`."""
    if spec.model == "rician":
        return f"rician(k={spec.k_factor:g})"
    if spec.model == "nakagami":
        return f"nakagami(m={spec.m:g})"
    return str(spec.model)


def _capacity_label(capacity_j: float | tuple[float, ...]) -> float | str:
    """The capacity as a table value: the number, or the per-node values as `a,b,...` (J)."""
    return capacity_j if isinstance(capacity_j, float) else ",".join(f"{c:g}" for c in capacity_j)


def radio_profile(section: Radio) -> RadioProfile:
    """The profile a config `radio` section names, presets filled in."""
    return RadioProfile(section.profile, **section.values(), datasheet=section.datasheet())


def node_batteries(
    section: Battery, n_nodes: int, capacity_j: np.ndarray | None = None
) -> list[BatteryModel[Any]]:
    """One battery model per node from a config `battery` section (per-node capacity_j and
    initial_soc broadcast, chemistry resolved); equal nodes share one model object.
    `capacity_j` (J, (n,)): the true capacities, in place of the section's."""
    models: dict[tuple, BatteryModel[Any]] = {}
    out = []
    for i in range(n_nodes):
        params = section.model_params(i)
        if capacity_j is not None:
            params["capacity_j"] = float(capacity_j[i])
        key = tuple(sorted(params.items()))
        if key not in models:
            models[key] = make_battery(**params)
        out.append(models[key])
    return out


def traffic_source(config: Config, scale: np.ndarray | None = None) -> TrafficSource:
    """The source a config's `traffic` section describes, its load times `scale` (K,)."""
    t = config.traffic
    buffer = math.inf if t.buffer_bits is None else t.buffer_bits
    period = config.simulation.period_s
    factor = np.ones(config.sensors.count) if scale is None else np.asarray(scale, float)
    scaled = bool(np.any(factor != 1.0))
    if t.model == "fixed":
        data = config.per_node("data_bits")
        return TrafficSource(data * factor if scaled else data, None, buffer, t.packet_bits, period)
    packet = np.full(config.sensors.count, t.packet_bits)
    mean = t.rate_hz * period
    # a scalar mean unless scaled: the same draws as before the key existed
    return TrafficSource(packet, mean * factor if scaled else mean, buffer, t.packet_bits, period)
