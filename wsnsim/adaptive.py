"""Closed loop: the `adaptive` scheme replans between missions from what the nodes report.

This module sits above both halves: the simulator (`wsnsim.sim`, no cvxpy) asks a
controller at every mission start, passing out a `NetworkReport` (each node's fuel gauge,
the energy it metered, its backlog, the bits it sensed and delivered, its blocks in outage,
whether it answers), and takes a new Plan in; the controller here calls the planner. The
`adaptive` plan made before the first mission is the optimised design with the lifetime
objective min max_k E_k / B_k for the nominal batteries (`wsnsim.planning.plan_scheme`).
From the reports it estimates what the planner is not told (`wsnsim.estimators`): each
node's capacity, offered load and outage rate, each tested against the value the plan
assumes. A replan uses

- B_k: the reported energies, or where the capacity was corrected, the estimated capacity
  less the metered drain (a dead node is taken out of the design: it gets no blocks, and
  the others share the mission);
- data targets: each node's reported backlog, at least one period's data
  (`wsnsim.targets.per_period_bits`, for the estimated load where the test rejected the
  configured one), with the configured ARQ margin (`traffic.arq_margin`, for the estimated
  outage rate where the test rejected eps), so a plan carries what is waiting;
- rates: where the test rejected the outage rate and ARQ resends what fails, rates for the
  Rician law fitted to the outage seen, at the outage target that delivers the most bits
  per block (so per joule) under it (`wsnsim.estimators.goodput_eps`): under Rayleigh
  fading the Rician design's rates fail 21 % of the time, and a target near 30 % at the
  distances a 50 s mission serves from delivers 4 % more per block;
- sharing: once a node's load is found above the one planned, the other nodes keep the
  radiated energy per mission the plan in force gave them, and the heavier node gets the
  longest life that leaves them (`spared_design`): the plain lifetime objective would
  spread its extra load's energy over every node and shorten the lives the plan promised;
- when: `simulation.replan`: at a death, when a node's energy leaves the course the plan
  predicted (its TX draw and its sleep, `mission_drain_j`) by more than `on_drift` of what
  it had, and beyond the fuel gauge's rounding, and every N missions if asked (not by
  default); when an estimator's test rejects a value the plan assumed (`capacity`,
  `load`, `outage`); before the first mission too, if the nodes report other than the full
  batteries the first design assumed (`battery.initial_soc`); and once the backlog a
  replan was made to carry is delivered (`backlog`: back to a period's data, not flying a
  plan sized for the queue it flushed).

Each replan is a row of `replans` (`wsnsim.results.REPLANS_COLUMNS`: the trigger, the
evidence and the estimates); the plans flown are kept with the mission they start at. A
replan starts from the trajectory flown (`simulation.replan.warm_start`), so it costs a
small part of the first design (configs/lifetime_adaptive_mixed.yaml: 0.11 s against
0.71 s a replan, median).

What it buys, and when not. The lifetime objective's gain is not the loop's: an open-loop
plan with `planner.objective: lifetime` has it too (configs/lifetime_adaptive.yaml: first
death 30 -> 50 missions either way, and no replan). The loop pays where the plan's model
is wrong (benchmarks/bench_loop.py, five seeds): capacities spread 25 % around the rated
one, first death 1.36 times the open-loop lifetime design's and 0.98 times the oracle's;
a Rayleigh channel under a Rician plan, every queue stable where the open loop's grow, at
0.98 times its energy per delivered bit; node 0 with 1.5 times its load, its queue stable
and the other nodes' first death no sooner than under the open loop (1.08 times), node 0
paying for its own load (first death 0.67 times the open loop's). Where the world is as
planned it flies the open loop's plan. Where sleep dominates the draw (ESP8266: 10.7 J an
hour against about 2.7 J of TX) more replans do not buy more: the objective's B_k are
energies, so a node that falls behind its share by sleeping is spared further at the
others' cost (every mission: half the nodes dead at 99 missions, not 102).
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from wsnsim.config import Config
from wsnsim.energy import LinearBattery
from wsnsim.estimators import (
    FUEL_GAUGE_RESOLUTION,
    GAUGE_STEPS,
    MIN_ENERGY_J,
    Estimates,
    Knowledge,
    ModelDrain,
    margin_bits,
)
from wsnsim.plan import Plan, save_plan
from wsnsim.planning import plan_scheme
from wsnsim.results import TABLES, replans_table
from wsnsim.results.schema import frame
from wsnsim.scenario import Scenario, build
from wsnsim.sim import NetworkReport, SimulationResult, World
from wsnsim.simulation import build_world, node_batteries, simulate
from wsnsim.targets import per_period_bits

__all__ = ["AdaptiveLoop", "replan", "save_flown_plans", "simulate_closed_loop"]


# --------------------------------------------------------------------------- the design
def _subset(value: object, idx: np.ndarray) -> object:
    """A per-node config value (scalar or one per node) for the nodes `idx`."""
    if isinstance(value, list | tuple):
        return [value[i] for i in idx]
    return value


def fixed_energy_j(world: World) -> np.ndarray:
    """What a node draws each period whatever the plan, J, (K,): asleep power over the
    period and the mission's wake-up (the TX time, a few seconds an hour, counted asleep)."""
    radio = world.radio
    per = radio.asleep_power_w * world.settings.period_s + radio.wakeup_s * radio.wakeup_power_w
    return np.full(world.n_nodes, per)


