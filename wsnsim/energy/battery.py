"""Sensor-node battery models with closed forms for a constant load.

A battery is a frozen *model* (its parameters) plus a small immutable *state*.
Between two simulator events a node draws a constant power ``P``, so each model
gives the state after ``drain(state, P, t)`` and the lifetime
``time_to_empty_s(state, P)`` in closed form (KiBaM needs one bracketed root).
Energies are in J, powers in W, times in s. A constant supply voltage is
assumed throughout, so charge and energy are proportional and the classic
current-based laws are used in power form.

Models
------
- :class:`LinearBattery`: an ideal energy tank (Castalia, ns-3 BasicEnergySource).
- :class:`PeukertBattery`: rate-capacity effect only (Peukert's law).
- :class:`KiBaM`: Manwell & McGowan's kinetic battery model; rate-capacity
  *and* recovery effects.

Every model also loses charge to *self-discharge*: a fixed fraction ``f`` of the
charge it holds per month (``MONTH_S``, 365.25 / 12 days), i.e. exponentially,
``dQ/dt = -lambda Q - load`` with ``lambda = -ln(1 - f) / MONTH_S``, so an idle
battery holds ``Q0 (1 - f) ** (t / MONTH_S)``. Defaults per chemistry are in
`SELF_DISCHARGE_PER_MONTH`. Every model can start partly charged
(``initial_soc``, the fraction of ``capacity_j`` held at the start).

Every state is a float or a NamedTuple of floats, cheap to create and to copy.
Under a piecewise-constant load (`wsnsim.energy.load`) each model drains in closed
form where it has one (`BatteryModel.load`, `drain_until`), and `drain_load` adds the
one emptiness rule the simulator uses.
``drain`` never returns less than an empty battery: a load that outlasts the
charge leaves the state at the moment it emptied.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, NamedTuple, Protocol, TypeVar

import numpy as np

from wsnsim import defaults
from wsnsim.energy.load import Load, drain_kibam, drain_segments, drain_tank, kibam_load, tank_load

__all__ = [
    "DEFAULT_CAPACITY_J",
    "EMPTY_FRACTION",
    "MONTH_S",
    "SELF_DISCHARGE_PER_MONTH",
    "BatteryModel",
    "KiBaM",
    "KiBaMState",
    "LinearBattery",
    "Load",
    "PeukertBattery",
    "make_battery",
    "reported_energy_j",
]

DEFAULT_CAPACITY_J = defaults.BATTERY_CAPACITY_J
"""Castalia's default node energy, "two AA batteries" (boulis/Castalia,
src/node/resourceManager/ResourceManager.ned, ``initialEnergy = 18720`` J)."""

MONTH_S = 365.25 / 12 * 86400.0
"""One month, s (a twelfth of a Julian year)."""

SELF_DISCHARGE_PER_MONTH: dict[str, float] = {
    # An ideal tank (Castalia's and ns-3's linear sources): no self-discharge.
    "ideal": 0.0,
    # Primary alkaline (the "two AA" of the default capacity): about 3 % a year at room
    # temperature, a 5-year shelf life (Encyclopedia of Alternative Energy and Wikipedia,
    # "Self-discharge"; Energizer quotes under 2 %/year at 21 C): 0.25 % a month.
    "alkaline": 0.0025,
    # Rechargeable cells, typical at room temperature: Li-ion 2-3 %, lead-acid 4-6 %,
    # NiMH 30 % a month (D. Darling, Encyclopedia of Alternative Energy, "self
    # discharge"); the lower end for Li-ion, the middle for lead-acid.
    "li_ion": 0.02,
    "lead_acid": 0.05,
    "nimh": 0.30,
}
"""Self-discharge, fraction of the held charge lost per month, by chemistry."""


def _decay_rate(fraction_per_month: float) -> float:
    """lambda (1/s) of a battery losing `fraction_per_month` of its charge a month."""
    return -math.log1p(-fraction_per_month) / MONTH_S


def _phi(x: float) -> float:
    """(1 - exp(-x)) / x, 1 at x = 0: the mean of exp(-lambda s) over [0, t] at x = lambda t."""
    return -math.expm1(-x) / x if x > 0.0 else 1.0


def _check_common(capacity_j: float, initial_soc: float, self_discharge: float) -> None:
    _check_capacity(capacity_j)
    if not 0.0 < initial_soc <= 1.0:
        raise ValueError(f"initial_soc must be in (0, 1], got {initial_soc}")
    if not 0.0 <= self_discharge < 1.0:
        raise ValueError(f"self_discharge_per_month must be in [0, 1), got {self_discharge}")


def _tank_drain(state: float, rate_w: float, duration_s: float, lam: float) -> float:
    """Charge left after drawing `rate_w` for `duration_s` with self-discharge `lam` (1/s)."""
    if rate_w == 0.0:
        return state * math.exp(-lam * duration_s) if lam else state
    # Compare times, not energies, so that drain(s, P, time_to_empty_s(s, P))
    # is exactly 0.0 whatever the rounding.
    if duration_s >= _tank_time_to_empty(state, rate_w, lam):
        return 0.0
    if not lam:
        return state - rate_w * duration_s
    x = lam * duration_s
    return state * math.exp(-x) - rate_w * duration_s * _phi(x)


def _tank_time_to_empty(state: float, rate_w: float, lam: float) -> float:
    """Solves Q e^(-lam t) = r (1 - e^(-lam t)) / lam for t: log1p(lam Q / r) / lam, s."""
    if rate_w == 0.0:
        return math.inf
    q = max(state, 0.0)
    if not lam:
        return q / rate_w
    return math.log1p(lam * q / rate_w) / lam


# Charge below this fraction of the capacity counts as empty: it absorbs the
# rounding of the closed forms, so a state drained for exactly time_to_empty_s
# reads as empty (18.7 uJ for the default capacity, 3 ms at 6 mW).
EMPTY_FRACTION = 1e-9

S = TypeVar("S")


class BatteryModel(Protocol[S]):
    """Interface shared by all battery models; ``S`` is the state type.

    A model gives its constant-load laws (`drain`, `time_to_empty_s`); subclassing this
    protocol brings the drain of a piecewise-constant `Load` segment by segment from them,
    which a model with a closed form overrides (`load`, `drain_until`).
    """

    # Nominal capacity of a full battery, J. A plain attribute, not a property: a model's
    # dataclass field of that name would take a property here for its default.
    capacity_j: float

    def initial(self) -> S:
        """State of a full battery."""
        ...

    def drain(self, state: S, power_w: float, duration_s: float) -> S:
        """State after drawing ``power_w`` (W) for ``duration_s`` (s)."""
        ...

    def time_to_empty_s(self, state: S, power_w: float) -> float:
        """Time (s) until empty under ``power_w``; ``math.inf`` if never."""
        ...

    def remaining_j(self, state: S) -> float:
        """Total charge still held (J), including any not yet usable."""
        ...

    def is_empty(self, state: S) -> bool:
        """Whether the battery can no longer supply a load."""
        ...

    def empties_within(self, state: S, power_w: float, horizon_s: float) -> float:
        """When (s) a constant ``power_w`` (W) empties it, if within ``horizon_s``, else inf."""
        if power_w <= 0.0:
            return math.inf
        t = self.time_to_empty_s(state, power_w)
        return t if t <= horizon_s else math.inf

    def load(self, power_w: Any, duration_s: Any) -> Load:
        """The segments ``power_w`` (W) drawn for ``duration_s`` (s), made for this model."""
        return Load.of(power_w, duration_s)

    def drain_until(self, state: S, load: Load, until_s: float) -> tuple[S, float]:
        """State after `load` (one made by `load`) up to ``until_s`` (s, at most its length)
        and the exact moment it empties (s from the load's start, or inf)."""
        return drain_segments(self, state, load, until_s)

    def drain_load(self, state: S, load: Load, until_s: float = math.inf) -> tuple[S, float]:
        """State after `load` up to ``until_s`` (s from its start) and when the battery empties
        (s, or inf; then the state is that moment's). Less than ``EMPTY_FRACTION`` of the capacity
        left in all counts as emptied at ``until_s`` (rounding after many missions)."""
        until_s = min(until_s, load.total_s)
        state, t_empty = self.drain_until(state, load, until_s)
        if t_empty == math.inf and self.remaining_j(state) <= EMPTY_FRACTION * self.capacity_j:
            return state, until_s
        return state, t_empty


def _check_load(power_w: float, duration_s: float = 0.0) -> None:
    if power_w < 0.0 or duration_s < 0.0:
        raise ValueError(f"power and duration must be >= 0, got {power_w} W for {duration_s} s")


def _check_capacity(capacity_j: float) -> None:
    if not 0.0 < capacity_j < math.inf:
        raise ValueError(f"capacity_j must be positive and finite, got {capacity_j}")


@dataclass(frozen=True, slots=True)
class LinearBattery(BatteryModel[float]):
    """Ideal linear battery: an energy tank drained at exactly the load power.

    Under a constant load ``P`` a battery holding ``E`` J dies after ``E / P`` s
    (``ln(1 + lambda E / P) / lambda`` with self-discharge). The state is the
    remaining energy (J, a float).

    Parameters
    ----------
    capacity_j : float
        Energy of a full battery (J). Default 18720 J, Castalia's "two AA"
        (boulis/Castalia, ResourceManager.ned).
    initial_soc : float
        Fraction of `capacity_j` held at the start, (0, 1]. Default 1.
    self_discharge_per_month : float
        Fraction of the held charge lost per month, [0, 1). Default 0, an ideal
        tank (``SELF_DISCHARGE_PER_MONTH["ideal"]``).
    """

    capacity_j: float = DEFAULT_CAPACITY_J
    initial_soc: float = 1.0
    self_discharge_per_month: float = SELF_DISCHARGE_PER_MONTH["ideal"]

    def __post_init__(self) -> None:
        _check_common(self.capacity_j, self.initial_soc, self.self_discharge_per_month)

    @property
    def decay_per_s(self) -> float:
        """Self-discharge rate lambda, 1/s."""
        return _decay_rate(self.self_discharge_per_month)

    def initial(self) -> float:
        return self.initial_soc * self.capacity_j

    def drain(self, state: float, power_w: float, duration_s: float) -> float:
        _check_load(power_w, duration_s)
        return _tank_drain(state, power_w, duration_s, self.decay_per_s)

    def load(self, power_w: Any, duration_s: Any) -> Load:
        return tank_load(power_w, duration_s, None, self.decay_per_s)

    def drain_until(self, state: float, load: Load, until_s: float) -> tuple[float, float]:
        return drain_tank(self, state, load, until_s)

    def time_to_empty_s(self, state: float, power_w: float) -> float:
        _check_load(power_w)
        return _tank_time_to_empty(state, power_w, self.decay_per_s)

    def remaining_j(self, state: float) -> float:
        return state

    def is_empty(self, state: float) -> bool:
        return state <= EMPTY_FRACTION * self.capacity_j


@dataclass(frozen=True, slots=True)
class PeukertBattery(BatteryModel[float]):
    """Battery obeying Peukert's law (rate-capacity effect, no recovery) where it holds.

    At a load ``P`` at or above the rated load the nominal charge is consumed at
    the effective rate ``P * (P / rated_power_w) ** (exponent - 1)``, so a full
    battery lasts

        t = (C / P_r) * (P_r / P) ** k,

    with ``C = capacity_j``, ``P_r = rated_power_w`` and ``k = exponent``. This is
    the usual form ``t = H * (C / (I * H)) ** k`` (``H`` the rated discharge time,
    ``C`` the rated capacity in Ah, ``I`` the current) written in power at a
    constant voltage: ``P_r = C / H`` is the load that drains the rated capacity
    in exactly ``H``. The state is the remaining *nominal* charge (J, a float),
    i.e. the energy the battery would still deliver at ``P_r``.

    Where the law is applied (a choice, documented here): only at and above the
    rated load. Peukert's exponent is fitted to constant discharges from about
    the rated (e.g. 20-hour) current upwards; extrapolated below it the law
    promises more than the rated capacity (at 500 times below the rated power,
    k = 1.2 would charge a sleeping node 0.29 times its power, i.e. a battery
    3.5 times its capacity), which no cell delivers. Below ``rated_power_w`` the
    battery is therefore linear at its rated capacity (effective rate = P): a
    node's microwatt sleep costs exactly its energy, and its radio bursts, far
    above the rated load, pay the rate-capacity penalty. Each constant-power
    segment of the simulator's load (a block run, a gap, a wake-up, a sleep) is
    judged on its own power: the radio's bursts last seconds, long enough to be
    a sustained discharge; recovery between pulses is KiBaM's business.

    Parameters
    ----------
    capacity_j : float
        Rated energy, delivered at ``rated_power_w`` (J). Default 18720 J,
        Castalia's "two AA" (boulis/Castalia, ResourceManager.ned).
    exponent : float
        Peukert exponent ``k >= 1`` (1 is linear). Default 1.2: a *typical*
        value, not taken from a datasheet. Tabulated values run from about 1.05
        (Li-ion, NiMH) to 1.2-1.3 (flooded lead-acid) (utilitiesbunker.com,
        "Peukert's Law" knowledge-base page); alkaline AA cells, which the
        default capacity describes, are strongly rate-sensitive, hence a mid
        value. Fit it to discharge curves for any real study.
    rated_power_w : float
        Load at which ``capacity_j`` is delivered (W). Default 6 mW, Castalia's
        baseline node power (ResourceManager.ned, ``baselineNodePower = 6`` mW):
        the capacity counts as rated at the node's idle draw, so every heavier
        load (radio on) is penalised; lighter ones are linear (above).
    initial_soc : float
        Fraction of `capacity_j` held at the start, (0, 1]. Default 1.
    self_discharge_per_month : float
        Fraction of the held charge lost per month. Default 0.25 %, alkaline
        (``SELF_DISCHARGE_PER_MONTH["alkaline"]``), the chemistry of the default
        capacity and exponent.
    """

    capacity_j: float = DEFAULT_CAPACITY_J
    exponent: float = defaults.PEUKERT_EXPONENT
    rated_power_w: float = defaults.PEUKERT_RATED_POWER_W
    initial_soc: float = 1.0
    self_discharge_per_month: float = SELF_DISCHARGE_PER_MONTH["alkaline"]

    def __post_init__(self) -> None:
        _check_common(self.capacity_j, self.initial_soc, self.self_discharge_per_month)
        if not self.exponent >= 1.0:
            raise ValueError(f"exponent must be >= 1, got {self.exponent}")
        if not self.rated_power_w > 0.0:
            raise ValueError(f"rated_power_w must be positive, got {self.rated_power_w}")

    @property
    def decay_per_s(self) -> float:
        """Self-discharge rate lambda, 1/s."""
        return _decay_rate(self.self_discharge_per_month)

    def effective_power_w(self, power_w: Any) -> Any:
        """Rate (W) at which a load ``power_w`` (W, scalar or array) consumes nominal charge.

        ``P (P / P_r) ** (k - 1)`` at and above the rated load ``P_r``, ``P`` below it.
        """
        ratio = np.maximum(np.asarray(power_w, float) / self.rated_power_w, 1.0)
        rate = power_w * ratio ** (self.exponent - 1.0)
        return float(rate) if np.ndim(rate) == 0 else rate

    def initial(self) -> float:
        return self.initial_soc * self.capacity_j

    def drain(self, state: float, power_w: float, duration_s: float) -> float:
        _check_load(power_w, duration_s)
        return _tank_drain(state, self.effective_power_w(power_w), duration_s, self.decay_per_s)

    def load(self, power_w: Any, duration_s: Any) -> Load:
        return tank_load(power_w, duration_s, self.effective_power_w, self.decay_per_s)

    def drain_until(self, state: float, load: Load, until_s: float) -> tuple[float, float]:
        return drain_tank(self, state, load, until_s)

    def time_to_empty_s(self, state: float, power_w: float) -> float:
        _check_load(power_w)
        return _tank_time_to_empty(state, self.effective_power_w(power_w), self.decay_per_s)

    def remaining_j(self, state: float) -> float:
        return state

    def is_empty(self, state: float) -> bool:
        return state <= EMPTY_FRACTION * self.capacity_j


class KiBaMState(NamedTuple):
    """Charge in the two wells of a :class:`KiBaM` battery (J)."""

    available_j: float
    bound_j: float


@dataclass(frozen=True, slots=True)
class KiBaM(BatteryModel[KiBaMState]):
    """Kinetic battery model (Manwell & McGowan, Solar Energy 50(5), 1993).

    The charge sits in two wells: the *available* well ``y1`` feeds the load and
    the *bound* well ``y2`` refills it through a valve of conductance ``k``::

        dy1/dt = -P + k (h2 - h1),   dy2/dt = -k (h2 - h1),
        h1 = y1 / c,   h2 = y2 / (1 - c),

    starting full at ``y1 = c C``, ``y2 = (1 - c) C``. The battery is empty when
    the available well is (``y1 = 0``): the bound charge is then stranded, which
    is the rate-capacity effect; at rest the wells level out again, which is the
    recovery effect. Under a constant load the total ``y = y1 + y2`` falls as
    ``y0 - P t`` and the height difference ``d = h2 - h1`` relaxes as

        d(t) = d_inf + (d0 - d_inf) exp(-k' t),   k' = k / (c (1 - c)),
        d_inf = P / (c k'),

    with ``y1 = c (y - (1 - c) d)``, a rewriting of the standard closed form (e.g.
    Jongerden & Haverkort, "Which battery model to use?", IET Software 3(6),
    2009). Self-discharge drains both wells in proportion to their charge
    (``- lambda y1``, ``- lambda y2``), which keeps the closed form: the total
    becomes ``y0 e^(-lambda t) - P (1 - e^(-lambda t)) / lambda`` and ``d`` relaxes
    at ``k' + lambda`` towards ``P / (c (k' + lambda))``. ``time_to_empty_s`` solves ``y1(t) = 0`` with :func:`scipy.optimize.brentq`
    on ``[0, y0 / P]``; ``drain`` is pure arithmetic.

    Parameters
    ----------
    capacity_j : float
        Total charge of a full battery, both wells (J). Default 18720 J,
        Castalia's "two AA" (boulis/Castalia, ResourceManager.ned).
    c : float
        Fraction of the charge in the available well, ``0 < c <= 1`` (``c = 1``
        is a linear battery). Default 0.625.
    k_per_s : float
        Valve conductance ``k`` (1/s) in the equations above, ``k >= 0``
        (``k = 0`` strands the bound well). Default 4.5e-5 /s.
    initial_soc : float
        Fraction of `capacity_j` held at the start, both wells at the same
        height (at rest), (0, 1]. Default 1.
    self_discharge_per_month : float
        Fraction of the held charge lost per month. Default 2 %, Li-ion
        (``SELF_DISCHARGE_PER_MONTH["li_ion"]``), the chemistry of the default c, k.

    Notes
    -----
    The defaults c = 0.625, k = 4.5e-5 /s are the KiBaM parameters of the Itsy
    Li-ion battery used by Jongerden & Haverkort (2009, above). The paper itself
    could not be consulted while writing this module; the numbers are
    corroborated by L. M. Rodrigues' public KiBaM code (github
    Newton1026/BatteryProject, Code/C/kibam.c: ``c = 0.625``,
    ``k = 0.000010; // Original Value: 0.000045``). The pair "c = 0.625,
    k = 1e-5 per minute" seen elsewhere is that code's *modified* k, labelled
    min^-1 in its Octave version. With k in 1/s, 1 / k' is about 87 min, a
    plausible recovery time scale; 1e-5 per minute would give 16 days.
    """

    capacity_j: float = DEFAULT_CAPACITY_J
    c: float = defaults.KIBAM_C
    k_per_s: float = defaults.KIBAM_K_PER_S
    initial_soc: float = 1.0
    self_discharge_per_month: float = SELF_DISCHARGE_PER_MONTH["li_ion"]

    def __post_init__(self) -> None:
        _check_common(self.capacity_j, self.initial_soc, self.self_discharge_per_month)
        if not 0.0 < self.c <= 1.0:
            raise ValueError(f"c must be in (0, 1], got {self.c}")
        if not 0.0 <= self.k_per_s < math.inf:
            raise ValueError(f"k_per_s must be >= 0 and finite, got {self.k_per_s}")

    @property
    def _coupled(self) -> bool:
        return self.c < 1.0 and self.k_per_s > 0.0

    @property
    def decay_per_s(self) -> float:
        """Self-discharge rate lambda, 1/s."""
        return _decay_rate(self.self_discharge_per_month)

    def initial(self) -> KiBaMState:
        full = self.initial_soc * self.capacity_j
        return KiBaMState(self.c * full, (1.0 - self.c) * full)

    def _evolve(self, state: KiBaMState, power_w: float, t: float) -> KiBaMState:
        """Closed-form state after ``t`` s at ``power_w``, ignoring emptiness."""
        y1, y2 = state
        lam = self.decay_per_s
        xl = lam * t
        # the load's share of the total's loss, P t (1 - e^-lam t) / (lam t); 0 * inf avoided
        drawn = power_w * t * _phi(xl) if power_w else 0.0
        keep = math.exp(-xl) if xl else 1.0
        if self.c >= 1.0 or (not self._coupled and not lam):
            return KiBaMState(y1 * keep - drawn, y2 * keep)
        c = self.c
        x = (self.k_per_s / (c * (1.0 - c)) + lam) * t  # (k' + lam) t
        # d(t) = d0 e^-x + (P / c) t (1 - e^-x) / x, kept finite as x -> 0
        d = (y2 / (1.0 - c) - y1 / c) * math.exp(-x) + (power_w * t if power_w else 0.0) / c * _phi(
            x
        )
        total = (y1 + y2) * keep - drawn
        available = c * (total - (1.0 - c) * d)
        # c -> 1 leaves rounding residues of either sign in the (empty) bound well
        return KiBaMState(available, max(total - available, 0.0))

    def drain(self, state: KiBaMState, power_w: float, duration_s: float) -> KiBaMState:
        _check_load(power_w, duration_s)
        if power_w > 0.0 and state.available_j <= 0.0:
            return state  # empty under load: nothing flows out any more
        new = self._evolve(state, power_w, duration_s)
        if new.available_j >= 0.0:
            return new
        if power_w == 0.0:  # rounding only: a rest cannot empty the well
            return KiBaMState(0.0, new.available_j + new.bound_j)
        # The load outlasted the available charge (rare: the simulator drains up
        # to time_to_empty_s at most): stop at the moment the well emptied.
        t_empty = self.time_to_empty_s(state, power_w)
        return KiBaMState(0.0, self._evolve(state, power_w, t_empty).bound_j)

    def time_to_empty_s(self, state: KiBaMState, power_w: float) -> float:
        _check_load(power_w)
        if power_w == 0.0:
            return math.inf
        if state.available_j <= 0.0:
            return 0.0
        lam = self.decay_per_s
        if self.c >= 1.0 or (not self._coupled and not lam):
            return _tank_time_to_empty(state.available_j, power_w, lam)
        # Under a constant load y1(t) is a line plus decaying exponentials: it
        # crosses zero once, and no later than when the total charge is gone.
        t_hi = _tank_time_to_empty(state.available_j + state.bound_j, power_w, lam)
        if self._evolve(state, power_w, t_hi).available_j >= 0.0:
            return t_hi  # only reachable through rounding

        def available(t: float) -> float:
            return self._evolve(state, power_w, t).available_j

        # Relative precision only: an absolute xtol would swamp short lifetimes.
        from scipy.optimize import brentq  # here: importing scipy.optimize costs 0.2 s

        return float(brentq(available, 0.0, t_hi, xtol=t_hi * 1e-18))

    def remaining_j(self, state: KiBaMState) -> float:
        return state.available_j + state.bound_j

    def empties_within(self, state: KiBaMState, power_w: float, horizon_s: float) -> float:
        if state.available_j > power_w * horizon_s:  # the well falls no faster than the load
            return math.inf
        return BatteryModel.empties_within(self, state, power_w, horizon_s)

    def load(self, power_w: Any, duration_s: Any) -> Load:
        # mu = k' + lambda (1/s); 0 for an uncoupled battery, drained segment by segment
        mu = self.k_per_s / (self.c * (1.0 - self.c)) + self.decay_per_s if self._coupled else 0.0
        return kibam_load(power_w, duration_s, self.c, mu, self.decay_per_s)

    def drain_until(
        self, state: KiBaMState, load: Load, until_s: float
    ) -> tuple[KiBaMState, float]:
        return drain_kibam(self, self.c, state, load, until_s)

    def is_empty(self, state: KiBaMState) -> bool:
        return state.available_j <= EMPTY_FRACTION * self.capacity_j


def make_battery(
    kind: str,
    chemistry: str | None = None,
    self_discharge_per_month: float | None = None,
    **params: Any,
) -> BatteryModel[Any]:
    """Build a battery model by name: ``"linear"``, ``"peukert"`` or ``"kibam"``.

    ``params`` are passed to the model's constructor, e.g.
    ``make_battery("kibam", capacity_j=9360.0, c=0.5)``. The self-discharge is
    ``self_discharge_per_month`` if given, else the default of ``chemistry``
    (`SELF_DISCHARGE_PER_MONTH`), else the model's own default.
    """
    if self_discharge_per_month is None and chemistry is not None:
        try:
            self_discharge_per_month = SELF_DISCHARGE_PER_MONTH[chemistry]
        except KeyError:
            raise ValueError(
                f"unknown chemistry {chemistry!r}; expected one of {sorted(SELF_DISCHARGE_PER_MONTH)}"
            ) from None
    if self_discharge_per_month is not None:
        params["self_discharge_per_month"] = self_discharge_per_month
    models: dict[str, type[Any]] = {
        "linear": LinearBattery,
        "peukert": PeukertBattery,
        "kibam": KiBaM,
    }
    try:
        model = models[kind.lower()]
    except KeyError:
        raise ValueError(
            f"unknown battery kind {kind!r}; expected one of {sorted(models)}"
        ) from None
    return model(**params)


def reported_energy_j(battery: BatteryModel[Any], state: Any, resolution: float = 0.01) -> float:
    """Usable energy a node reports from its own state-of-charge estimate, J.

    A node does not see its battery's internal state: it estimates a state of
    charge (SoC) from its terminal voltage or a coulomb counter and reports
    ``SoC * capacity_j``, with the SoC rounded *down* to whole steps of
    `resolution` (default 1 %, a fuel gauge's whole percent; 0 reports it exactly).
    What the estimate reflects, by model:

    - linear, Peukert: the charge held (Peukert: nominal, i.e. at the rated load);
    - KiBaM: the *available* well's height ``h1 = y1 / c``, which the terminal
      voltage follows, so right after a heavy burst the node reports less than
      its total charge and, after a rest, all of it (the wells level out).

    Pure: no state is changed. Returns 0 for an empty battery.
    """
    if not 0.0 <= resolution < 1.0:
        raise ValueError(f"resolution must be in [0, 1), got {resolution}")
    if battery.is_empty(state):
        return 0.0
    if isinstance(state, KiBaMState):
        c = getattr(battery, "c", 1.0)
        held = state.available_j / c
    else:
        held = battery.remaining_j(state)
    soc = min(max(held / battery.capacity_j, 0.0), 1.0)
    if resolution:
        soc = math.floor(soc / resolution + 1e-9) * resolution
    return soc * battery.capacity_j
