"""The build stage: a validated `Config` turned into the numbers both halves use.

`Scenario` holds SI-unit numpy arrays (dB converted here, once) and the rate
function (4). Planner and simulator both start from it; it imports neither
cvxpy nor simpy.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import ArrayLike

from wsnsim.channel import FadingLaw, db_to_linear, dbm_to_w, fading_law, rate_bps_hz
from wsnsim.config import Config
from wsnsim.targets import design_bits

__all__ = ["Scenario", "build"]


@dataclass(frozen=True, eq=False)
class Scenario:
    """Numeric form of a config. Arrays are read-only; shapes use K nodes, M slots."""

    config: Config
    nodes_m: np.ndarray  # (K, 2) SN positions w_k
    tx_power_w: np.ndarray  # (K,) P_k
    data_bits: np.ndarray  # (K,) S_k
    altitude_m: float  # H
    max_step_m: float  # D_max = V_max delta_t
    start_m: np.ndarray  # (2,) q_0
    end_m: np.ndarray  # (2,) q_F
    slots: int  # M
    slot_s: float  # delta_t
    blocks_per_slot: int  # L
    bandwidth_hz: float  # B
    ref_gain: float  # beta_0, linear
    noise_w: float  # sigma^2
    snr_gap: float  # Gamma, linear
    exponent: float  # alpha
    outage_target: float  # epsilon
    fading: FadingLaw  # law of |rho|^2 assumed by the planner
    outage_quantile: float  # F^{-1}(epsilon)

    @property
    def n_nodes(self) -> int:
        """K."""
        return len(self.nodes_m)

    @property
    def required_bps_hz(self) -> np.ndarray:
        """r_k = S_k / (B delta_t), bps/Hz-slots, shape (K,)."""
        return self.data_bits / (self.bandwidth_hz * self.slot_s)

    @property
    def slot_energy_j(self) -> np.ndarray:
        """E_k = delta_t P_k, J per fully used slot, shape (K,)."""
        return self.slot_s * self.tx_power_w

    @property
    def snr_scale(self) -> np.ndarray:
        """F^{-1}(eps) P_k beta_0 / (sigma^2 Gamma), m^alpha, shape (K,)."""
        return (
            self.outage_quantile * self.tx_power_w * self.ref_gain / (self.noise_w * self.snr_gap)
        )

    @property
    def time_s(self) -> np.ndarray:
        """Start time of each slot, (M,), s."""
        return np.arange(self.slots) * self.slot_s

    def _rate(
        self, uav_xy_m: np.ndarray, node_xy_m: np.ndarray, tx_power_w: np.ndarray
    ) -> np.ndarray:
        return rate_bps_hz(
            uav_xy_m,
            node_xy_m,
            tx_power_w=tx_power_w,
            altitude_m=self.altitude_m,
            ref_gain=self.ref_gain,
            exponent=self.exponent,
            noise_w=self.noise_w,
            snr_gap=self.snr_gap,
            outage_quantile=self.outage_quantile,
        )

    def rates(self, trajectory_m: np.ndarray) -> np.ndarray:
        """Designed rates R_k[m] (4) along a trajectory (M, 2), bps/Hz, shape (K, M)."""
        return self._rate(trajectory_m[None], self.nodes_m[:, None], self.tx_power_w[:, None])

    def overhead_rates(self) -> np.ndarray:
        """R_k(d = H): the best rate each SN can have, bps/Hz, shape (K,)."""
        return self._rate(self.nodes_m, self.nodes_m, self.tx_power_w)

    def reachable_rates(self) -> np.ndarray:
        """Each SN's best rate in each slot over every point the UAV can be at then (within
        m steps of V_max delta_t from q_0 and M - 1 - m from q_F), bps/Hz, (K, M): no
        flyable trajectory has a higher R_k[m]. The acceleration limit is left out (the
        set only grows)."""
        steps = np.arange(self.slots) * self.max_step_m
        d = lens_distance_m(self.nodes_m, self.start_m, steps, self.end_m, steps[::-1])
        nodes = self.nodes_m[:, None, :]
        uav = nodes + np.stack([d, np.zeros_like(d)], axis=2)  # a point d from each SN
        return self._rate(uav, nodes, self.tx_power_w[:, None])

    def node_lower_bounds_j(self) -> np.ndarray:
        """P_k S_k / (B R_k(d=H)), (K,) J: each node's energy if it sent everything from
        straight below the UAV; no trajectory and schedule do better."""
        return self.tx_power_w * self.data_bits / (self.bandwidth_hz * self.overhead_rates())

    def lower_bound_j(self) -> float:
        """max_k P_k S_k / (B R_k(d=H)): no trajectory does better, J."""
        return float(np.max(self.node_lower_bounds_j()))

    @property
    def max_accel_step_m(self) -> float | None:
        """a_max delta_t^2, the largest change between consecutive steps (m); None: unlimited."""
        a = self.config.uav.max_accel_mps2
        return None if a is None else a * self.slot_s**2

    def _straight_steps(self) -> tuple[np.ndarray, float]:
        """Step lengths (M-1,) of the accelerate / cruise / decelerate flight q_0 -> q_F (m)
        and the distance the fastest such profile covers (m)."""
        distance = float(np.linalg.norm(self.end_m - self.start_m))
        n = self.slots - 1
        ramp = self.max_accel_step_m
        if ramp is None:
            return np.full(n, distance / n), self.max_step_m * n
        m = np.arange(1, n + 1)
        # step m can be at most m ramps after the start (at rest) and n + 1 - m before the end
        envelope = ramp * np.minimum(m, n + 1 - m)
        reach = float(np.minimum(envelope, self.max_step_m).sum())
        if distance >= reach:
            return np.minimum(envelope, self.max_step_m), reach
        # the cruise step c with sum(min(c, envelope)) = distance: piecewise linear in c
        env = np.sort(envelope)
        covered = np.cumsum(env) + env * (n - 1 - np.arange(n))  # at c = env[i]
        i = int(np.searchsorted(covered, distance))
        below = env[:i].sum()
        cruise = (distance - below) / (n - i)
        return np.minimum(envelope, cruise), reach

    def straight_infeasibility(self) -> str | None:
        """Why no flight from q_0 to q_F fits in T within V_max and a_max, or None."""
        distance = float(np.linalg.norm(self.end_m - self.start_m))
        _, reach = self._straight_steps()
        if distance > reach * (1 + 1e-12):
            limit = (
                ""
                if self.max_accel_step_m is None
                else (f" and {self.config.uav.max_accel_mps2:g} m/s^2 from rest to rest")
            )
            return (
                f"q_0 -> q_F is {distance:.6g} m but at most {reach:.6g} m can be flown in "
                f"{(self.slots - 1) * self.slot_s:g} s at {self.max_step_m / self.slot_s:g} m/s"
                f"{limit}"
            )
        return None

    def straight_trajectory(self) -> np.ndarray:
        """Straight flight q_0 -> q_F over the M slots, (M, 2), m.

        Constant speed (the paper's baseline) when `uav.max_accel_mps2` is unset;
        otherwise accelerate from rest at a_max, cruise, and decelerate to rest
        at a_max. When that cannot reach q_F (see `straight_infeasibility`), the
        constant-speed flight.
        """
        steps, _ = self._straight_steps()
        distance = float(np.linalg.norm(self.end_m - self.start_m))
        if self.straight_infeasibility() is not None or not distance:
            steps = np.full(self.slots - 1, distance / (self.slots - 1))
        s = np.append(0.0, np.cumsum(steps))
        s = (s / s[-1] if s[-1] > 0 else np.linspace(0.0, 1.0, self.slots))[:, None]
        q = (1 - s) * self.start_m + s * self.end_m
        q[-1] = self.end_m
        return q

    def tour_trajectory(self) -> np.ndarray | None:
        """Visit every SN (nearest neighbour first) at V_max, hovering over each, (M, 2), m.

        The spare time is shared among the SNs in proportion to the slots each
        needs from directly above. None when the tour is too long for T.
        """
        order, here, left = [], self.start_m, list(range(self.n_nodes))
        while left:
            k = left[int(np.argmin(np.sum((self.nodes_m[left] - here) ** 2, axis=1)))]
            order.append(k)
            left.remove(k)
            here = self.nodes_m[k]
        points = np.vstack([self.start_m, self.nodes_m[order], self.end_m])
        flight_s = np.linalg.norm(np.diff(points, axis=0), axis=1) / (self.max_step_m / self.slot_s)
        spare_s = (self.slots - 1) * self.slot_s - flight_s.sum()
        if spare_s < 0:
            return None
        need = (self.required_bps_hz / self.overhead_rates())[order]
        hover_s = spare_s * need / need.sum()
        # breakpoints: arrive at each SN, leave it after hovering, arrive at q_F
        arrive = np.cumsum(flight_s + np.append(0.0, hover_s))
        times = np.concatenate(
            [[0.0], np.column_stack([arrive[:-1], arrive[:-1] + hover_s]).ravel(), [arrive[-1]]]
        )
        xy = np.vstack([points[:1], np.repeat(points[1:-1], 2, axis=0), points[-1:]])
        t = np.minimum(self.time_s, times[-1])
        return np.column_stack([np.interp(t, times, xy[:, 0]), np.interp(t, times, xy[:, 1])])

    def static_trajectory(self) -> np.ndarray:
        """The collector hovering above the SN centroid in every slot, (M, 2), m."""
        return np.repeat(self.nodes_m.mean(axis=0, keepdims=True), self.slots, axis=0)

    def infeasibility(self) -> str | None:
        """Why no trajectory at all can meet the data targets, or None.

        Necessary conditions: each SN served from directly above for the whole
        mission, and all SNs' hover times together, must fit in T.
        """
        best = self.overhead_rates()
        need_slots = self.required_bps_hz / best
        k = int(np.argmax(need_slots))
        if need_slots[k] > self.slots:
            return (
                f"node {k} needs {self.data_bits[k]:.4g} bits but could send at most "
                f"{best[k] * self.bandwidth_hz * self.slot_s * self.slots:.4g} bits "
                f"even from directly above for the whole mission"
            )
        if need_slots.sum() > self.slots:
            return (
                f"the nodes' hover times alone ({need_slots.sum() * self.slot_s:.4g} s, each node "
                f"served from directly above) exceed the mission time {self.slots * self.slot_s:.4g} s"
            )
        return None


def lens_distance_m(
    points_m: np.ndarray, a_m: np.ndarray, ra_m: np.ndarray, b_m: np.ndarray, rb_m: np.ndarray
) -> np.ndarray:
    """Distance from each point (K, 2) m to the intersection of the discs (a, ra[m]) and
    (b, rb[m]) (M,) m, (K, M) m, 0 inside; the discs must meet (|a - b| <= ra + rb).

    The lens is convex, so its closest point to an outside point is on its boundary: the
    radial projection onto one circle where that lies in the other disc, else a corner
    (where the circles cross); the least distance to those candidates is the distance.
    Shrunk by 1e-9 relative, so that rounding never makes it exceed the true one."""
    p = points_m[:, None, :]
    ra, rb = ra_m[None, :], rb_m[None, :]
    to_a = np.linalg.norm(p - a_m, axis=2)
    to_b = np.linalg.norm(p - b_m, axis=2)
    out = np.where((to_a <= ra) & (to_b <= rb), 0.0, np.inf)
    for c, n, r, o, ro in ((a_m, to_a, ra, b_m, rb), (b_m, to_b, rb, a_m, ra)):
        unit = np.divide(p - c, n[..., None], out=np.zeros((*n.shape, 2)), where=n[..., None] > 0)
        proj = c + r[..., None] * unit  # the closest point of the circle
        on_lens = np.linalg.norm(proj - o, axis=2) <= ro * (1 + 1e-9) + 1e-9
        out = np.where(on_lens, np.minimum(out, np.abs(n - r)), out)
    gap = float(np.linalg.norm(b_m - a_m))
    if gap > 0:  # the corners, where the two circles cross
        e = (b_m - a_m) / gap
        x = (gap**2 + ra_m**2 - rb_m**2) / (2 * gap)
        h = np.sqrt(np.maximum(ra_m**2 - x**2, 0.0))
        crosses = np.abs(ra_m - rb_m) <= gap
        for sign in (1.0, -1.0):
            corner = a_m + x[:, None] * e + sign * h[:, None] * np.array([-e[1], e[0]])
            dist = np.linalg.norm(p - corner[None], axis=2)
            out = np.where(crosses[None, :], np.minimum(out, dist), out)
    return out * (1 - 1e-9)


def _frozen(a: ArrayLike) -> np.ndarray:
    a = np.array(a, dtype=float)
    a.setflags(write=False)
    return a


def build(config: Config) -> Scenario:
    """Convert a validated config into a `Scenario` (dB -> linear, layouts drawn).

    Its data targets S_k come from the traffic model (`wsnsim.targets.design_bits`).
    """
    law = fading_law(config.link.fading)
    scenario = Scenario(
        config=config,
        nodes_m=_frozen(config.sensor_positions_m()),
        tx_power_w=_frozen(config.per_node("tx_power_w")),
        data_bits=_frozen(config.per_node("data_bits")),
        altitude_m=config.uav.altitude_m,
        max_step_m=config.uav.max_speed_mps * config.mission.slot_s,
        start_m=_frozen(config.uav.starts_m()[0]),  # UAV 0 (the one UAV)
        end_m=_frozen(config.uav.ends_m()[0]),
        slots=config.mission.slots,
        slot_s=config.mission.slot_s,
        blocks_per_slot=config.mission.blocks_per_slot,
        bandwidth_hz=config.link.bandwidth_hz,
        ref_gain=float(db_to_linear(config.link.ref_gain_db)),
        noise_w=float(dbm_to_w(config.link.noise_dbm)),
        snr_gap=float(db_to_linear(config.link.snr_gap_db)),
        exponent=config.link.pathloss_exponent,
        outage_target=config.link.outage_target,
        fading=law,
        outage_quantile=float(law.ppf(config.link.outage_target)),
    )
    t = config.traffic
    if t.design == "data_bits" and (t.arq_margin == "none" or not config.simulation.arq):
        return scenario  # the paper's S_k as given
    return replace(scenario, data_bits=_frozen(design_bits(config, scenario)))
