"""Scenario configuration: frozen pydantic models, YAML loading and `--set` overrides.

YAML is read here and nowhere else. Every key carries its SI unit in its name;
dB values stay in dB in the config and are converted once, by the builder
(`wsnsim.planning.instance`). Unknown keys are rejected.
"""

from __future__ import annotations

import copy
import functools
import math
import re
import reprlib
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any, Literal, get_args, get_origin

import yaml
from pydantic import (
    BaseModel,
    ConfigDict,
    Discriminator,
    Field,
    PositiveFloat,
    PositiveInt,
    Tag,
    ValidationError,
    field_validator,
    model_validator,
)
from pydantic_core import PydanticCustomError

if TYPE_CHECKING:  # numpy is imported where used: a config error needs none
    import numpy as np

__all__ = [
    "Config",
    "ConfigError",
    "apply_overrides",
    "load_config",
    "parse_overrides",
]


class ConfigError(ValueError):
    """A bad config value or key; the message is one line naming the key."""


# --------------------------------------------------------------------------- limits
# Checked at validation, before anything is allocated; each error names the key and the limit.
MAX_MAGNITUDE = 1.0e15  # |value| of any float key (1e308 overflows squares and sums)
MAX_DB = 400.0  # |value| of any *_db / *_dbm key
MAX_NODES = 1_000  # sensors
MAX_SLOTS = 100_000  # mission.duration_s / mission.slot_s
MAX_BLOCKS_PER_SLOT = 100_000
MAX_NODE_SLOTS = 2_000_000  # K M: the planner's arrays
MAX_SLOT_BLOCKS = 10_000_000  # M L: fading draws per mission
MAX_PERIOD_SLOTS = 1.0e9  # simulation.period_s / mission.slot_s (timing resolution)
MAX_NODE_MISSIONS = 5_000_000  # K x missions: rows of the rounds table
MAX_SWEEP_CELLS = 100_000  # axes combinations x replicates
MAX_AXIS_VALUES = 10_000  # values of one sweep axis (list or Range num)
MAX_ITERATIONS = 1_000_000  # planner iteration caps


def _numeric(annotation: Any) -> bool:
    """Whether a field annotation takes numbers (float or int, possibly in a tuple or union)."""
    if annotation is bool:
        return False
    if annotation in (float, int):
        return True
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return False
    if get_origin(annotation) is Literal:
        return False
    return any(_numeric(a) for a in get_args(annotation) if a is not Ellipsis and a is not Any)


def _has_bool(value: Any) -> bool:
    if isinstance(value, bool):
        return True
    return isinstance(value, list | tuple) and any(_has_bool(v) for v in value)


def _floats(value: Any) -> Iterable[float]:
    if isinstance(value, float):
        yield value
    elif isinstance(value, tuple):
        for v in value:
            yield from _floats(v)


class _Frozen(BaseModel):
    """Base of every config section: frozen, unknown keys rejected, and for every numeric
    field (also those added later): no NaN or infinity, no booleans, magnitude bounded."""

    # defer_build: a section's validator is built when first used (most are only ever
    # validated inside Config), not at import: a config error answers faster
    model_config = ConfigDict(frozen=True, extra="forbid", allow_inf_nan=False, defer_build=True)

    @model_validator(mode="before")
    @classmethod
    def _no_booleans(cls, data: Any) -> Any:
        if isinstance(data, dict):
            for name, field in cls.model_fields.items():
                if name in data and _numeric(field.annotation) and _has_bool(data[name]):
                    raise PydanticCustomError(
                        "bool_number",
                        "must be a number, not a boolean (got {got})",
                        {"key": name, "got": repr(data[name])[:40]},
                    )
        return data

    @model_validator(mode="after")
    def _bounded(self) -> Any:
        for name in type(self).model_fields:
            limit = MAX_DB if name.endswith(("_db", "_dbm")) else MAX_MAGNITUDE
            for x in _floats(getattr(self, name)):
                if abs(x) > limit:
                    raise PydanticCustomError(
                        "too_large",
                        "must be at most {limit} in magnitude (got {got})",
                        {"key": name, "limit": f"{limit:g}", "got": f"{x:g}"},
                    )
        return self


Point = tuple[float, float]
PerNode = float | tuple[float, ...]


# --------------------------------------------------------------------------- sensors
class RandomLayout(_Frozen):
    """SNs drawn uniformly in a square centred on the origin."""

    count: PositiveInt = Field(le=MAX_NODES)
    side_m: PositiveFloat = 1600.0
    seed: int | None = Field(None, ge=0)  # None: spawned from the scenario seed


class Sensors(_Frozen):
    positions_m: tuple[Point, ...] | None = None
    random: RandomLayout | None = None
    data_bits: PerNode = 10.0e6
    tx_power_w: PerNode = 0.1

    @model_validator(mode="after")
    def _one_layout(self) -> Sensors:
        if (self.positions_m is None) == (self.random is None):
            raise ValueError("give exactly one of sensors.positions_m or sensors.random")
        if self.positions_m is not None and len(self.positions_m) == 0:
            raise ValueError("sensors.positions_m needs at least one node")
        if self.positions_m is not None and len(self.positions_m) > MAX_NODES:
            raise ValueError(
                f"sensors.positions_m has {len(self.positions_m)} nodes; at most {MAX_NODES}"
            )
        n = self.count
        for key in ("data_bits", "tx_power_w"):
            v = getattr(self, key)
            vals = v if isinstance(v, tuple) else (v,)
            if isinstance(v, tuple) and len(v) != n:
                raise ValueError(f"sensors.{key} has {len(v)} values for {n} nodes")
            if any(not (x > 0 and math.isfinite(x)) for x in vals):
                raise ValueError(f"sensors.{key} must be positive and finite")
        return self

    @property
    def count(self) -> int:
        """Number of sensor nodes K."""
        return len(self.positions_m) if self.positions_m is not None else self.random.count