def tx_draw_ratio(world: World) -> np.ndarray:
    """Battery energy per joule radiated, (K,): a node's TX draw (less the sleep it replaces)
    over its radiated power P_k, the planner's E_k (1 for the paper's radio)."""
    return (world.tx_draw_w - world.radio.asleep_power_w) / world.link.tx_power_w


def replan(
    config: Config,
    report: NetworkReport,
    scheme: str = "adaptive",
    warm: Plan | None = None,
    knowledge: Knowledge | None = None,
) -> Plan:
    """The adaptive design for the reported state: live nodes only, lifetime objective
    with B_k the reported energies, targets the backlogs (at least a period's data).

    `warm`: the plan in force, whose trajectory the design starts from (a warm start:
    near the state it was made for, Algorithm 2 then needs an outer iteration or two);
    None starts as the first design (`planner.initial_trajectory`).
    `scheme` another planner scheme on the same targets (the baselines ignore B_k).
    `knowledge`: the loop's corrections of B_k, a period's data and the outage rate the
    ARQ margin is sized for (`traffic.arq_margin`, with each node's rate for epsilon)."""
    know = knowledge or Knowledge()
    flown = config
    if know.fading is not None:  # rates for the fitted law, at its outage target
        data = config.model_dump()
        data["link"] |= {"fading": know.fading, "outage_target": know.outage_target}
        config = Config.model_validate(data)
    k = config.sensors.count
    idx = np.flatnonzero(report.alive)
    data = config.model_dump()
    period = per_period_bits(config) if know.period_bits is None else know.period_bits
    target = np.maximum(report.backlog_bits, period)
    if know.outage is not None:
        peak = build(config).overhead_rates()
        target = margin_bits(config, target, know.outage, peak)
        data["traffic"]["arq_margin"] = "none"  # the margin is in the targets
    target = target[idx]
    data["sensors"] = {
        "positions_m": [tuple(p) for p in config.sensor_positions_m()[idx]],
        "random": None,
        "data_bits": [float(x) for x in target],
        "tx_power_w": _subset(data["sensors"]["tx_power_w"], idx),
    }
    data["traffic"]["design"] = "data_bits"  # the targets above; the ARQ margin stays
    for key in ("capacity_j", "initial_soc"):
        if key in data["battery"]:
            data["battery"][key] = _subset(data["battery"][key], idx)
    sub = Config.model_validate(data)
    reported = report.energy_j if know.energy_j is None else know.energy_j
    energy = np.maximum(reported[idx], MIN_ENERGY_J)
    start = None if warm is None or not warm.feasible else warm.trajectory_m
    if scheme == "adaptive" and know.cap_j is not None:
        plan = spared_design(build(sub), energy, know.cap_j[idx], start)
    else:
        battery = energy if scheme == "adaptive" else None
        plan = plan_scheme(build(sub), scheme, battery_j=battery, start_m=start)
    plan = replace(plan, scheme="adaptive")

    def grow(a: np.ndarray) -> np.ndarray:
        out = np.zeros((k, *a.shape[1:]), a.dtype)
        out[idx] = a
        return out

    if not plan.feasible:
        return replace(plan, config=flown)
    return replace(
        plan,
        config=flown,
        x=grow(plan.x),
        blocks=grow(plan.blocks),
        rate_bps_hz=grow(plan.rate_bps_hz),
    )


