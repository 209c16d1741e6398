"""simulation.trace: trace.parquet sums to rounds.parquet bit for bit, costs nothing when off."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

from wsnsim import simulation
from wsnsim.cli import main
from wsnsim.config import ConfigError, load_config
from wsnsim.pipeline import make_plans, run
from wsnsim.sim import trace as trace_module
from wsnsim.sim.radio_states import STATES
from wsnsim.sim.trace import MAX_TRACE_ROWS, TRACE_FIELDS
from wsnsim.simulation import build_world

PAPER = "configs/paper.yaml"
LIFETIME = "configs/lifetime.yaml"
# Poisson traffic below the plan's load (backlog mode: bursts end as the buffer empties),
# small unequal batteries: every node dies within a few missions, some inside a burst
DYING = [
    "traffic={model: poisson, rate_hz: 0.3, packet_bits: 8000.0}",
    "battery.capacity_j=[23.0, 17.3, 31.0, 12.9]",
    "simulation.missions=12",
    "simulation.until=all_dead",
]


def _run(path: str, overrides: list[str]):
    config = load_config(path, overrides)
    return run(config, make_plans(config))[0]


@pytest.fixture(scope="module")
def paper():
    return _run(PAPER, ["simulation.trace=true"])


@pytest.fixture(scope="module")
def dying():
    return _run(LIFETIME, [*DYING, "simulation.trace=true"])


def _in_simulator_order(rows: pd.DataFrame) -> dict[str, float]:
    """One node's rows of one round summed as the node's tallies are: each sleep row added,
    each burst's rows (those between two sleep rows) summed per state, then added."""
    total = dict.fromkeys([*STATES, "bits"], 0.0)
    burst = dict.fromkeys(STATES, 0.0)

    def close() -> None:
        for s in STATES:
            total[s] += burst[s]
            burst[s] = 0.0

    columns = (rows["state"], rows["energy_j"], rows["bits_delivered"])
    for state, energy, bits in zip(*columns, strict=True):
        if state == "sleep":
            close()
            total["sleep"] += energy
        else:
            burst[state] += energy
        total["bits"] += bits
    close()
    return total


def _check_sums(result) -> None:
    trace, rounds = result.trace, result.rounds
    assert list(trace.columns[:4]) == ["scheme", "round", "node", "uav"]
    by_key = dict(list(trace.groupby(["scheme", "round", "node"], sort=False)))
    for row in rounds.itertuples():
        rows = by_key.get((row.scheme, row.round, row.node))
        if rows is None:  # dead before the round: the node books nothing
            assert not row.alive and row.energy_j == 0.0
            continue
        total = _in_simulator_order(rows)
        for s in STATES:
            assert total[s] == getattr(row, f"energy_{s}_j"), (row.scheme, row.round, row.node, s)
            assert math.fsum(rows.loc[rows["state"] == s, "energy_j"]) == pytest.approx(
                getattr(row, f"energy_{s}_j"), rel=1e-14, abs=1e-300
            )
        assert total["bits"] == row.bits_delivered
        assert rows["battery_j"].iloc[-1] == row.battery_j  # where the round ends


def _check_battery(result) -> None:
    """Monotone, intervals back to back, and ending where the rounds table ends."""
    last = result.rounds.groupby(["scheme", "node"])["battery_j"].last()
    ends = result.trace.groupby(["scheme", "node"])["battery_j"].last()
    pd.testing.assert_series_equal(ends, last)
    for _, rows in result.trace.groupby(["scheme", "node"], sort=False):
        assert (np.diff(rows["battery_j"].to_numpy()) <= 0.0).all()
        assert (np.diff(rows["time_s"].to_numpy()) >= 0.0).all()
        np.testing.assert_allclose(
            rows["time_s"].iloc[1:], (rows["time_s"] + rows["duration_s"]).iloc[:-1], atol=1e-9
        )


def test_paper_trace_sums_to_the_rounds_table_bit_for_bit(paper):
    _check_sums(paper)
    assert set(paper.trace["state"]) == {"sleep", "tx", "idle"}  # the paper radio: no wake-up
    asleep = paper.trace["state"] == "sleep"
    assert (paper.trace["uav"][asleep] == -1).all() and (paper.trace["uav"][~asleep] == 0).all()


def test_two_uav_trace_names_the_uav_each_burst_sends_to():
    """Paper layout, T = 40 s, two UAVs: the design gives nodes 0 and 2 to one UAV and 1
    and 3 to the other (tests/unit/test_multi_config.py); the trace's bursts say so, and
    the sums still equal the rounds table."""
    two = [
        "uav.count=2",
        "uav.start_m=[[-800, 100], [-800, -100]]",
        "uav.end_m=[[800, 100], [800, -100]]",
        "mission.duration_s=40",
        "simulation.missions=2",
        "planner.schemes=[optimized]",
        "simulation.trace=true",
    ]
    result = _run(PAPER, two)
    _check_sums(result)
    bursts = result.trace[result.trace["state"] != "sleep"]
    by_node = bursts.groupby("node")["uav"].agg(lambda u: set(u))
    assert all(len(u) == 1 for u in by_node)  # each node sends to one UAV
    first = {int(n): next(iter(u)) for n, u in by_node.items()}
    assert first[0] == first[2] != first[1] == first[3]