# --------------------------------------------------------------------------- uav
class Propulsion(_Frozen):
    """Rotary-wing power model of Zeng, Xu and Zhang (IEEE TWC 2019), Table I values."""

    profile_drag_coeff: PositiveFloat = 0.012  # delta
    air_density_kgpm3: PositiveFloat = 1.225  # rho
    rotor_solidity: PositiveFloat = 0.05  # s
    rotor_disc_area_m2: PositiveFloat = 0.503  # A
    blade_angular_velocity_radps: PositiveFloat = 300.0  # Omega
    rotor_radius_m: PositiveFloat = 0.4  # R
    tip_speed_mps: PositiveFloat = 120.0  # U_tip
    induced_power_correction: float = Field(0.1, ge=0)  # k
    weight_n: PositiveFloat = 20.0  # W
    hover_induced_velocity_mps: PositiveFloat = 4.03  # v0
    fuselage_drag_ratio: PositiveFloat = 0.6  # d0


class Uav(_Frozen):
    altitude_m: PositiveFloat = 100.0
    max_speed_mps: PositiveFloat = 50.0
    start_m: Point = (-800.0, 0.0)
    end_m: Point = (800.0, 0.0)
    propulsion: Propulsion = Field(default_factory=Propulsion)
    # |q[m+1] - 2 q[m] + q[m-1]| <= a_max delta_t^2, from rest to rest; None: unlimited (the paper)
    max_accel_mps2: PositiveFloat | None = None
    battery_j: PositiveFloat | None = None  # on-board propulsion energy; None: unlimited


# --------------------------------------------------------------------------- mission
class Mission(_Frozen):
    duration_s: PositiveFloat = 100.0
    slot_s: PositiveFloat = 0.5
    blocks_per_slot: PositiveInt = Field(100, le=MAX_BLOCKS_PER_SLOT)

    @model_validator(mode="after")
    def _whole_slots(self) -> Mission:
        m = self.duration_s / self.slot_s
        if m > MAX_SLOTS:
            raise ValueError(
                f"mission.duration_s / mission.slot_s is {m:.3g} slots; at most {MAX_SLOTS} "
                "(memory grows with the slots)"
            )
        if abs(m - round(m)) > 1e-9 * m or round(m) < 2:
            raise ValueError("mission.duration_s must be a whole number (>= 2) of mission.slot_s")
        return self

    @property
    def slots(self) -> int:
        """Number of slots M = T / delta_t."""
        return round(self.duration_s / self.slot_s)


# --------------------------------------------------------------------------- link
class Rician(_Frozen):
    model: Literal["rician"] = "rician"
    k_factor: float = Field(10.0, ge=0)


class Rayleigh(_Frozen):
    model: Literal["rayleigh"] = "rayleigh"


class Nakagami(_Frozen):
    model: Literal["nakagami"] = "nakagami"
    m: float = Field(1.0, ge=0.5)


class NoFading(_Frozen):
    model: Literal["none"] = "none"


Fading = Annotated[Rician | Rayleigh | Nakagami | NoFading, Field(discriminator="model")]


class Link(_Frozen):
    bandwidth_hz: PositiveFloat = 1.0e6
    ref_gain_db: float = -60.0
    noise_dbm: float = -110.0
    snr_gap_db: float = Field(7.0, ge=0)
    pathloss_exponent: float = Field(2.0, ge=2.0)
    outage_target: float = Field(1.0e-2, gt=0, lt=1)
    fading: Fading = Field(default_factory=Rician)


# --------------------------------------------------------------------------- planner
Scheme = Literal["optimized", "straight", "static", "adaptive"]  # adaptive: wsnsim.adaptive


