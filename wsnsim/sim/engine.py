"""Run plans through the discrete-event simulation and collect the tables.

Each scheme gets its own SimPy environment with one UAV process; the nodes act on
its commands and on their own timers (`wsnsim.sim.node`). The simulation reads only a
`World` (`wsnsim.simulation.build_world` makes one from a config) and the plans.
Randomness comes only from generators spawned from the world's seed (spawn key
(1,); the random layout uses (0,)): one fading stream per node, one traffic
stream and one for the packets' generation times, the same for every scheme, so
schemes see comparable draws.
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable, Generator, Mapping, Sequence
from dataclasses import dataclass
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import simpy

from wsnsim.energy import mission_energy_j, reported_energy_j
from wsnsim.plan import Plan
from wsnsim.results import (
    ENERGY_STATE_COLUMNS,
    ROUND_AOI,
    ROUND_SNAPSHOTS,
    ROUND_TALLIES,
    SimulationRecord,
    delay_table,
    lifetime_table,
    nodes_table,
    rounds_table,
    simulation_summary,
    trace_table,
    uavs_table,
)
from wsnsim.sim.arrivals import Arrivals
from wsnsim.sim.bursts import bursts
from wsnsim.sim.node import AOI_KEYS, Clock, Node
from wsnsim.sim.trace import Trace
from wsnsim.sim.uav import Uav, fleet_orders, plan_warnings, uav_process
from wsnsim.sim.world import World

__all__ = [
    "Controller",
    "NetworkReport",
    "SimulationResult",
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
    # per scheme, per node (LogHistogram; None without delays)
    delay_histograms: dict[str, Sequence[Any] | None] | None = None
    replans: pd.DataFrame | None = None  # the closed loop's replans (wsnsim.adaptive)
    replan_nodes: pd.DataFrame | None = None  # per (replan, node): what the loop estimated
    nodes: pd.DataFrame | None = None  # per (scheme, node): the world's truth and the deaths
    trace: pd.DataFrame | None = None  # per radio-state interval (simulation.trace)
    uavs: pd.DataFrame | None = None  # per (scheme, UAV), several UAVs only


@dataclass(frozen=True, eq=False)
class NetworkReport:
    """What the nodes report as mission `mission` (from 0) starts, its data handed over:
    each node's usable energy from its own fuel gauge (not the hidden battery state;
    `wsnsim.energy.reported_energy_j`), J, its buffered bits, and whether it answers."""

    mission: int
    energy_j: np.ndarray  # (K,), 0 for a dead node: the gauge's SoC x the rated capacity
    backlog_bits: np.ndarray  # (K,)
    alive: np.ndarray  # (K,) bool
    # what else the nodes tell (None where a caller does not give it), (K,) each:
    soc: np.ndarray | None = None  # the fuel gauge's state of charge, in its steps
    used_j: np.ndarray | None = None  # drawn last round by the node's own metering, J
    # the same by radio state (K, 4), J, in `wsnsim.results.ENERGY_STATE_COLUMNS` order
    used_by_state_j: np.ndarray | None = None
    generated_bits: np.ndarray | None = None  # sensed for this mission (the offered load)
    delivered_bits: np.ndarray | None = None  # delivered in the last mission
    blocks_sent: np.ndarray | None = None  # in the last mission
    blocks_outage: np.ndarray | None = None  # of those, in outage


# A closed loop above the simulator: given the report, a new Plan to fly from this mission
# on, or None to keep the current one. The simulator never plans (no cvxpy here).
Controller = Callable[[NetworkReport], "Plan | None"]


def simulate(
    world: World,
    plans: Sequence[Plan],
    progress: Callable[[int], None] | None = None,
    controllers: Mapping[str, Controller] | None = None,
    plan_params: Mapping[str, Mapping[str, object]] | None = None,
) -> SimulationResult:
    """Execute each feasible plan in `world` (infeasible ones get a summary row only).

    `progress(1)` is called after every simulated mission (as `tqdm.update`).
    `controllers[scheme]`, if given, is asked at every mission start (`NetworkReport`)
    and may hand in a new plan for that scheme (same nodes and slots); the `adaptive`
    scheme needs one. `plan_params[scheme]`: labels of that scheme's plan for the tables
    (e.g. `fading_planned`), over `world.params`.
    """
    controllers = controllers or {}
    plan_params = plan_params or {}
    for plan in plans:
        if plan.feasible and plan.scheme == "adaptive" and plan.scheme not in controllers:
            raise ValueError(
                "plan 'adaptive' replans between missions: fly it under its closed loop "
                "(wsnsim.adaptive.simulate_closed_loop), not open loop"
            )
    records = []
    for plan in plans:
        params = {**world.params, **plan_params.get(plan.scheme, {})}
        if plan.feasible:
            run = _Run(world, plan, progress, controllers.get(plan.scheme))
            records.append(run.record(params))
        else:
            records.append(_skipped(plan, params))
    truth = world.truth
    nodes = None
    if truth is not None:
        columns = ("capacity_planned_j", "capacity_true_j", "traffic_scale", "failure_s")
        nodes = nodes_table(records, world.link.nodes_m, {c: getattr(truth, c) for c in columns})
    return SimulationResult(
        rounds_table(records),
        lifetime_table(records),
        simulation_summary(records),
        delay_table(records),
        {r.scheme: r.delays for r in records if r.feasible},
        nodes=nodes,
        trace=trace_table(records) if world.settings.trace else None,
        uavs=uavs_table(records) if len(world.fleet) > 1 else None,
    )


def _skipped(plan: Plan, params: dict[str, object]) -> SimulationRecord:
    none = np.zeros(0)
    return SimulationRecord(
        scheme=plan.scheme,
        feasible=False,
        reason=plan.reason,
        params=params,
        per_round={},
        round_start_s=none,
        round_s=none,
        death_s=none,
        theta_design_j=plan.theta_block_j,
        uav_energy_j=math.nan,
    )


def _check(world: World, plan: Plan) -> None:
    """A plan must have the world's nodes and slots."""
    link = world.link
    if plan.blocks.shape != (link.n_nodes, link.slots):
        raise ValueError(
            f"plan {plan.scheme!r} was made for another scenario: {plan.blocks.shape} "
            f"nodes x slots; the world has {(link.n_nodes, link.slots)}"
        )
    if plan.n_uavs != len(world.fleet):
        raise ValueError(
            f"plan {plan.scheme!r} flies {plan.n_uavs} UAVs; the world has {len(world.fleet)}"
        )


