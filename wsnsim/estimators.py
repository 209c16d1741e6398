"""What the closed loop learns from the nodes' reports, and the tests that say when to act.

Pure numpy over (K,) arrays, one value per node; `wsnsim.adaptive` asks them at every
mission start. Each estimator checks a value the plan assumes (nominal until rejected)
against the evidence:

- capacity: the battery's capacity from the energy the node meters (time in each radio
  state x its power, as Contiki's Energest) against its fuel gauge's SoC, rounded down to
  whole steps: sure bounds (`capacity_bounds`), no statistics. A linear battery's gauge
  falls by the metered energy over the capacity; for the other models (Peukert's rate
  effect, KiBaM's wells, self-discharge) the loop drains the node's own battery model,
  as metered, at two large capacities (`ModelDrain`): every model's gauge reads
  a - b / C at capacity C, so the model's own drain b takes the metered energy's place;
- offered load: the mean bits per period, a z test with the assumed model's variance
  (Poisson packets; fixed traffic has none) (`load_rejects`);
- outage: blocks in outage over blocks sent, Clopper-Pearson bounds (`outage_bounds`).
  Where a test rejects the design's outage rate and ARQ resends what fails, the loop also
  fits the channel: the Rician factor whose law gives the pooled outage rate at the rates'
  fading threshold (`rician_k`, one parameter from one statistic), and picks the outage
  target whose rates deliver the most bits per block under that law over the blocks the
  plan uses (`goodput_eps`): a block costs the same energy whatever its rate, so that is
  also the most bits per joule. Then it replans at those rates.

The tests run at every report for the first 8 missions, then each time the data has grown
by a quarter (`TEST_SCHEDULE`), and each spends its error as (1 - CONFIDENCE) / (n (n + 1))
at the n-th (`spent_confidence`): over a whole run a true load or outage rate is rejected
with probability at most 1 - CONFIDENCE per node and estimator.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from types import SimpleNamespace
from typing import TYPE_CHECKING

import numpy as np
from scipy.optimize import brentq
from scipy.special import betaincinv, ndtri

from wsnsim.channel import FadingLaw, RicianFading, fading_law
from wsnsim.targets import per_period_bits, poisson_quantile

if TYPE_CHECKING:
    from wsnsim.config import Config
    from wsnsim.energy import BatteryModel
    from wsnsim.plan import Plan
    from wsnsim.sim import NetworkReport

__all__ = [
    "CONFIDENCE",
    "Estimates",
    "Knowledge",
    "ModelDrain",
    "capacity_bounds",
    "goodput_eps",
    "load_rejects",
    "margin_bits",
    "outage_bounds",
    "period_bits",
    "rician_k",
    "spent_confidence",
]

MIN_ENERGY_J = 1e-6  # a live node reporting an empty gauge still counts as this much
FUEL_GAUGE_RESOLUTION = 0.01  # the SoC step nodes report in (wsnsim.energy.reported_energy_j)
GAUGE_STEPS = 2  # a drift must exceed this many steps, J, besides `on_drift`: two readings
CONFIDENCE = 0.99  # that a test of a node's load or outage never rejects a true value, per run
# a capacity is corrected only when it lies this far (relative) outside the gauge's bounds:
# the load `ModelDrain` rebuilds from the meter is the burst's states in one order, not the
# blocks' interleaving, and a battery may not be the model the config names
CAPACITY_TOLERANCE = 0.03
# tests at every report for the first 8, then each time the data grew by a quarter: the
# evidence grows as sqrt(n), so tests in between add little and would cost every mission
TEST_SCHEDULE = (8, 1.25)
LOAD_TOL = 1e-9  # relative: a deterministic load differs from the assumed one beyond rounding
K_MAX = 1e3  # a Rician factor beyond which the fit takes the channel for unfaded
# the outage targets `goodput_eps` chooses from: past 0.6 a block fails more often than not
# for a rate gain of a few per cent at any SNR the planner schedules
EPS_GRID = np.arange(1, 601) * 1e-3


def rician_k(outage: float, threshold: float) -> float:
    """The Rician factor K whose unit-mean fading power falls below `threshold` with
    probability `outage`: F_K(threshold) = outage, K in [0, K_MAX] (0 where the outage is
    Rayleigh's or worse, K_MAX where below K_MAX's). F_K(g) falls with K for g < 1."""

    def gap(k: float) -> float:
        return float(RicianFading(k).cdf(threshold)) - outage

    if gap(0.0) <= 0.0:
        return 0.0
    if gap(K_MAX) >= 0.0:
        return K_MAX
    return float(brentq(gap, 0.0, K_MAX, xtol=1e-9, rtol=1e-12))


def goodput_eps(law: FadingLaw, snr: np.ndarray, blocks: np.ndarray) -> float:
    """The outage target eps (`EPS_GRID`) whose rates log2(1 + F^{-1}(eps) snr) deliver the
    most bits over blocks at SNR `snr` (linear, before fading), `blocks` of each: the sum
    of blocks x (1 - eps) log2(1 + F^{-1}(eps) snr), with F the fading `law`. With ARQ a block in outage is resent, so this eps also
    gives the most delivered bits per joule."""
    g = np.asarray(law.ppf(EPS_GRID))[:, None]
    s, n = np.ravel(snr), np.ravel(blocks).astype(float)
    bits = (1.0 - EPS_GRID[:, None]) * np.log2(1.0 + g * s[None, :]) @ n
    return float(EPS_GRID[int(np.argmax(bits))])


def spent_confidence(n: int | np.ndarray, confidence: float = CONFIDENCE) -> np.ndarray:
    """The confidence of the n-th test (n >= 1) of a sequence repeated every mission: the
    error 1 - confidence spent as (1 - confidence) / (n (n + 1)), which sums to it, so the
    whole sequence rejects a true value with probability at most 1 - confidence."""
    n = np.maximum(np.asarray(n, float), 1.0)
    return np.asarray(1.0 - (1.0 - confidence) / (n * (n + 1.0)))


def capacity_bounds(
    used_j: np.ndarray, soc0: np.ndarray, soc: np.ndarray, resolution: float
) -> tuple[np.ndarray, np.ndarray]:
    """Bounds on a linear battery's capacity, J, from the energy drawn since it held `soc0`
    (`used_j`, J, the node's own metering) and a fuel-gauge reading `soc` rounded down to
    `resolution`: the true SoC soc0 - used / C lies in [soc, soc + resolution), so
    used / (soc0 - soc) <= C < used / (soc0 - soc - resolution) (inf where the gauge has
    not moved a step past the drain). Sure, not statistical; (K,) each."""
    used, soc0, soc = (np.asarray(a, float) for a in (used_j, soc0, soc))
    drop_hi = soc0 - soc + 1e-9 * resolution  # the gauge's own rounding slack
    drop_lo = soc0 - soc - resolution
    with np.errstate(divide="ignore", invalid="ignore"):
        lo = np.where(drop_hi > 0, used / drop_hi, np.inf)
        hi = np.where(drop_lo > 0, used / drop_lo, np.inf)
    return np.where(used > 0, lo, 0.0), hi


def load_rejects(
    n: np.ndarray, mean: np.ndarray, assumed: np.ndarray, var0: np.ndarray, confidence: np.ndarray
) -> np.ndarray:
    """Whether n per-period loads of sample mean `mean` (bits) reject the assumed mean: a
    two-sided z test at `confidence` with the assumed model's variance `var0` (bits^2;
    Poisson packets: packet_bits x mean; 0 for fixed traffic: any difference), (K,)."""
    z = ndtri(0.5 + np.asarray(confidence) / 2.0)
    off = np.abs(mean - assumed)
    with np.errstate(divide="ignore", invalid="ignore"):
        sd = np.sqrt(var0 / np.maximum(n, 1))
    return (n > 0) & (off > np.maximum(z * sd, LOAD_TOL * np.abs(assumed)))


def outage_bounds(
    outages: np.ndarray, sent: np.ndarray, confidence: float | np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Two-sided Clopper-Pearson bounds on a block's outage probability after `outages` of
    `sent` blocks, at `confidence` (covers the true rate at least that often), (K,) each."""
    o, n = np.asarray(outages, float), np.asarray(sent, float)
    a = (1.0 - np.asarray(confidence)) / 2.0
    with np.errstate(divide="ignore", invalid="ignore"):
        lo = np.where(o > 0, betaincinv(np.maximum(o, 1e-300), n - o + 1, a), 0.0)
        hi = np.where(o < n, betaincinv(o + 1, np.maximum(n - o, 1e-300), 1 - a), 1.0)
    return np.where(n > 0, lo, 0.0), np.where(n > 0, hi, 1.0)


