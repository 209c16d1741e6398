"""The paper's sections: sensors, uav, mission, link and planner (SI units in the key names)."""

from __future__ import annotations

import math
from typing import Annotated, Any, Literal

from pydantic import Field, PositiveFloat, PositiveInt, field_validator, model_validator

from wsnsim.config.base import (
    MAX_BLOCKS_PER_SLOT,
    MAX_ITERATIONS,
    MAX_NODES,
    MAX_SLOTS,
    MAX_UAVS,
    MIN_DATA_BITS,
    MIN_TX_POWER_W,
    PerNode,
    Point,
    _Frozen,
)
from wsnsim.defaults import ROTARY_WING as _ROTOR


# --------------------------------------------------------------------------- sensors
class RandomLayout(_Frozen):
    """SNs drawn uniformly in a square centred on the origin."""

    count: PositiveInt = Field(le=MAX_NODES, description="number of sensor nodes K")
    side_m: PositiveFloat = Field(default=1600.0, description="side of the square, m")
    seed: int | None = Field(
        default=None, ge=0, description="layout seed; null: spawned from the scenario seed"
    )


class Sensors(_Frozen):
    """The sensor nodes (SNs): exactly one of `positions_m` and `random`."""

    positions_m: tuple[Point, ...] | None = Field(
        default=None, description="ground position w_k of each node, [[x, y], ...] in m"
    )
    random: RandomLayout | None = Field(
        default=None, description="a random layout instead of positions_m"
    )
    data_bits: PerNode = Field(
        default=10.0e6,
        description="S_k: bits each node sends per mission, one value or one per node, >= 1 "
        "(a bit)",
    )
    tx_power_w: PerNode = Field(
        default=0.1,
        description="P_k: radiated transmit power, W, one value or one per node, >= 1e-9 W "
        "(-60 dBm, below any radio's lowest level: the CC2420's is -25 dBm)",
    )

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
        for key, least in (("data_bits", MIN_DATA_BITS), ("tx_power_w", MIN_TX_POWER_W)):
            v = getattr(self, key)
            vals = v if isinstance(v, tuple) else (v,)
            if isinstance(v, tuple) and len(v) != n:
                raise ValueError(f"sensors.{key} has {len(v)} values for {n} nodes")
            if any(not (x > 0 and math.isfinite(x)) for x in vals):
                raise ValueError(f"sensors.{key} must be positive and finite")
            if min(vals) < least:
                raise ValueError(f"sensors.{key} must be at least {least:g} (got {min(vals):g})")
        return self

    @property
    def count(self) -> int:
        """Number of sensor nodes K."""
        if self.positions_m is not None:
            return len(self.positions_m)
        assert self.random is not None  # one of the two, checked at validation
        return self.random.count


# --------------------------------------------------------------------------- uav
class Propulsion(_Frozen):
    """Rotary-wing power model of Zeng, Xu and Zhang (IEEE TWC 2019), Table I values
    (`wsnsim.energy.RotaryWing`; the defaults are written once, in `wsnsim.defaults`)."""

    profile_drag_coeff: float = Field(
        default=_ROTOR["profile_drag_coeff"],
        gt=0,
        description="delta: blade profile drag coefficient",
    )
    air_density_kgpm3: float = Field(
        default=_ROTOR["air_density_kgpm3"], gt=0, description="rho: air density, kg/m^3"
    )
    rotor_solidity: float = Field(
        default=_ROTOR["rotor_solidity"],
        gt=0,
        description="s: rotor solidity, blade area over disc area",
    )
    rotor_disc_area_m2: float = Field(
        default=_ROTOR["rotor_disc_area_m2"], gt=0, description="A: rotor disc area, m^2"
    )
    blade_angular_velocity_radps: float = Field(
        default=_ROTOR["blade_angular_velocity_radps"],
        gt=0,
        description="Omega: blade angular velocity, rad/s",
    )
    rotor_radius_m: float = Field(
        default=_ROTOR["rotor_radius_m"], gt=0, description="R: rotor radius, m"
    )
    tip_speed_mps: float = Field(
        default=_ROTOR["tip_speed_mps"],
        gt=0,
        description="U_tip: blade tip speed, m/s (the paper's equals Omega R)",
    )
    induced_power_correction: float = Field(
        default=_ROTOR["induced_power_correction"],
        ge=0,
        description="k: incremental correction factor of the induced power",
    )
    weight_n: float = Field(
        default=_ROTOR["weight_n"],
        gt=0,
        description="W: aircraft weight, N (its mass is W / 9.80665 m/s^2)",
    )
    hover_induced_velocity_mps: float = Field(
        default=_ROTOR["hover_induced_velocity_mps"],
        gt=0,
        description="v0: mean rotor induced velocity in hover, m/s "
        "(the paper's is sqrt(W / (2 rho A)))",
    )
    fuselage_drag_ratio: float = Field(
        default=_ROTOR["fuselage_drag_ratio"], gt=0, description="d0: fuselage drag ratio"
    )


