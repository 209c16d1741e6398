"""Radio profiles: one mission's per-state energy recomputed by hand from each radio's
datasheet numbers (typed in here, not read from wsnsim), and the link checks."""

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tests.conftest import PAPER_DEFAULTS
from wsnsim.cli import main
from wsnsim.config import ConfigError, check_simulation, load_config
from wsnsim.energy.radios import RADIOS
from wsnsim.planning import plan_scheme
from wsnsim.scenario import build
from wsnsim.simulation import simulate

PAPER = str(PAPER_DEFAULTS)  # the paper scenario, simulator sections at their defaults
PERIOD_S = 3600.0

# One node on the straight flight line, so the UAV passes right above it; each radio at
# a power its datasheet tabulates and on a link it can run.
ONE_NODE = ["sensors.positions_m=[[0.0, 0.0]]", "planner.schemes=[straight]"]

# profile -> (overrides, supply V, TX A at that power, idle A, sleep A, wake-up steps (s, A))
HAND = {
    # the paper's radio: only the radiated 0.1 W, nothing else
    "paper": ([], None, None, 0.0, 0.0, ()),
    # CC2420 datasheet SWRS041c: -5 dBm (PA_LEVEL 19) 13.9 mA; idle 426 uA; power down
    # 20 uA; at 3.3 V; wake-up 0.194 ms at the 18.8 mA RX current (Castalia CC2420.txt).
    # 250 kbit/s: a 2 MHz channel with a realistic noise floor (-100 dBm) keeps B R below it.
    "cc2420": (
        [
            "sensors.tx_power_w=0.00031622776601683794",
            "sensors.data_bits=4.0e5",
            "link.bandwidth_hz=2.0e6",
            "link.noise_dbm=-100.0",
        ],
        3.3,
        13.9e-3,
        426e-6,
        20e-6,
        ((0.194e-3, 18.8e-3),),
    ),
    # nRF24L01+ Product Specification v1.0 (VDD 3 V): 0 dBm 11.3 mA; standby-I 26 uA;
    # power down 900 nA; wake-up 1.5 ms at 400 uA, then 130 us at 8.0 mA. 2 Mbit/s, 2 MHz.
    "nrf24l01p": (
        ["sensors.tx_power_w=0.001", "sensors.data_bits=2.0e6", "link.bandwidth_hz=2.0e6"],
        3.0,
        11.3e-3,
        26e-6,
        900e-9,
        ((1.5e-3, 400e-6), (130e-6, 8.0e-3)),
    ),
    # ESP8266 datasheet section 7.1 (3.3 V): +18.5 dBm (802.11b 11 Mbit/s) 197 mA; standby
    # 0.9 mA (idle and asleep); wake up and transmit in < 2 ms, at the 60 mA RX current.
    "esp8266": (
        ["sensors.tx_power_w=0.0707945784384138"],
        3.3,
        197e-3,
        0.9e-3,
        0.9e-3,
        ((2e-3, 60e-3),),
    ),
}


def _bursts(blocks: np.ndarray) -> list[tuple[int, int]]:
    """(first, last) slot of each maximal run of slots with blocks."""
    runs, start = [], None
    for m, n in enumerate(blocks):
        if n > 0 and start is None:
            start = m
        if n == 0 and start is not None:
            runs.append((start, m - 1))
            start = None
    if start is not None:
        runs.append((start, len(blocks) - 1))
    return runs


# a hand-made schedule for the node: three bursts, gaps inside the first two
PATTERN = {10: 60, 11: 100, 12: 40, 40: 70, 41: 5, 100: 100}


@pytest.mark.parametrize("pattern", [False, True], ids=["planned", "three-bursts"])
@pytest.mark.parametrize("profile", HAND)
def test_one_mission_energy_per_state_by_hand(profile, pattern):
    over, volts, i_tx, i_idle, i_sleep, wake = HAND[profile]
    config = load_config(
        PAPER,
        [
            *ONE_NODE,
            *over,
            f"radio.profile={profile}",
            "simulation.missions=2",
            f"simulation.period_s={PERIOD_S}",
            "simulation.fading.model=none",
        ],
    )
    plan = plan_scheme(build(config), "straight")
    assert plan.feasible
    if pattern:
        blocks = np.zeros_like(plan.blocks)
        for m, n in PATTERN.items():
            blocks[0, m] = n
        plan = dataclasses.replace(plan, blocks=blocks)
    rounds = simulate(config, [plan]).rounds
    got = rounds[rounds["round"] == 1].iloc[0]

    # by hand, from the plan's block counts and the datasheet
    slot_s, per_slot = config.mission.slot_s, config.mission.blocks_per_slot
    tau = slot_s / per_slot
    b = np.asarray(plan.blocks[0])
    tx_s = b.sum() * tau
    runs = _bursts(b)
    # alone in its slots, the node's blocks start each slot; a burst spans from its first
    # slot's start to the end of its last block
    span_s = sum((z - a) * slot_s + b[z] * tau for a, z in runs)
    idle_s = span_s - tx_s
    wake_s = sum(d for d, _ in wake)
    sleep_s = PERIOD_S - len(runs) * wake_s - span_s
    if profile == "paper":
        want = {"tx": 0.1 * tx_s, "idle": 0.0, "wakeup": 0.0, "sleep": 0.0}
    else:
        want = {
            "tx": volts * i_tx * tx_s,
            "idle": volts * i_idle * idle_s,
            "wakeup": len(runs) * volts * sum(d * i for d, i in wake),
            "sleep": volts * i_sleep * sleep_s,
        }
    assert len(runs) == (3 if pattern else len(runs)) and tx_s > 0
    for state, energy in want.items():
        assert got[f"energy_{state}_j"] == pytest.approx(energy, rel=1e-9, abs=1e-15), state
    assert got["energy_j"] == pytest.approx(sum(want.values()), rel=1e-9)


