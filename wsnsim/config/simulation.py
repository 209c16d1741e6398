"""The sections the simulator reads (wsnsim.sim): radio, battery, traffic and simulation, all
optional with defaults."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Annotated, Any, Literal

from pydantic import Field, PositiveInt, Tag, field_validator, model_validator

from wsnsim import defaults
from wsnsim.config.base import MAX_NODE_MISSIONS, NonNegative, PerNode, Positive, _Frozen, _tag
from wsnsim.config.sections import Fading

if TYPE_CHECKING:  # numpy is imported where used: a config error needs none
    import numpy as np

    from wsnsim.energy.radios import Datasheet

RADIO_KEYS = (
    "pa_efficiency",
    "tx_circuit_power_w",
    "idle_power_w",
    "sleep_power_w",
    "wakeup_receiver_power_w",
    "wakeup_s",
    "wakeup_power_w",
)

RADIO_PROFILES: dict[str, dict[str, float]] = {
    # Only the radiated P_k counts, so simulated energy equals the plan's.
    "paper": dict.fromkeys(RADIO_KEYS, 0.0) | {"pa_efficiency": 1.0},
}
"""The scalar presets. The datasheet radios (cc2420, nrf24l01p, esp8266) are in
`wsnsim.energy.radios.RADIOS`, with their sources."""

DATASHEET_RADIOS = ("cc2420", "nrf24l01p", "esp8266")

_CUSTOM = "; only with profile: custom (default: the paper's "


class Radio(_Frozen):
    """SN radio state powers.

    `paper`: only the radiated P_k (the plan's energy). `cc2420`, `nrf24l01p`,
    `esp8266`: the numbers of one real radio each (`wsnsim.energy.radios`: TX
    current per output power, idle, sleep, wake-up, supply voltage), and the
    config's link must be one that radio can run (output power within its range,
    bandwidth within its channel, planned bit rates within its maximum). `custom`:
    TX = P_k / pa_efficiency + tx_circuit_power_w and the other fields as given,
    the rest from `paper` (no datasheet, so no link check).
    """

    profile: Literal["paper", "cc2420", "nrf24l01p", "esp8266", "custom"] = Field(
        default="paper",
        description="paper (only the radiated P_k), a datasheet radio (cc2420, nrf24l01p, "
        "esp8266: its link must be one the radio can run) or custom (the keys below)",
    )
    pa_efficiency: float | None = Field(
        default=None, gt=0, le=1, description="eta: radiated over drawn by the PA" + _CUSTOM + "1)"
    )
    tx_circuit_power_w: NonNegative | None = Field(
        default=None, description="drawn while transmitting besides the PA, W" + _CUSTOM + "0)"
    )
    idle_power_w: NonNegative | None = Field(
        default=None, description="awake within a burst, between own blocks, W" + _CUSTOM + "0)"
    )
    sleep_power_w: NonNegative | None = Field(
        default=None, description="asleep, W" + _CUSTOM + "0)"
    )
    wakeup_receiver_power_w: NonNegative | None = Field(
        default=None, description="added while asleep, W" + _CUSTOM + "0)"
    )
    wakeup_s: NonNegative | None = Field(
        default=None,
        description="SLEEP -> TX transition time, s, < mission.slot_s" + _CUSTOM + "0)",
    )
    wakeup_power_w: NonNegative | None = Field(
        default=None, description="drawn during that transition, W" + _CUSTOM + "0)"
    )

    @field_validator("profile", mode="before")
    @classmethod
    def _retired(cls, v: Any) -> Any:
        if v == "realistic":
            raise ValueError(
                "'realistic' was retired (it mixed an SX1276 TX fit, CC2420 wake-up timing and "
                "a link neither radio runs): use cc2420, nrf24l01p or esp8266 (datasheet "
                "radios) or custom"
            )
        return v

    @model_validator(mode="after")
    def _custom_only(self) -> Radio:
        if self.profile != "custom":
            given = [k for k in RADIO_KEYS if getattr(self, k) is not None]
            if given:
                raise ValueError(f"{given[0]} can only be set with profile: custom")
        return self

    def datasheet(self) -> Datasheet | None:
        """The `wsnsim.energy.radios.Datasheet` of a datasheet profile, else None."""
        if self.profile not in DATASHEET_RADIOS:
            return None
        from wsnsim.energy.radios import RADIOS

        return RADIOS[self.profile]

    def values(self) -> dict[str, float]:
        """Every scalar radio value of this section, presets filled in (W, s).

        A datasheet radio's TX draw is its table, not P / eta + P_c: its
        pa_efficiency and tx_circuit_power_w are NaN here.
        """
        sheet = self.datasheet()
        if sheet is not None:
            return {
                "pa_efficiency": math.nan,
                "tx_circuit_power_w": math.nan,
                "idle_power_w": sheet.idle_power_w,
                "sleep_power_w": sheet.sleep_power_w,
                "wakeup_receiver_power_w": 0.0,  # the node wakes on its own timer
                "wakeup_s": sheet.wakeup_s,
                "wakeup_power_w": sheet.wakeup_power_w,
            }
        base = RADIO_PROFILES["paper"]
        return {k: base[k] if getattr(self, k) is None else getattr(self, k) for k in RADIO_KEYS}


# The battery defaults are those of wsnsim.energy (wsnsim.defaults, sources there).
Chemistry = Literal["ideal", "alkaline", "li_ion", "lead_acid", "nimh"]
_CHEMISTRY = (
    "sets the self-discharge (wsnsim.energy.SELF_DISCHARGE_PER_MONTH): ideal 0, alkaline "
    "0.25 %, li_ion 2 %, lead_acid 5 %, nimh 30 % a month"
)


class _Battery(_Frozen):
    """Keys shared by every battery kind. `capacity_j` and `initial_soc` are one value
    for every node or one per node (like sensors.data_bits); self-discharge is
    `self_discharge_per_month` (a fraction of the held charge, exponential) if given,
    else the default of `chemistry` (wsnsim.energy.SELF_DISCHARGE_PER_MONTH)."""

    capacity_j: PerNode = Field(
        default=defaults.BATTERY_CAPACITY_J,
        description="energy of a full battery, J, one value or one per node, > 0 and finite "
        '(default: Castalia\'s "two AA")',
    )
    initial_soc: PerNode = Field(
        default=1.0,
        description="fraction of capacity_j held at the start, in (0, 1], or one per node",
    )
    self_discharge_per_month: Annotated[float, Field(ge=0, lt=1)] | None = Field(
        default=None,
        description="fraction of the held charge lost per month, in [0, 1); null: chemistry's",
    )

    @field_validator("capacity_j", "initial_soc")
    @classmethod
    def _values(cls, v: Any, info: Any) -> Any:
        vals = v if isinstance(v, tuple) else (v,)
        if not vals:
            raise ValueError("give one value, or one per node")
        if info.field_name == "capacity_j" and not all(0 < x < math.inf for x in vals):
            raise ValueError("every capacity must be positive and finite (J)")
        if info.field_name == "initial_soc" and not all(0 < x <= 1 for x in vals):
            raise ValueError("every initial state of charge must be in (0, 1]")
        return v

    def per_node(self, key: Literal["capacity_j", "initial_soc"], n: int) -> np.ndarray:
        """`capacity_j` or `initial_soc` broadcast to shape (n,)."""
        import numpy as np

        return np.broadcast_to(np.asarray(getattr(self, key), float), n).copy()

    def model_params(self, node: int = 0) -> dict[str, Any]:
        """Keyword arguments of `wsnsim.energy.make_battery` for one node."""
        params = self.model_dump()
        for key in ("capacity_j", "initial_soc"):
            v = params[key]
            params[key] = float(v[node] if isinstance(v, tuple) else v)
        return params


class BatteryLinear(_Battery):
    """An ideal energy tank drained at exactly the load power (Castalia, ns-3)."""

    kind: Literal["linear"] = Field(default="linear", description="the battery model")
    chemistry: Chemistry = Field(default="ideal", description=_CHEMISTRY)


class BatteryPeukert(_Battery):
    """Peukert's law at and above the rated power (rate-capacity effect), linear below."""

    kind: Literal["peukert"] = Field(default="peukert", description="the battery model")
    chemistry: Chemistry = Field(default="alkaline", description=_CHEMISTRY)
    exponent: Annotated[float, Field(ge=1, le=2, allow_inf_nan=False)] = Field(
        default=defaults.PEUKERT_EXPONENT,
        description="Peukert exponent k, 1 (linear) to 2 (measured cells lie between 1.0 and "
        "about 1.5: lithium 1.05, lead-acid 1.1-1.4)",
    )
    rated_power_w: Positive = Field(
        default=defaults.PEUKERT_RATED_POWER_W,
        description="load at which capacity_j is delivered, W; the law applies at and above it",
    )