SHADOW_SCALE = (1e3, 2e3)  # `ModelDrain`'s capacities, x the rated: never near empty


@dataclass
class ModelDrain:
    """Each node's battery model drained by the load its meter saw, at two capacities
    (`SHADOW_SCALE` x the rated). The gauge's true SoC is a - b / C at capacity C: a tank
    (linear, Peukert) holds C soc0 e^(-lambda t) less a drain that does not depend on C,
    KiBaM is a linear ODE whose start is proportional to C, and its gauge reads the
    available well's height. So the two shadows give a (the SoC at no load) and b (the
    model's own drain, J), (K,) each, as long as the load is the metered one."""

    batteries: list[BatteryModel]  # one per node, the rated capacity
    powers_w: np.ndarray  # (K, 4): TX, idle, wake-up and asleep power, W (metered states)
    period_s: float  # a round: the burst, then asleep for the rest, s
    shadows: list[list[BatteryModel]] = field(init=False)
    states: list[list[object]] = field(init=False)

    def __post_init__(self) -> None:
        self.shadows = [
            [dataclasses.replace(b, capacity_j=b.capacity_j * s) for s in SHADOW_SCALE]  # type: ignore[type-var]
            for b in self.batteries
        ]
        self.states = [[m.initial() for m in pair] for pair in self.shadows]

    def drain(self, by_state_j: np.ndarray) -> None:
        """One round's metered energy per radio state (K, 4), J: wake-up, TX and idle each
        for its energy over its power, then asleep for the rest of the round."""
        for k, pair in enumerate(self.shadows):
            e, p = np.asarray(by_state_j[k], float), self.powers_w[k]
            t = np.divide(e, p, out=np.zeros(4), where=p > 0)
            t[3] = max(self.period_s - t[:3].sum(), 0.0)
            w = np.divide(e, t, out=np.zeros(4), where=t > 0)
            for i in (2, 0, 1, 3):
                self.states[k] = [
                    m.drain(x, w[i], t[i]) for m, x in zip(pair, self.states[k], strict=True)
                ]

    def affine(self) -> tuple[np.ndarray, np.ndarray]:
        """(a, b), (K,) each: the gauge's true SoC is a - b / C at capacity C, J."""
        from wsnsim.energy import reported_energy_j  # the energy package imports no estimator

        c = np.array([[m.capacity_j for m in pair] for pair in self.shadows])
        held = np.array(
            [
                [reported_energy_j(m, x, 0.0) for m, x in zip(pair, xs, strict=True)]
                for pair, xs in zip(self.shadows, self.states, strict=True)
            ]
        )
        soc = held / c
        b = (soc[:, 1] - soc[:, 0]) / (1.0 / c[:, 0] - 1.0 / c[:, 1])
        return soc[:, 0] + b / c[:, 0], b


