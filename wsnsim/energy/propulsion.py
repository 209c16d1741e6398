"""UAV propulsion power in straight, level flight, and the energy of a trajectory.

Powers are in W, speeds in m/s, energies in J. Both models give the power
needed to fly at a constant horizontal speed ``V``; :func:`mission_energy_j`
adds the work needed to speed up (kinetic-energy gains). Climb and wind are
not modelled.

- :class:`RotaryWing`: Zeng, Xu, Zhang, "Energy minimization for wireless
  communication with rotary-wing UAV", IEEE Trans. Wireless Commun. 18(4), 2019.
- :class:`FixedWing`: Zeng & Zhang, "Energy-efficient UAV communication with
  trajectory optimization", IEEE Trans. Wireless Commun. 16(6), 2017.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Protocol

import numpy as np
from numpy.typing import ArrayLike, NDArray

from wsnsim.defaults import ROTARY_WING

if TYPE_CHECKING:
    from wsnsim.config import Config

__all__ = [
    "STANDARD_GRAVITY_MPS2",
    "FixedWing",
    "PropulsionModel",
    "RotaryWing",
    "mission_energy_j",
    "slot_energy_j",
    "slot_speeds_mps",
    "uav_energy_j",
]

STANDARD_GRAVITY_MPS2 = 9.80665  # g0, turns the rotary wing's weight W into its mass


class PropulsionModel(Protocol):
    """A level-flight power curve ``power_w(speed_mps)`` and the aircraft's mass (kg)."""

    @property
    def mass_kg(self) -> float:
        """Mass (kg) whose kinetic-energy gains :func:`mission_energy_j` counts."""
        ...

    def power_w(self, speed_mps: ArrayLike) -> NDArray[np.float64]:
        """Propulsion power (W) at horizontal speed ``speed_mps`` (m/s)."""
        ...


def _speeds(speed_mps: ArrayLike) -> NDArray[np.float64]:
    v = np.asarray(speed_mps, dtype=float)
    if np.any(v < 0.0):
        raise ValueError("speeds are magnitudes and must be >= 0")
    return v


@dataclass(frozen=True, slots=True)
class RotaryWing:
    """Rotary-wing UAV power model of Zeng, Xu & Zhang (2019)::

        P(V) = P0 (1 + 3 V^2 / U_tip^2)
             + Pi (sqrt(1 + V^4 / (4 v0^4)) - V^2 / (2 v0^2))^(1/2)
             + (1/2) d0 rho s A V^3,

    blade profile, induced and parasite power. The defaults are the paper's
    simulation values (SI units, `wsnsim.defaults.ROTARY_WING`); with them
    ``P0 = 79.86`` W, ``Pi = 88.63`` W and the hover power ``P(0) = P0 + Pi = 168.48`` W. The power is least, about
    126.0 W, near 10.2 m/s. The mass is ``W / g0`` (2.039 kg for W = 20 N).

    Parameters
    ----------
    profile_drag_coeff : float
        Blade profile drag coefficient delta (-).
    air_density_kgpm3 : float
        Air density rho (kg/m^3).
    rotor_solidity : float
        Rotor solidity s, blade area over disc area (-).
    rotor_disc_area_m2 : float
        Rotor disc area A (m^2).
    blade_angular_velocity_radps : float
        Blade angular velocity Omega (rad/s).
    rotor_radius_m : float
        Rotor radius R (m).
    tip_speed_mps : float
        Blade tip speed U_tip (m/s); the paper's equals Omega R.
    induced_power_correction : float
        Incremental correction factor k of the induced power (-).
    weight_n : float
        Aircraft weight W (N).
    hover_induced_velocity_mps : float
        Mean rotor induced velocity in hover v0 (m/s); the paper's equals
        sqrt(W / (2 rho A)).
    fuselage_drag_ratio : float
        Fuselage drag ratio d0 (-).
    """

    profile_drag_coeff: float = ROTARY_WING["profile_drag_coeff"]
    air_density_kgpm3: float = ROTARY_WING["air_density_kgpm3"]
    rotor_solidity: float = ROTARY_WING["rotor_solidity"]
    rotor_disc_area_m2: float = ROTARY_WING["rotor_disc_area_m2"]
    blade_angular_velocity_radps: float = ROTARY_WING["blade_angular_velocity_radps"]
    rotor_radius_m: float = ROTARY_WING["rotor_radius_m"]
    tip_speed_mps: float = ROTARY_WING["tip_speed_mps"]
    induced_power_correction: float = ROTARY_WING["induced_power_correction"]
    weight_n: float = ROTARY_WING["weight_n"]
    hover_induced_velocity_mps: float = ROTARY_WING["hover_induced_velocity_mps"]
    fuselage_drag_ratio: float = ROTARY_WING["fuselage_drag_ratio"]

    @property
    def _rho_s_a(self) -> float:
        return self.air_density_kgpm3 * self.rotor_solidity * self.rotor_disc_area_m2

    @property
    def mass_kg(self) -> float:
        """Aircraft mass W / g0 (kg), g0 = 9.80665 m/s^2."""
        return self.weight_n / STANDARD_GRAVITY_MPS2

    @property
    def blade_power_w(self) -> float:
        """Blade profile power in hover, P0 = (delta/8) rho s A Omega^3 R^3 (W)."""
        omega_r = self.blade_angular_velocity_radps * self.rotor_radius_m
        return self.profile_drag_coeff / 8.0 * self._rho_s_a * omega_r**3

    @property
    def induced_power_w(self) -> float:
        """Induced power in hover, Pi = (1 + k) W^(3/2) / sqrt(2 rho A) (W)."""
        return (
            (1.0 + self.induced_power_correction)
            * self.weight_n**1.5
            / math.sqrt(2.0 * self.air_density_kgpm3 * self.rotor_disc_area_m2)
        )

    @property
    def hover_power_w(self) -> float:
        """Power to hover, P(0) = P0 + Pi (W)."""
        return self.blade_power_w + self.induced_power_w

    def power_w(self, speed_mps: ArrayLike) -> NDArray[np.float64]:
        """Propulsion power (W) at horizontal speed ``speed_mps`` (m/s), elementwise."""
        v = _speeds(speed_mps)
        v2 = v * v
        x = v2 / (2.0 * self.hover_induced_velocity_mps**2)
        # sqrt(1 + x^2) - x, rewritten to avoid cancellation at high speed.
        induced = 1.0 / (np.sqrt(1.0 + x * x) + x)
        parasite = 0.5 * self.fuselage_drag_ratio * self._rho_s_a * v2 * v
        return (
            self.blade_power_w * (1.0 + 3.0 * v2 / self.tip_speed_mps**2)
            + self.induced_power_w * np.sqrt(induced)
            + parasite
        )


