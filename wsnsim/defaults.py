"""Default values shared by the config models (`wsnsim.config`) and the physics classes
(`wsnsim.energy`), written once here. No imports: the config needs them at start-up."""

from __future__ import annotations

from types import MappingProxyType

__all__ = [
    "BATTERY_CAPACITY_J",
    "KIBAM_C",
    "KIBAM_K_PER_S",
    "PEUKERT_EXPONENT",
    "PEUKERT_RATED_POWER_W",
    "ROTARY_WING",
]

ROTARY_WING = MappingProxyType(
    {
        # Zeng, Xu and Zhang, IEEE TWC 2019, Table I (SI units); P0 = 79.86 W, Pi = 88.63 W
        "profile_drag_coeff": 0.012,  # delta
        "air_density_kgpm3": 1.225,  # rho
        "rotor_solidity": 0.05,  # s
        "rotor_disc_area_m2": 0.503,  # A
        "blade_angular_velocity_radps": 300.0,  # Omega
        "rotor_radius_m": 0.4,  # R
        "tip_speed_mps": 120.0,  # U_tip = Omega R
        "induced_power_correction": 0.1,  # k
        "weight_n": 20.0,  # W
        "hover_induced_velocity_mps": 4.03,  # v0 = sqrt(W / (2 rho A))
        "fuselage_drag_ratio": 0.6,  # d0
    }
)
"""The rotary-wing UAV's parameters (`wsnsim.energy.RotaryWing`, config `uav.propulsion`)."""

BATTERY_CAPACITY_J = 18720.0
"""Castalia's default node energy, "two AA batteries" (boulis/Castalia,
src/node/resourceManager/ResourceManager.ned, ``initialEnergy = 18720`` J)."""

PEUKERT_EXPONENT = 1.2
"""Peukert exponent of the default (alkaline) battery; see `wsnsim.energy.PeukertBattery`."""

PEUKERT_RATED_POWER_W = 0.006
"""Load (W) at which the rated capacity is delivered: Castalia's 6 mW baseline node power."""

KIBAM_C = 0.625
"""KiBaM capacity fraction of the available well (Li-ion); see `wsnsim.energy.KiBaM`."""

KIBAM_K_PER_S = 4.5e-5
"""KiBaM rate constant between the wells, 1/s; see `wsnsim.energy.KiBaM`."""