_BOOK_FLOATS = (*ROUND_TALLIES, "backlog_bits", "battery_j", "battery_reported_j", *AOI_KEYS)


class _Book:
    """Round records: the nodes' tallies and end-of-round snapshots, one (K, columns)
    matrix a round."""

    def __init__(self, nodes: Sequence[Node], rated: Sequence[float]) -> None:
        self.nodes = nodes
        # a node reports its SoC times its rated capacity (it does not know the true one)
        self.gauge = [r / n.battery.capacity_j for n, r in zip(nodes, rated, strict=True)]
        self.rows: list[list[list[float]]] = []
        self.alive: list[list[bool]] = []
        self.start_s: list[float] = []
        self.length_s: list[float] = []

    def open(self, now: float) -> None:
        self.start_s.append(now)

    def close(self, now: float) -> None:
        row = []
        for n, gauge in zip(self.nodes, self.gauge, strict=True):
            tally, queue = n.tally, n.queue
            aoi = queue.aoi
            row.append(
                [
                    *[tally[c] for c in ROUND_TALLIES],
                    queue.buffer_bits,
                    n.battery.remaining_j(n.state),
                    reported_energy_j(n.battery, n.state) * gauge,
                    *[aoi[c] for c in AOI_KEYS],
                ]
            )
            n.tally = dict.fromkeys(tally, 0.0)
            queue.aoi = dict.fromkeys(AOI_KEYS, math.nan)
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


