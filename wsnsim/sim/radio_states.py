"""Sensor-node radio: its states and the power drawn in each.

A node's radio runs SLEEP -> WAKEUP -> TX (with IDLE gaps between its own
blocks inside a burst) -> SLEEP. The presets come with the config's `radio`
section (`wsnsim.simulation.radio_profile`); the datasheet radios (cc2420, nrf24l01p,
esp8266), with their sources, in `wsnsim.energy.radios.RADIOS`: their TX draw
is the datasheet's current at the node's output power times the supply voltage,
their wake-up one segment of the datasheet's wake-up time at its mean power
(so its energy is exact).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from wsnsim.energy.radios import Datasheet

__all__ = ["IDLE", "SLEEP", "STATES", "TX", "WAKEUP", "RadioProfile"]

STATES = ("tx", "idle", "wakeup", "sleep")  # table columns are energy_<state>_j
TX, IDLE, WAKEUP, SLEEP = range(len(STATES))


@dataclass(frozen=True)
class RadioProfile:
    """State powers (W) and the wake-up transition of one radio profile."""

    name: str
    pa_efficiency: float  # radiated / drawn by the power amplifier, (0, 1]
    tx_circuit_power_w: float
    idle_power_w: float
    sleep_power_w: float
    wakeup_receiver_power_w: float
    wakeup_s: float
    wakeup_power_w: float
    datasheet: Datasheet | None = None  # a datasheet radio's TX table (then eta, P_c are NaN)

    def tx_power_w(self, radiated_w: np.ndarray) -> np.ndarray:
        """Power drawn while transmitting `radiated_w` (W), W: the datasheet's V I_tx(P),
        else P / eta + P_circuit."""
        if self.datasheet is not None:
            return self.datasheet.tx_power_w(radiated_w)
        return np.asarray(radiated_w, float) / self.pa_efficiency + self.tx_circuit_power_w

    def __post_init__(self) -> None:
        if self.datasheet is None and not math.isfinite(self.pa_efficiency):
            raise ValueError("a radio without a datasheet needs a finite pa_efficiency")

    @property
    def asleep_power_w(self) -> float:
        """Power drawn asleep: radio sleep plus the wake-up receiver, W."""
        return self.sleep_power_w + self.wakeup_receiver_power_w
