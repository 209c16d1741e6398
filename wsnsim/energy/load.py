"""Piecewise-constant loads and the closed forms of a battery's drain under one.

A `Load` is a sequence of segments, ``power_w[i]`` drawn for ``duration_s[i]``.
A battery model makes the loads it drains (`wsnsim.energy.BatteryModel.load`)
with the sums that do not depend on its state worked out once, so a drain costs a
few vector operations. With self-discharge ``lambda`` (1/s) a charge ``Q`` drawn
at a rate ``r_j`` over segment ``j`` (start ``tau_j``, length ``t_j``) obeys
``dQ/dt = -lambda Q - r_j``, so after n segments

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
comes from the model's own ``time_to_empty_s``; a model without a closed form
is drained segment by segment (`drain_segments`).
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Protocol, TypeVar

import numpy as np

__all__ = ["Load", "drain_kibam", "drain_segments", "drain_tank", "kibam_load", "tank_load"]

# Beyond this rate x length the discounted sums lose precision: drain segment by segment.
MAX_EXPONENT = 30.0

S = TypeVar("S")


class _Drains(Protocol[S]):
    """What the drains here ask of a battery model (`wsnsim.energy.BatteryModel`)."""

    def drain(self, state: S, power_w: float, duration_s: float) -> S: ...

    def time_to_empty_s(self, state: S, power_w: float) -> float: ...

    def empties_within(self, state: S, power_w: float, horizon_s: float) -> float: ...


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

    @classmethod
    def of(cls, power_w: Any, duration_s: Any) -> Load:
        """The plain segments (no sums): W, s."""
        power_w, duration_s = np.asarray(power_w, float), np.asarray(duration_s, float)
        return cls(power_w, duration_s, np.cumsum(duration_s))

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
        assert self.charge_j is not None and self.keep is not None
        return float(self.charge_j[-1]), float(self.keep[-1])


def drain_segments(battery: _Drains[S], state: S, load: Load, until_s: float) -> tuple[S, float]:
    """The generic rule: `load` up to `until_s` (s, at most its length) one segment at a
    time with the model's constant-load laws; the state and when it empties (s, or inf)."""
    t = 0.0
    for p, d in zip(load.power_w.tolist(), load.duration_s.tolist(), strict=True):
        run = min(d, until_s - t)
        if run <= 0.0:
            break
        t_empty = battery.empties_within(state, p, run)
        if t_empty < math.inf:
            return battery.drain(state, p, t_empty), t + t_empty
        state = battery.drain(state, p, run)
        t += run
    return state, math.inf


def _discounted(
    rate_w: np.ndarray, duration_s: np.ndarray, end_s: np.ndarray, lam: float
) -> tuple[np.ndarray, np.ndarray]:
    """C_n (J, cumulative) and exp(-lambda end_s) of the module docstring."""
    if lam == 0.0:
        return np.cumsum(rate_w * duration_s), np.ones_like(end_s)
    start = end_s - duration_s
    return (
        np.cumsum(rate_w * np.exp(lam * start) * np.expm1(lam * duration_s) / lam),
        np.exp(-lam * end_s),
    )


# --------------------------------------------------------------------------- tank-like
def tank_load(
    power_w: Any, duration_s: Any, rate: Callable[[np.ndarray], np.ndarray] | None, lam: float
) -> Load:
    """A load for a tank-like model that draws nominal charge at `rate(power_w)` (W; None:
    the power itself) and self-discharges at `lam` (1/s); plain segments where the sums
    would lose precision."""
    plain = Load.of(power_w, duration_s)
    if lam * plain.end_s[-1] >= MAX_EXPONENT:
        return plain
    drawn = plain.power_w if rate is None else rate(plain.power_w)
    charge, keep = _discounted(drawn, plain.duration_s, plain.end_s, lam)
    return Load(plain.power_w, plain.duration_s, plain.end_s, charge_j=charge, keep=keep)


def drain_tank(
    battery: _Drains[float], state: float, load: Load, until_s: float
) -> tuple[float, float]:
    """A tank-like model's state after `load` up to `until_s` (s) and when it empties."""
    if load.charge_j is None or load.keep is None:
        return drain_segments(battery, state, load, until_s)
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


# --------------------------------------------------------------------------- KiBaM
def kibam_load(power_w: Any, duration_s: Any, c: float, mu: float, lam: float) -> Load:
    """A load for KiBaM (available fraction `c`, mu = k' + lambda and lambda in 1/s); plain
    segments for an uncoupled battery (mu = 0) or where the sums would lose precision."""
    plain = Load.of(power_w, duration_s)
    power_w, duration_s, end = plain.power_w, plain.duration_s, plain.end_s
    if not 0.0 < mu * end[-1] < MAX_EXPONENT:
        return plain
    charge, keep = _discounted(power_w, duration_s, end, lam)
    b = power_w * -np.expm1(-mu * duration_s) / (c * mu)
    return Load(
        power_w,
        duration_s,
        end,
        charge_j=charge,
        keep=keep,
        decay=np.exp(-mu * end),
        inflow=np.cumsum(b * np.exp(mu * end)),
    )


def drain_kibam(
    battery: _Drains[Any], c: float, state: Any, load: Load, until_s: float
) -> tuple[Any, float]:
    """KiBaM's state (available, bound) after `load` up to `until_s` (s), when it empties."""
    if load.decay is None or load.inflow is None or load.charge_j is None or load.keep is None:
        return drain_segments(battery, state, load, until_s)
    available_j, bound_j = state
    if available_j <= 0.0 and load.power_w[0] > 0.0:
        return state, 0.0  # empty under load (the model's rule): no recovery first
    make = type(state)
    d0 = bound_j / (1.0 - c) - available_j / c
    total = load.keep * (available_j + bound_j - load.charge_j)
    available = c * (total - (1.0 - c) * load.decay * (d0 + load.inflow))  # y1 at segment ends

    def at_start(i: int) -> Any:
        if i == 0:
            return state
        return make(float(available[i - 1]), float(total[i - 1] - available[i - 1]))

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
        return make(float(available[n]), float(total[n] - available[n])), math.inf
    j = int(np.searchsorted(load.end_s, until_s))
    return battery.drain(at_start(j), float(load.power_w[j]), until_s - load.start_s[j]), math.inf
