"""Config: validation, one-line errors naming the key, overrides, layouts."""

from __future__ import annotations

import re

import numpy as np
import pytest
from pydantic import ValidationError

from tests.conftest import PAPER, paper_config
from wsnsim.config import ConfigError, load_config, parse_overrides


def test_paper_config_holds_section_iv(paper) -> None:
    assert paper.sensors.count == 4
    assert paper.sensor_positions_m().tolist() == [
        [-600, 400],
        [-300, -500],
        [200, 500],
        [600, -400],
    ]
    assert paper.mission.slots == 200
    assert paper.link.fading.model == "rician" and paper.link.fading.k_factor == 10.0
    assert paper.uav.start_m == (-800.0, 0.0) and paper.uav.end_m == (800.0, 0.0)


def test_config_is_frozen(paper) -> None:
    with pytest.raises(ValidationError):
        paper.seed = 1  # type: ignore[misc]


@pytest.mark.parametrize(
    ("override", "key"),
    [
        ("link.foo=1", "link.foo: unknown key"),
        ("mission.duration_s=-5", "mission.duration_s"),
        ("mission.duration_s=100.25", "mission.duration_s must be a whole number"),
        ("link.fading.k_factor=-1", "link.fading.k_factor"),
        ("link.fading.model=weibull", "link.fading"),
        ("link.outage_target=1.5", "link.outage_target"),
        ("sensors.tx_power_w=[0.1, 0.2]", "sensors.tx_power_w has 2 values for 4 nodes"),
        ("planner.lp_solver=gurobi", "planner.lp_solver"),
        ("uav.end_m=[5000, 0]", "uav.end_m is out of reach"),
    ],
)
def test_bad_values_give_one_line_naming_the_key(override: str, key: str) -> None:
    with pytest.raises(ConfigError) as err:
        load_config(PAPER, [override])
    msg = str(err.value)
    assert key in msg and "\n" not in msg


def test_overrides_parse_yaml_values() -> None:
    assert parse_overrides(["a.b=1e-3", "c=[1, 2]", "d=rayleigh"]) == [
        ("a.b", 1e-3),
        ("c", [1, 2]),
        ("d", "rayleigh"),
    ]
    with pytest.raises(ConfigError, match="KEY=VALUE"):
        parse_overrides(["novalue"])
    cfg = load_config(PAPER, ["link.fading={model: rayleigh}", "mission.duration_s=50"])
    assert cfg.link.fading.model == "rayleigh" and cfg.mission.slots == 100


def test_random_layout_replaces_positions_and_is_seeded() -> None:
    a = paper_config(**{"sensors.random": {"count": 6, "side_m": 1000.0, "seed": 3}})
    b = paper_config(**{"sensors.random": {"count": 6, "side_m": 1000.0, "seed": 3}})
    c = paper_config(**{"sensors.random": {"count": 6, "side_m": 1000.0, "seed": 4}})
    w = a.sensor_positions_m()
    assert w.shape == (6, 2) and np.all(np.abs(w) <= 500.0)
    assert np.array_equal(w, b.sensor_positions_m())
    assert not np.array_equal(w, c.sensor_positions_m())
    # without a layout seed it is spawned from the scenario seed
    d = paper_config(**{"sensors.random": {"count": 6}, "seed": 11})
    e = paper_config(**{"sensors.random": {"count": 6}, "seed": 12})
    assert not np.array_equal(d.sensor_positions_m(), e.sensor_positions_m())


def test_per_node_values() -> None:
    cfg = paper_config(**{"sensors.data_bits": [1e6, 2e6, 3e6, 4e6], "sensors.tx_power_w": 0.2})
    assert cfg.per_node("data_bits").tolist() == [1e6, 2e6, 3e6, 4e6]
    assert cfg.per_node("tx_power_w").tolist() == [0.2] * 4


