"""Datasheet radios: the sensor-node radios the simulator's profiles are built from.

Each `Datasheet` holds the numbers of ONE real radio, with its source: supply
voltage, supply current per output power (TX), in receive, in the state the
node idles in between its own blocks, asleep, and the steps of its wake-up
(sleep -> ready to transmit), plus what links it can run: its output power
range, channel bandwidth and highest bit rate (at each output power, for radios
that must back off their power to reach higher rates). All currents in A,
powers in W, times in s, voltages in V; power drawn is ``V I``.

Between two tabulated output powers the TX current is interpolated linearly in
dBm (the datasheets tabulate a few register settings; the radio's other
settings lie between them); outside the tabulated range there is no value, and
`link_problem` reports a config that asks for one.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["RADIOS", "Datasheet", "link_problem"]

# Output powers within this of a tabulated level count as that level (register
# settings are 0.5 dB or more apart; 0.0708 W is 18.5 dBm).
_TOL_DB = 0.01


def _dbm(watts: np.ndarray | float) -> np.ndarray:
    return 10.0 * np.log10(np.asarray(watts, float) * 1e3)


@dataclass(frozen=True)
class Datasheet:
    """One radio's datasheet numbers (A, V, s, bit/s, Hz) and where they come from."""

    name: str
    source: str
    supply_v: float
    tx_dbm: tuple[float, ...]  # tabulated output powers, ascending, dBm
    tx_current_a: tuple[float, ...]  # supply current at each, A
    max_bit_rate_bps: tuple[float, ...]  # highest air bit rate at each output power, bit/s
    rx_current_a: float
    idle_current_a: float  # awake between its own blocks (ready to transmit)
    sleep_current_a: float
    wakeup_steps: tuple[tuple[float, float], ...]  # (duration s, current A), sleep -> TX
    channel_bandwidth_hz: float  # the widest channel the radio occupies, Hz

    def __post_init__(self) -> None:
        n = len(self.tx_dbm)
        if not n or len(self.tx_current_a) != n or len(self.max_bit_rate_bps) != n:
            raise ValueError(f"{self.name}: one current and one bit rate per output power")
        if list(self.tx_dbm) != sorted(self.tx_dbm):
            raise ValueError(f"{self.name}: tx_dbm must be ascending")

    # ------------------------------------------------------------------ TX
    @property
    def tx_range_w(self) -> tuple[float, float]:
        """Lowest and highest output power the datasheet tabulates, W."""
        return 1e-3 * 10 ** (self.tx_dbm[0] / 10), 1e-3 * 10 ** (self.tx_dbm[-1] / 10)

    def tx_current(self, radiated_w: np.ndarray | float) -> np.ndarray:
        """Supply current while transmitting `radiated_w` (W), A; linear in dBm between levels."""
        dbm = _dbm(radiated_w)
        lo, hi = self.tx_dbm[0], self.tx_dbm[-1]
        if np.any((dbm < lo - _TOL_DB) | (dbm > hi + _TOL_DB)):
            raise ValueError(f"{self.name} transmits from {lo:g} to {hi:g} dBm")
        return np.interp(self._snapped(dbm), self.tx_dbm, self.tx_current_a)

    def _snapped(self, dbm: np.ndarray) -> np.ndarray:
        """`dbm` with each value within _TOL_DB of a tabulated level set to that level, dBm."""
        levels = np.asarray(self.tx_dbm)
        nearest = levels[np.abs(dbm[..., None] - levels).argmin(axis=-1)]
        return np.where(np.abs(dbm - nearest) <= _TOL_DB, nearest, dbm)

    def tx_power_w(self, radiated_w: np.ndarray | float) -> np.ndarray:
        """Power drawn while transmitting `radiated_w` (W): V I_tx, W."""
        return self.supply_v * self.tx_current(radiated_w)

    def max_bit_rate_at(self, radiated_w: np.ndarray | float) -> np.ndarray:
        """Highest bit rate the radio reaches at `radiated_w` (W), bit/s.

        A power between two tabulated levels needs the setting of the higher one,
        whose bit rate limit applies.
        """
        dbm = _dbm(radiated_w)
        i = np.searchsorted(np.asarray(self.tx_dbm), dbm - _TOL_DB)
        return np.asarray(self.max_bit_rate_bps)[np.minimum(i, len(self.tx_dbm) - 1)]

    # ------------------------------------------------------------------ other states
    @property
    def idle_power_w(self) -> float:
        return self.supply_v * self.idle_current_a

    @property
    def sleep_power_w(self) -> float:
        return self.supply_v * self.sleep_current_a

    @property
    def wakeup_s(self) -> float:
        """Time from sleep until ready to transmit, s."""
        return math.fsum(d for d, _ in self.wakeup_steps)

    @property
    def wakeup_energy_j(self) -> float:
        """Energy of one wake-up, J: V sum(I_i t_i)."""
        return self.supply_v * math.fsum(d * i for d, i in self.wakeup_steps)

    @property
    def wakeup_power_w(self) -> float:
        """Mean power over the wake-up, W (the simulator books it as one segment)."""
        return self.wakeup_energy_j / self.wakeup_s