class Planner(_Frozen):
    schemes: tuple[Scheme, ...] = ("optimized", "straight", "static")
    # the solver of (P2) on each scheme's final trajectory: the plan's theta and schedule;
    # the others are the fallbacks, in the order highs, piqp, clarabel. The iterates of
    # the optimised design are HiGHS's whatever this says (design._ITERATE_LP), so the
    # choice does not change the trajectory (issue 11). HiGHS's dual simplex is the
    # fastest; PIQP hits its iteration limit on the max-min LPs of tight random scenarios
    lp_solver: Literal["piqp", "highs", "clarabel"] = "highs"
    qcqp_solver: Literal["clarabel", "scs"] = "clarabel"
    tolerance: float = Field(1.0e-5, gt=0, lt=1)  # kappa, outer and inner (see design.optimize)
    max_outer_iterations: PositiveInt = Field(2000, le=MAX_ITERATIONS)
    max_inner_iterations: PositiveInt = Field(50, le=MAX_ITERATIONS)
    # (P4) steps per (P2) in Algorithm 2: one step, then a fresh schedule, needs fewer
    # (P4) solves than running Algorithm 1 to convergence on a schedule about to change
    trajectory_steps: PositiveInt = 1
    # Algorithm 2's starting trajectory: the paper's straight flight; a tour over every SN
    # at V_max hovering above each (straight when the tour does not fit in T), which
    # escapes the poor local optima straight flight leads to with many SNs but is not
    # always better (paper layout at 50 Mbit: 0.988 J against 0.918 J); the widest zigzag
    # through the SNs that fits in T; or (the default) the best design from all of them
    initial_trajectory: Literal["straight", "tour", "zigzag", "best"] = "best"
    # the optimised design's objective: the paper's min max_k E_k ("energy"), or
    # min max_k E_k / B_k with B_k each node's usable battery energy ("lifetime": all
    # nodes run out together); straight and static always keep the paper's
    objective: Literal["energy", "lifetime"] = "energy"
    # the optimised scheme's UAV propulsion energy per mission stays within this; None: no limit
    uav_energy_budget_j: PositiveFloat | None = None

    @field_validator("schemes")
    @classmethod
    def _distinct(cls, v: tuple[str, ...]) -> tuple[str, ...]:
        if not v or len(set(v)) != len(v):
            raise ValueError("planner.schemes must be a non-empty list without repeats")
        return v


# --------------------------------------------------------------------------- sweep
class Range(_Frozen):
    """`num` values from `start` to `stop`, both included; geometrically spaced when `log`."""

    start: float
    stop: float
    num: PositiveInt = Field(le=MAX_AXIS_VALUES)
    log: bool = False

    @model_validator(mode="after")
    def _log_positive(self) -> Range:
        if self.log and not (self.start > 0 and self.stop > 0):
            raise ValueError("a log range needs start > 0 and stop > 0")
        return self

    def values(self) -> tuple[float, ...]:
        """The values, rounded to 12 significant digits (a log range hits 0.01, not 0.0100...02)."""
        import numpy as np

        space = np.geomspace if self.log else np.linspace
        return tuple(float(f"{v:.12g}") for v in space(self.start, self.stop, self.num))


class SweepFigure(_Frozen):
    """A figure that `wsnsim.report` draws from a sweep's tables."""

    # front: theta against uav_energy_j, one line per value of the other axes (issue 9)
    kind: Literal["theta", "lifetime", "trajectories", "schedule", "front"]
    x: str | None = None  # theta, lifetime, front: the swept key (default: the only axis)
    scheme: Scheme = "optimized"  # trajectories, schedule: whose plans are drawn
    where: dict[str, Any] = {}  # swept key -> value: the cells drawn (schedule: exactly one)
    name: str | None = None  # file stem in the sweep folder (default `<kind>_<x>`)
    title: str | None = None  # theta, lifetime, trajectories


