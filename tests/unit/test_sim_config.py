"""The simulator's config sections: defaults, checks, and their mapping onto the models."""

import pytest

from tests.conftest import PAPER_DEFAULTS
from wsnsim.config import RADIO_PROFILES, ConfigError, Propulsion, load_config
from wsnsim.energy import KiBaM, LinearBattery, PeukertBattery, RotaryWing, make_battery
from wsnsim.simulation import radio_profile

PAPER = str(PAPER_DEFAULTS)  # the paper scenario, simulator sections at their defaults


def test_paper_config_gets_defaults():
    c = load_config(PAPER)
    assert c.radio.profile == "paper" and c.battery.kind == "linear"
    assert c.traffic.model == "fixed" and c.simulation.missions == 1
    assert c.simulation.fading is None and c.simulation.arq


def test_propulsion_section_maps_onto_rotary_wing():
    assert RotaryWing(**Propulsion().model_dump()) == RotaryWing()


@pytest.mark.parametrize(
    ("kind", "model"), [("linear", LinearBattery), ("peukert", PeukertBattery), ("kibam", KiBaM)]
)
def test_battery_defaults_are_the_energy_models(kind, model):
    section = load_config(PAPER, [f"battery.kind={kind}"]).battery
    assert make_battery(**section.model_dump()) == model()


def test_battery_kind_defaults_to_linear():
    assert load_config(PAPER, ["battery.capacity_j=50"]).battery.kind == "linear"


def test_radio_presets_and_custom():
    paper = radio_profile(load_config(PAPER).radio)
    assert paper.tx_power_w(0.1) == 0.1 and paper.asleep_power_w == 0.0
    esp = load_config(PAPER, ["radio.profile=esp8266", "sensors.tx_power_w=0.0708"]).radio
    assert radio_profile(esp).tx_power_w(10**1.85 / 1e3) == pytest.approx(3.3 * 0.197)
    custom = load_config(PAPER, ["radio.profile=custom", "radio.sleep_power_w=0.001"]).radio
    assert custom.values() == RADIO_PROFILES["paper"] | {"sleep_power_w": 0.001}
    with pytest.raises(ConfigError, match=r"radio\.profile: 'realistic' was retired"):
        load_config(PAPER, ["radio.profile=realistic"])


@pytest.mark.parametrize(
    ("overrides", "key"),
    [
        (["radio.sleep_power_w=0.1"], "radio"),  # only with profile: custom
        (["radio.profile=custom", "radio.pa_efficiency=1.5"], "radio.pa_efficiency"),
        (["radio.profile=custom", "radio.idle_power_w=-1"], "radio.idle_power_w"),
        (["battery.kind=lead"], "battery"),
        (["battery.capacity_j=.inf"], "battery.capacity_j"),
        (["battery.kind=kibam", "battery.c=0"], "battery.c"),
        (["battery.volts=3"], "battery.volts"),
        (["traffic.model=poisson"], "traffic.rate_hz"),
        (["traffic.model=poisson", "traffic.rate_hz=1", "traffic.buffer_bits=10"], "traffic"),
        (["simulation.missions=null"], "simulation"),
        (["simulation.fading.model=lognormal"], "simulation.fading"),
    ],
)
def test_bad_values_name_their_key(overrides, key):
    with pytest.raises(ConfigError, match=key.replace(".", r"\.")):
        load_config(PAPER, overrides)