RADIOS: dict[str, Datasheet] = {
    # TI (Chipcon) CC2420, 2.4 GHz IEEE 802.15.4, datasheet SWRS041c: "Output power
    # settings and typical current consumption @ 2.45 GHz" (TXCTRL.PA_LEVEL 3..31:
    # -25..0 dBm, 8.5..17.4 mA); RX 18.8 mA; idle (crystal oscillator on, ready for
    # TX) 426 uA; power down (voltage regulator on) 20 uA; O-QPSK DSSS at 2 Mchip/s,
    # 250 kbit/s in a 2 MHz channel. Currents at 3.3 V, as Castalia's CC2420.txt
    # (57.42 mW at 0 dBm = 17.4 mA x 3.3 V; RX 62 mW = 18.8 mA x 3.3 V). Wake-up: the
    # datasheet gives no current for it; Castalia's CC2420.txt books SLEEP -> TX as
    # 0.194 ms at the RX power (12 symbol periods of PLL settling), used here.
    "cc2420": Datasheet(
        name="cc2420",
        source="TI CC2420 datasheet SWRS041c; wake-up from Castalia CC2420.txt",
        supply_v=3.3,
        tx_dbm=(-25.0, -15.0, -10.0, -7.0, -5.0, -3.0, -1.0, 0.0),
        tx_current_a=(8.5e-3, 9.9e-3, 11.2e-3, 12.5e-3, 13.9e-3, 15.2e-3, 16.5e-3, 17.4e-3),
        max_bit_rate_bps=(250e3,) * 8,
        rx_current_a=18.8e-3,
        idle_current_a=426e-6,
        sleep_current_a=20e-6,
        wakeup_steps=((0.194e-3, 18.8e-3),),
        channel_bandwidth_hz=2e6,
    ),
    # Nordic nRF24L01+, 2.4 GHz GFSK, Product Specification v1.0 (2008), section 5.1
    # "Power consumption" (VDD = 3 V): TX 7.0 / 7.5 / 9.0 / 11.3 mA at -18 / -12 / -6 /
    # 0 dBm; RX 13.5 mA at 2 Mbit/s; standby-I (crystal on, ready) 26 uA; power down
    # 900 nA; wake-up = 1.5 ms crystal start-up at 400 uA average (power down ->
    # standby-I), then 130 us TX settling at 8.0 mA average; 250 kbit/s, 1 and
    # 2 Mbit/s, a 2 MHz channel at 2 Mbit/s.
    "nrf24l01p": Datasheet(
        name="nrf24l01p",
        source="Nordic nRF24L01+ Product Specification v1.0, section 5.1",
        supply_v=3.0,
        tx_dbm=(-18.0, -12.0, -6.0, 0.0),
        tx_current_a=(7.0e-3, 7.5e-3, 9.0e-3, 11.3e-3),
        max_bit_rate_bps=(2e6,) * 4,
        rx_current_a=13.5e-3,
        idle_current_a=26e-6,
        sleep_current_a=900e-9,
        wakeup_steps=((1.5e-3, 400e-6), (130e-6, 8.0e-3)),
        channel_bandwidth_hz=2e6,
    ),
    # Espressif ESP8266EX Wi-Fi SoC (whole chip: radio and CPU), datasheet "ESP8266
    # 802.11bgn Smart Device" section 7.1 (3.3 V, 25 C, continuous TX at 90 % duty):
    # TX 135 mA at +14 dBm (802.11n MCS7), 145 mA at +16 dBm (802.11g 54 Mbit/s),
    # 197 mA at +18.5 dBm (802.11b 11 Mbit/s), 215 mA at +19.5 dBm (802.11b 1 Mbit/s):
    # the power must back off for the faster modulations, hence a bit rate limit per
    # level (MCS7 in 20 MHz: 72.2 Mbit/s); RX 60 mA (802.11b); standby 0.9 mA; "wake
    # up and transmit packets in < 2 ms" (features), booked at the RX current. Deep
    # sleep (10 uA) needs a reboot and reconnection (0.3-1 s, not in the datasheet):
    # model it with `custom` if wanted. 20 MHz channels.
    "esp8266": Datasheet(
        name="esp8266",
        source="Espressif ESP8266 802.11bgn Smart Device datasheet, section 7.1",
        supply_v=3.3,
        tx_dbm=(14.0, 16.0, 18.5, 19.5),
        tx_current_a=(135e-3, 145e-3, 197e-3, 215e-3),
        max_bit_rate_bps=(72.2e6, 54e6, 11e6, 1e6),
        rx_current_a=60e-3,
        idle_current_a=0.9e-3,
        sleep_current_a=0.9e-3,
        wakeup_steps=((2e-3, 60e-3),),
        channel_bandwidth_hz=20e6,
    ),
}
"""The datasheet radios, by profile name."""