def _flat_axes(axes: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    """Nested sections to dotted keys, so `--set sweep.axes.link.outage_target=[...]` works."""
    out: dict[str, Any] = {}
    for key, value in axes.items():
        if isinstance(value, Mapping) and not {"start", "num"} & value.keys():
            out.update(_flat_axes(value, f"{prefix}{key}."))
        else:
            out[f"{prefix}{key}"] = value
    return out


class Sweep(_Frozen):
    """A grid of config overrides: every combination of the axes, each run `replicates` times.

    Replicate r of a cell runs with the scenario seed `seed + r`, from which the
    random layout and the fading draws are spawned.
    """

    axes: dict[str, Range | tuple[Any, ...]] = {}  # dotted key -> values; the last varies fastest
    replicates: PositiveInt = Field(1, le=MAX_SWEEP_CELLS)
    simulate: bool = False  # plan only, or plan and simulate each cell
    cell_figures: bool = False  # also draw each cell's plan figures (~0.6 s a cell)
    figures: tuple[SweepFigure, ...] | None = None  # None: theta (and lifetime) against each axis

    @field_validator("axes", mode="before")
    @classmethod
    def _flatten(cls, v: Any) -> Any:
        if not isinstance(v, Mapping):
            return v
        flat = _flat_axes(v)
        for key, values in flat.items():
            if not isinstance(values, list | tuple | Mapping):
                raise ValueError(f"{key} needs a list of values or {{start, stop, num, log}}")
        return flat

    @model_validator(mode="after")
    def _check(self) -> Sweep:
        cells = self.replicates
        for key, axis in self.axes.items():
            n = axis.num if isinstance(axis, Range) else len(axis)
            if n > MAX_AXIS_VALUES:
                raise ValueError(f"sweep.axes.{key} has {n} values; at most {MAX_AXIS_VALUES}")
            cells *= n
        if cells > MAX_SWEEP_CELLS:
            raise ValueError(
                f"sweep: {cells} cells (axes combinations x replicates); at most {MAX_SWEEP_CELLS}"
            )
        for key in self.axes:
            values = self.values(key)
            if key.split(".")[0] == "sweep":
                raise ValueError("sweep.axes cannot sweep the sweep section")
            if not values or len({repr(v) for v in values}) != len(values):
                raise ValueError(f"sweep.axes.{key} must be a non-empty list without repeats")
        if self.replicates > 1 and "seed" in self.axes:
            raise ValueError("sweep: give replicates or a seed axis, not both")
        for fig in self.figures or ():
            for key in (fig.x, *fig.where):
                if key is not None and key not in self.axes:
                    raise ValueError(f"sweep.figures: {key} is not a swept key")
            if fig.kind in ("theta", "lifetime") and fig.x is None and len(self.axes) != 1:
                raise ValueError(f"sweep.figures: a {fig.kind} figure needs x (a swept key)")
            if fig.kind == "lifetime" and not self.simulate:
                raise ValueError("sweep.figures: a lifetime figure needs sweep.simulate: true")
        return self

    def values(self, key: str) -> tuple[Any, ...]:
        """The values of one axis."""
        axis = self.axes[key]
        return axis.values() if isinstance(axis, Range) else axis


# --------------------------------------------------------------------------- simulator
# Sections read by the simulator (wsnsim.sim) only; all optional with defaults.
NonNegative = Annotated[float, Field(ge=0, allow_inf_nan=False)]
Positive = Annotated[float, Field(gt=0, allow_inf_nan=False)]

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

    profile: Literal["paper", "cc2420", "nrf24l01p", "esp8266", "custom"] = "paper"
    pa_efficiency: float | None = Field(None, gt=0, le=1)  # eta: radiated / drawn by the PA
    tx_circuit_power_w: NonNegative | None = None  # drawn while transmitting, besides the PA
    idle_power_w: NonNegative | None = None  # awake within a burst, between own blocks
    sleep_power_w: NonNegative | None = None
    wakeup_receiver_power_w: NonNegative | None = None  # added while asleep
    wakeup_s: NonNegative | None = None  # SLEEP -> TX transition time
    wakeup_power_w: NonNegative | None = None  # drawn during that transition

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

    def datasheet(self) -> Any:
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


# Battery defaults are those of wsnsim.energy (sources there): 18720 J is Castalia's "two AA".
Chemistry = Literal["ideal", "alkaline", "li_ion", "lead_acid", "nimh"]


class _Battery(_Frozen):
    """Keys shared by every battery kind. `capacity_j` and `initial_soc` are one value
    for every node or one per node (like sensors.data_bits); self-discharge is
    `self_discharge_per_month` (a fraction of the held charge, exponential) if given,
    else the default of `chemistry` (wsnsim.energy.SELF_DISCHARGE_PER_MONTH)."""

    capacity_j: PerNode = 18720.0
    initial_soc: PerNode = 1.0  # fraction of capacity_j held at the start
    self_discharge_per_month: Annotated[float, Field(ge=0, lt=1)] | None = None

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
    kind: Literal["linear"] = "linear"
    chemistry: Chemistry = "ideal"  # an ideal tank by default, as in Castalia and ns-3


class BatteryPeukert(_Battery):
    kind: Literal["peukert"] = "peukert"
    chemistry: Chemistry = "alkaline"  # the default capacity's two AA cells
    exponent: Annotated[float, Field(ge=1, allow_inf_nan=False)] = 1.2
    rated_power_w: Positive = 0.006  # Peukert's law applies at and above it; linear below


class BatteryKiBaM(_Battery):
    kind: Literal["kibam"] = "kibam"
    chemistry: Chemistry = "li_ion"  # the default c, k are a Li-ion cell's
    c: float = Field(0.625, gt=0, le=1)
    k_per_s: NonNegative = 4.5e-5


def _tag(key: str, choices: tuple[str, ...]) -> Any:
    """Discriminator on `key`, which defaults to the first choice when left out."""

    def tag(v: Any) -> str:
        return v.get(key, choices[0]) if isinstance(v, dict) else getattr(v, key, choices[0])

    return Discriminator(
        tag,
        custom_error_type="invalid_tag",
        custom_error_message=f"{key} must be one of {', '.join(choices)}",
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
    `arq_quantile` (wsnsim.traffic.design_bits).
    """

    model: str  # each traffic model's tag, first (error messages name it first)
    design: Literal["data_bits", "mean", "quantile"] = "data_bits"
    design_quantile: float = Field(0.95, gt=0, lt=1)
    arq_margin: Literal["none", "mean", "quantile"] = "none"
    arq_quantile: float = Field(0.99, gt=0, lt=1)


class FixedTraffic(_TrafficDesign):
    """The paper's traffic: S_k (sensors.data_bits) new bits per node per mission."""

    model: Literal["fixed"] = "fixed"
    buffer_bits: Positive | None = None  # None: unbounded
    packet_bits: Positive = 8000.0  # sensed evenly over the period in packets of this size


class PoissonTraffic(_TrafficDesign):
    """Poisson packet arrivals per node into a finite buffer; overflow is dropped."""

    model: Literal["poisson"] = "poisson"
    rate_hz: Positive  # packets per second per node
    packet_bits: Positive = 8000.0
    buffer_bits: Positive | None = None  # None: unbounded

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

    every_missions: PositiveInt | None = None
    on_death: bool = True
    on_drift: Annotated[float, Field(gt=0, lt=1)] | None = 0.1
    warm_start: bool = True


class Simulation(_Frozen):
    """How missions are executed and when the run stops (whichever limit comes first)."""

    missions: PositiveInt | None = Field(1, le=MAX_NODE_MISSIONS)  # stop after this many
    duration_s: Positive | None = None  # stop at this simulated time
    until: Literal["first_dead", "half_dead", "all_dead"] | None = None  # stop at these deaths
    period_s: Positive = 3600.0  # one mission starts every period_s (hourly by default)
    fading: Fading | None = None  # the real |rho|^2 law; None: the planner's link.fading
    arq: bool = True  # outage bits stay buffered (True) or are lost (False)
    # schedule: every planned block is sent and paid for (the paper); backlog: only what the
    # buffer holds, then back to sleep (see wsnsim.sim.node)
    transmit: Literal["schedule", "backlog"] = "backlog"
    # track each packet's delay and the age of information (delay.csv): off by default, as
    # statistics are in ns-3 and Castalia, for it costs per delivered packet (on the paper
    # scenario about as much as the rest of a mission); configs/paper.yaml turns it on
    delay: bool = False
    # the adaptive scheme's rule (other schemes never replan)
    replan: Replan = Field(default_factory=Replan)

    @model_validator(mode="after")
    def _stops(self) -> Simulation:
        if self.missions is None and self.duration_s is None and self.until is None:
            raise ValueError(
                "give at least one of missions, duration_s or until, or it never stops"
            )
        return self


# --------------------------------------------------------------------------- root
class Config(_Frozen):
    """A whole scenario. Sections beyond the paper's are optional with defaults."""

    seed: int = Field(2018, ge=0)  # numpy SeedSequence entropy: a non-negative integer
    sensors: Sensors
    uav: Uav = Field(default_factory=Uav)
    mission: Mission = Field(default_factory=Mission)
    link: Link = Field(default_factory=Link)
    planner: Planner = Field(default_factory=Planner)
    sweep: Sweep | None = None
    radio: Radio = Field(default_factory=Radio)
    battery: Battery = Field(default_factory=BatteryLinear)
    traffic: Traffic = Field(default_factory=FixedTraffic)
    simulation: Simulation = Field(default_factory=Simulation)

    @model_validator(mode="after")
    def _timing(self) -> Config:
        wakeup_s = self.radio.values()["wakeup_s"]
        if wakeup_s >= self.mission.slot_s:
            raise ValueError("radio.wakeup_s must be shorter than mission.slot_s")
        if self.simulation.period_s < self.mission.duration_s + wakeup_s:
            raise ValueError(
                "simulation.period_s must be >= mission.duration_s + radio.wakeup_s "
                "(missions may not overlap)"
            )
        return self

    @model_validator(mode="after")
    def _radio_runs_link(self) -> Config:
        sheet = self.radio.datasheet()
        if sheet is None:
            return self
        import numpy as np

        from wsnsim.channel import db_to_linear, dbm_to_w, fading_law, rate_bps_hz
        from wsnsim.energy.radios import link_problem

        link = self.link
        power = self.per_node("tx_power_w")
        peak = rate_bps_hz(
            np.zeros(2),
            np.zeros(2),
            tx_power_w=power,
            altitude_m=self.uav.altitude_m,
            ref_gain=float(db_to_linear(link.ref_gain_db)),
            exponent=link.pathloss_exponent,
            noise_w=float(dbm_to_w(link.noise_dbm)),
            snr_gap=float(db_to_linear(link.snr_gap_db)),
            outage_quantile=float(fading_law(link.fading).ppf(link.outage_target)),
        )
        problem = link_problem(sheet, power, link.bandwidth_hz, peak)
        if problem is not None:
            raise ValueError(f"{problem[0]}: {problem[1]} (radio.profile: {sheet.name})")
        return self

    @model_validator(mode="after")
    def _resources(self) -> Config:
        k, m = self.sensors.count, self.mission.slots
        limits = (
            (k * m, MAX_NODE_SLOTS, "sensors x mission slots"),
            (m * self.mission.blocks_per_slot, MAX_SLOT_BLOCKS, "mission slots x blocks_per_slot"),
            (self.simulation.period_s / self.mission.slot_s, MAX_PERIOD_SLOTS,
             "simulation.period_s / mission.slot_s"),
        )  # fmt: skip
        for value, limit, what in limits:
            if value > limit:
                raise ValueError(f"{what} is {value:.3g}; at most {limit:.3g}")
        sim = self.simulation
        missions = [
            n
            for n in (sim.missions, sim.duration_s and math.ceil(sim.duration_s / sim.period_s))
            if n
        ]
        if missions and k * min(missions) > MAX_NODE_MISSIONS:
            raise ValueError(
                f"simulation: {min(missions)} missions x {k} sensors is {k * min(missions):.3g} "
                f"node-rounds; at most {MAX_NODE_MISSIONS:.3g} (simulation.missions, duration_s)"
            )
        return self

    @model_validator(mode="after")
    def _battery_per_node(self) -> Config:
        n = self.sensors.count
        for key in ("capacity_j", "initial_soc"):
            v = getattr(self.battery, key)
            if isinstance(v, tuple) and len(v) != n:
                raise ValueError(f"battery.{key} has {len(v)} values for {n} nodes")
        return self

    @model_validator(mode="after")
    def _ends(self) -> Config:
        """A run bounded only by deaths must end within MAX_NODE_MISSIONS node-rounds."""
        sim = self.simulation
        if sim.until is None or sim.missions is not None or sim.duration_s is not None:
            return self
        missions = self.missions_to_deaths()
        k = self.sensors.count
        if missions * k > MAX_NODE_MISSIONS:
            raise ValueError(
                f"simulation.until: {sim.until} can take up to {missions:.3g} missions (battery "
                "capacity over the least energy a node can spend per mission), more than "
                f"{MAX_NODE_MISSIONS // k} for {k} nodes: bound the run with simulation.missions "
                "or simulation.duration_s"
            )
        return self

    def missions_to_deaths(self) -> float:
        """Upper bound on the missions until `simulation.until` deaths (inf when none is
        certain): each node spends at least P_k S_k / (B R_k(d=H)) radiated per mission, plus
        its sleep power between missions. Nominal capacity (no rate-capacity gain)."""
        import numpy as np

        from wsnsim.scenario import build

        s = build(self)
        data = s.data_bits
        traffic = self.traffic
        if getattr(traffic, "model", "fixed") != "fixed":
            rate = getattr(traffic, "rate_hz", 0.0) * getattr(traffic, "packet_bits", 0.0)
            data = np.full(s.n_nodes, rate * self.simulation.period_s)
            if getattr(traffic, "buffer_bits", None):
                data = np.minimum(data, traffic.buffer_bits)
        per_mission = s.tx_power_w * data / (s.bandwidth_hz * s.overhead_rates())
        idle = self.simulation.period_s - self.mission.duration_s
        per_mission = per_mission + self.radio.values()["sleep_power_w"] * idle
        with np.errstate(divide="ignore"):
            missions = np.sort(
                np.asarray(getattr(self.battery, "capacity_j", np.inf))
                * np.asarray(getattr(self.battery, "initial_soc", 1.0))
                / per_mission
            )
        k = len(missions)
        needed = {"first_dead": 1, "half_dead": (k + 1) // 2, "all_dead": k}
        return float(missions[needed.get(self.simulation.until, k) - 1])

    @model_validator(mode="after")
    def _reachable(self) -> Config:
        reach = self.uav.max_speed_mps * (self.mission.duration_s - self.mission.slot_s)
        if math.dist(self.uav.start_m, self.uav.end_m) > reach * (1 + 1e-12):
            raise ValueError(
                "uav.end_m is out of reach: |end - start| must be <= "
                "uav.max_speed_mps * (mission.duration_s - mission.slot_s)"
            )
        return self

    def sensor_positions_m(self) -> np.ndarray:
        """SN ground positions w_k, shape (K, 2), m. Random layouts are drawn here."""
        import numpy as np

        s = self.sensors
        if s.positions_m is not None:
            return np.asarray(s.positions_m, dtype=float)
        seed = s.random.seed if s.random.seed is not None else self.seed
        rng = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(0,)))
        return rng.uniform(-s.random.side_m / 2, s.random.side_m / 2, (s.random.count, 2))

    def per_node(self, key: Literal["data_bits", "tx_power_w"]) -> np.ndarray:
        """A per-node sensor value broadcast to shape (K,)."""
        import numpy as np

        return np.broadcast_to(
            np.asarray(getattr(self.sensors, key), float), self.sensors.count
        ).copy()


# --------------------------------------------------------------------------- loading
MAX_FILE_BYTES = 1 << 20  # a config file; the shipped ones are a few kB
MAX_YAML_NODES = 50_000  # nodes of a document with its aliases expanded (an alias bomb has 1e9)
MAX_YAML_DEPTH = 64
MAX_ERROR_CHARS = 300


_SafeBase: Any = getattr(yaml, "CSafeLoader", yaml.SafeLoader)  # libyaml: 50x faster parsing


class _Loader(_SafeBase):
    """The safe loader (libyaml's when installed), reading `1e-3` as a float as YAML 1.2 does
    (1.1 wants `1.0e-3`) and refusing duplicate keys. `_load_yaml` also refuses documents
    whose aliases expand past MAX_YAML_NODES nodes, before anything is constructed."""

    def construct_mapping(self, node: yaml.MappingNode, deep: bool = False) -> dict:
        seen: dict[Any, yaml.Node] = {}
        for key_node, _ in node.value:
            if key_node.tag == "tag:yaml.org,2002:merge":
                continue
            key = self.construct_object(key_node, deep=True)
            try:
                first = seen.setdefault(key, key_node)
            except TypeError:
                continue  # unhashable: the base class says so
            if first is not key_node:
                raise yaml.constructor.ConstructorError(
                    None,
                    None,
                    f"duplicate key {str(key)[:40]!r} (first at line {first.start_mark.line + 1})",
                    key_node.start_mark,
                )
        return super().construct_mapping(node, deep)


def _expanded_size(root: yaml.Node | None) -> int:
    """Nodes of the document with every alias expanded, computed without expanding them."""
    sizes: dict[int, int] = {}
    open_: set[int] = set()

    def size(node: yaml.Node, depth: int) -> int:
        key = id(node)
        if key in sizes:
            return sizes[key]
        if key in open_:
            raise yaml.YAMLError("a recursive alias (a node that contains itself)")
        if depth > MAX_YAML_DEPTH:
            raise yaml.YAMLError(f"nested deeper than {MAX_YAML_DEPTH} levels")
        open_.add(key)
        n = 1
        if isinstance(node, yaml.SequenceNode):
            n += sum(size(child, depth + 1) for child in node.value)
        elif isinstance(node, yaml.MappingNode):
            n += sum(size(k, depth + 1) + size(v, depth + 1) for k, v in node.value)
        open_.discard(key)
        if n > MAX_YAML_NODES:
            raise yaml.YAMLError(f"more than {MAX_YAML_NODES} nodes with its aliases expanded")
        sizes[key] = n
        return n

    return 0 if root is None else size(root, 0)


_Loader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"^[-+]?(?:\d[\d_]*)?(?:\.\d*)?[eE][-+]?\d+$"),
    list("-+0123456789."),
)