class BatteryKiBaM(_Battery):
    """Kinetic battery model (Manwell & McGowan): rate-capacity and recovery effects."""

    kind: Literal["kibam"] = Field(default="kibam", description="the battery model")
    chemistry: Chemistry = Field(default="li_ion", description=_CHEMISTRY)
    c: float = Field(
        default=defaults.KIBAM_C,
        gt=0,
        le=1,
        description="fraction of the charge in the available well",
    )
    k_per_s: NonNegative = Field(
        default=defaults.KIBAM_K_PER_S, description="valve conductance k between the wells, 1/s"
    )


Battery = Annotated[
    Annotated[BatteryLinear, Tag("linear")]
    | Annotated[BatteryPeukert, Tag("peukert")]
    | Annotated[BatteryKiBaM, Tag("kibam")],
    _tag("kind", ("linear", "peukert", "kibam")),
]


class _TrafficDesign(_Frozen):
    """What the planner designs for (the S_k of (P2)), derived from the traffic model.

    design: `data_bits` plans sensors.data_bits; `mean` the bits generated per period
    on average; `quantile` the `design_quantile` of the bits generated per period
    (Poisson: of the packet count; fixed traffic: S_k either way). arq_margin, with
    ARQ: `none` plans that as is (the paper; the queue then grows by about eps S_k a
    mission); `mean` divides by (1 - eps), so the expected delivery equals it;
    `quantile` plans enough that one mission delivers it with probability
    `arq_quantile` (wsnsim.targets.design_bits).
    """

    model: str  # each traffic model's tag, first (error messages name it first)
    design: Literal["data_bits", "mean", "quantile"] = Field(
        default="data_bits",
        description="what the planner designs for: sensors.data_bits, the mean bits generated "
        "per period, or their design_quantile",
    )
    design_quantile: float = Field(default=0.95, gt=0, lt=1, description="the quantile of design")
    arq_margin: Literal["none", "mean", "quantile"] = Field(
        default="none",
        description="with ARQ: none (plan the design as is, the paper), mean (divide by "
        "1 - eps) or quantile (one mission delivers it with probability arq_quantile)",
    )
    arq_quantile: float = Field(
        default=0.99, gt=0, lt=1, description="the probability of arq_margin"
    )