class _Run:
    """One plan flown in its own SimPy environment until the world's settings say stop."""

    def __init__(
        self,
        world: World,
        plan: Plan,
        progress: Callable[[int], None] | None,
        controller: Controller | None,
    ) -> None:
        _check(world, plan)
        self.world, self.plan, self.progress, self.controller = world, plan, progress, controller
        settings, k = world.settings, world.n_nodes
        *fading_seeds, traffic_seed, times_seed = np.random.SeedSequence(
            world.seed, spawn_key=SIM_SPAWN_KEY
        ).spawn(k + 2)  # the first k + 1 streams are those of a run without generation times
        self.traffic_rng = np.random.default_rng(traffic_seed)
        self.times_rng = np.random.default_rng(times_seed) if settings.delay else None
        self.env = simpy.Environment()
        self.stop = self.env.event()
        self.clock = Clock(settings.period_s, world.radio.wakeup_s, settings.missions)
        deaths = {None: math.inf, "first_dead": 1, "half_dead": (k + 1) // 2, "all_dead": k}
        self.needed = deaths[settings.until]  # deaths that end the run
        self.dead: list[int] = []
        # (mission, when a UAV's energy ran out) per UAV
        self.depleted: list[list[tuple[int, float]]] = [[] for _ in range(plan.n_uavs)]
        mission = bursts(plan, world.link, world.radio)
        self.nodes = [
            Node(
                index=i,
                bursts=[b for b in mission if b.node == i],
                battery=world.batteries[i],
                radio=world.radio,
                tx_power_w=float(world.tx_draw_w[i]),
                law=world.fading,
                rng=np.random.default_rng(fading_seeds[i]),
                arq=settings.arq,
                clock=self.clock,
                on_death=self._on_death,
                transmit=settings.transmit,
                track_delay=settings.delay,
            )
            for i in range(k)
        ]
        truth = world.truth
        self.rated_j = (
            np.array([b.capacity_j for b in world.batteries])
            if truth is None
            else truth.capacity_planned_j
        )
        self.book = _Book(self.nodes, self.rated_j.tolist())
        self.failure_s = np.full(k, math.inf) if truth is None else truth.failure_s
        self.flown = [_Commands(u) for u in fleet_orders(world.fleet, plan.trajectories_m, mission)]
        self.trace = Trace() if settings.trace else None
        for node in self.nodes:
            node.trace = self.trace

    # --------------------------------------------------------------- events
    def _on_death(self, node: Node) -> None:
        self.dead.append(node.index)
        if len(self.dead) >= self.needed and not self.stop.triggered:
            self.stop.succeed()

    def _on_depleted(self, uav: int, n: int, t: float) -> None:
        self.depleted[uav].append((n, t))

    def _end_mission(self, n: int) -> None:
        if self.progress is not None:
            self.progress(1)

    def _start_round(self, n: int) -> None:
        """Round n begins: book the last one, hand out the new data, maybe a new plan."""
        nodes, now = self.nodes, self.env.now
        if n:
            for node in nodes:
                if node.alive:
                    node.settle(now)
            self.book.close(now)
        self.book.open(now)
        if self.trace is not None:
            self.trace.round = n + 1
        new = self.world.traffic.arrive(
            self.traffic_rng,
            np.array([node.queue.buffer_bits for node in nodes]),
            now,
            self.times_rng,
        )
        if self.controller is not None:
            self._consult(n, new)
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

    def _consult(self, n: int, new: Arrivals) -> None:
        """Ask the controller with the nodes' report; fly the plan it hands in, if any."""
        nodes = self.nodes
        alive = np.array([node.alive for node in nodes])
        held = np.array(
            [reported_energy_j(nd.battery, nd.state) if nd.alive else 0.0 for nd in nodes]
        )
        true = np.array([nd.battery.capacity_j for nd in nodes])
        last = np.array(self.book.rows[-1]) if n else np.zeros((len(nodes), len(_BOOK_FLOATS)))
        col = {c: last[:, i] for i, c in enumerate(_BOOK_FLOATS)}
        report = NetworkReport(
            mission=n,
            # a node knows its SoC, not its true capacity: it reports SoC x its rated one
            energy_j=held * (self.rated_j / true),
            backlog_bits=np.array([nd.queue.buffer_bits for nd in nodes]) + new.admitted * alive,
            alive=alive,
            soc=held / true,
            used_j=np.sum([col[c] for c in ENERGY_STATE_COLUMNS], axis=0),
            used_by_state_j=np.stack([col[c] for c in ENERGY_STATE_COLUMNS], axis=1),
            generated_bits=new.generated * alive,
            delivered_bits=col["bits_delivered"],
            blocks_sent=col["blocks_sent"],
            blocks_outage=col["blocks_outage"],
        )
        assert self.controller is not None
        fresh = self.controller(report)
        if fresh is None:
            return
        _check(self.world, fresh)
        mission = bursts(fresh, self.world.link, self.world.radio)
        for node in nodes:
            node.set_bursts([b for b in mission if b.node == node.index])
        for flown, swapped in zip(
            self.flown, fleet_orders(self.world.fleet, fresh.trajectories_m, mission), strict=True
        ):
            flown.commands, flown.depleted_s = swapped.commands, swapped.depleted_s

    # --------------------------------------------------------------- the run
    def _fly(self) -> dict[str, np.ndarray]:
        """Run the environment to the stop; the per-round records."""
        env, nodes = self.env, self.nodes
        for u, flown in enumerate(self.flown):  # UAV 0 keeps the rounds
            first = u == 0
            env.process(
                uav_process(
                    env,
                    flown,
                    nodes,
                    self.clock,
                    self._start_round if first else _ignore,
                    self._end_mission if first else _ignore,
                    self.stop if first else env.event(),
                    partial(self._on_depleted, u),
                )
            )
        for node in nodes:
            node.start(env)
            if self.failure_s[node.index] < math.inf:
                failing = env.timeout(float(self.failure_s[node.index]))
                failing.callbacks.append(partial(_fail, node, env))
        if self.world.settings.duration_s is not None:
            env.process(_alarm(env, self.world.settings.duration_s, self.stop))
        env.run(until=self.stop)
        for node in nodes:
            node.stop(env.now)
        self.book.close(env.now)
        per_round = self.book.per_round()
        for node in nodes:  # ages of information resolved in bulk (lossless FIFOs)
            fifo = node.queue.fifo
            if fifo is not None:
                fifo.resolve()
                for rounds, aoi in fifo.aoi:
                    per_round["aoi_s"][rounds, node.index] = aoi
                for rounds, peak in fifo.peak:
                    per_round["peak_aoi_s"][rounds, node.index] = peak
        return per_round

    def record(self, params: dict[str, object]) -> SimulationRecord:
        """Fly the plan; its record, labelled with `params`."""
        per_round = self._fly()
        plan = self.plan
        depleted = sorted(d for per_uav in self.depleted for d in per_uav)  # (mission, s)
        trajectories = plan.trajectories_m
        fleet = self.world.fleet
        propulsion = [
            mission_energy_j(s.propulsion, q, s.slot_s)
            for s, q in zip(fleet, trajectories, strict=True)
        ]
        uavs = None
        if len(fleet) > 1:
            uavs = {
                "propulsion_j": np.array(propulsion),
                "battery_j": np.array(
                    [math.nan if s.battery_j is None else s.battery_j for s in fleet]
                ),
                "depleted_missions": np.array([len({n for n, _ in d}) for d in self.depleted]),
                "depleted_s": np.array([d[0][1] if d else math.nan for d in self.depleted]),
            }
        return SimulationRecord(
            scheme=plan.scheme,
            feasible=True,
            reason="",
            params=params,
            per_round=per_round,
            round_start_s=np.array(self.book.start_s),
            round_s=np.array(self.book.length_s),
            death_s=np.array([node.death_s for node in self.nodes]),
            theta_design_j=plan.theta_block_j,
            uav_energy_j=sum(propulsion) if len(trajectories) > 1 else propulsion[0],
            uav_depleted_missions=len({n for n, _ in depleted}),
            uav_depleted_s=depleted[0][1] if depleted else math.nan,
            uav_warning="; ".join(filter(None, map(plan_warnings, self.world.fleet, trajectories))),
            delays=[node.queue.delays for node in self.nodes]
            if self.world.settings.delay
            else None,
            death_cause=[node.death_cause for node in self.nodes],
            trace=None if self.trace is None else self.trace.columns(),
            uavs=uavs,
        )


def _backlog_growth_bits(summary: pd.DataFrame) -> dict[str, float]:
    """scheme -> its fastest-growing node's backlog growth per mission, bit (summary.csv's
    `backlog_growth_max_bits`), 0 where every queue is stable (`queues_stable`)."""
    growing = ~summary["queues_stable"].eq(True)
    growth = summary["backlog_growth_max_bits"].where(growing, 0.0).fillna(0.0).clip(lower=0.0)
    return dict(zip(summary["scheme"].astype(str), growth.astype(float), strict=True))


def _ignore(n: int) -> None:
    """A round callback of the UAVs after the first (UAV 0 keeps the rounds)."""


def _fail(node: Node, env: simpy.Environment, _: object) -> None:
    """A hardware failure's timeout fired: the node dies now, whatever its battery holds."""
    node.fail(env.now)


def _write_table(table: pd.DataFrame, parquet: bool, path: Path) -> None:
    """`table` to `path`, as Parquet or CSV."""
    if parquet:
        table.to_parquet(path, index=False)
    else:
        table.to_csv(path, index=False)


def write_simulation(
    result: SimulationResult, out_dir: str | Path, figures: bool = True
) -> list[Path]:
    """Write rounds.parquet, lifetime.csv, summary.csv and those of delay.csv, uavs.csv,
    trace.parquet, replans.csv, replan_nodes.csv and nodes.csv the result has; with
    `figures`, alive.png, energy_by_state.png and (with delays tracked) delay.png (each
    figure in every chosen format, `wsnsim.formats`).

    Each file is written under a temporary name and renamed, so none is left half-written.
    """
    from wsnsim.formats import figure_paths

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    histograms = {s: h for s, h in (result.delay_histograms or {}).items() if h is not None}
    tables = {
        "rounds.parquet": result.rounds,
        "lifetime.csv": result.lifetime,
        "summary.csv": result.summary,
        "delay.csv": result.delay,
        "uavs.csv": result.uavs,
        "trace.parquet": result.trace,
        "replans.csv": result.replans,
        "replan_nodes.csv": result.replan_nodes,
        "nodes.csv": result.nodes,
    }
    writers: dict[str, Callable[[Path], object]] = {
        name: partial(_write_table, table, name.endswith(".parquet"))
        for name, table in tables.items()
        if table is not None
    }
    if figures:  # matplotlib only when drawing: sweep cells skip it unless asked
        from wsnsim.plots import plot_alive, plot_energy_by_state

        writers["alive.png"] = lambda p: plot_alive(result.rounds, p)
        writers["energy_by_state.png"] = lambda p: plot_energy_by_state(result.rounds, p)
    if histograms and figures:
        from wsnsim.plots_delay import plot_delay

        writers["delay.png"] = lambda p: plot_delay(
            histograms, p, _backlog_growth_bits(result.summary)
        )
    written = []
    for name, write in writers.items():
        if name.endswith(".png"):  # a figure: save_figure writes each format whole itself
            write(out_dir / name)
            written += figure_paths(out_dir / name)
            continue
        tmp = out_dir / f".{name}.{os.getpid()}.tmp"
        try:
            write(tmp)
            os.replace(tmp, out_dir / name)
        except BaseException:
            tmp.unlink(missing_ok=True)
            raise
        written.append(out_dir / name)
    return written