def link_problem(
    sheet: Datasheet,
    tx_power_w: np.ndarray,
    bandwidth_hz: float,
    peak_rate_bps_hz: np.ndarray,
) -> tuple[str, str] | None:
    """Why `sheet` cannot run this link, as (config key, message), or None if it can.

    `tx_power_w` (W) and `peak_rate_bps_hz` (bps/Hz) are per node; the peak rate is
    the best any plan can ask for, R_k at d = H, so a plan's bit rates
    ``B R_k[m]`` stay within the radio's limit whatever the trajectory.
    """
    p = np.asarray(tx_power_w, float)
    lo, hi = sheet.tx_range_w
    dbm = _dbm(p)
    bad = np.flatnonzero((dbm < sheet.tx_dbm[0] - _TOL_DB) | (dbm > sheet.tx_dbm[-1] + _TOL_DB))
    if len(bad):
        k = int(bad[0])
        return (
            "sensors.tx_power_w",
            f"the {sheet.name} radio transmits from {sheet.tx_dbm[0]:g} to "
            f"{sheet.tx_dbm[-1]:g} dBm ({lo:.3g} to {hi:.3g} W); node {k} asks for "
            f"{_dbm(p[k]):.3g} dBm ({p[k]:.3g} W)",
        )
    if bandwidth_hz > sheet.channel_bandwidth_hz * (1 + 1e-9):
        return (
            "link.bandwidth_hz",
            f"the {sheet.name} radio occupies at most {sheet.channel_bandwidth_hz:.3g} Hz, "
            f"got {bandwidth_hz:.3g} Hz",
        )
    bits = bandwidth_hz * np.asarray(peak_rate_bps_hz, float)
    limit = sheet.max_bit_rate_at(p)
    over = np.flatnonzero(bits > limit * (1 + 1e-9))
    if len(over):
        k = int(over[0])
        return (
            "link.bandwidth_hz",
            f"the {sheet.name} radio sends at most {limit[k]:.3g} bit/s at "
            f"{_dbm(p[k]):.3g} dBm, but this link plans up to {bits[k]:.3g} bit/s for node "
            f"{k} (B R_k at d = H); lower link.bandwidth_hz or sensors.tx_power_w, or raise "
            "link.snr_gap_db / link.noise_dbm to the radio's real link budget",
        )
    return None