# the search for the heavier nodes' weight in `spared_design`: log2 of it in [-SPARE_LOG2, 0]
SPARE_LOG2, SPARE_STEPS = 10.0, 7
CAP_TOLERANCE = 5e-3  # relative: a capped node's energy may exceed its cap by block rounding


def spared_design(
    scenario: Scenario, energy_j: np.ndarray, cap_j: np.ndarray, start_m: np.ndarray | None
) -> Plan:
    """The lifetime design min max_k w_k E_k / B_k that keeps each capped node's radiated
    energy per mission E_k within `cap_j` (J; NaN: uncapped), the uncapped nodes' weight w
    as large as that allows (w = 1 for all: the plain lifetime objective).

    A node whose load turned out heavier than planned should carry its extra load itself:
    the plain objective equalises E_k / B_k, so it would share that load's energy with the
    others and shorten the lives the plan promised them (missions left B_k / E_k: a cap on
    E_k keeps that promise). Lowering the heavier nodes' weight w moves the min-max design
    along its Pareto front towards sparing the others; the largest w whose design meets
    the caps is the longest life for the heavier nodes that keeps the promise, found by
    bisection on log2 w (`SPARE_STEPS` designs). If even the smallest w breaks a cap, the
    others are spared as far as the design can (its design at that w)."""
    capped = ~np.isnan(cap_j)

    def design(log2_w: float) -> Plan:
        b = np.where(capped, energy_j, energy_j / 2.0**log2_w)  # w_k ~ 1 / B_k
        return plan_scheme(scenario, "adaptive", battery_j=b, start_m=start_m)

    def keeps(plan: Plan) -> bool:
        e = plan.node_energy_j()[capped]
        return plan.feasible and bool(np.all(e <= cap_j[capped] * (1 + CAP_TOLERANCE)))

    plan = design(0.0)
    if keeps(plan) or not plan.feasible or not capped.any():
        return plan
    lo, hi, best = -SPARE_LOG2, 0.0, None  # keeps at lo (assumed), not at hi
    for _ in range(SPARE_STEPS):
        mid = (lo + hi) / 2
        trial = design(mid)
        lo, hi, best = (mid, hi, trial) if keeps(trial) else (lo, mid, best)
    return best if best is not None else design(-SPARE_LOG2)


def model_drain(config: Config, world: World) -> ModelDrain | None:
    """The nodes' battery models at their rated capacities, drained by what they meter
    (`wsnsim.estimators.ModelDrain`); None for lossless linear tanks, whose gauge falls by
    the metered energy alone."""
    batteries = node_batteries(config.battery, config.sensors.count)
    if all(isinstance(b, LinearBattery) and not b.self_discharge_per_month for b in batteries):
        return None
    r = world.radio
    awake = np.array([r.idle_power_w, r.wakeup_power_w, r.asleep_power_w])
    powers = np.column_stack([world.tx_draw_w, np.tile(awake, (len(batteries), 1))])
    return ModelDrain(batteries, powers, world.settings.period_s)


def mission_drain_j(world: World, plan: Plan) -> np.ndarray:
    """What each node's battery is expected to lose per mission flying `plan`, J, (K,):
    its TX draw for the plan's radiated E_k and what it draws asleep (`fixed_energy_j`).
    Not the battery model's rate effects (Peukert, KiBaM), which the fuel gauge shows."""
    return tx_draw_ratio(world) * plan.node_energy_j() + fixed_energy_j(world)


def drifted(
    energy_j: np.ndarray,
    expected_j: np.ndarray,
    assumed_j: np.ndarray,
    step_j: np.ndarray,
    limit: float,
) -> bool:
    """Whether the reported energies left the plan's course: some node is more than
    `limit` x its energy at the plan away from what the plan's drain predicts, and by more
    than `step_j` J (each of two readings is rounded down by up to a gauge step; near
    empty, that alone is a large fraction)."""
    off = np.abs(energy_j - expected_j)
    return bool(np.any((off > limit * assumed_j) & (off > step_j)))