@dataclass
class Estimates:
    """What the loop has learnt of each node (K,) from the reports, against the values its
    plan assumes (`*_in_use`: the nominal ones until a test rejects them)."""

    capacity_in_use: np.ndarray  # J
    capacity_nominal: np.ndarray  # J, battery.capacity_j
    soc0: np.ndarray  # battery.initial_soc
    load_in_use: np.ndarray  # mean bits per period
    packet_bits: float | None  # Poisson packets (None: fixed traffic, no variance)
    outage_in_use: np.ndarray  # per block, at the planned rates
    # the gauge's SoC follows the metered drain (a linear battery): else no capacity test
    linear: bool = True
    design_eps: float = 0.0  # the outage target the rates in use are designed for
    fading: dict[str, object] | None = None  # the fitted law they are designed for (None: planned)
    model: ModelDrain | None = None  # the battery model's drain (None: a lossless linear tank)
    used_j: np.ndarray = field(init=False)  # metered energy drawn so far, J
    cap_lo: np.ndarray = field(init=False)  # the gauge's bounds on the capacity so far, J
    cap_hi: np.ndarray = field(init=False)
    loads: np.ndarray = field(init=False)  # per-period loads seen
    load_sum: np.ndarray = field(init=False)  # bits
    load_sq: np.ndarray = field(init=False)  # bits^2
    sent: np.ndarray = field(init=False)  # blocks
    outages: np.ndarray = field(init=False)
    missions: int = 0  # reports taken in
    tests: int = 0  # tests made (at `next_test` reports: `TEST_SCHEDULE`)
    next_test: int = 1
    soc: np.ndarray = field(init=False)  # the latest gauge readings

    def __post_init__(self) -> None:
        k = len(self.capacity_in_use)
        self.used_j, self.cap_lo = np.zeros(k), np.zeros(k)
        self.cap_hi = np.full(k, np.inf)
        self.loads, self.load_sum, self.load_sq = np.zeros(k), np.zeros(k), np.zeros(k)
        self.sent, self.outages = np.zeros(k), np.zeros(k)
        self.soc = self.soc0.copy()

    @classmethod
    def nominal(cls, config: Config) -> Estimates:
        """The nominal values the config tells the planner."""
        k, t = config.sensors.count, config.traffic
        cap = config.battery.per_node("capacity_j", k)
        if t.model == "fixed":
            load, packet = config.per_node("data_bits"), None
        else:
            load = np.full(k, t.rate_hz * config.simulation.period_s * t.packet_bits)
            packet = t.packet_bits
        eps = np.full(k, config.link.outage_target)
        soc0 = config.battery.per_node("initial_soc", k)
        linear = config.battery.kind == "linear"
        return cls(cap, cap.copy(), soc0, load, packet, eps, linear, config.link.outage_target)

    def observe(self, report: NetworkReport) -> None:
        """Take in one mission's report (its optional fields; a report without them adds
        nothing)."""
        if report.soc is None or report.used_j is None:
            return
        self.missions += 1
        alive = report.alive
        self.used_j += report.used_j
        if self.model is not None and report.used_by_state_j is not None:
            self.model.drain(report.used_by_state_j)
        self.soc = np.where(alive, report.soc, self.soc)
        if report.generated_bits is not None:
            x = report.generated_bits * alive
            self.loads += alive
            self.load_sum, self.load_sq = self.load_sum + x, self.load_sq + x * x
        if report.blocks_sent is not None and report.blocks_outage is not None:
            self.sent += report.blocks_sent
            self.outages += report.blocks_outage

    def affine(self) -> tuple[np.ndarray, np.ndarray]:
        """(a, b), (K,) each: the gauge's true SoC is a - b / C at capacity C (`ModelDrain`;
        a lossless linear tank: the SoC it started at and the metered energy, J)."""
        return (self.soc0, self.used_j) if self.model is None else self.model.affine()

    # the estimates, (K,) each
    def capacity_j(self) -> np.ndarray:
        """The gauge's bounds' midpoint (their lower end while unbounded above), J."""
        return np.where(np.isfinite(self.cap_hi), (self.cap_lo + self.cap_hi) / 2, self.cap_lo)

    def load_bits(self) -> np.ndarray:
        return np.where(self.loads > 0, self.load_sum / np.maximum(self.loads, 1), np.nan)

    def load_ci_bits(self) -> np.ndarray:
        """Half-width of the load's interval at `CONFIDENCE` (sample variance), bits."""
        n = np.maximum(self.loads, 1)
        var = np.maximum(self.load_sq / n - self.load_bits() ** 2, 0.0) * n / np.maximum(n - 1, 1)
        return ndtri(0.5 + CONFIDENCE / 2) * np.sqrt(var / n)

    def outage_rate(self) -> np.ndarray:
        return np.where(self.sent > 0, self.outages / np.maximum(self.sent, 1), np.nan)

    # the tests: which nodes' values in use the evidence rejects
    def rejected(self, alive: np.ndarray) -> dict[str, np.ndarray]:
        """Per estimator (capacity, load, outage), the live nodes whose value in use the
        evidence rejects (K,) bool; tested only at the schedule's reports (`TEST_SCHEDULE`),
        none rejected in between."""
        none = np.zeros(len(alive), bool)
        if self.missions < self.next_test:
            return {"capacity": none, "load": none, "outage": none}
        self.tests += 1
        dense, growth = TEST_SCHEDULE
        later = math.ceil(self.missions * growth)
        self.next_test = self.missions + 1 if self.missions < dense else later
        level = spent_confidence(self.tests)
        capacity = none
        if self.linear or self.model is not None:
            soc0, drawn = self.affine()
            lo, hi = capacity_bounds(drawn, soc0, self.soc, FUEL_GAUGE_RESOLUTION)
            self.cap_lo = np.where(alive, np.maximum(self.cap_lo, lo), self.cap_lo)
            self.cap_hi = np.where(alive, np.minimum(self.cap_hi, hi), self.cap_hi)
            cap = self.capacity_in_use
            capacity = (cap * (1 - CAPACITY_TOLERANCE) > self.cap_hi) | (
                cap * (1 + CAPACITY_TOLERANCE) < self.cap_lo
            )
            capacity &= self.cap_lo <= self.cap_hi  # else the battery is not this model
        var0 = self.load_in_use * (self.packet_bits or 0.0)
        load = load_rejects(self.loads, self.load_bits(), self.load_in_use, var0, level)
        lo, hi = outage_bounds(self.outages, self.sent, level)
        outage = (self.sent > 0) & ((self.outage_in_use < lo) | (self.outage_in_use > hi))
        return {"capacity": capacity & alive, "load": load & alive, "outage": outage & alive}

    def accept(self, rejected: dict[str, np.ndarray]) -> None:
        """The rejected values in use give way to the estimates."""
        self.capacity_in_use = np.where(
            rejected["capacity"], self.capacity_j(), self.capacity_in_use
        )
        self.load_in_use = np.where(rejected["load"], self.load_bits(), self.load_in_use)
        self.outage_in_use = np.where(rejected["outage"], self.outage_rate(), self.outage_in_use)

    def refit_channel(self, plan: Plan, config: Config) -> None:
        """After a rejected outage rate: the Rician law fitted to the pooled outage rate at
        the fading threshold of the rates in use (`rician_k`), the outage target delivering
        the most bits per block under it over the blocks of `plan` (`goodput_eps`), and
        the outage counts restarted for the rates that target gives."""
        planned = config.link.fading if self.fading is None else SimpleNamespace(**self.fading)
        threshold = float(fading_law(planned).ppf(self.design_eps))
        k = rician_k(float(self.outages.sum() / max(self.sent.sum(), 1.0)), threshold)
        snr = np.expm1(np.log(2.0) * plan.rate_bps_hz) / threshold
        self.fading = {"model": "rician", "k_factor": k}
        self.design_eps = goodput_eps(RicianFading(k), snr, plan.blocks)
        self.outage_in_use = np.full(len(self.outage_in_use), self.design_eps)
        self.sent, self.outages = np.zeros_like(self.sent), np.zeros_like(self.outages)

    def evidence(self, rejected: dict[str, np.ndarray]) -> str:
        """What each rejection rests on, one clause a node and estimator."""
        lo, hi = outage_bounds(self.outages, self.sent, spent_confidence(self.tests))
        ci = self.load_ci_bits()
        parts = []
        for k in np.flatnonzero(rejected["capacity"]):
            parts.append(
                f"node {k} capacity in [{self.cap_lo[k]:.4g}, {self.cap_hi[k]:.4g}] J, "
                f"assumed {self.capacity_in_use[k]:.4g} J"
            )
        for k in np.flatnonzero(rejected["load"]):
            parts.append(
                f"node {k} load {self.load_bits()[k]:.4g} +- {ci[k]:.2g} bits/period over "
                f"{int(self.loads[k])}, assumed {self.load_in_use[k]:.4g}"
            )
        for k in np.flatnonzero(rejected["outage"]):
            parts.append(
                f"node {k} outage in [{lo[k]:.3g}, {hi[k]:.3g}] over {int(self.sent[k])} "
                f"blocks, assumed {self.outage_in_use[k]:.3g}"
            )
        return "; ".join(parts)

    def confidence(self) -> float:
        """The level of the latest test (`spent_confidence`)."""
        return float(spent_confidence(self.tests))

    def node_columns(self) -> dict[str, np.ndarray]:
        """The estimates per node, (K,) each, as replan_nodes.csv's columns."""
        lo, hi = outage_bounds(self.outages, self.sent, self.confidence())
        return {
            "capacity_est_j": self.capacity_in_use.copy(),
            "capacity_low_j": self.cap_lo.copy(),
            "capacity_high_j": self.cap_hi.copy(),
            "load_est_bits": self.load_bits(),
            "load_ci_bits": self.load_ci_bits(),
            "outage_est": self.outage_rate(),
            "outage_low": lo,
            "outage_high": hi,
        }

    def knowledge(self, report: NetworkReport, config: Config) -> Knowledge:
        """The corrected B_k, a period's data and outage rates for a replan (None where
        every node's value in use is still the nominal one)."""
        energy = period = outage = None
        moved = self.capacity_in_use != self.capacity_nominal
        if moved.any() and report.soc is not None:
            soc0, drawn = self.affine()
            held = np.maximum(self.capacity_in_use * soc0 - drawn, MIN_ENERGY_J)
            energy = np.where(moved & report.alive, held, report.energy_j)
        nominal = Estimates.nominal(config)
        if np.any(self.load_in_use != nominal.load_in_use):
            period = period_bits(config, self.load_in_use)
        if np.any(self.outage_in_use != self.design_eps):
            outage = self.outage_in_use
        if self.fading is None:
            return Knowledge(energy, period, outage)
        return Knowledge(energy, period, outage, fading=self.fading, outage_target=self.design_eps)


