"""Config: validation, one-line errors naming the key, overrides, layouts."""

from __future__ import annotations

import ast
import re
import subprocess
import sys
from pathlib import Path
from typing import Literal

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st
from pydantic import ValidationError

from tests.conftest import PAPER, ROOT, paper_config
from wsnsim.config import ConfigError, check_simulation, load_config, parse_overrides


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
    from wsnsim.config import Config
    from wsnsim.config.base import _numeric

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
    # a run that may never end is a simulation's problem: planning it is fine
    endless = load_config(PAPER, ["battery.capacity_j=1e12"])
    with pytest.raises(ConfigError, match=r"simulation.until: all_dead can take up to .* missions"):
        check_simulation(endless)
    # the shipped until-deaths configs stay within the bound
    for name in ("lifetime.yaml", "lifetime_battery.yaml", "paper.yaml"):
        check_simulation(load_config(PAPER.parent / name))


# what only a simulation needs, each with the message the config gave when it refused it itself
SIMULATION_ONLY = [
    (["radio.profile=cc2420"], "sensors.tx_power_w: the cc2420 radio transmits from -25 to 0 dBm "
     "(3.16e-06 to 0.001 W); node 0 asks for 20 dBm (0.1 W) (radio.profile: cc2420)"),
    (["simulation.period_s=99"], "simulation.period_s must be >= mission.duration_s + "
     "radio.wakeup_s (missions may not overlap)"),
    (["radio.profile=custom", "radio.wakeup_s=0.6"],
     "radio.wakeup_s must be shorter than mission.slot_s"),
    (["simulation.missions=2000000"], "config: simulation: 2000000 missions x 4 sensors is 8e+06 "
     "node-rounds; at most 5e+06 (simulation.missions, duration_s)"),
    (["mission.blocks_per_slot=100000"],
     "config: mission slots x blocks_per_slot is 2e+07; at most 1e+07"),
    (["simulation.period_s=1e12"], "simulation.period_s / mission.slot_s is 2e+12; at most 1e+09"),
]  # fmt: skip


@pytest.mark.parametrize(("overrides", "message"), SIMULATION_ONLY)
def test_simulation_only_checks_refuse_a_simulation_not_a_plan(overrides, message) -> None:
    from wsnsim.simulation import build_world

    config = load_config(PAPER, overrides)  # planning needs none of these
    for check in (check_simulation, build_world):  # the CLI's check, and the Python API's
        with pytest.raises(ConfigError) as err:
            check(config)
        assert str(err.value) == message


def _layout(count: int, duration_s: float) -> list[str]:
    return [f"sensors.random={{count: {count}, side_m: 2000, seed: 1}}",
            f"mission.duration_s={duration_s}", "sensors.data_bits=1e5"]  # fmt: skip