class FixedTraffic(_TrafficDesign):
    """The paper's traffic: S_k (sensors.data_bits) new bits per node per mission."""

    model: Literal["fixed"] = Field(default="fixed", description="the traffic model")
    buffer_bits: Positive | None = Field(
        default=None, description="node buffer, bits; null: unbounded"
    )
    packet_bits: Positive = Field(
        default=8000.0, description="sensed evenly over the period in packets of this size, bits"
    )


class PoissonTraffic(_TrafficDesign):
    """Poisson packet arrivals per node into a finite buffer; overflow is dropped."""

    model: Literal["poisson"] = Field(default="poisson", description="the traffic model")
    rate_hz: Positive = Field(description="packet arrivals per second per node, 1/s")
    packet_bits: Positive = Field(default=8000.0, description="packet size, bits")
    buffer_bits: Positive | None = Field(
        default=None, description="node buffer, bits, >= packet_bits; null: unbounded"
    )

    @model_validator(mode="after")
    def _packet_fits(self) -> PoissonTraffic:
        if self.buffer_bits is not None and self.buffer_bits < self.packet_bits:
            raise ValueError("buffer_bits must hold at least one packet (>= packet_bits)")
        return self


Traffic = Annotated[
    Annotated[FixedTraffic, Tag("fixed")] | Annotated[PoissonTraffic, Tag("poisson")],
    _tag("model", ("fixed", "poisson")),
]


