"""Batteries (wsnsim.energy) under a piecewise-constant load, with the exact emptying time.

A `Load` is a sequence of segments, ``power_w[i]`` drawn for ``duration_s[i]``.
Sums that do not depend on the battery's state are made once per load, so a
drain costs a few vector operations. With self-discharge ``lambda`` (1/s) a
charge ``Q`` drawn at a rate ``r_j`` over segment ``j`` (start ``tau_j``, length
``t_j``) obeys ``dQ/dt = -lambda Q - r_j``, so after n segments

    Q_n = exp(-lambda tau_n) (Q_0 - C_n),
    C_n = sum_{j<n} r_j exp(lambda tau_j) expm1(lambda t_j) / lambda

(``r_j t_j`` summed when ``lambda = 0``): for the tank-like models (linear,
Peukert: the state is the remaining nominal energy, drawn at a constant
effective rate per segment) ``C`` is the discounted cumulative charge and the
battery empties in the first segment where ``C_n >= Q_0``. For KiBaM the total
follows the same law with ``r_j = P_j``, and its well-height difference ``d``
over consecutive segments is

    d_n = exp(-mu tau_n) (d_0 + sum_{j<n} b_j exp(mu tau_{j+1})),
    b_j = P_j (1 - exp(-mu t_j)) / (c mu),   mu = k' + lambda

(notation of `wsnsim.energy.KiBaM`). The moment of emptying inside a segment
comes from the model's own ``time_to_empty_s``; any other model is drained
segment by segment.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from wsnsim.energy import (
    BatteryModel,
    KiBaM,
    KiBaMState,
    LinearBattery,
    PeukertBattery,
    make_battery,
)

__all__ = ["Load", "drain", "empties_within", "make_load", "node_batteries"]


def node_batteries(section: Any, n_nodes: int) -> list[BatteryModel[Any]]:
    """One battery model per node from a config `battery` section (per-node capacity_j and
    initial_soc broadcast, chemistry resolved); equal nodes share one model object."""
    models: dict[tuple, BatteryModel[Any]] = {}
    out = []
    for i in range(n_nodes):
        params = section.model_params(i)
        key = tuple(sorted(params.items()))
        if key not in models:
            models[key] = make_battery(**params)
        out.append(models[key])
    return out


@dataclass(frozen=True, eq=False)
class Load:
    """Segments of constant power: W, s, and the cumulative end time of each, s."""

    power_w: np.ndarray
    duration_s: np.ndarray
    end_s: np.ndarray
    charge_j: np.ndarray | None = None  # C_n: discounted cumulative charge drawn (tank-like, KiBaM)
    keep: np.ndarray | None = None  # exp(-lambda end_s): self-discharge survival (tank-like, KiBaM)
    decay: np.ndarray | None = None  # KiBaM: exp(-mu end_s)
    inflow: np.ndarray | None = None  # KiBaM: cumulative b_j exp(mu end_s[j])

    @property
    def start_s(self) -> np.ndarray:
        return self.end_s - self.duration_s

    @functools.cached_property
    def total_s(self) -> float:
        """Length of the whole load, s."""
        return float(self.end_s[-1])

    @functools.cached_property
    def tank_total(self) -> tuple[float, float]:
        """(C, exp(-lambda T)) of the whole load, as floats (tank-like loads)."""
        return float(self.charge_j[-1]), float(self.keep[-1])


def _tank(battery: BatteryModel[Any]) -> bool:
    return isinstance(battery, LinearBattery | PeukertBattery)


def _rate_w(battery: BatteryModel[Any], power_w: np.ndarray) -> np.ndarray:
    """Rate (W) at which a tank-like battery loses nominal charge under `power_w`."""
    return battery.effective_power_w(power_w) if isinstance(battery, PeukertBattery) else power_w


# Beyond this rate x length the discounted sums lose precision: drain segment by segment.
_MAX_EXPONENT = 30.0


def _kibam_rate(battery: KiBaM) -> float:
    """mu = k / (c (1 - c)) + lambda, 1/s; 0 for an uncoupled battery (c = 1 or k = 0)."""
    if battery.c >= 1.0 or battery.k_per_s <= 0.0:
        return 0.0
    return battery.k_per_s / (battery.c * (1.0 - battery.c)) + battery.decay_per_s


def _discounted(rate_w: np.ndarray, duration_s: np.ndarray, end_s: np.ndarray, lam: float):
    """C_n (J, cumulative) and exp(-lambda end_s) of the module docstring."""
    if lam == 0.0:
        return np.cumsum(rate_w * duration_s), np.ones_like(end_s)
    start = end_s - duration_s
    return (
        np.cumsum(rate_w * np.exp(lam * start) * np.expm1(lam * duration_s) / lam),
        np.exp(-lam * end_s),
    )


def make_load(battery: BatteryModel[Any], power_w: np.ndarray, duration_s: np.ndarray) -> Load:
    """A `Load` prepared for `battery`."""
    power_w, duration_s = np.asarray(power_w, float), np.asarray(duration_s, float)
    end = np.cumsum(duration_s)
    if _tank(battery) and battery.decay_per_s * end[-1] < _MAX_EXPONENT:
        charge, keep = _discounted(_rate_w(battery, power_w), duration_s, end, battery.decay_per_s)
        return Load(power_w, duration_s, end, charge_j=charge, keep=keep)
    if isinstance(battery, KiBaM) and 0.0 < (mu := _kibam_rate(battery)) * end[-1] < _MAX_EXPONENT:
        charge, keep = _discounted(power_w, duration_s, end, battery.decay_per_s)
        b = power_w * -np.expm1(-mu * duration_s) / (battery.c * mu)
        return Load(
            power_w,
            duration_s,
            end,
            charge_j=charge,
            keep=keep,
            decay=np.exp(-mu * end),
            inflow=np.cumsum(b * np.exp(mu * end)),
        )
    return Load(power_w, duration_s, end)


def drain(
    battery: BatteryModel[Any], state: Any, load: Load, until_s: float = math.inf
) -> tuple[Any, float]:
    """State after `load` up to `until_s` (s from its start), and when it empties (s, or inf).

    If the battery empties first, the state is the one at that moment.
    """
    until_s = min(until_s, load.total_s)
    if load.decay is not None:
        return _drain_kibam(battery, state, load, until_s)
    if load.charge_j is not None:
        return _drain_tank(battery, state, load, until_s)
    t = 0.0
    for p, d in zip(load.power_w.tolist(), load.duration_s.tolist(), strict=True):
        run = min(d, until_s - t)
        if run <= 0.0:
            break
        t_empty = empties_within(battery, state, p, run)
        if t_empty < math.inf:
            return battery.drain(state, p, t_empty), t + t_empty
        state = battery.drain(state, p, run)
        t += run
    return state, math.inf


def _drain_tank(
    battery: BatteryModel[Any], state: float, load: Load, until_s: float
) -> tuple[float, float]:
    total_j, keep_total = load.tank_total
    if state > total_j and until_s >= load.total_s:  # the usual case: it lasts the whole load
        return keep_total * (state - total_j), math.inf
    charge, keep, end, start = load.charge_j, load.keep, load.end_s, load.start_s

    def at_start(i: int) -> float:
        return float(keep[i - 1] * (state - charge[i - 1])) if i else state

    # first segment that overdraws (an empty battery: the first that draws at all)
    i = int(np.searchsorted(charge, state, side="left" if state > 0.0 else "right"))
    if i < len(charge):
        before = at_start(i)
        t_empty = float(start[i]) + battery.time_to_empty_s(before, load.power_w[i])
        if t_empty <= until_s:
            return battery.drain(before, load.power_w[i], t_empty - start[i]), t_empty
    if until_s >= end[-1]:
        return float(keep[-1] * (state - charge[-1])), math.inf
    j = int(np.searchsorted(end, until_s))  # segment holding until_s
    return battery.drain(at_start(j), load.power_w[j], until_s - start[j]), math.inf


def _drain_kibam(
    battery: KiBaM, state: KiBaMState, load: Load, until_s: float
) -> tuple[KiBaMState, float]:
    if state.available_j <= 0.0 and load.power_w[0] > 0.0:
        return state, 0.0  # empty under load (the model's rule): no recovery first
    c = battery.c
    d0 = state.bound_j / (1.0 - c) - state.available_j / c
    total = load.keep * (state.available_j + state.bound_j - load.charge_j)
    available = c * (total - (1.0 - c) * load.decay * (d0 + load.inflow))  # y1 at segment ends

    def at_start(i: int) -> KiBaMState:
        if i == 0:
            return state
        return KiBaMState(float(available[i - 1]), float(total[i - 1] - available[i - 1]))

    # Under a constant load y1 is monotone or concave, so it cannot dip below 0 between
    # two non-negative ends: checking the ends finds the emptying segment.
    empty = np.flatnonzero(available <= 0.0)
    if len(empty):
        i = int(empty[0])
        before, p = at_start(i), float(load.power_w[i])
        t_empty = float(load.start_s[i]) + min(
            battery.time_to_empty_s(before, p), load.duration_s[i]
        )
        if t_empty <= until_s:
            return battery.drain(before, p, t_empty - load.start_s[i]), t_empty
    if until_s >= load.end_s[-1]:
        n = len(available) - 1
        return KiBaMState(float(available[n]), float(total[n] - available[n])), math.inf
    j = int(np.searchsorted(load.end_s, until_s))
    return battery.drain(at_start(j), float(load.power_w[j]), until_s - load.start_s[j]), math.inf


def empties_within(
    battery: BatteryModel[Any], state: Any, power_w: float, horizon_s: float
) -> float:
    """When (s from now) a constant `power_w` empties the battery, if within `horizon_s`; else inf."""
    if power_w <= 0.0:
        return math.inf
    # The KiBaM available well falls no faster than the load, so this bound spares a root search.
    if isinstance(battery, KiBaM) and state.available_j > power_w * horizon_s:
        return math.inf
    t = battery.time_to_empty_s(state, power_w)
    return t if t <= horizon_s else math.inf