def test_the_size_guard_weighs_the_memory_a_design_needs_against_the_machines(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    from wsnsim.config.base import design_bytes, memory_bytes

    assert load_config(PAPER, _layout(2000, 2000.0)).sensors.count == 2000  # K = 2000, M = 4000
    assert design_bytes(2000, 4000) < memory_bytes() < 2**50
    monkeypatch.setattr("wsnsim.config.root.memory_bytes", lambda: 1.0 * 2**30)
    load_config(PAPER, _layout(100, 2000.0))
    with pytest.raises(ConfigError) as err:
        load_config(PAPER, _layout(2000, 2000.0))
    message = str(err.value)
    assert message.startswith("sensors.random.count, mission.duration_s / mission.slot_s: ")
    assert "K = 2000 nodes over M = 4000 slots needs about " in message
    need = f"{design_bytes(2000, 4000) / 2**30:.3g} GiB, more than the 1 GiB of memory"
    assert need in message and "\n" not in message


def test_error_lines_are_bounded() -> None:
    big = "[" + ",".join(["[1, 2]"] * 3000) + "]"
    with pytest.raises(ConfigError) as info:
        load_config(PAPER, [f"sensors.positions_m={big}", "sensors.data_bits=[1, 2]"])
    assert len(str(info.value)) <= 300


# --------------------------------------------------------------------------- messages
def test_an_unknown_key_gets_the_nearest_key_of_its_section() -> None:
    with pytest.raises(ConfigError) as info:
        load_config(PAPER, ["mission.duraton_s=50"])
    assert str(info.value) == "mission.duraton_s: unknown key; did you mean duration_s?"
    with pytest.raises(
        ConfigError, match=r"^battery\.k_per_second: unknown key; did you mean k_per_s\?$"
    ):
        load_config(PAPER, ["battery.kind=kibam", "battery.k_per_second=1e-5"])
    with pytest.raises(
        ConfigError, match=r"^link\.fading\.kfactor: unknown key; did you mean k_factor\?$"
    ):
        load_config(PAPER, ["link.fading.kfactor=3"])
    with pytest.raises(ConfigError, match=r"^missoin: unknown key; did you mean mission\?$"):
        load_config(PAPER, ["missoin.duration_s=50"])
    with pytest.raises(ConfigError, match=r"^uav\.wings: unknown key$"):  # nothing near
        load_config(PAPER, ["uav.wings=2"])


def test_an_error_in_a_file_names_the_file_and_the_line(tmp_path) -> None:
    text = PAPER.read_text()
    bad = tmp_path / "typo.yaml"
    bad.write_text(text.replace("  duration_s:", "  duraton_s:", 1))
    line = next(i for i, s in enumerate(bad.read_text().splitlines(), 1) if "duraton_s" in s)
    with pytest.raises(ConfigError) as info:
        load_config(bad)
    assert str(info.value) == (
        f"{bad}: line {line}: mission.duraton_s: unknown key; did you mean duration_s?"
    )
    bad.write_text(text.replace("altitude_m: 100.0", "altitude_m: -100.0", 1))
    line = next(i for i, s in enumerate(bad.read_text().splitlines(), 1) if "altitude_m" in s)
    with pytest.raises(
        ConfigError, match=rf"^{re.escape(str(bad))}: line {line}: uav\.altitude_m: "
    ):
        load_config(bad)
    # overridden by --set: no longer the file's value, so no line
    with pytest.raises(ConfigError, match=r"^uav\.altitude_m: "):
        load_config(PAPER, ["uav.altitude_m=-1"])


def test_out_of_reach_gives_the_distances_and_the_least_mission_time() -> None:
    with pytest.raises(ConfigError) as info:
        load_config(PAPER, ["mission.duration_s=5"])
    msg = str(info.value)
    assert msg.startswith("uav.end_m is out of reach: |end_m - start_m| is 1600 m against 225 m")
    assert msg.endswith("mission.duration_s: 32.5 (s) would do") and "\n" not in msg
    assert load_config(PAPER, ["mission.duration_s=32.5"]).mission.slots == 65
    with pytest.raises(ConfigError, match="out of reach"):
        load_config(PAPER, ["mission.duration_s=32"])


def test_a_yaml_set_is_refused_where_order_matters(tmp_path) -> None:
    """`!!set` has no order (Python's follows string hashing): refused with one line."""
    bad = tmp_path / "set.yaml"
    text = PAPER.read_text().replace(
        "schemes: [optimized, straight, static]", "schemes: !!set {static, optimized}"
    )
    assert "!!set" in text
    bad.write_text(text)
    with pytest.raises(ConfigError) as info:
        load_config(bad)
    assert str(info.value).endswith(
        "planner.schemes: must be a list, not a set: a set has no order "
        "(got !!set {optimized, static})"
    )
    with pytest.raises(ConfigError, match=r"^sensors\.data_bits: must be a list, not a set"):
        load_config(PAPER, ["sensors.data_bits=!!set {1.0e6, 2.0e6, 3.0e6, 4.0e6}"])
    with pytest.raises(ConfigError, match=r"^planner\.schemes must be a list in table order"):
        load_config(PAPER, ["planner.schemes=optimized"])


# --------------------------------------------------------------------------- structure
def _modules() -> dict[str, Path]:
    return {
        ".".join(p.relative_to(ROOT).with_suffix("").parts).removesuffix(".__init__"): p
        for p in (ROOT / "wsnsim").rglob("*.py")
    }


def _runtime_imports(path: Path) -> set[str]:
    """The wsnsim modules a file imports when run, at module level or inside functions
    (imports under `if TYPE_CHECKING:` never run)."""
    found: set[str] = set()

    def visit(node: ast.AST) -> None:
        if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test):
            for child in node.orelse:
                visit(child)
            return
        if isinstance(node, ast.Import):
            found.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module:
            found.add(node.module)
            found.update(f"{node.module}.{a.name}" for a in node.names)
        for child in ast.iter_child_nodes(node):
            visit(child)

    visit(ast.parse(path.read_text()))
    return {m for m in found if m.startswith("wsnsim")}


