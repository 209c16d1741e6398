"""Ground-to-UAV channel: path loss (1), outage-constrained rate (4), fading laws.

Every fading law describes the small-scale power gain ``g = |rho|^2`` with unit
mean, E[g] = 1, and offers ``cdf(g)``, ``ppf(p)`` (the inverse cdf ``F^{-1}``)
and ``sample(rng, size)`` drawing from an explicit `numpy.random.Generator`.
The laws use `scipy.special` (the functions `scipy.stats` wraps, the same
values) so that the simulator never pays for importing `scipy.stats`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np
from scipy import special

__all__ = [
    "FadingLaw",
    "NakagamiFading",
    "NoFading",
    "RayleighFading",
    "RicianFading",
    "capacity_bps_hz",
    "db_to_linear",
    "dbm_to_w",
    "fading_law",
    "path_gain",
    "rate_bps_hz",
]


def db_to_linear(db: float | np.ndarray) -> float | np.ndarray:
    """Power ratio from dB."""
    return 10.0 ** (np.asarray(db, float) / 10.0)


def dbm_to_w(dbm: float | np.ndarray) -> float | np.ndarray:
    """Power in W from dBm."""
    return 10.0 ** ((np.asarray(dbm, float) - 30.0) / 10.0)


def path_gain(
    uav_xy_m: np.ndarray, node_xy_m: np.ndarray, altitude_m: float, ref_gain: float, exponent: float
) -> np.ndarray:
    """Large-scale power gain beta = beta0 / (H^2 + ||q - w||^2)^(alpha/2), eq. (1).

    `uav_xy_m` (..., 2) and `node_xy_m` (..., 2) broadcast against each other;
    `ref_gain` is beta0 (linear, at 1 m). Returns a dimensionless array.
    """
    d2 = altitude_m**2 + np.sum((np.asarray(uav_xy_m) - np.asarray(node_xy_m)) ** 2, axis=-1)
    return ref_gain / d2 ** (exponent / 2.0)


def capacity_bps_hz(
    gain: np.ndarray, tx_power_w: np.ndarray | float, noise_w: float, snr_gap: float
) -> np.ndarray:
    """Instantaneous rate log2(1 + |h|^2 P / (sigma^2 Gamma)) in bps/Hz, eq. (2)."""
    return np.log2(1.0 + np.asarray(gain) * tx_power_w / (noise_w * snr_gap))


def rate_bps_hz(
    uav_xy_m: np.ndarray,
    node_xy_m: np.ndarray,
    *,
    tx_power_w: np.ndarray | float,
    altitude_m: float,
    ref_gain: float,
    exponent: float,
    noise_w: float,
    snr_gap: float,
    outage_quantile: float,
) -> np.ndarray:
    """Rate with outage probability exactly eps, eq. (4), in bps/Hz.

    `outage_quantile` is F^{-1}(eps) of the unit-mean fading power.
    """
    beta = path_gain(uav_xy_m, node_xy_m, altitude_m, ref_gain, exponent)
    return capacity_bps_hz(outage_quantile * beta, tx_power_w, noise_w, snr_gap)


class FadingLaw(Protocol):
    """Law of the unit-mean small-scale power gain |rho|^2."""

    def cdf(self, g: np.ndarray | float) -> np.ndarray: ...

    def ppf(self, p: np.ndarray | float) -> np.ndarray: ...

    def sample(self, rng: np.random.Generator, size: int | tuple[int, ...]) -> np.ndarray: ...


@dataclass(frozen=True)
class RicianFading:
    """Rician power with factor K: |rho|^2 = X / (2(K+1)), X ~ noncentral chi^2(2, 2K).

    Equivalent to F(z) = 1 - Q1(sqrt(2K), sqrt(2(K+1) z)) of the paper's Section IV.
    """

    k_factor: float

    @property
    def _scale(self) -> float:
        return 2.0 * (self.k_factor + 1.0)

    def cdf(self, g: np.ndarray | float) -> np.ndarray:
        x = np.maximum(np.asarray(g, float), 0.0) * self._scale
        if self.k_factor == 0:  # chi^2(2): exponential of mean 2
            return -np.expm1(-x / 2.0)
        return special.chndtr(x, 2.0, 2.0 * self.k_factor)

    def ppf(self, p: np.ndarray | float) -> np.ndarray:
        p = np.asarray(p, float)
        if self.k_factor == 0:
            return -2.0 * np.log1p(-p) / self._scale
        return special.chndtrix(p, 2.0, 2.0 * self.k_factor) / self._scale

    def sample(self, rng: np.random.Generator, size: int | tuple[int, ...]) -> np.ndarray:
        # LoS amplitude sqrt(K/(K+1)) plus complex Gaussian scatter of power 1/(K+1):
        # faster than rng.noncentral_chisquare and the same law.
        # One draw of both parts and in-place arithmetic: the same numbers as drawing the
        # real part, then the imaginary part (a Generator fills arrays in order).
        s = math.sqrt(self.k_factor / (self.k_factor + 1.0))
        sd = math.sqrt(0.5 / (self.k_factor + 1.0))
        z = rng.standard_normal((2, size) if isinstance(size, int | np.integer) else (2, *size))
        z *= sd
        z[0] += s
        np.square(z, out=z)
        return z[0] + z[1]


@dataclass(frozen=True)
class RayleighFading:
    """Rayleigh fading: unit-mean exponential power."""

    def cdf(self, g: np.ndarray | float) -> np.ndarray:
        return -np.expm1(-np.maximum(np.asarray(g, float), 0.0))

    def ppf(self, p: np.ndarray | float) -> np.ndarray:
        return -np.log1p(-np.asarray(p, float))

    def sample(self, rng: np.random.Generator, size: int | tuple[int, ...]) -> np.ndarray:
        return rng.standard_exponential(size)


@dataclass(frozen=True)
class NakagamiFading:
    """Nakagami-m fading: power ~ Gamma(shape m, scale 1/m), unit mean."""

    m: float

    def cdf(self, g: np.ndarray | float) -> np.ndarray:
        return special.gammainc(self.m, self.m * np.maximum(np.asarray(g, float), 0.0))

    def ppf(self, p: np.ndarray | float) -> np.ndarray:
        return special.gammaincinv(self.m, np.asarray(p, float)) / self.m

    def sample(self, rng: np.random.Generator, size: int | tuple[int, ...]) -> np.ndarray:
        return rng.standard_gamma(self.m, size) / self.m


@dataclass(frozen=True)
class NoFading:
    """Pure line of sight: |rho|^2 = 1 always."""

    def cdf(self, g: np.ndarray | float) -> np.ndarray:
        return (np.asarray(g, float) >= 1.0).astype(float)

    def ppf(self, p: np.ndarray | float) -> np.ndarray:
        # F^{-1}(p) = inf{g : F(g) >= p} = 1 for every p in (0, 1]
        return np.where(np.asarray(p, float) > 0, 1.0, 0.0)

    def sample(self, rng: np.random.Generator, size: int | tuple[int, ...]) -> np.ndarray:
        return np.ones(size)


def fading_law(spec: Any) -> FadingLaw:
    """The law for a config `link.fading` section (`wsnsim.config.Rician` etc.): any object
    with a `model` and that model's parameters (`k_factor`, `m`), so the config's own checks
    can use this module without it importing the config."""
    model = spec.model
    if model == "rician":
        return RicianFading(spec.k_factor)
    if model == "rayleigh":
        return RayleighFading()
    if model == "nakagami":
        return NakagamiFading(spec.m)
    if model == "none":
        return NoFading()
    raise ValueError(f"unknown fading model {model!r}")
