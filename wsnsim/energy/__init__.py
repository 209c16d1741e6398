"""Energy models: sensor-node batteries and UAV propulsion."""

from wsnsim.energy.battery import (
    DEFAULT_CAPACITY_J,
    MONTH_S,
    SELF_DISCHARGE_PER_MONTH,
    BatteryModel,
    KiBaM,
    KiBaMState,
    LinearBattery,
    PeukertBattery,
    make_battery,
    reported_energy_j,
)
from wsnsim.energy.propulsion import (
    FixedWing,
    PropulsionModel,
    RotaryWing,
    mission_energy_j,
    slot_energy_j,
    slot_speeds_mps,
    uav_energy_j,
)

__all__ = [
    "DEFAULT_CAPACITY_J",
    "MONTH_S",
    "SELF_DISCHARGE_PER_MONTH",
    "BatteryModel",
    "FixedWing",
    "KiBaM",
    "KiBaMState",
    "LinearBattery",
    "PeukertBattery",
    "PropulsionModel",
    "RotaryWing",
    "make_battery",
    "mission_energy_j",
    "reported_energy_j",
    "slot_energy_j",
    "slot_speeds_mps",
    "uav_energy_j",
]