def _yaml_problem(err: BaseException) -> str:
    """One short line for a YAML error: its problem and line."""
    if isinstance(err, RecursionError):
        return f"nested deeper than {MAX_YAML_DEPTH} levels"
    if isinstance(err, yaml.MarkedYAMLError) and err.problem:
        mark = err.problem_mark
        where = f"line {mark.line + 1}: " if mark is not None else ""
        return f"{where}{err.problem}"
    return (str(err).splitlines() or ["invalid"])[0]


def _load_yaml(text: str) -> Any:
    """Parse YAML text with `_Loader` (raises yaml.YAMLError or RecursionError): compose the
    node graph, measure it with aliases expanded (without expanding them), then construct."""
    loader = _Loader(text)
    try:
        node = loader.get_single_node()
        _expanded_size(node)
        return None if node is None else loader.construct_document(node)
    finally:
        loader.dispose()


# tags of the tagged unions (fading model, battery kind, traffic model): never key names
_UNION_TAGS = (
    "rician",
    "rayleigh",
    "nakagami",
    "none",
    "linear",
    "peukert",
    "kibam",
    "fixed",
    "poisson",
)


def _models_in(annotation: Any) -> list[type[BaseModel]]:
    """The pydantic models an annotation can hold (union members, optional, tuples)."""
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return [annotation]
    return [m for a in get_args(annotation) for m in _models_in(a)]


