"""Property: a random config, valid or not, gives results or an exit-2 one-liner, never a
traceback. Plan-only, tiny missions, baseline schemes, few examples (cheap on CI)."""

from __future__ import annotations

import math

import pandas as pd
import yaml
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

from tests.conftest import PAPER
from wsnsim.cli import main

_numbers = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.floats(min_value=1e-3, max_value=1e4),
    st.integers(min_value=-(2**70), max_value=2**70),
    st.booleans(),
    st.none(),
    st.text(max_size=8),
    st.lists(st.floats(min_value=-1e3, max_value=1e3), max_size=5),
)


def _yaml(value: object) -> str:
    """The value as one --set YAML flow string."""
    return (
        yaml.safe_dump(value, default_flow_style=True, width=math.inf)
        .strip()
        .removesuffix("...")
        .strip()
    )


KEYS = {
    "uav.altitude_m": st.one_of(_numbers, st.floats(min_value=10, max_value=500)),
    "uav.max_speed_mps": st.one_of(_numbers, st.floats(min_value=20, max_value=100)),
    "uav.start_m": st.one_of(
        _numbers, st.tuples(st.floats(-900, 900), st.floats(-900, 900)).map(list)
    ),
    "mission.duration_s": st.one_of(st.sampled_from([40.0, 60.0, 100.0, 5e6, -1.0]), _numbers),
    "mission.slot_s": st.sampled_from([0.5, 1.0, 2.0, 0.3, 0.0, -1.0, float("nan"), True]),
    "mission.blocks_per_slot": st.one_of(st.integers(-3, 200), st.just(10**12), _numbers),
    "sensors.data_bits": st.one_of(_numbers, st.floats(min_value=1e5, max_value=3e7)),
    "sensors.tx_power_w": st.one_of(_numbers, st.floats(min_value=1e-3, max_value=1.0)),
    "sensors.random": st.fixed_dictionaries(
        {"count": st.one_of(st.integers(-1, 6), _numbers)},
        optional={"side_m": _numbers, "seed": st.integers(-5, 2**40)},
    ),
    "link.outage_target": st.one_of(_numbers, st.floats(min_value=1e-3, max_value=0.3)),
    "link.ref_gain_db": st.one_of(_numbers, st.floats(min_value=-80, max_value=-40)),
    "link.fading": st.one_of(
        st.sampled_from(["rayleigh", "model:rayleigh", "none", "weibull"]),
        st.fixed_dictionaries({"model": st.sampled_from(["rician", "rayleigh", "none", "x", 1])}),
        st.fixed_dictionaries({"model": st.just("rician"), "k_factor": _numbers}),
        st.fixed_dictionaries({"model": st.just("nakagami"), "m": _numbers}),
    ),
    "battery": st.one_of(
        st.sampled_from(["peukert", "kind:kibam"]),
        st.fixed_dictionaries(
            {"kind": st.sampled_from(["linear", "peukert", "kibam", "lead"])},
            optional={"capacity_j": _numbers},
        ),
    ),
    "seed": st.one_of(st.integers(-(2**65), 2**65), _numbers),
    "simulation.period_s": _numbers,
    "uav.wings": st.integers(),
}

VALID = {  # values a user would try, all within the limits (mission of 40 s)
    "uav.altitude_m": st.floats(min_value=50, max_value=300),
    "uav.max_speed_mps": st.floats(min_value=45, max_value=80),
    "sensors.data_bits": st.floats(min_value=1e5, max_value=2e7),
    "sensors.tx_power_w": st.floats(min_value=0.01, max_value=0.5),
    "sensors.random": st.fixed_dictionaries(
        {"count": st.integers(1, 6), "side_m": st.floats(500, 2000), "seed": st.integers(0, 99)}
    ),
    "link.outage_target": st.floats(min_value=1e-3, max_value=0.2),
    "link.ref_gain_db": st.floats(min_value=-70, max_value=-50),
    "link.fading": st.sampled_from(
        [
            {"model": "rayleigh"},
            {"model": "none"},
            {"model": "rician", "k_factor": 3.0},
            {"model": "nakagami", "m": 2.0},
        ]
    ),
    "battery": st.fixed_dictionaries(
        {"kind": st.sampled_from(["linear", "peukert", "kibam"]), "capacity_j": st.floats(1, 1e4)}
    ),
    "seed": st.integers(0, 2**32),
    "mission.slot_s": st.sampled_from([0.5, 1.0, 2.0]),
}


def _overrides(table: dict) -> st.SearchStrategy[dict]:
    keys = st.dictionaries(st.sampled_from(sorted(table)), st.none(), max_size=4)
    return keys.flatmap(lambda ks: st.fixed_dictionaries({k: table[k] for k in ks}))


# half the examples from values a user would try (mostly results), half hostile
overrides = st.one_of(_overrides(VALID), _overrides(KEYS))
raw_sets = st.one_of(st.just([]), st.lists(st.text(max_size=30), max_size=2))  # any --set


@settings(
    max_examples=30,
    deadline=None,
    derandomize=True,
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
)
@given(values=overrides, raw=raw_sets)
def test_random_config_gives_results_or_a_one_line_error(values, raw, tmp_path_factory, capsys):
    out = tmp_path_factory.mktemp("rand") / "out"
    sets = ["planner.schemes=[straight, static]", "mission.duration_s=40"]
    sets += [f"{k}={_yaml(v)}" for k, v in values.items()] + raw
    argv = ["plan", str(PAPER), "--out", str(out), "-q"]
    for s in sets:
        argv += ["--set", s]
    capsys.readouterr()
    code = main(argv)  # any exception other than SystemExit fails the test: a traceback
    event(f"exit {code}")
    err = capsys.readouterr().err
    if code in (0, 3):  # 3: planned, but no scheme feasible (plan_summary.csv says why)
        assert (out / "plan_summary.csv").is_file() and (out / "manifest.json").is_file()
        assert (code == 3) == (not pd.read_csv(out / "plan_summary.csv")["feasible"].any())
    else:
        assert code == 2, err
        assert err.startswith("wsnsim: error: ") and err.count("\n") == 1, err
        assert len(err) < 400 and not out.exists()


@settings(
    max_examples=60,
    deadline=None,
    derandomize=True,
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
)
@given(values=overrides, raw=raw_sets, seed=st.one_of(st.none(), st.integers(-5, 2**70)))
def test_random_config_prints_back_or_gives_a_one_line_error(
    values, raw, seed, tmp_path_factory, capsys
):
    """`wsnsim config` on the same random configs, written into the file (so an error names
    its line) or given as --set: YAML that loads back to the same config, or exit 2."""
    from wsnsim.config import load_config, read_yaml

    data = read_yaml(PAPER)
    for key, value in values.items():
        section, _, leaf = key.rpartition(".")
        (data.setdefault(section, {}) if section else data)[leaf or key] = value
    if "sensors.random" in values:
        data["sensors"].pop("positions_m")
    path = tmp_path_factory.mktemp("cfg") / "random.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    argv = ["config", str(path), *(a for s in raw for a in ("--set", s))]
    argv += [] if seed is None else ["--seed", str(seed)]
    capsys.readouterr()
    code = main(argv)
    captured = capsys.readouterr()
    event(f"exit {code}")
    if code == 0:
        back = path.with_name("back.yaml")
        back.write_text(captured.out)
        assert load_config(back) == load_config(
            path, [*raw, *([] if seed is None else [f"seed={seed}"])]
        )
    else:
        err = captured.err
        assert code == 2, err
        assert err.startswith("wsnsim: error: ") and err.count("\n") == 1 and len(err) < 400, err
