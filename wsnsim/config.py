"""Scenario configuration: frozen pydantic models, YAML loading and `--set` overrides.

YAML is read here and nowhere else. Every key carries its SI unit in its name;
dB values stay in dB in the config and are converted once, by the builder
(`wsnsim.planning.instance`). Unknown keys are rejected.
"""

from __future__ import annotations

import copy
import math
import re
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Annotated, Any, Literal

import numpy as np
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

__all__ = [
    "Config",
    "ConfigError",
    "apply_overrides",
    "load_config",
    "parse_overrides",
]


class ConfigError(ValueError):
    """A bad config value or key; the message is one line naming the key."""


class _Frozen(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid")


Point = tuple[float, float]
PerNode = float | tuple[float, ...]


# --------------------------------------------------------------------------- sensors
class RandomLayout(_Frozen):
    """SNs drawn uniformly in a square centred on the origin."""

    count: PositiveInt
    side_m: PositiveFloat = 1600.0
    seed: int | None = None  # None: spawned from the scenario seed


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
    propulsion: Propulsion = Propulsion()


# --------------------------------------------------------------------------- mission
class Mission(_Frozen):
    duration_s: PositiveFloat = 100.0
    slot_s: PositiveFloat = 0.5
    blocks_per_slot: PositiveInt = 100

    @model_validator(mode="after")
    def _whole_slots(self) -> Mission:
        m = self.duration_s / self.slot_s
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
    fading: Fading = Rician()


# --------------------------------------------------------------------------- planner
Scheme = Literal["optimized", "straight", "static"]


class Planner(_Frozen):
    schemes: tuple[Scheme, ...] = ("optimized", "straight", "static")
    lp_solver: Literal["piqp", "highs", "clarabel"] = "piqp"
    qcqp_solver: Literal["clarabel", "scs"] = "clarabel"
    tolerance: float = Field(1.0e-5, gt=0, lt=1)  # kappa, outer and inner (see design.optimize)
    max_outer_iterations: PositiveInt = 2000
    max_inner_iterations: PositiveInt = 50
    # Algorithm 2's starting trajectory: the paper's straight flight; a tour over every SN
    # at V_max hovering above each (straight when the tour does not fit in T), which
    # escapes the poor local optima straight flight leads to with many SNs but is not
    # always better (paper layout at 50 Mbit: 0.988 J against 0.918 J); or the best of both
    initial_trajectory: Literal["straight", "tour", "best"] = "straight"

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
    num: PositiveInt
    log: bool = False

    @model_validator(mode="after")
    def _log_positive(self) -> Range:
        if self.log and not (self.start > 0 and self.stop > 0):
            raise ValueError("a log range needs start > 0 and stop > 0")
        return self

    def values(self) -> tuple[float, ...]:
        """The values, rounded to 12 significant digits (a log range hits 0.01, not 0.0100...02)."""
        space = np.geomspace if self.log else np.linspace
        return tuple(float(f"{v:.12g}") for v in space(self.start, self.stop, self.num))


class SweepFigure(_Frozen):
    """A figure that `wsnsim.report` draws from a sweep's tables."""

    kind: Literal["theta", "lifetime", "trajectories", "schedule"]
    x: str | None = None  # theta, lifetime: the swept key on the x axis (default: the only axis)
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
    replicates: PositiveInt = 1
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
    # A composite of published numbers; the voltage is taken as 3.3 V where a source gives currents.
    "realistic": {
        # TX draw = P_k / eta + P_c, a least-squares line through LoRaEnergySim's measured SX1276
        # draw {2: 91.8, 5: 95.9, 8: 101.6, 11: 120.8, 14: 146.5} mW per dBm radiated
        # (github GillesC/LoRaEnergySim, tx_power_mW): eta = 0.425, P_c = 88.4 mW
        # (324 mW at the paper's 20 dBm).
        "pa_efficiency": 0.425,
        "tx_circuit_power_w": 0.0884,
        # awake between own blocks: LoRa standby 1.4 mA (ns-3 lorawan, lora-radio-energy-model.cc)
        "idle_power_w": 0.0014 * 3.3,
        # LoRaEnergySim EnergyProfile(sleep_power = 5.7e-3 mW)
        "sleep_power_w": 5.7e-6,
        # 868 MHz wake-up receiver, 5.71 uW (Fromm et al., Sensors 23(19) 8188, 2023)
        "wakeup_receiver_power_w": 5.71e-6,
        # SLEEP -> TX in 0.194 ms at 62 mW (github boulis/Castalia, Parameters/Radio/CC2420.txt)
        "wakeup_s": 0.194e-3,
        "wakeup_power_w": 0.062,
    },
}


class Radio(_Frozen):
    """SN radio state powers. `paper` and `realistic` are fixed presets (values in
    `RADIO_PROFILES`, with sources); `custom` takes any field, the rest from `realistic`."""

    profile: Literal["paper", "realistic", "custom"] = "paper"
    pa_efficiency: float | None = Field(None, gt=0, le=1)  # eta: radiated / drawn by the PA
    tx_circuit_power_w: NonNegative | None = None  # drawn while transmitting, besides the PA
    idle_power_w: NonNegative | None = None  # awake within a burst, between own blocks
    sleep_power_w: NonNegative | None = None
    wakeup_receiver_power_w: NonNegative | None = None  # added while asleep
    wakeup_s: NonNegative | None = None  # SLEEP -> TX transition time
    wakeup_power_w: NonNegative | None = None  # drawn during that transition

    @model_validator(mode="after")
    def _custom_only(self) -> Radio:
        if self.profile != "custom":
            given = [k for k in RADIO_KEYS if getattr(self, k) is not None]
            if given:
                raise ValueError(f"{given[0]} can only be set with profile: custom")
        return self

    def values(self) -> dict[str, float]:
        """Every radio value of this section, presets filled in."""
        base = RADIO_PROFILES["realistic" if self.profile == "custom" else self.profile]
        return {k: base[k] if getattr(self, k) is None else getattr(self, k) for k in RADIO_KEYS}