def test_the_config_is_in_no_import_circle() -> None:
    """Nothing the config imports (however late) imports the config back."""
    modules = _modules()
    unit = lambda m: "wsnsim.config" if m.startswith("wsnsim.config") else m  # noqa: E731
    graph: dict[str, set[str]] = {}
    for name, path in modules.items():
        graph.setdefault(unit(name), set()).update(
            unit(m) for m in _runtime_imports(path) if m in modules and unit(m) != unit(name)
        )
    reached, todo = set(), list(graph["wsnsim.config"])
    while todo:
        m = todo.pop()
        if m not in reached:
            reached.add(m)
            todo.extend(graph.get(m, ()))
    assert "wsnsim.config" not in reached, sorted(m for m in reached if "wsnsim.config" in graph[m])
    assert {"wsnsim.channel", "wsnsim.energy.radios", "wsnsim.targets"} <= reached  # the checks


def test_config_modules_and_functions_are_small() -> None:
    for path in (ROOT / "wsnsim" / "config").glob("*.py"):
        tree = ast.parse(path.read_text())
        assert len(path.read_text().splitlines()) <= 600, path.name
        for node in ast.walk(tree):
            if isinstance(node, ast.FunctionDef):
                assert node.end_lineno - node.lineno < 80, (path.name, node.name)


def test_importing_the_config_loads_no_numerics() -> None:
    heavy = "{'numpy', 'pandas', 'cvxpy', 'scipy'}"
    code = f"import sys, wsnsim.config; print(*sorted({heavy} & set(sys.modules)))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == ""


def test_defaults_are_written_once() -> None:
    from wsnsim import defaults
    from wsnsim.config import BatteryKiBaM, BatteryPeukert, Propulsion
    from wsnsim.energy import KiBaM, PeukertBattery, RotaryWing

    assert Propulsion().model_dump() == dict(defaults.ROTARY_WING)
    assert RotaryWing() == RotaryWing(**defaults.ROTARY_WING)
    assert (BatteryPeukert().exponent, PeukertBattery().exponent) == (
        defaults.PEUKERT_EXPONENT,
    ) * 2
    assert BatteryKiBaM().c == KiBaM().c == defaults.KIBAM_C
    for name in ("config/sections.py", "config/simulation.py", "energy/propulsion.py"):
        text = (ROOT / "wsnsim" / name).read_text()
        for value in ("18720", "0.012", "4.03", "0.625", "4.5e-5", "0.006"):
            assert value not in text, (name, value)


# --------------------------------------------------------------------------- reference
def _fields(model, prefix=""):
    from wsnsim.config.errors import _models_in

    for name, f in model.model_fields.items():
        yield prefix + name, f
        for m in _models_in(f.annotation):
            yield from _fields(m, f"{prefix}{name}.")


def test_every_key_is_described() -> None:
    from wsnsim.config import Config

    keys = dict(_fields(Config))
    assert len(keys) > 100
    missing = [k for k, f in keys.items() if not f.description]
    assert not missing, f"give these fields a Field(description=...): {missing}"


def test_docs_config_md_is_generated_from_the_models() -> None:
    from wsnsim.config.reference import config_reference

    text = (ROOT / "docs" / "config.md").read_text()
    assert text == config_reference(), (
        "docs/config.md is out of date: run `python -m wsnsim.config docs/config.md`"
    )
    assert "| `uav.altitude_m` | number | `100.0` | m | ≥ 1, ≤ 100000 |" in text
    assert "`battery.k_per_s` | number | `4.5e-05` | 1/s | ≥ 0 |" in text