def _union_tag(members: list[type[BaseModel]]) -> tuple[str, tuple[str, ...]] | None:
    """The tag key (a Literal field every member has, with values no two members share) and
    all its values."""
    for name in members[0].model_fields:
        choices: list[str] = []
        for m in members:
            f = m.model_fields.get(name)
            if f is None or get_origin(f.annotation) is not Literal:
                break
            choices.extend(get_args(f.annotation))
        else:
            if len(set(choices)) == len(choices):  # a discriminator: one value per member
                return name, tuple(choices)
    return None


@functools.cache
def _unions(model: type[BaseModel] | None = None, prefix: str = "") -> dict:
    """Dotted key -> (tag key, choices) of every tagged union in the config (fading, battery,
    traffic and any added later)."""
    out: dict[str, tuple[str, tuple[str, ...]]] = {}
    for name, f in (model or Config).model_fields.items():
        if get_origin(f.annotation) in (tuple, dict):
            continue  # sweep figures and axes: indexed locations
        members = _models_in(f.annotation)
        tag = _union_tag(members) if len(members) > 1 else None
        if tag:
            out[prefix + name] = tag
        for m in members:
            out |= _unions(m, f"{prefix}{name}.")
    return out


_UNION_ERRORS = (
    "union_tag_not_found",
    "union_tag_invalid",
    "invalid_tag",
    "model_type",
    "model_attributes_type",
    "dict_type",
)
_REPR = reprlib.Repr()
_REPR.maxstring = _REPR.maxother = 60
_REPR.maxlist = _REPR.maxtuple = _REPR.maxdict = _REPR.maxset = 6
_REPR.maxlevel = 3


