"""Run plans through the discrete-event simulation and collect the tables.

Each scheme gets its own SimPy environment with one UAV and K node processes.
Randomness comes only from generators spawned from the scenario seed (spawn key
(1,); the random layout uses (0,)): one fading stream per node, one traffic
stream and one for the packets' generation times, the same for every scheme, so
schemes see comparable draws.
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable, Generator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import simpy

from wsnsim.channel import fading_law
from wsnsim.config import Config, ConfigError
from wsnsim.energy import reported_energy_j
from wsnsim.plan import Plan
from wsnsim.results import (
    ROUND_AOI,
    ROUND_SNAPSHOTS,
    ROUND_TALLIES,
    SimulationRecord,
    delay_table,
    lifetime_table,
    rounds_table,
    simulation_summary,
)
from wsnsim.scenario import Scenario, build
from wsnsim.sim.battery import node_batteries
from wsnsim.sim.node import AOI_KEYS, Clock, Node
from wsnsim.sim.radio import RadioProfile
from wsnsim.sim.schedule import bursts
from wsnsim.sim.traffic import traffic_source
from wsnsim.sim.uav import Uav, depletion_s, plan_warnings, propulsion_energy_j, uav_process

__all__ = [
    "Controller",
    "NetworkReport",
    "SimulationResult",
    "fading_label",
    "simulate",
    "write_simulation",
]

SIM_SPAWN_KEY = (1,)


@dataclass(frozen=True, eq=False)
class SimulationResult:
    """The simulation's tidy tables (columns in `wsnsim.results`)."""

    rounds: pd.DataFrame
    lifetime: pd.DataFrame
    summary: pd.DataFrame
    delay: pd.DataFrame | None = None  # per (scheme, node): delay, age of information, queue
    delay_histograms: dict[str, list[Any]] | None = None  # per scheme, per node (LogHistogram)
    replans: pd.DataFrame | None = None  # the closed loop's replans (wsnsim.adaptive)


@dataclass(frozen=True, eq=False)
class NetworkReport:
    """What the nodes report as mission `mission` (from 0) starts, its data handed over:
    each node's usable energy from its own fuel gauge (not the hidden battery state;
    `wsnsim.energy.reported_energy_j`), J, its buffered bits, and whether it answers."""

    mission: int
    energy_j: np.ndarray  # (K,), 0 for a dead node
    backlog_bits: np.ndarray  # (K,)
    alive: np.ndarray  # (K,) bool


# A closed loop above the simulator: given the report, a new Plan to fly from this mission
# on, or None to keep the current one. The simulator never plans (no cvxpy here).
Controller = Callable[[NetworkReport], "Plan | None"]


def simulate(
    config: Config,
    plans: Sequence[Plan],
    progress: Callable[[int], None] | None = None,
    controllers: dict[str, Controller] | None = None,
) -> SimulationResult:
    """Execute each feasible plan under `config` (infeasible ones get a summary row only).

    `progress(1)` is called after every simulated mission (as `tqdm.update`).
    `controllers[scheme]`, if given, is asked at every mission start (`NetworkReport`)
    and may hand in a new plan for that scheme (same nodes and slots).
    """
    scenario = build(config)
    controllers = controllers or {}
    records = [
        _run(config, scenario, plan, progress, controllers.get(plan.scheme))
        if plan.feasible
        else _skipped(config, plan)
        for plan in plans
    ]
    return SimulationResult(
        rounds_table(records),
        lifetime_table(records),
        simulation_summary(records),
        delay_table(records),
        {r.scheme: r.delays for r in records if r.feasible},
    )


def fading_label(spec: Any) -> str:
    """A fading section as text, e.g. `rician(k=10)`."""
    if spec.model == "rician":
        return f"rician(k={spec.k_factor:g})"
    if spec.model == "nakagami":
        return f"nakagami(m={spec.m:g})"
    return spec.model