def test_paper_battery_is_monotone_and_ends_as_the_rounds_table(paper):
    _check_battery(paper)
    assert (paper.trace.groupby(["scheme", "node"])["battery_j"].last() < 1e-9).all()


def test_dying_poisson_trace_sums_to_the_rounds_table_bit_for_bit(dying):
    assert dying.lifetime["lnd_round"].notna().all()  # every node died
    assert set(dying.trace["state"]) == set(STATES)
    _check_sums(dying)
    _check_battery(dying)
    # KiBaM: a node dies with its available well empty, charge left in the bound one
    assert (dying.trace.groupby(["scheme", "node"])["battery_j"].last() > 0).all()


def test_a_death_inside_a_burst_ends_the_burst_there(dying):
    trace, nodes = dying.trace, dying.nodes
    awake = trace[trace["state"] != "sleep"]
    ends = awake["time_s"] + awake["duration_s"]
    cut = [
        (s, k)
        for s, k, t in zip(nodes["scheme"], nodes["node"], nodes["death_s"], strict=True)
        if np.isclose(ends[(awake["scheme"] == s) & (awake["node"] == k)], t, atol=1e-9).any()
        and trace[(trace["scheme"] == s) & (trace["node"] == k)]["state"].iloc[-1] != "sleep"
    ]
    assert cut, "no node died inside a burst: the scenario no longer tests it"


def test_trace_off_writes_no_file_and_changes_no_table(paper, tmp_path):
    off = _run(PAPER, [])
    assert off.trace is None
    for name in ("rounds", "lifetime", "summary", "delay", "nodes"):
        pd.testing.assert_frame_equal(getattr(off, name), getattr(paper, name))
    out = tmp_path / "off"
    assert main(["run", PAPER, "--set", "simulation.missions=2", "--out", str(out), "-q"]) == 0
    assert not (out / "trace.parquet").exists()


def test_trace_parquet_is_written_and_listed(tmp_path):
    out = tmp_path / "on"
    argv = ["run", PAPER, "--set", "simulation.missions=2", "--set", "simulation.trace=true"]
    assert main([*argv, "--out", str(out), "-q"]) == 0
    trace = pd.read_parquet(out / "trace.parquet")
    assert list(trace.columns) == ["scheme", "round", "node", "uav", *_ordered()]
    assert set(trace["round"]) == {1, 2}
    assert "trace.parquet" in (out / "manifest.json").read_text()


def _ordered() -> list[str]:
    from wsnsim.results import TABLES

    names = TABLES["trace"].names()[4:]
    assert set(names) == set(TRACE_FIELDS) - {"round", "node", "uav"}
    return names


def test_the_adaptive_closed_loop_is_traced():
    result = _run(
        "configs/lifetime_adaptive.yaml", ["simulation.missions=3", "simulation.trace=true"]
    )
    assert "adaptive" in set(result.trace["scheme"])
    _check_sums(result)


@pytest.mark.parametrize("value", ["maybe", "[true]", "2"])
def test_a_bad_value_exits_2_with_one_line(value, tmp_path, capsys):
    code = main(["run", PAPER, "--set", f"simulation.trace={value}", "--out", str(tmp_path / "x")])
    err = capsys.readouterr().err.strip()
    assert code == 2
    assert "simulation.trace" in err and len(err.splitlines()) == 1


def test_a_trace_too_large_is_refused_up_front(tmp_path, capsys):
    # the paper run to every node's death is 10,384 rows; 1e6 missions of it are not
    config = load_config(PAPER, ["simulation.trace=true"])
    plans = make_plans(config)
    world = build_world(config)
    from wsnsim.sim.trace import estimate_rows

    assert estimate_rows(world, plans) == pytest.approx(10_384, rel=0.02)
    long = [
        "simulation.missions=1000000",
        "simulation.until=null",
        "battery.capacity_j=1e9",
        "simulation.trace=true",
    ]
    with pytest.raises(ConfigError, match=r"simulation.trace: .* more than 2,000,000"):
        run(load_config(PAPER, long), plans)
    assert MAX_TRACE_ROWS == 2_000_000


def test_a_trace_too_large_is_refused_on_the_command_line(tmp_path, capsys):
    argv = ["run", PAPER, "--set", "simulation.trace=true", "--set", "battery.capacity_j=1e9"]
    argv += ["--set", "simulation.missions=1000000", "--set", "simulation.until=null"]
    assert main([*argv, "--out", str(tmp_path / "x"), "-q"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("wsnsim: error: simulation.trace:") and len(err.splitlines()) == 1
    assert not (tmp_path / "x").exists()


def test_a_trace_the_estimate_missed_stops_the_run(monkeypatch):
    monkeypatch.setattr(trace_module, "MAX_TRACE_ROWS", 30)
    monkeypatch.setattr(simulation, "estimate_rows", lambda world, plans: 0.0)
    with pytest.raises(ConfigError, match=r"the run has reached 3\d rows, more than 30"):
        _run(PAPER, ["simulation.missions=3", "simulation.until=null", "simulation.trace=true"])