def _union_message(loc: str, tag: tuple[str, tuple[str, ...]], got: Any) -> str:
    key, choices = tag
    msg = (
        f"{loc}: needs {key}: one of {', '.join(choices)}, e.g. "
        f"--set '{loc}={{{key}: {choices[min(1, len(choices) - 1)]}}}'"
    )
    colon = [k for k in got if isinstance(k, str) and ":" in k] if isinstance(got, dict) else []
    if colon:
        a, _, b = colon[0].partition(":")
        msg += (
            f"; YAML reads {colon[0][:40]!r} as one key because there is no space after the "
            f"colon: write {{{a}: {b.strip()}}}"
        )
    elif isinstance(got, str) and got in choices:
        msg += f"; {got!r} alone is not a section: write {loc}={{{key}: {got}}}"
    elif isinstance(got, dict) and key in got:
        msg += f" (got {key}: {_REPR.repr(got[key])})"
    elif not isinstance(got, dict):
        msg += f" (got {_REPR.repr(got)})"
    return msg


def _is_type_name(part: object) -> bool:
    """A union member's type in an error location (`float`, `tuple[float, ...]`)."""
    return isinstance(part, str) and (part in ("float", "int", "str", "bool") or "[" in part)


def _bounded(msg: str) -> str:
    msg = " ".join(msg.split())
    return msg if len(msg) <= MAX_ERROR_CHARS else msg[: MAX_ERROR_CHARS - 3] + "..."