def _params(config: Config, plan: Plan) -> dict[str, object]:
    return {
        "seed": config.seed,
        "outage_target": config.link.outage_target,
        "fading_planned": fading_label(plan.config.link.fading),
        "fading_real": fading_label(config.simulation.fading or config.link.fading),
        "arq": config.simulation.arq,
        "battery": config.battery.kind,
        "battery_capacity_j": _capacity_label(config.battery.capacity_j),
        "radio_profile": config.radio.profile,
        "traffic": config.traffic.model,
        "period_s": config.simulation.period_s,
        "transmit": config.simulation.transmit,
    }


def _capacity_label(capacity_j: float | tuple[float, ...]) -> float | str:
    """The capacity as a table value: the number, or the per-node values as `a,b,...` (J)."""
    return capacity_j if isinstance(capacity_j, float) else ",".join(f"{c:g}" for c in capacity_j)


def _skipped(config: Config, plan: Plan) -> SimulationRecord:
    none = np.zeros(0)
    return SimulationRecord(
        scheme=plan.scheme,
        feasible=False,
        reason=plan.reason,
        params=_params(config, plan),
        per_round={},
        round_start_s=none,
        round_s=none,
        death_s=none,
        theta_design_j=plan.theta_block_j,
        uav_energy_j=math.nan,
    )


def _check(config: Config, scenario: Scenario, plan: Plan) -> None:
    m = plan.config.mission
    if plan.blocks.shape != (scenario.n_nodes, scenario.slots) or (
        (m.slot_s, m.blocks_per_slot) != (config.mission.slot_s, config.mission.blocks_per_slot)
    ):
        raise ConfigError(
            f"--plan: plan {plan.scheme!r} was made for another scenario: "
            f"{plan.blocks.shape} nodes x slots, slot_s {m.slot_s}, blocks_per_slot "
            f"{m.blocks_per_slot}; the config has {(scenario.n_nodes, scenario.slots)}, "
            f"{config.mission.slot_s}, {config.mission.blocks_per_slot}"
        )


_BOOK_FLOATS = (*ROUND_TALLIES, "backlog_bits", "battery_j", "battery_reported_j", *AOI_KEYS)


class _Book:
    """Round records: the nodes' tallies and end-of-round snapshots, one (K, columns)
    matrix a round."""

    def __init__(self, nodes: Sequence[Node]) -> None:
        self.nodes = nodes
        self.rows: list[list[list[float]]] = []
        self.alive: list[list[bool]] = []
        self.start_s: list[float] = []
        self.length_s: list[float] = []

    def open(self, now: float) -> None:
        self.start_s.append(now)

    def close(self, now: float) -> None:
        row = []
        for n in self.nodes:
            tally, aoi = n.tally, n.aoi
            row.append(
                [
                    *[tally[c] for c in ROUND_TALLIES],
                    n.buffer_bits,
                    n.battery.remaining_j(n.state),
                    reported_energy_j(n.battery, n.state),
                    *[aoi[c] for c in AOI_KEYS],
                ]
            )
            n.tally = dict.fromkeys(tally, 0.0)
            n.aoi = dict.fromkeys(AOI_KEYS, math.nan)
        self.rows.append(row)
        self.alive.append([n.alive for n in self.nodes])
        self.length_s.append(now - self.start_s[-1])

    def per_round(self) -> dict[str, np.ndarray]:
        values = np.array(self.rows, float).reshape(len(self.rows), len(self.nodes), -1)
        out = {c: values[:, :, i] for i, c in enumerate(_BOOK_FLOATS)}
        out["alive"] = np.array(self.alive, bool).reshape(len(self.rows), len(self.nodes))
        columns = ROUND_TALLIES + ROUND_SNAPSHOTS + ROUND_AOI
        return {c: out[c] for c in columns}