def test_reference_units_and_allowed_values() -> None:
    from wsnsim.config.reference import allowed, type_name, unit

    assert [unit(k) for k in ("max_accel_mps2", "noise_dbm", "ref_gain_db", "k_factor")] == [
        "m/s²", "dBm", "dB", ""]  # fmt: skip
    assert type_name(tuple[float, float] | None) == "[number, number] or null"
    assert allowed(Literal["a", "b"] | None) == "`a`, `b`, or null"


# --------------------------------------------------------------------------- dump, --seed
_SHIPPED = sorted((ROOT / "configs").glob("*.yaml"))
_OVERRIDES = st.lists(
    st.one_of(
        st.integers(0, 2**40).map(lambda s: f"seed={s}"),
        st.sampled_from([40.0, 50.0, 100.0]).map(lambda t: f"mission.duration_s={t}"),
        st.floats(1e5, 3e7).map(lambda b: f"sensors.data_bits={b!r}"),
        st.floats(1e-3, 0.3).map(lambda e: f"link.outage_target={e!r}"),
        st.sampled_from(["{model: rayleigh}", "{model: nakagami, m: 2.5}", "{model: none}"]).map(
            lambda f: f"link.fading={f}"
        ),
        st.sampled_from(["{kind: kibam, c: 0.5}", "{kind: peukert, capacity_j: 50}"]).map(
            lambda b: f"battery={b}"
        ),
        st.sampled_from(["[straight, static]", "[optimized]"]).map(
            lambda s: f"planner.schemes={s}"
        ),
        st.just("sensors.random={count: 5, side_m: 800.0}"),
        st.just(
            "sweep.axes={sensors.data_bits: [1.0e6, 2.0e6], "
            "link.outage_target: {start: 0.01, stop: 0.1, num: 3, log: true}}"
        ),
        st.just("radio={profile: custom, sleep_power_w: 1.0e-6}"),
    ),
    max_size=4,
)


@settings(
    max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(path=st.sampled_from(_SHIPPED), overrides=_OVERRIDES)
def test_the_printed_config_loads_back_to_the_same_config(tmp_path, path, overrides) -> None:
    from wsnsim.config import dump_yaml

    try:
        config = load_config(path, overrides)
    except ConfigError:
        assume(False)  # e.g. a duration out of reach of a shipped layout
    dumped = tmp_path / "dumped.yaml"
    dumped.write_text(dump_yaml(config))
    assert load_config(dumped) == config
    assert dump_yaml(load_config(dumped)) == dump_yaml(config)


def test_config_command_prints_the_resolved_config(capsys) -> None:
    from wsnsim.cli import main

    assert main(["config", str(PAPER), "--set", "mission.duration_s=50", "--seed", "7"]) == 0
    out = capsys.readouterr().out
    assert "seed: 7\n" in out and "  duration_s: 50.0\n" in out and "  slot_s: 0.5\n" in out
    assert main(["config", str(PAPER), "--set", "mission.duraton_s=50"]) == 2
    assert capsys.readouterr().err.strip() == (
        "wsnsim: error: mission.duraton_s: unknown key; did you mean duration_s?"
    )
    assert main(["config", str(PAPER), "--seed", "-1"]) == 2
    assert capsys.readouterr().err.startswith("wsnsim: error: seed: ")


@pytest.mark.parametrize("command", ["plan", "simulate", "run", "sweep", "config"])
def test_every_command_takes_a_seed(command) -> None:
    from wsnsim.cli import _config, build_parser

    out = [] if command == "config" else ["--out", "x"]
    args = build_parser().parse_args([command, str(PAPER), *out, "--set", "seed=3", "--seed", "9"])
    assert _config(args).seed == 9  # --seed wins over --set seed
    args = build_parser().parse_args([command, str(PAPER), *out])
    assert _config(args).seed == load_config(PAPER).seed