def period_bits(config: Config, load_bits: np.ndarray) -> np.ndarray:
    """A period's data `traffic.design` asks for when each node's mean load per period is
    `load_bits` (K,), bits: as `wsnsim.targets.per_period_bits` for that load."""
    t = config.traffic
    nominal = Estimates.nominal(config).load_in_use
    if t.model == "poisson" and t.design == "quantile":
        return np.array(
            [
                poisson_quantile(t.design_quantile, m / t.packet_bits) * t.packet_bits
                for m in load_bits
            ]
        )
    return per_period_bits(config) * load_bits / nominal


def margin_bits(
    config: Config, base: np.ndarray, outage: np.ndarray, peak_rate_bps_hz: np.ndarray
) -> np.ndarray:
    """`wsnsim.targets.target_bits` with each node's own outage rate for epsilon, bits."""
    t = config.traffic
    if not config.simulation.arq or t.arq_margin == "none":
        return base
    if t.arq_margin == "mean":
        return base / (1.0 - outage)
    m = config.mission
    block_max = config.link.bandwidth_hz * m.slot_s / m.blocks_per_slot * peak_rate_bps_hz
    a = float(ndtri(t.arq_quantile)) * np.sqrt(outage * (1.0 - outage) * block_max)
    root = (a + np.sqrt(a * a + 4.0 * (1.0 - outage) * base)) / (2.0 * (1.0 - outage))
    return root * root


@dataclass(frozen=True)
class Knowledge:
    """What a replan corrects, (K,) each; None: the nominal (reported) value."""

    energy_j: np.ndarray | None = None  # B_k, J (else the reported energies)
    period_bits: np.ndarray | None = None  # a period's data per node, bits
    outage: np.ndarray | None = None  # each node's outage rate at the planned rates
    # radiated energy per mission a node may spend at most, J (NaN: no cap): what the plan
    # in force promised the nodes whose load is not above the one planned (`wsnsim.adaptive`)
    cap_j: np.ndarray | None = None
    fading: dict[str, object] | None = None  # the law to design the rates for (`link.fading`)
    outage_target: float | None = None  # and their outage target (`link.outage_target`)

    @property
    def empty(self) -> bool:
        """Nothing corrected."""
        fields = (self.energy_j, self.period_bits, self.outage, self.cap_j, self.fading)
        return all(f is None for f in fields)