def _alarm(env: simpy.Environment, at_s: float, stop: simpy.Event) -> Generator:
    yield env.timeout(at_s)
    if not stop.triggered:
        stop.succeed()


class _Commands:
    """The UAV's commands of the plan in force (read by `uav_process` at each mission)."""

    def __init__(self, uav: Uav) -> None:
        self.commands, self.depleted_s = uav.commands, uav.depleted_s


def _run(
    config: Config,
    scenario: Scenario,
    plan: Plan,
    progress: Callable[[int], None] | None,
    controller: Controller | None = None,
) -> SimulationRecord:
    _check(config, scenario, plan)
    sim = config.simulation
    k = scenario.n_nodes
    radio = RadioProfile.from_config(config.radio)
    batteries = node_batteries(config.battery, k)
    law = fading_law(sim.fading or config.link.fading)
    traffic = traffic_source(config)
    *fading_seeds, traffic_seed, times_seed = np.random.SeedSequence(
        config.seed, spawn_key=SIM_SPAWN_KEY
    ).spawn(k + 2)  # the first k + 1 streams are those of a run without generation times
    traffic_rng = np.random.default_rng(traffic_seed)
    times_rng = np.random.default_rng(times_seed) if sim.delay else None

    env = simpy.Environment()
    stop = env.event()
    clock = Clock(sim.period_s, radio.wakeup_s, sim.missions)
    needed = {None: math.inf, "first_dead": 1, "half_dead": (k + 1) // 2, "all_dead": k}[sim.until]
    dead = []

    def on_death(node: Node) -> None:
        dead.append(node.index)
        if len(dead) >= needed and not stop.triggered:
            stop.succeed()

    mission = bursts(plan, scenario, radio)
    tx_power = radio.tx_power_w(scenario.tx_power_w)
    nodes = [
        Node(
            index=i,
            bursts=[b for b in mission if b.node == i],
            battery=batteries[i],
            radio=radio,
            tx_power_w=float(tx_power[i]),
            law=law,
            rng=np.random.default_rng(fading_seeds[i]),
            arq=sim.arq,
            clock=clock,
            on_death=on_death,
            transmit=sim.transmit,
            track_delay=sim.delay,
        )
        for i in range(k)
    ]
    book = _Book(nodes)

    def start_round(n: int) -> None:
        if n:
            for node in nodes:
                if node.alive:
                    node.settle(env.now)
            book.close(env.now)
        book.open(env.now)
        new = traffic.arrive(
            traffic_rng, np.array([node.buffer_bits for node in nodes]), env.now, times_rng
        )
        if controller is not None:
            alive = np.array([node.alive for node in nodes])
            report = NetworkReport(
                mission=n,
                energy_j=np.array(
                    [reported_energy_j(nd.battery, nd.state) if nd.alive else 0.0 for nd in nodes]
                ),
                backlog_bits=np.array([nd.buffer_bits for nd in nodes]) + new.admitted * alive,
                alive=alive,
            )
            fresh = controller(report)
            if fresh is not None:
                _check(config, scenario, fresh)
                mission = bursts(fresh, scenario, radio)
                for node in nodes:
                    node.set_bursts([b for b in mission if b.node == node.index])
                swapped = Uav.for_bursts(mission, depletion_s(config, fresh.trajectory_m))
                flown.commands, flown.depleted_s = swapped.commands, swapped.depleted_s
        admitted, generated, dropped = (
            new.admitted.tolist(),
            new.generated.tolist(),
            new.dropped.tolist(),
        )  # Python floats: cheaper scalar arithmetic in the nodes, the same values
        for node in nodes:
            if node.alive:
                i = node.index
                packets = None if new.packets is None else new.packets[i]
                node.start_round(admitted[i], generated[i], dropped[i], packets)

    def end_mission(n: int) -> None:
        if progress is not None:
            progress(1)

    depleted: list[float] = []  # issue 9: missions in which the UAV's energy ran out

    def on_depleted(n: int, t: float) -> None:
        depleted.append(t)

    flown = _Commands(Uav.for_bursts(mission, depletion_s(config, plan.trajectory_m)))
    env.process(uav_process(env, flown, nodes, clock, start_round, end_mission, stop, on_depleted))
    for node in nodes:
        node.start(env)
    if sim.duration_s is not None:
        env.process(_alarm(env, sim.duration_s, stop))
    env.run(until=stop)
    for node in nodes:
        node.stop(env.now)
    book.close(env.now)
    per_round = book.per_round()
    for node in nodes:  # ages of information resolved in bulk (lossless FIFOs)
        if node.fifo is not None:
            node.fifo.resolve()
            for rounds, aoi in node.fifo.aoi:
                per_round["aoi_s"][rounds, node.index] = aoi
            for rounds, peak in node.fifo.peak:
                per_round["peak_aoi_s"][rounds, node.index] = peak

    return SimulationRecord(
        scheme=plan.scheme,
        feasible=True,
        reason="",
        params=_params(config, plan),
        per_round=per_round,
        round_start_s=np.array(book.start_s),
        round_s=np.array(book.length_s),
        death_s=np.array([node.death_s for node in nodes]),
        theta_design_j=plan.theta_block_j,
        uav_energy_j=propulsion_energy_j(config, plan.trajectory_m),
        uav_depleted_missions=len(depleted),
        uav_depleted_s=depleted[0] if depleted else math.nan,
        uav_warning=plan_warnings(config, plan.trajectory_m),
        delays=[node.delays for node in nodes] if sim.delay else None,
    )


def _backlog_growth_bits(summary: pd.DataFrame) -> dict[str, float]:
    """scheme -> its fastest-growing node's backlog growth per mission, bit (summary.csv's
    `backlog_growth_max_bits`), 0 where every queue is stable (`queues_stable`)."""
    growing = ~summary["queues_stable"].eq(True)
    growth = summary["backlog_growth_max_bits"].where(growing, 0.0).fillna(0.0).clip(lower=0.0)
    return dict(zip(summary["scheme"].astype(str), growth.astype(float), strict=True))


def write_simulation(result: SimulationResult, out_dir: Path) -> list[Path]:
    """Write rounds.parquet, lifetime.csv, summary.csv, delay.csv, alive.png,
    energy_by_state.png and (with delays tracked) delay.png.

    Each file is written under a temporary name and renamed, so none is left half-written.
    """
    from wsnsim.plots import plot_alive, plot_energy_by_state  # matplotlib only when writing
    from wsnsim.plots_delay import plot_delay

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    writers: dict[str, Callable[[Path], object]] = {
        "rounds.parquet": lambda p: result.rounds.to_parquet(p, index=False),
        "lifetime.csv": lambda p: result.lifetime.to_csv(p, index=False),
        "summary.csv": lambda p: result.summary.to_csv(p, index=False),
        "delay.csv": lambda p: result.delay.to_csv(p, index=False),
        "alive.png": lambda p: plot_alive(result.rounds, p),
        "energy_by_state.png": lambda p: plot_energy_by_state(result.rounds, p),
    }
    if result.delay is None:
        del writers["delay.csv"]
    if result.replans is not None:
        writers["replans.csv"] = lambda p: result.replans.to_csv(p, index=False)
    if result.delay_histograms and any(h is not None for h in result.delay_histograms.values()):
        writers["delay.png"] = lambda p: plot_delay(
            {s: h for s, h in result.delay_histograms.items() if h is not None},
            p,
            _backlog_growth_bits(result.summary),
        )
    written = []
    for name, write in writers.items():
        tmp = out_dir / f".{name}.{os.getpid()}.tmp"
        try:
            write(tmp)
            os.replace(tmp, out_dir / name)
        except BaseException:
            tmp.unlink(missing_ok=True)
            raise
        written.append(out_dir / name)
    return written