_KEY_FIRST = re.compile(r"^[a-z_][a-z0-9_]*(\.[a-z0-9_]+)+\b")


def _format_error(err: ValidationError) -> str:
    """One line naming the key: the most specific of pydantic's errors."""
    errors = err.errors()
    e = max(errors, key=lambda e: len(e["loc"]))
    # drop pydantic's union tags (`fading.rician.k_factor` -> `fading.k_factor`)
    parts = [
        str(p)
        for p in e["loc"]
        if not str(p).startswith("function-") and p not in _UNION_TAGS and not _is_type_name(p)
    ]
    ctx = e.get("ctx") or {}
    if e["type"] in ("bool_number", "too_large"):
        parts.append(str(ctx["key"]))
    got = e.get("input")
    unions = _unions()
    if e["type"] == "extra_forbidden" and ":" in parts[-1] and ".".join(parts[:-1]) in unions:
        loc = ".".join(parts[:-1])
        return _bounded(_union_message(loc, unions[loc], {parts[-1]: None}))
    loc = ".".join(parts)
    if loc in unions and e["type"] in _UNION_ERRORS:
        return _bounded(_union_message(loc, unions[loc], got))
    msg = e["msg"].removeprefix("Value error, ")
    if e["type"] == "extra_forbidden":
        msg = "unknown key"
        if ":" in parts[-1]:
            a, _, b = parts[-1].partition(":")
            msg += f" (YAML needs a space after the colon: write {a}: {b.strip()})"
    elif e["type"] == "missing":
        msg = "required key is missing"
    tail = (
        ""
        if e["type"] in ("extra_forbidden", "missing", "bool_number", "too_large")
        or isinstance(got, dict)
        else f" (got {_REPR.repr(got)})"
    )
    if _KEY_FIRST.match(msg) and e["type"] == "value_error":
        return _bounded(f"{msg}{tail}")  # the message names its keys
    return _bounded(f"{loc or 'config'}: {msg}{tail}")


def validate(data: Mapping[str, Any]) -> Config:
    """Validate a plain mapping into a frozen `Config`, or raise a one-line ConfigError."""
    try:
        return Config.model_validate(data)
    except ValidationError as err:
        raise ConfigError(_format_error(err)) from None


def parse_overrides(items: Iterable[str]) -> list[tuple[str, Any]]:
    """Parse `a.b.c=VALUE` strings; VALUE is YAML (so `1e-3`, `[1, 2]`, `rayleigh` work)."""
    out = []
    for item in items:
        key, sep, raw = item.partition("=")
        if not sep or not key.strip():
            raise ConfigError(f"--set {item!r}: expected KEY=VALUE, e.g. mission.duration_s=50")
        try:
            value = _load_yaml(raw) if raw.strip() else None
        except (yaml.YAMLError, RecursionError) as err:
            raise ConfigError(
                _bounded(
                    f"--set {key}: value {_REPR.repr(raw)} is not valid YAML ({_yaml_problem(err)})"
                )
            ) from None
        out.append((key.strip(), value))
    return out


def apply_overrides(data: Mapping[str, Any], overrides: Iterable[tuple[str, Any]]) -> dict:
    """Return a deep copy of `data` with dotted keys set (sections created as needed)."""
    data = copy.deepcopy(dict(data))
    for key, value in overrides:
        node = data
        *parents, leaf = key.split(".")
        for p in parents:
            child = node.get(p)
            if child is None:
                child = node[p] = {}
            if not isinstance(child, dict):
                raise ConfigError(f"{key}: {p} is a value, not a section")
            node = child
        node[leaf] = value
        # a new layout replaces the other kind, so `--set sensors.random.count=10` just works
        if parents == ["sensors"] and leaf in ("positions_m", "random"):
            node.pop("random" if leaf == "positions_m" else "positions_m", None)
        elif parents[:2] == ["sensors", "random"]:
            data["sensors"].pop("positions_m", None)
    return data


def read_yaml(path: str | Path) -> dict:
    """Read a YAML mapping with the safe loader: UTF-8, at most MAX_FILE_BYTES, no duplicate
    keys, aliases expanding to at most MAX_YAML_NODES nodes."""
    try:
        with open(path, "rb") as fh:
            raw = fh.read(MAX_FILE_BYTES + 1)
    except OSError as err:
        raise ConfigError(f"{path}: cannot read ({err.strerror})") from None
    if len(raw) > MAX_FILE_BYTES:
        raise ConfigError(f"{path}: larger than {MAX_FILE_BYTES >> 20} MB; not a config file")
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as err:
        raise ConfigError(
            f"{path}: not UTF-8 text (byte 0x{raw[err.start]:02x} at offset {err.start})"
        ) from None
    try:
        data = _load_yaml(text)
    except (yaml.YAMLError, RecursionError) as err:
        raise ConfigError(_bounded(f"{path}: not valid YAML ({_yaml_problem(err)})")) from None
    if not isinstance(data, dict):
        raise ConfigError(f"{path}: the top level must be a mapping of sections")
    return data


def load_config(path: str | Path, overrides: Iterable[str] = ()) -> Config:
    """Load, override and validate a YAML config file."""
    return validate(apply_overrides(read_yaml(path), parse_overrides(overrides)))