# --------------------------------------------------------------------------- the loop
@dataclass
class AdaptiveLoop:
    """The controller of one adaptive run (`wsnsim.sim.Controller`)."""

    config: Config
    plan: Plan
    planner: Callable[..., Plan] = replan  # (config, report, warm=..., knowledge=...)
    world: World | None = None  # the config's (`wsnsim.simulation.build_world`), built if not given
    rows: list[dict[str, object]] = field(default_factory=list)  # replans.csv's
    node_rows: list[dict[str, object]] = field(default_factory=list)  # replan_nodes.csv's
    flown: list[tuple[int, Plan]] = field(default_factory=list)  # (first round, plan)
    estimates: Estimates = field(init=False)
    _world: World = field(init=False, repr=False)
    _assumed: np.ndarray = field(init=False, repr=False)  # energies the plan was made for, J
    _drain: np.ndarray = field(init=False, repr=False)  # its expected drain per mission, J
    _alive: np.ndarray = field(init=False, repr=False)
    _step_j: np.ndarray = field(init=False, repr=False)  # a drift a gauge's rounding may hide, J
    _period: np.ndarray = field(init=False, repr=False)  # a period's data per node, bits
    _since: int = 0  # the mission the plan in force was made at
    _over: bool = False  # the plan in force was made for more than a period's data
    _cap_j: np.ndarray | None = field(default=None, repr=False)  # `Knowledge.cap_j`
    _started: bool = False  # asked at the first mission yet

    def __post_init__(self) -> None:
        self.flown.append((1, self.plan))
        self._world = build_world(self.config) if self.world is None else self.world
        k = self.config.sensors.count
        cap = self.config.battery.per_node("capacity_j", k)
        self._step_j = GAUGE_STEPS * FUEL_GAUGE_RESOLUTION * cap
        self._period = per_period_bits(self.config)
        self._assumed, self._alive = cap, np.ones(k, bool)
        self._drain = mission_drain_j(self._world, self.plan)
        self.estimates = Estimates.nominal(self.config)
        self.estimates.model = model_drain(self.config, self._world)

    def _believed_j(self, report: NetworkReport) -> np.ndarray:
        """The reported energies on the capacities the loop believes (the gauge's SoC x
        the capacity in use; the rated one until corrected), J."""
        est = self.estimates
        return report.energy_j * (est.capacity_in_use / est.capacity_nominal)

    def trigger(self, report: NetworkReport, tested: dict[str, np.ndarray]) -> str | None:
        """Why to replan at this report, or None (`tested`: the estimators' rejections)."""
        rule = self.config.simulation.replan
        alive = report.alive
        if rule.on_death and (self._alive & ~alive).any():
            return "death"
        if rule.every_missions is not None and report.mission - self._since >= rule.every_missions:
            return "every_missions"
        if self._over and np.all(report.backlog_bits[alive] <= self._period[alive]):
            return "backlog"  # the queue it was made to flush is gone: back to a period's data
        for name, nodes in tested.items():
            if nodes.any():
                return name
        if rule.on_drift is not None and alive.any():
            expected = self._assumed - (report.mission - self._since) * self._drain
            if drifted(
                self._believed_j(report)[alive],
                expected[alive],
                self._assumed[alive],
                self._step_j[alive],
                rule.on_drift,
            ):
                return "drift"
        return None

    def __call__(self, report: NetworkReport) -> Plan | None:
        self.estimates.observe(report)
        tested = self.estimates.rejected(report.alive)
        if not self._started:
            # the initial design assumed full batteries (plan_scheme): where the nodes
            # report otherwise (battery.initial_soc), replan before the first mission
            self._started, self._alive = True, report.alive.copy()
            why = self.trigger(report, tested)
            why = "start" if why == "drift" else why
            if why is None:
                self._assumed = self._believed_j(report)
        else:
            why = self.trigger(report, tested)
        self._alive = report.alive.copy()
        if why is None or not report.alive.any():
            return None
        return self._replan(report, why, tested)

    def _caps(self) -> np.ndarray | None:
        """Per node, the radiated energy per mission it may spend at most, J (NaN: no cap):
        once some node's load is found above the one planned, the others keep what the
        plan then in force gave them (`spared_design`); None while no load is above."""
        est = self.estimates
        heavier = est.load_in_use > Estimates.nominal(self.config).load_in_use
        if not heavier.any():
            return None
        if self._cap_j is None:
            self._cap_j = self.flown[-1][1].node_energy_j()
        self._cap_j = np.where(heavier, np.nan, self._cap_j)
        return self._cap_j

    def _replan(
        self, report: NetworkReport, why: str, tested: dict[str, np.ndarray]
    ) -> Plan | None:
        """Replan for `why`, the estimates the evidence rejected corrected first."""
        est = self.estimates
        evidence = est.evidence(tested)
        est.accept(tested)
        # the rates in force and the evidence at them, should the plan for new rates fail
        flown_rates = (est.fading, est.design_eps, est.outage_in_use, est.sent, est.outages)
        if tested["outage"].any() and self.config.simulation.arq:
            est.refit_channel(self.flown[-1][1], self.config)
        know = replace(est.knowledge(report, self.config), cap_j=self._caps())
        t0 = time.perf_counter()
        warm = self.flown[-1][1] if self.config.simulation.replan.warm_start else None
        if know.empty:  # nothing corrected: the planner as without estimators
            plan = self.planner(self.config, report, warm=warm)
        else:
            plan = self.planner(self.config, report, warm=warm, knowledge=know)
        self._since = report.mission
        self.rows.append(
            {
                "scheme": self.plan.scheme,
                "round": report.mission + 1,
                "trigger": why,
                "feasible": plan.feasible,
                "nodes_alive": int(report.alive.sum()),
                "theta_j": plan.theta_j,
                "theta_block_j": plan.theta_block_j,
                "solve_s": time.perf_counter() - t0,
                "reason": plan.reason,
                "evidence": evidence,
                "confidence": est.confidence(),
            }
        )
        energy = self._believed_j(report) if know.energy_j is None else know.energy_j
        per_node = est.node_columns() | {"energy_est_j": energy}
        for k in range(len(energy)):
            first = {"scheme": self.plan.scheme, "round": report.mission + 1, "node": k}
            self.node_rows.append(first | {c: float(v[k]) for c, v in per_node.items()})
        if not plan.feasible:  # keep flying the plan in force, at its rates
            est.fading, est.design_eps, est.outage_in_use, est.sent, est.outages = flown_rates
            return None
        self._assumed = self._believed_j(report) if know.energy_j is None else know.energy_j.copy()
        self._drain = mission_drain_j(self._world, plan)
        if know.period_bits is not None:
            self._period = know.period_bits
        alive = report.alive
        self._over = bool(np.any(report.backlog_bits[alive] > self._period[alive]))
        if report.mission == 0:  # replaces the initial design, which never flew
            self.flown[0] = (1, plan)
        else:
            self.flown.append((report.mission + 1, plan))
        return plan