def test_datasheet_tables_interpolate_in_dbm_between_levels_only():
    cc = RADIOS["cc2420"]
    assert cc.tx_current(1e-3) == pytest.approx(17.4e-3)
    # -2 dBm lies halfway between -3 dBm (15.2 mA) and -1 dBm (16.5 mA)
    assert cc.tx_current(1e-3 * 10 ** (-0.2)) == pytest.approx((15.2e-3 + 16.5e-3) / 2)
    with pytest.raises(ValueError, match="transmits from -25 to 0 dBm"):
        cc.tx_current(0.1)
    esp = RADIOS["esp8266"]
    assert esp.tx_power_w(0.0251188643150958) == pytest.approx(3.3 * 0.135)
    # the higher modulations need the power backed off
    rates = esp.max_bit_rate_at(np.array([10**1.4, 10**1.5, 10**1.85, 10**1.95]) / 1e3)
    np.testing.assert_array_equal(rates, [72.2e6, 54e6, 11e6, 1e6])
    nrf = RADIOS["nrf24l01p"]
    assert nrf.wakeup_s == pytest.approx(1.63e-3)
    assert nrf.wakeup_energy_j == pytest.approx(3.0 * (1.5e-3 * 400e-6 + 130e-6 * 8e-3))


def test_a_power_within_the_tolerance_of_a_level_draws_exactly_that_level():
    esp = RADIOS["esp8266"]
    # 0.0708 W is 18.5003 dBm, the configs' 18.5 dBm: 197 mA, not 197.005 mA interpolated
    assert esp.tx_current(0.0708) == 197e-3
    np.testing.assert_array_equal(esp.tx_current(np.array([0.0708, 0.0891])), [197e-3, 215e-3])
    cc = RADIOS["cc2420"]
    assert cc.tx_current(1e-3 * 10 ** (-0.0005)) == 17.4e-3  # -0.005 dBm: the 0 dBm level
    assert cc.tx_current(1e-3 * 10 ** (-0.2)) == pytest.approx((15.2e-3 + 16.5e-3) / 2)
    assert 15.2e-3 < cc.tx_current(1e-3 * 10 ** (-0.102)) < 16.5e-3  # -1.02 dBm: not snapped


@pytest.mark.parametrize(
    ("overrides", "key", "what"),
    [
        (["radio.profile=cc2420"], "sensors.tx_power_w", "-25 to 0 dBm"),
        (["radio.profile=esp8266"], "sensors.tx_power_w", "14 to 19.5 dBm"),
        (
            ["radio.profile=nrf24l01p", "sensors.tx_power_w=1e-3", "link.bandwidth_hz=5e6"],
            "link.bandwidth_hz",
            "at most 2e+06 Hz",
        ),
        (
            ["radio.profile=cc2420", "sensors.tx_power_w=1e-3", "link.bandwidth_hz=2e6"],
            "link.bandwidth_hz",
            "at most 2.5e+05 bit/s",
        ),
        (
            ["radio.profile=esp8266", "sensors.tx_power_w=0.089"],  # 19.5 dBm: 1 Mbit/s only
            "link.bandwidth_hz",
            "at most 1e+06 bit/s at 19.5 dBm",
        ),
        (
            ["radio.profile=nrf24l01p", "sensors.tx_power_w=[1e-3, 1e-3, 1e-3, 2e-3]"],
            "sensors.tx_power_w",
            "node 3",
        ),
    ],
)
def test_link_the_radio_cannot_run_is_a_config_error(overrides, key, what):
    config = load_config(PAPER, overrides)  # a plan needs no radio
    with pytest.raises(ConfigError) as err:
        check_simulation(config)
    message = str(err.value)
    assert f"{key}: " in message and what in message and "\n" not in message


def test_cli_exits_2_naming_the_key(tmp_path, capsys):
    code = main(["run", "configs/paper.yaml", "--set", "radio.profile=cc2420", "--out",
                 str(tmp_path / "x")])  # fmt: skip
    assert code == 2
    assert "sensors.tx_power_w" in capsys.readouterr().err
    assert not (tmp_path / "x").exists()


def test_shipped_configs_run_their_radio():
    for name in ("lifetime", "lifetime_battery", "lifetime_period"):
        config = load_config(f"configs/{name}.yaml")
        assert config.radio.profile == "esp8266"
        assert math.isclose(config.sensors.tx_power_w, 0.0708)


@given(st.sampled_from(sorted(RADIOS)), st.floats(0.0, 1.0), st.floats(0.0, 1.0))
@settings(max_examples=200, deadline=None)
def test_tx_draw_grows_with_output_power_within_the_table(name, a, b):
    sheet = RADIOS[name]
    lo, hi = sheet.tx_dbm[0], sheet.tx_dbm[-1]
    p_a, p_b = (1e-3 * 10 ** ((lo + (hi - lo) * x) / 10) for x in sorted((a, b)))
    i_a, i_b = sheet.tx_current(p_a), sheet.tx_current(p_b)
    assert min(sheet.tx_current_a) - 1e-15 <= i_a <= i_b + 1e-15 <= max(sheet.tx_current_a) + 2e-15
    assert sheet.max_bit_rate_at(p_a) >= sheet.max_bit_rate_at(p_b)
    # the radio draws more than it radiates
    assert sheet.tx_power_w(p_b) > p_b