class Replan(_Frozen):
    """When the `adaptive` scheme replans (wsnsim.adaptive), checked at every mission start:
    every `every_missions` missions since the last plan, when a node has died
    (`on_death`), or when the reported energies drift from the plan's course by more than
    `on_drift` (a fraction: some node's |B_k - B_k,expected| > on_drift B_k,plan, where
    B_k,expected is B_k,plan less the plan's drain per mission, TX and sleep, and by more
    than two fuel-gauge steps; wsnsim.adaptive.drifted). Always, whatever the rule: before
    the first mission if the nodes report other than full batteries, and once the backlog
    a replan was sized for is delivered (a plan for one period's data again).
    `warm_start`: a replan starts from the trajectory flown (else from
    `planner.initial_trajectory`, as the first design). No periodic replan by default:
    where sleep dominates a node's draw, a small battery falls behind its share whatever
    the plan, and each periodic replan spares it further at the others' cost (10,000
    missions of configs/lifetime_adaptive_mixed.yaml: every 500 missions gave half the
    nodes dead 3.4 % sooner than deaths and drift alone, for 0.6 % more first-node life)."""

    every_missions: PositiveInt | None = Field(
        default=None, description="replan every this many missions; null: never periodically"
    )
    on_death: bool = Field(default=True, description="replan when a node has died")
    on_drift: Annotated[float, Field(gt=0, lt=1)] | None = Field(
        default=0.1,
        description="replan when a node's energy drifts from the plan's course by more than "
        "this fraction of its planned energy; null: never",
    )
    warm_start: bool = Field(
        default=True,
        description="start from the trajectory flown (else planner.initial_trajectory)",
    )


class Simulation(_Frozen):
    """How missions are executed and when the run stops (whichever limit comes first)."""

    missions: PositiveInt | None = Field(
        default=1, le=MAX_NODE_MISSIONS, description="stop after this many missions; null: no limit"
    )
    duration_s: Positive | None = Field(
        default=None, description="stop at this simulated time, s; null: no limit"
    )
    until: Literal["first_dead", "half_dead", "all_dead"] | None = Field(
        default=None, description="stop at these deaths; null: not on deaths"
    )
    period_s: Positive = Field(
        default=3600.0,
        description="one mission starts every period_s, s, >= mission.duration_s + radio.wakeup_s",
    )
    fading: Fading | None = Field(
        default=None, description="the real law of |rho|^2; null: the planner's link.fading"
    )
    arq: bool = Field(
        default=True, description="outage bits stay buffered (true) or are lost (false)"
    )
    transmit: Literal["schedule", "backlog"] = Field(
        default="backlog",
        description="schedule: every planned block is sent and paid for (the paper); backlog: "
        "only what the buffer holds, then back to sleep (wsnsim.sim.node)",
    )
    # off by default, as statistics are in ns-3 and Castalia, for it costs per delivered
    # packet (on the paper scenario about as much as the rest of a mission)
    delay: bool = Field(
        default=False,
        description="track each packet's delay and the age of information (delay.csv)",
    )
    # off by default: rows per radio-state interval of every node, memory and disk that a
    # lifetime study's tables do not need
    trace: bool = Field(
        default=False,
        description="write trace.parquet: one row per radio-state interval of every node "
        "(time, round, node, UAV, state, duration, energy, bits, battery); at most 2,000,000 "
        "rows, a longer run is refused",
    )
    replan: Replan = Field(
        default_factory=lambda: Replan(),
        description="the adaptive scheme's rule (other schemes never replan)",
    )
    # the world unlike the plan: the planner and the open-loop schemes see the nominal
    # battery.capacity_j and traffic, the simulator runs these (wsnsim.simulation)
    capacity_spread: NonNegative = Field(
        default=0.0,
        description="each node's true capacity is battery.capacity_j times a factor drawn once "
        "per node from the seed: normal, mean 1, this standard deviation, clipped to [0.3, 1.7]",
    )
    traffic_scale: PerNode = Field(
        default=1.0,
        description="the offered load is this multiple of what the traffic section says, > 0, "
        "one value or one per node",
    )
    failures_per_year: NonNegative = Field(
        default=0.0,
        description="hardware failures per node and year, independent of the battery "
        "(exponential, seeded): a failed node is dead",
    )

    @field_validator("traffic_scale")
    @classmethod
    def _scales(cls, v: Any) -> Any:
        vals = v if isinstance(v, tuple) else (v,)
        if not vals or not all(0 < x < math.inf for x in vals):
            raise ValueError("give one positive finite value, or one per node")
        return v

    @model_validator(mode="after")
    def _stops(self) -> Simulation:
        if self.missions is None and self.duration_s is None and self.until is None:
            raise ValueError(
                "give at least one of missions, duration_s or until, or it never stops"
            )
        return self
