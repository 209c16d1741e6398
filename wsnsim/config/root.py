"""The whole scenario, `Config`, and the checks across its sections.

The checks that need physics (an SNR a receiver can use, nodes a mission can reach) use
`wsnsim.channel` and `wsnsim.targets`, neither of which imports the config at run time, so
there is no import circle. What only a simulation needs is checked by
`wsnsim.config.check_simulation`, not here: `wsnsim plan` does not refuse a config for it.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Literal

from pydantic import Field, model_validator

from wsnsim.config.base import MIN_SNR_DB, _Frozen, design_bytes, memory_bytes
from wsnsim.config.sections import Link, Mission, Planner, Sensors, Uav
from wsnsim.config.simulation import (
    Battery,
    BatteryLinear,
    FixedTraffic,
    Radio,
    Simulation,
    Traffic,
)
from wsnsim.config.sweep import Sweep

if TYPE_CHECKING:  # numpy is imported where used: a config error needs none
    import numpy as np


class Config(_Frozen):
    """A whole scenario. Sections beyond the paper's are optional with defaults."""

    seed: int = Field(
        default=2018,
        ge=0,
        description="scenario seed (numpy SeedSequence entropy) of layouts and draws",
    )
    sensors: Sensors = Field(description="the sensor nodes")
    uav: Uav = Field(default_factory=lambda: Uav(), description="the UAV")
    mission: Mission = Field(default_factory=lambda: Mission(), description="one mission's time")
    link: Link = Field(default_factory=lambda: Link(), description="the ground-to-UAV link")
    planner: Planner = Field(default_factory=lambda: Planner(), description="the designs")
    sweep: Sweep | None = Field(default=None, description="a grid of overrides for `wsnsim sweep`")
    radio: Radio = Field(default_factory=lambda: Radio(), description="the SN radio's powers")
    battery: Battery = Field(
        default_factory=lambda: BatteryLinear(), description="the SN battery, by kind"
    )
    traffic: Traffic = Field(
        default_factory=lambda: FixedTraffic(), description="the SN traffic, by model"
    )
    simulation: Simulation = Field(
        default_factory=lambda: Simulation(), description="how missions run and when they stop"
    )

    @model_validator(mode="after")
    def _memory(self) -> Config:
        """The design's arrays must fit in the memory this machine has."""
        k, m = self.sensors.count, self.mission.slots
        need, have = design_bytes(k, m), memory_bytes()
        if need > have:
            where = "sensors.positions_m" if self.sensors.positions_m else "sensors.random.count"
            raise ValueError(
                f"{where}, mission.duration_s / mission.slot_s: planning K = {k} nodes over "
                f"M = {m} slots needs about {need / 2**30:.3g} GiB, more than the "
                f"{have / 2**30:.3g} GiB of memory this machine has (physical, or its "
                "cgroup's limit): fewer nodes or fewer, longer slots"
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
    def _reachable(self) -> Config:
        uav, mission = self.uav, self.mission
        reach = uav.max_speed_mps * (mission.duration_s - mission.slot_s)
        several = uav.count > 1
        for u, (start, end) in enumerate(zip(uav.starts_m(), uav.ends_m(), strict=True)):
            distance = math.dist(start, end)
            if distance > reach * (1 + 1e-12):
                which = f" of UAV {u}" if several else ""
                raise ValueError(
                    f"uav.end_m{which} is out of reach: |end_m - start_m| is {distance:.6g} m "
                    f"against {reach:.6g} m = uav.max_speed_mps * (mission.duration_s - "
                    f"mission.slot_s); mission.duration_s: {self.least_duration_s():.6g} (s) "
                    "would do"
                )
        if several:
            self._several_uavs()
        return self

    def _several_uavs(self) -> None:
        """What the planner of several UAVs supports, and UAVs apart where they start and end."""
        uav, planner = self.uav, self.planner
        if planner.uav_energy_budget_j is not None:
            raise ValueError(
                "planner.uav_energy_budget_j must be null for several UAVs (uav.count > 1)"
            )
        if planner.objective != "energy":
            raise ValueError("planner.objective must be energy for several UAVs (uav.count > 1)")
        if "adaptive" in planner.schemes:
            raise ValueError("planner.schemes: adaptive plans one UAV; not for uav.count > 1")
        for key, points in (("start_m", uav.starts_m()), ("end_m", uav.ends_m())):
            for u in range(len(points)):
                for v in range(u):
                    gap = math.dist(points[u], points[v])
                    if gap < uav.min_separation_m * (1 - 1e-9):
                        raise ValueError(
                            f"uav.{key}: UAVs {v} and {u} are {gap:.6g} m apart, less than "
                            f"uav.min_separation_m = {uav.min_separation_m:g}"
                        )

    @model_validator(mode="after")
    def _link_budget(self) -> Config:
        """Each node's best SNR (from directly above, after the fading margin and the gap)
        must be one a receiver could use: below MIN_SNR_DB the rate (4) is lost to rounding."""
        import numpy as np

        snr_db = self.peak_snr_db()
        bad = ~(snr_db >= MIN_SNR_DB)  # NaN too
        if bad.any():
            k = int(np.argmax(bad))
            raise ValueError(
                f"sensors.tx_power_w, link and uav.altitude_m give node {k} an SNR of "
                f"{snr_db[k]:.4g} dB even from directly above (P_k beta_0 F^-1(eps) / (sigma^2 "
                f"Gamma H^alpha)); at least {MIN_SNR_DB:g} dB, below what any receiver decodes"
            )
        return self

    @model_validator(mode="after")
    def _nodes_in_reach(self) -> Config:
        """A node no trajectory can fly over and that could not send its data for the whole
        mission even from the closest point a trajectory reaches: no mission can serve it."""
        import numpy as np

        from wsnsim.targets import target_bits

        uav, mission = self.uav, self.mission
        nodes = self.sensor_positions_m()
        tour = np.min(
            [
                np.hypot(*(nodes - start).T) + np.hypot(*(nodes - end).T)
                for start, end in zip(uav.starts_m(), uav.ends_m(), strict=True)
            ],
            axis=0,
        )  # the UAV whose path passes closest
        reach = uav.max_speed_mps * (mission.duration_s - mission.slot_s)
        # every point q of a trajectory has |q - q_0| + |q - q_F| <= reach, so by the
        # triangle inequality it is at least (tour - reach) / 2 from the node
        closest_m = np.maximum(tour - reach, 0.0) / 2
        if not np.any(closest_m > 0):
            return self
        bits = self.link.bandwidth_hz * mission.duration_s * self._rates_bps_hz(closest_m)
        need = target_bits(self, self.peak_rates_bps_hz())
        out = (closest_m > 0) & (bits * (1 + 1e-9) < need)
        if not out.any():
            return self
        k = int(np.argmax(np.where(out, tour, -np.inf)))
        where = "sensors.positions_m" if self.sensors.positions_m else "sensors.random"
        raise ValueError(
            f"{where}: node {k} at [{nodes[k, 0]:.4g}, {nodes[k, 1]:.4g}] m is out of reach: "
            f"|w - start_m| + |w - end_m| = {tour[k]:.4g} m > {reach:.4g} m = uav.max_speed_mps"
            f" (mission.duration_s - mission.slot_s), so the UAV stays {closest_m[k]:.4g} m "
            f"away, too far to send its {need[k]:.3g} bits (at most {bits[k]:.3g}); "
            f"mission.duration_s: {self.least_duration_s(float(tour[k])):.6g} would reach it"
        )

    def least_duration_s(self, distance_m: float | None = None) -> float:
        """The least whole-slot mission time T (s) in which a path of `distance_m` (default
        q_0 -> q_F) can be flown at V_max."""
        uav, slot_s = self.uav, self.mission.slot_s
        if distance_m is None:  # the UAV with the farthest to fly
            distance_m = max(map(math.dist, uav.starts_m(), uav.ends_m()))
        distance = distance_m
        steps = max(1, math.ceil(distance / (uav.max_speed_mps * slot_s)))
        while distance > uav.max_speed_mps * steps * slot_s * (1 + 1e-12):
            steps += 1  # rounding of the division above
        return (steps + 1) * slot_s

    def peak_rates_bps_hz(self) -> np.ndarray:
        """R_k(d = H): the best rate (4) each node can have, from straight below, bps/Hz, (K,)."""
        import numpy as np

        return self._rates_bps_hz(np.zeros(self.sensors.count))

    def _rates_bps_hz(self, ground_m: np.ndarray) -> np.ndarray:
        """The rate (4) of each node at ground distance `ground_m` (m, (K,)) from it, bps/Hz."""
        import numpy as np

        from wsnsim.channel import db_to_linear, dbm_to_w, fading_law, rate_bps_hz

        link = self.link
        return rate_bps_hz(
            np.zeros(2),
            np.column_stack([ground_m, np.zeros_like(ground_m)]),
            tx_power_w=self.per_node("tx_power_w"),
            altitude_m=self.uav.altitude_m,
            ref_gain=float(db_to_linear(link.ref_gain_db)),
            exponent=link.pathloss_exponent,
            noise_w=float(dbm_to_w(link.noise_dbm)),
            snr_gap=float(db_to_linear(link.snr_gap_db)),
            outage_quantile=float(fading_law(link.fading).ppf(link.outage_target)),
        )

    def peak_snr_db(self) -> np.ndarray:
        """P_k beta_0 F^-1(eps) / (sigma^2 Gamma H^alpha): each node's SNR in the rate (4)
        from directly above, dB, (K,), summed in dB so that no product underflows."""
        import numpy as np

        from wsnsim.channel import fading_law

        link = self.link
        with np.errstate(divide="ignore"):  # a quantile of 0 is -inf dB, refused
            margin_db = 10 * np.log10(fading_law(link.fading).ppf(link.outage_target))
            power_db = 10 * np.log10(self.per_node("tx_power_w"))
        path_db = 10 * link.pathloss_exponent * math.log10(self.uav.altitude_m)
        noise_db = link.noise_dbm - 30.0
        return power_db + link.ref_gain_db + margin_db - noise_db - link.snr_gap_db - path_db

    def missions_to_deaths(self) -> float:
        """Upper bound on the missions until `simulation.until` deaths (inf when none is
        certain): each node spends at least P_k S_k / (B R_k(d=H)) radiated per mission, plus
        its sleep power between missions. Nominal capacity (no rate-capacity gain)."""
        import numpy as np

        from wsnsim.targets import target_bits

        peak = self.peak_rates_bps_hz()
        traffic = self.traffic
        if traffic.model == "fixed":
            data = target_bits(self, peak)
        else:
            data = np.full(
                self.sensors.count, traffic.rate_hz * traffic.packet_bits * self.simulation.period_s
            )
            if traffic.buffer_bits:
                data = np.minimum(data, traffic.buffer_bits)
        power = self.per_node("tx_power_w")
        per_mission = power * data / (self.link.bandwidth_hz * peak)
        idle = self.simulation.period_s - self.mission.duration_s
        per_mission = per_mission + self.radio.values()["sleep_power_w"] * idle
        battery = self.battery
        with np.errstate(divide="ignore"):
            missions = np.sort(
                np.asarray(battery.capacity_j) * np.asarray(battery.initial_soc) / per_mission
            )
        k = len(missions)
        needed = {"first_dead": 1, "half_dead": (k + 1) // 2, "all_dead": k}
        return float(missions[needed.get(self.simulation.until or "all_dead", k) - 1])

    def sensor_positions_m(self) -> np.ndarray:
        """SN ground positions w_k, shape (K, 2), m. Random layouts are drawn here."""
        import numpy as np

        s = self.sensors
        if s.positions_m is not None:
            return np.asarray(s.positions_m, dtype=float)
        assert s.random is not None  # one of the two, checked at validation
        seed = s.random.seed if s.random.seed is not None else self.seed
        rng = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(0,)))
        return rng.uniform(-s.random.side_m / 2, s.random.side_m / 2, (s.random.count, 2))

    def per_node(self, key: Literal["data_bits", "tx_power_w"]) -> np.ndarray:
        """A per-node sensor value broadcast to shape (K,)."""
        import numpy as np

        return np.broadcast_to(
            np.asarray(getattr(self.sensors, key), float), self.sensors.count
        ).copy()