class Uav(_Frozen):
    """The UAVs: how many, flight limits, end points, propulsion and on-board energy."""

    count: PositiveInt = Field(
        default=1,
        le=MAX_UAVS,
        description="U: number of UAVs, each on its own channel of bandwidth B; above 1 the "
        "schemes are planned for U UAVs (planner.initial_trajectory is then not used: the "
        "starts are straight flights and partitions of the nodes)",
    )
    altitude_m: float = Field(
        default=100.0,
        ge=1.0,
        le=1.0e5,
        description="H: flight altitude, m, from 1 m (beta_0's reference distance: the path "
        "loss (1) holds from there on) to 100 km (the edge of space: nothing flies higher)",
    )
    max_speed_mps: PositiveFloat = Field(
        default=50.0, description="V_max: top horizontal speed, m/s"
    )
    start_m: Point | tuple[Point, ...] = Field(
        default=(-800.0, 0.0),
        description="q_0: start position [x, y], m; several UAVs: one point per UAV, or one "
        "point for all (they then start side by side, min_separation_m apart across the "
        "direction start_m -> end_m, centred on it)",
    )
    end_m: Point | tuple[Point, ...] = Field(
        default=(800.0, 0.0),
        description="q_F: end position [x, y], m, within max_speed_mps * (duration_s - slot_s) "
        "of start_m; several UAVs: one point per UAV or one for all, as start_m",
    )
    min_separation_m: float = Field(
        default=10.0,
        ge=0.0,
        le=1.0e5,
        description="d_min: least distance between two UAVs at every instant (they fly at the "
        "same altitude), m; the default 10 m is a few rotor spans plus GPS error: 0 would let "
        "a plan put two UAVs at one point",
    )
    propulsion: Propulsion = Field(
        default_factory=lambda: Propulsion(), description="rotary-wing power model"
    )
    max_accel_mps2: PositiveFloat | None = Field(
        default=None,
        description="a_max, m/s^2: |q[m+1] - 2 q[m] + q[m-1]| <= a_max delta_t^2, from rest to "
        "rest; null: unlimited (the paper, and the only choice for several UAVs)",
    )
    battery_j: PositiveFloat | tuple[PositiveFloat, ...] | None = Field(
        default=None,
        description="on-board propulsion energy per mission, J, one value or one per UAV; "
        "null: unlimited",
    )

    @model_validator(mode="after")
    def _per_uav(self) -> Uav:
        u = self.count
        for key in ("start_m", "end_m", "battery_j"):
            v = getattr(self, key)
            per_uav = isinstance(v, tuple) and (key == "battery_j" or isinstance(v[0], tuple))
            if per_uav and len(v) != u:
                raise ValueError(f"uav.{key} has {len(v)} values for {u} UAVs (uav.count)")
        if u > 1 and self.max_accel_mps2 is not None:
            raise ValueError("uav.max_accel_mps2 must be null for several UAVs (uav.count > 1)")
        return self

    def _points(self, key: str) -> tuple[Point, ...]:
        v = getattr(self, key)
        if isinstance(v[0], tuple):
            return v
        if self.count == 1:
            return (v,)
        # one point for all: side by side across the flight, d_min apart, centred on it
        (x0, y0), (x1, y1) = self._one("start_m"), self._one("end_m")
        length = math.hypot(x1 - x0, y1 - y0)
        nx, ny = ((y0 - y1) / length, (x1 - x0) / length) if length > 0 else (0.0, 1.0)
        offsets = [(i - (self.count - 1) / 2) * self.min_separation_m for i in range(self.count)]
        return tuple((v[0] + o * nx, v[1] + o * ny) for o in offsets)

    def _one(self, key: str) -> Point:
        v = getattr(self, key)
        return v if not isinstance(v[0], tuple) else v[0]

    def starts_m(self) -> tuple[Point, ...]:
        """Each UAV's start q_0, U points [x, y], m."""
        return self._points("start_m")

    def ends_m(self) -> tuple[Point, ...]:
        """Each UAV's end q_F, U points [x, y], m."""
        return self._points("end_m")

    def batteries_j(self) -> tuple[float | None, ...]:
        """Each UAV's on-board energy per mission, J (None: unlimited), U values."""
        v = self.battery_j
        return v if isinstance(v, tuple) else (v,) * self.count