@dataclass(frozen=True, slots=True)
class FixedWing:
    """Fixed-wing UAV in straight level flight, Zeng & Zhang (2017)::

        P(V) = c1 V^3 + c2 / V.

    The defaults c1 = 9.26e-4 and c2 = 2250 are the paper's values.
    A fixed wing cannot hover: ``power_w(0)`` is ``inf``, and so is the energy
    of any mission that ends at rest.

    Parameters
    ----------
    c1 : float
        Parasite-drag coefficient (W s^3/m^3). Default 9.26e-4.
    c2 : float
        Induced-drag coefficient (W m/s). Default 2250.
    mass_kg : float
        Aircraft mass (kg) for the kinetic-energy term; 0 (the default) leaves it out.
    """

    c1: float = 9.26e-4
    c2: float = 2250.0
    mass_kg: float = 0.0

    def power_w(self, speed_mps: ArrayLike) -> NDArray[np.float64]:
        """Propulsion power (W) at horizontal speed ``speed_mps`` (m/s), elementwise."""
        v = _speeds(speed_mps)
        with np.errstate(divide="ignore"):
            return self.c1 * v**3 + self.c2 / v


def _positions(positions_m: ArrayLike) -> NDArray[np.float64]:
    q = np.asarray(positions_m, dtype=float)
    if q.ndim != 2 or q.shape[1] != 2:
        raise ValueError(f"positions_m must have shape (M, 2), got {q.shape}")
    return q


def slot_speeds_mps(positions_m: ArrayLike, slot_s: float) -> NDArray[np.float64]:
    """Speed (m/s) in each of the M slots of a trajectory sampled once per slot, shape (M,).

    The UAV is at ``q[m]`` at the start of slot m and flies a straight line at
    constant speed to ``q[m+1]``; in the last slot it hovers over ``q[M-1]``
    (the mission lasts ``T = M slot_s``), so the last speed is 0.
    """
    q = _positions(positions_m)
    if not slot_s > 0.0:
        raise ValueError(f"slot_s must be positive, got {slot_s}")
    steps = np.linalg.norm(np.diff(q, axis=0), axis=1) / slot_s
    return np.append(steps, 0.0) if len(q) else steps


def mission_energy_j(model: PropulsionModel, positions_m: ArrayLike, slot_s: float) -> float:
    """Propulsion energy (J) of one mission flown along a trajectory sampled once per slot.

    With ``V[m]`` the speed of slot m (:func:`slot_speeds_mps`: constant between
    samples, 0 in the last slot, which hovers at the end point) and ``V[-1] = 0``
    (the UAV starts at rest)::

        E = slot_s * sum_{m=0}^{M-1} P(V[m])
            + (mass / 2) * sum_{m=0}^{M-1} max(0, V[m]^2 - V[m-1]^2),

    the discretised energy of Zeng, Xu & Zhang (2019) over all M slots, plus the
    work needed to speed up. Zeng et al. count the signed kinetic-energy change
    ``m (V(T)^2 - V(0)^2) / 2``, which is 0 for a mission from rest to rest;
    here only the gains count (a multirotor does not recover its braking
    energy), so a plan that keeps changing speed pays for it. Assumed: level
    flight at a fixed altitude, no wind.

    Parameters
    ----------
    model : PropulsionModel
        Power curve and mass, e.g. :class:`RotaryWing`.
    positions_m : array_like, shape (M, 2)
        Horizontal positions (m) at the start of each slot.
    slot_s : float
        Slot length (s), positive.
    """
    return float(np.sum(slot_energy_j(model, positions_m, slot_s)))


def slot_energy_j(
    model: PropulsionModel, positions_m: ArrayLike, slot_s: float
) -> NDArray[np.float64]:
    """The terms of :func:`mission_energy_j` slot by slot (J), shape (M,): what the UAV
    spends in slot m, the kinetic-energy gain at its start included."""
    v = slot_speeds_mps(positions_m, slot_s)
    v2 = v * v
    gains = np.maximum(np.diff(v2, prepend=0.0), 0.0)
    return slot_s * model.power_w(v) + 0.5 * model.mass_kg * gains


def uav_energy_j(config: Config, trajectory_m: ArrayLike) -> float:
    """Rotary-wing propulsion energy (J) of one mission of `config` along `trajectory_m` (M, 2).

    The one function the planner, the simulator and the tables use
    (:func:`mission_energy_j` with ``config.uav.propulsion``).
    """
    model = RotaryWing(**config.uav.propulsion.model_dump())
    return mission_energy_j(model, trajectory_m, config.mission.slot_s)