@pytest.mark.parametrize(
    ("override", "choices", "hint"),
    [
        ("link.fading={model:rayleigh}", "rician, rayleigh, nakagami, none", "no space after the colon: write {model: rayleigh}"),
        ("link.fading=rayleigh", "rician, rayleigh, nakagami, none", "write link.fading={model: rayleigh}"),
        ("link.fading.model=weibull", "rician, rayleigh, nakagami, none", "(got model: 'weibull')"),
        ("simulation.fading={model:none}", "rician, rayleigh, nakagami, none", "write {model: none}"),
        ("battery={kind:kibam}", "linear, peukert, kibam", "write {kind: kibam}"),
        ("battery=peukert", "linear, peukert, kibam", "write battery={kind: peukert}"),
        ("battery.kind=lead", "linear, peukert, kibam", "(got kind: 'lead')"),
        ("traffic={model:poisson}", "fixed, poisson", "write {model: poisson}"),
        ("traffic=poisson", "fixed, poisson", "write traffic={model: poisson}"),
    ],
)  # fmt: skip
def test_union_errors_list_the_choices_and_the_colon_trap(override, choices, hint) -> None:
    with pytest.raises(ConfigError) as info:
        load_config(PAPER, [override])
    msg = str(info.value)
    key = override.split("=")[0].removesuffix(".model").removesuffix(".kind")
    assert msg.startswith(f"{key}: needs ") and f"one of {choices}" in msg
    assert hint in msg and "\n" not in msg


def test_every_float_key_rejects_nan_inf_and_booleans() -> None:
    """Generic over the models: every float field of every section, also ones added later."""
    from wsnsim.config import Config, _numeric

    def float_keys(model, prefix=""):
        for name, f in model.model_fields.items():
            sub = [a for a in getattr(f.annotation, "__args__", (f.annotation,))
                   if isinstance(a, type) and hasattr(a, "model_fields")]  # fmt: skip
            if f.annotation is float or (f.annotation == (float | None)):
                yield prefix + name
            for m in sub if len(sub) == 1 else ():
                yield from float_keys(m, f"{prefix}{name}.")

    keys = list(float_keys(Config))
    assert {"uav.altitude_m", "link.ref_gain_db", "mission.slot_s"} <= set(keys)
    needs = {"sensors.random.": ["sensors.random.count=4"]}  # sections that need a key
    for key in keys:
        pre = next((v for k, v in needs.items() if key.startswith(k)), [])
        for bad in (".nan", ".inf", "-.inf", "true"):
            with pytest.raises(ConfigError, match=re.escape(key)):
                load_config(PAPER, [*pre, f"{key}={bad}"])
    assert _numeric(float | tuple[float, ...]) and not _numeric(bool)


def test_yaml_duplicates_aliases_and_encoding(tmp_path) -> None:
    dup = tmp_path / "dup.yaml"
    dup.write_text(PAPER.read_text() + "\nuav: {altitude_m: 50}\n")
    with pytest.raises(
        ConfigError, match=r"dup.yaml: not valid YAML \(line \d+: duplicate key 'uav'"
    ):
        load_config(dup)
    ok = tmp_path / "anchors.yaml"  # a few aliases are fine
    ok.write_text(PAPER.read_text().replace("start_m: [-800.0, 0.0]", "start_m: &s [-800.0, 0.0]")
                  .replace("end_m: [800.0, 0.0]", "end_m: *s"))  # fmt: skip
    assert load_config(ok).uav.end_m == (-800.0, 0.0)
    latin = tmp_path / "latin.yaml"
    latin.write_bytes(PAPER.read_bytes() + b"# \xe9\n")
    with pytest.raises(ConfigError, match=r"not UTF-8 text \(byte 0xe9 at offset \d+\)"):
        load_config(latin)


def test_resource_limits_name_the_key_and_the_limit() -> None:
    with pytest.raises(
        ConfigError, match=r"mission.duration_s / mission.slot_s is 1e\+07 slots; at most 100000"
    ):
        load_config(PAPER, ["mission.duration_s=5e6", "simulation.period_s=1e7"])
    with pytest.raises(ConfigError, match=r"simulation.until: all_dead can take up to .* missions"):
        load_config(PAPER, ["battery.capacity_j=1e12"])
    # the shipped until-deaths configs stay within the bound
    for name in ("lifetime.yaml", "lifetime_battery.yaml", "paper.yaml"):
        load_config(PAPER.parent / name)


def test_error_lines_are_bounded() -> None:
    big = "[" + ",".join(["[1, 2]"] * 3000) + "]"
    with pytest.raises(ConfigError) as info:
        load_config(PAPER, [f"sensors.positions_m={big}", "sensors.data_bits=[1, 2]"])
    assert len(str(info.value)) <= 300