# --------------------------------------------------------------------------- mission
class Mission(_Frozen):
    """One data-collection mission: its time T in slots of delta_t, each of L fading blocks."""

    duration_s: PositiveFloat = Field(
        default=100.0, description="T: mission time, s, a whole number (>= 2) of slot_s"
    )
    slot_s: PositiveFloat = Field(default=0.5, description="delta_t: slot length, s")
    blocks_per_slot: PositiveInt = Field(
        default=100, le=MAX_BLOCKS_PER_SLOT, description="L: fading blocks per slot"
    )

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
    """Rician fading: line of sight plus scatter (the paper's)."""

    model: Literal["rician"] = Field(default="rician", description="the fading law")
    k_factor: float = Field(
        default=10.0, ge=0, description="K_c: LoS over scattered power (linear)"
    )


class Rayleigh(_Frozen):
    """Rayleigh fading: no line of sight."""

    model: Literal["rayleigh"] = Field(default="rayleigh", description="the fading law")


class Nakagami(_Frozen):
    """Nakagami-m fading."""

    model: Literal["nakagami"] = Field(default="nakagami", description="the fading law")
    m: float = Field(default=1.0, ge=0.5, description="shape m (1 is Rayleigh)")


class NoFading(_Frozen):
    """No fading: pure line of sight."""

    model: Literal["none"] = Field(default="none", description="the fading law")


Fading = Annotated[Rician | Rayleigh | Nakagami | NoFading, Field(discriminator="model")]


class Link(_Frozen):
    """The ground-to-UAV link: path loss (1) and the outage-constrained rate (4)."""

    bandwidth_hz: PositiveFloat = Field(default=1.0e6, description="B: channel bandwidth, Hz")
    ref_gain_db: float = Field(default=-60.0, description="beta_0: channel power gain at 1 m, dB")
    noise_dbm: float = Field(
        default=-110.0, description="sigma^2: noise power at the receiver, dBm"
    )
    snr_gap_db: float = Field(
        default=7.0,
        ge=0,
        le=20.0,
        description="Gamma: SNR gap to capacity, dB, 0 to 20 (uncoded QAM at a symbol error "
        "rate of 1e-9 needs 11 dB; coding only lowers it)",
    )
    pathloss_exponent: float = Field(
        default=2.0,
        ge=2.0,
        le=6.0,
        description="alpha: path-loss exponent, 2 (free space) to 6 (the highest measured, "
        "obstructed in buildings)",
    )
    outage_target: float = Field(
        default=1.0e-2,
        ge=1.0e-9,
        lt=1,
        description="epsilon: outage probability of each fading block, in [1e-9, 1) (1e-9: "
        "beyond the strictest reliability targets, ultra-reliable links' 1e-5 to 1e-9)",
    )
    fading: Fading = Field(
        default_factory=lambda: Rician(),
        description="law of the small-scale power gain |rho|^2 the planner designs for",
    )


# --------------------------------------------------------------------------- planner
# adaptive: wsnsim.adaptive; hover: fly-hover-communicate (wsnsim.planning.hover)
Scheme = Literal["optimized", "straight", "static", "adaptive", "hover"]