# Battery defaults are those of wsnsim.energy (sources there): 18720 J is Castalia's "two AA".
class BatteryLinear(_Frozen):
    kind: Literal["linear"] = "linear"
    capacity_j: Positive = 18720.0


class BatteryPeukert(_Frozen):
    kind: Literal["peukert"] = "peukert"
    capacity_j: Positive = 18720.0
    exponent: Annotated[float, Field(ge=1, allow_inf_nan=False)] = 1.2
    rated_power_w: Positive = 0.006


class BatteryKiBaM(_Frozen):
    kind: Literal["kibam"] = "kibam"
    capacity_j: Positive = 18720.0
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


class Simulation(_Frozen):
    """How missions are executed and when the run stops (whichever limit comes first)."""

    missions: PositiveInt | None = 1  # stop after this many missions
    duration_s: Positive | None = None  # stop at this simulated time
    until: Literal["first_dead", "half_dead", "all_dead"] | None = None  # stop at these deaths
    period_s: Positive = 3600.0  # one mission starts every period_s (hourly by default)
    fading: Fading | None = None  # the real |rho|^2 law; None: the planner's link.fading
    arq: bool = True  # outage bits stay buffered (True) or are lost (False)
    # schedule: every planned block is sent and paid for (the paper); backlog: only what the
    # buffer holds, then back to sleep (see wsnsim.sim.node)
    transmit: Literal["schedule", "backlog"] = "backlog"
    delay: bool = True  # track each packet's delay and the age of information (delay.csv)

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

    seed: int = 2018
    sensors: Sensors
    uav: Uav = Uav()
    mission: Mission = Mission()
    link: Link = Link()
    planner: Planner = Planner()
    sweep: Sweep | None = None
    radio: Radio = Radio()
    battery: Battery = BatteryLinear()
    traffic: Traffic = FixedTraffic()
    simulation: Simulation = Simulation()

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
    def _reachable(self) -> Config:
        q0, qf = np.asarray(self.uav.start_m), np.asarray(self.uav.end_m)
        reach = self.uav.max_speed_mps * (self.mission.duration_s - self.mission.slot_s)
        if np.linalg.norm(qf - q0) > reach * (1 + 1e-12):
            raise ValueError(
                "uav.end_m is out of reach: |end - start| must be <= "
                "uav.max_speed_mps * (mission.duration_s - mission.slot_s)"
            )
        return self

    def sensor_positions_m(self) -> np.ndarray:
        """SN ground positions w_k, shape (K, 2), m. Random layouts are drawn here."""
        s = self.sensors
        if s.positions_m is not None:
            return np.asarray(s.positions_m, dtype=float)
        seed = s.random.seed if s.random.seed is not None else self.seed
        rng = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(0,)))
        return rng.uniform(-s.random.side_m / 2, s.random.side_m / 2, (s.random.count, 2))

    def per_node(self, key: Literal["data_bits", "tx_power_w"]) -> np.ndarray:
        """A per-node sensor value broadcast to shape (K,)."""
        return np.broadcast_to(
            np.asarray(getattr(self.sensors, key), float), self.sensors.count
        ).copy()


# --------------------------------------------------------------------------- loading
class _Loader(yaml.SafeLoader):
    """The safe loader, reading `1e-3` as a float as YAML 1.2 does (1.1 wants `1.0e-3`)."""


_Loader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"^[-+]?(?:\d[\d_]*)?(?:\.\d*)?[eE][-+]?\d+$"),
    list("-+0123456789."),
)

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


def _is_type_name(part: object) -> bool:
    """A union member's type in an error location (`float`, `tuple[float, ...]`)."""
    return isinstance(part, str) and (part in ("float", "int", "str", "bool") or "[" in part)


def _format_error(err: ValidationError) -> str:
    e = err.errors()[0]
    # drop pydantic's union tags (`fading.rician.k_factor` -> `fading.k_factor`)
    loc = ".".join(
        str(p)
        for p in e["loc"]
        if not str(p).startswith("function-") and p not in _UNION_TAGS and not _is_type_name(p)
    )
    msg = e["msg"].removeprefix("Value error, ")
    if e["type"] == "extra_forbidden":
        msg = "unknown key"
    elif e["type"] == "missing":
        msg = "required key is missing"
    got = e.get("input")
    tail = (
        ""
        if e["type"] in ("extra_forbidden", "missing") or isinstance(got, dict)
        else f" (got {got!r})"
    )
    return f"{loc or 'config'}: {msg}{tail}"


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
            value = yaml.load(raw, _Loader) if raw.strip() else None
        except yaml.YAMLError:
            raise ConfigError(f"--set {key}: value {raw!r} is not valid YAML") from None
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
    """Read a YAML mapping with the safe loader."""
    try:
        text = Path(path).read_text()
    except OSError as err:
        raise ConfigError(f"{path}: cannot read ({err.strerror})") from None
    try:
        data = yaml.load(text, _Loader)
    except yaml.YAMLError as err:
        raise ConfigError(f"{path}: not valid YAML ({str(err).splitlines()[0]})") from None
    if not isinstance(data, dict):
        raise ConfigError(f"{path}: the top level must be a mapping of sections")
    return data


def load_config(path: str | Path, overrides: Iterable[str] = ()) -> Config:
    """Load, override and validate a YAML config file."""
    return validate(apply_overrides(read_yaml(path), parse_overrides(overrides)))