def simulate_closed_loop(
    config: Config, plans: Sequence[Plan], progress: Callable[[int], None] | None = None
) -> tuple[SimulationResult, dict[str, AdaptiveLoop]]:
    """`wsnsim.simulation.simulate` with every feasible `adaptive` plan under its closed loop.

    Returns the result (its `replans` table filled) and the loops (their plans flown).
    """
    world = build_world(config)
    loops = {
        p.scheme: AdaptiveLoop(config, p, world=world)
        for p in plans
        if p.scheme == "adaptive" and p.feasible
    }
    result = simulate(config, plans, progress, controllers=dict(loops), world=world)
    rows = [row for loop in loops.values() for row in loop.rows]
    nodes = [row for loop in loops.values() for row in loop.node_rows]
    tables = {"replans": replans_table(rows), "replan_nodes": frame(TABLES["replan_nodes"], nodes)}
    return replace(result, **tables), loops


def save_flown_plans(loops: dict[str, AdaptiveLoop], out_dir: Path) -> list[Path]:
    """Each flown plan as `<scheme>_plans/round_<r>/plan.npz` (r: the first round it flew)."""
    written = []
    for scheme, loop in loops.items():
        for first, plan in loop.flown:
            d = Path(out_dir) / f"{scheme}_plans" / f"round_{first:06d}"
            d.mkdir(parents=True, exist_ok=True)
            written.append(save_plan(plan, d / "plan.npz"))
    return written