class Planner(_Frozen):
    """The designs: which schemes, their solvers, tolerances and starting trajectory."""

    schemes: tuple[Scheme, ...] = Field(
        default=("optimized", "straight", "static"),
        description="the schemes designed, a list without repeats in table order: optimized "
        "(Algorithm 2), straight (flight q_0 -> q_F), static (hover over the SN centroid), "
        "adaptive (optimized, replanned in flight: simulation.replan)",
    )
    # The iterates of the optimised design are HiGHS's whatever this says (feasibility.ITERATE_LP),
    # so the choice does not change the trajectory. HiGHS's dual simplex is the fastest; PIQP
    # hits its iteration limit on the max-min LPs of tight random scenarios.
    lp_solver: Literal["piqp", "highs", "clarabel"] = Field(
        default="highs",
        description="solver of (P2) on each scheme's final trajectory (the plan's theta and "
        "schedule); the others are the fallbacks, in the order highs, piqp, clarabel",
    )
    qcqp_solver: Literal["clarabel", "scs"] = Field(
        default="clarabel",
        description="solver of the trajectory QCQP (P4); the other is the fallback",
    )
    tolerance: float = Field(
        default=1.0e-5,
        gt=0,
        lt=1,
        description="kappa: relative tolerance of the outer and inner loops",
    )
    max_outer_iterations: PositiveInt = Field(
        default=2000, le=MAX_ITERATIONS, description="cap on Algorithm 2's (P2)-(P4) alternations"
    )
    max_inner_iterations: PositiveInt = Field(
        default=50, le=MAX_ITERATIONS, description="cap on Algorithm 1's (P4) steps per trajectory"
    )
    # one step, then a fresh schedule, needs fewer (P4) solves than running Algorithm 1 to
    # convergence on a schedule about to change
    trajectory_steps: PositiveInt = Field(
        default=1, description="(P4) steps per (P2) in Algorithm 2"
    )
    # a tour escapes the poor local optima straight flight leads to with many SNs but is not
    # always better (paper layout at 50 Mbit: 0.988 J against 0.918 J)
    initial_trajectory: Literal["straight", "tour", "zigzag", "best"] = Field(
        default="best",
        description="Algorithm 2's starting trajectory: straight (the paper's), tour (every SN "
        "at V_max, hovering above each; straight when it does not fit in T), zigzag (the "
        "widest through the SNs that fits in T) or best (the best design from all of them)",
    )
    objective: Literal["energy", "lifetime"] = Field(
        default="energy",
        description="the optimised design's objective: energy (the paper's min max_k E_k) or "
        "lifetime (min max_k E_k / B_k, B_k each node's usable battery energy: all nodes run "
        "out together); straight and static always keep energy",
    )
    uav_energy_budget_j: PositiveFloat | None = Field(
        default=None,
        description="the optimised scheme's UAV propulsion energy per mission stays within "
        "this, J; null: no limit",
    )
    # the paper solved (P2) with CVX, whose interior-point solvers return an optimum inside
    # the optimal face; HiGHS's simplex returns a vertex, the spread LP one with surplus
    first_steps: Literal["spread", "interior"] = Field(
        default="spread",
        description="the schedule Algorithm 2's first trajectory steps start from: spread "
        "(the (P2) optimum that gives the nodes below theta surplus data) or interior (an "
        "optimum inside (P2)'s optimal face, as the paper's interior-point solvers return, "
        "while theta falls by at least 1 % an outer iteration; spread after). Each leads to "
        "other local optima: with initial_trajectory best every start takes this choice and, "
        "up to 5,000 (node, slot) pairs, the straight start the other one too (one UAV "
        "only: several step from their spread schedule)",
    )
    # off by default for its cost: the extra straight start on the lower bound and the
    # least-energy steps, each a conic program about as large as a trajectory step's
    tie_break: Literal["none", "uav_energy"] = Field(
        default="none",
        description="among optimised designs whose theta is within planner.tolerance of the "
        "least: none (whichever Algorithm 2 ends on: the UAV energy depends on the start) or "
        "uav_energy (the least UAV propulsion energy: with initial_trajectory best the "
        "straight start runs even once a design is on the lower bound, then successive "
        "convex steps lower the energy, theta kept within kappa; Clarabel only). Costs time: on the paper's layout at T = 100 s 0.06 -> 0.34 s, "
        "88.96 or 125.4 -> 88.91 kJ",
    )

    @field_validator("schemes", mode="before")
    @classmethod
    def _a_list(cls, v: Any) -> Any:
        if not isinstance(v, list | tuple):
            raise ValueError(
                "planner.schemes must be a list in table order, e.g. [optimized, straight, static]"
            )
        return v

    @field_validator("schemes")
    @classmethod
    def _distinct(cls, v: tuple[str, ...]) -> tuple[str, ...]:
        if not v or len(set(v)) != len(v):
            raise ValueError("planner.schemes must be a non-empty list without repeats")
        return v
