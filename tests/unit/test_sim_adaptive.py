"""The closed loop: the simulator reports the state and takes a new plan in;
the adaptive controller replans by its rule, takes dead nodes out, is deterministic."""

from __future__ import annotations

import dataclasses
from functools import partial

import numpy as np
import pandas as pd
import pytest

from tests.conftest import PAPER_DEFAULTS
from wsnsim.adaptive import (
    AdaptiveLoop,
    drifted,
    fixed_energy_j,
    mission_drain_j,
    replan,
    simulate_closed_loop,
    tx_draw_ratio,
)
from wsnsim.config import load_config
from wsnsim.planning import plan_scheme
from wsnsim.scenario import build
from wsnsim.sim import NetworkReport
from wsnsim.simulation import build_world, simulate

PAPER = str(PAPER_DEFAULTS)  # the paper scenario, simulator sections at their defaults
FAST = partial(replan, scheme="static")  # the loop's machinery with a quick LP design


def _report(config, mission=1, alive=(True, True, True, True), energy=None, backlog=None):
    k = config.sensors.count
    cap = config.battery.per_node("capacity_j", k)
    return NetworkReport(
        mission=mission,
        energy_j=cap.copy() if energy is None else np.asarray(energy, float),
        backlog_bits=np.full(k, 1.0e7) if backlog is None else np.asarray(backlog, float),
        alive=np.asarray(alive),
    )


def test_controller_plan_is_flown_from_its_mission():
    config = load_config(PAPER, ["simulation.missions=4", "simulation.transmit=schedule"])
    sc = build(config)
    static, straight = plan_scheme(sc, "static"), plan_scheme(sc, "straight")
    seen = []

    def swap(report):
        seen.append(report)
        return straight if report.mission == 2 else None

    rounds = simulate(config, [static], controllers={"static": swap}).rounds
    per = rounds.pivot(index="round", columns="node", values="blocks_scheduled").to_numpy()
    np.testing.assert_array_equal(per[:2], np.tile(static.blocks.sum(axis=1), (2, 1)))
    np.testing.assert_array_equal(per[2:], np.tile(straight.blocks.sum(axis=1), (2, 1)))
    tx = rounds.pivot(index="round", columns="node", values="energy_tx_j").to_numpy()
    np.testing.assert_allclose(tx[2:], np.tile(straight.node_energy_j(), (2, 1)), rtol=1e-12)
    assert [r.mission for r in seen] == [0, 1, 2, 3]
    np.testing.assert_array_equal(seen[0].backlog_bits, 1.0e7)  # the data handed over
    np.testing.assert_allclose(seen[0].energy_j, config.battery.capacity_j)
    assert seen[1].energy_j[0] < seen[0].energy_j[0]  # the fuel gauge follows the drain


def test_a_dead_node_gets_no_blocks_and_the_targets_are_the_backlogs():
    config = load_config(PAPER)
    backlog = [2.0e7, 1.0e6, 5.0e6, 1.2e7]
    plan = FAST(config, _report(config, alive=(True, False, True, True), backlog=backlog))
    assert plan.feasible and plan.scheme == "adaptive"
    assert plan.blocks.shape == (4, build(config).slots)
    assert plan.blocks[1].sum() == 0 and (plan.blocks[[0, 2, 3]].sum(axis=1) > 0).all()
    bits = plan.node_bits()
    assert bits[0] >= 2.0e7 and bits[2] >= 1.0e7 and bits[3] >= 1.2e7  # >= one period's S_k
    assert bits[0] < 2.1e7


@pytest.mark.slow
def test_replanning_an_unchanged_state_returns_the_same_plan():
    config = load_config(PAPER, ["battery.capacity_j=[10.0, 20.0, 20.0, 20.0]"])
    first = plan_scheme(build(config), "adaptive")
    again = replan(config, _report(config))  # full batteries, one period's data, all alive
    np.testing.assert_array_equal(again.blocks, first.blocks)
    np.testing.assert_allclose(again.trajectory_m, first.trajectory_m)
    assert again.theta_block_j == first.theta_block_j


def test_rule_triggers():
    config = load_config(
        PAPER, ["simulation.replan={every_missions: 3, on_death: true, on_drift: 0.2}"]
    )
    loop = AdaptiveLoop(config, plan_scheme(build(config), "static"), planner=FAST)
    cap = config.battery.capacity_j
    assert loop(_report(config, 0)) is None  # the first mission flies the initial design
    assert loop(_report(config, 1, energy=[cap * 0.9] * 4)) is None
    assert loop(_report(config, 2, energy=[cap * 0.5, cap * 0.9, cap * 0.9, cap * 0.9])) is not None
    assert loop.rows[-1]["trigger"] == "drift" and loop.rows[-1]["round"] == 3
    assert loop(_report(config, 3, alive=(True, False, True, True))) is not None
    assert loop.rows[-1]["trigger"] == "death"
    assert loop(_report(config, 4, alive=(True, False, True, True))) is None
    assert loop(_report(config, 6, alive=(True, False, True, True))) is not None
    assert loop.rows[-1]["trigger"] == "every_missions"
    assert [first for first, _ in loop.flown] == [1, 3, 4, 7]
    assert loop.flown[2][1].blocks[1].sum() == 0


def _closed_loop(config):
    sc = build(config)
    plans = [plan_scheme(sc, "static"), plan_scheme(sc, "straight")]
    plans[0] = plans[0].__class__(**{**plans[0].__dict__, "scheme": "adaptive"})
    loops = {"adaptive": AdaptiveLoop(config, plans[0], planner=FAST)}
    result = simulate(config, plans, controllers=dict(loops))
    return result, loops


def test_an_adaptive_plan_without_its_controller_is_refused():
    config = load_config(PAPER, ["simulation.missions=1"])
    plan = dataclasses.replace(plan_scheme(build(config), "static"), scheme="adaptive")
    with pytest.raises(ValueError, match=r"closed loop \(wsnsim\.adaptive\.simulate_closed_loop\)"):
        simulate(config, [plan])
    result, _ = simulate_closed_loop(config, [plan])  # under its loop it flies
    assert result.summary["feasible"].all()


def test_closed_loop_is_deterministic_and_drops_the_dead():
    config = load_config(
        PAPER,
        [
            "battery.capacity_j=[1.0, 3.0, 3.0, 3.0]",
            "simulation.missions=null",
            "simulation.until=all_dead",
            "simulation.replan={every_missions: 2, on_death: true, on_drift: null}",
        ],
    )
    (a, la), (b, lb) = _closed_loop(config), _closed_loop(config)
    for name in ("rounds", "lifetime", "summary", "delay"):
        pd.testing.assert_frame_equal(getattr(a, name), getattr(b, name), check_exact=True)
    drop = ["solve_s"]
    ra = pd.DataFrame(la["adaptive"].rows).drop(columns=drop)
    pd.testing.assert_frame_equal(ra, pd.DataFrame(lb["adaptive"].rows).drop(columns=drop))
    assert (ra["trigger"] == "death").any() and (ra["trigger"] == "every_missions").any()
    # after the replan that follows a death, the dead node is scheduled nothing
    r = a.rounds[a.rounds["scheme"] == "adaptive"]
    death = ra[ra["trigger"] == "death"].iloc[0]
    dead = r[(r["round"] == death["round"] - 1) & ~r["alive"]]["node"]
    later = r[(r["round"] >= death["round"]) & r["node"].isin(dead)]
    assert len(dead) and (later["blocks_scheduled"] == 0).all()


def test_simulate_closed_loop_without_adaptive_is_open_loop():
    config = load_config(PAPER, ["simulation.missions=2"])
    plans = [plan_scheme(build(config), "static")]
    closed, loops = simulate_closed_loop(config, plans)
    open_ = simulate(config, plans)
    assert loops == {} and closed.replans.empty
    pd.testing.assert_frame_equal(closed.rounds, open_.rounds)


def test_lifetime_adaptive_config():
    config = load_config("configs/lifetime_adaptive.yaml")
    assert "adaptive" in config.planner.schemes and "optimized" in config.planner.schemes
    cap = config.battery.per_node("capacity_j", config.sensors.count)
    np.testing.assert_allclose(cap / cap.max(), [0.5, 1, 1, 1])
    assert config.mission.duration_s == 50.0 and config.radio.profile == "paper"


def test_the_adaptive_design_gives_a_dead_node_no_blocks():
    config = load_config(PAPER, ["mission.duration_s=50.0"])
    plan = replan(config, _report(config, alive=(True, True, False, True)))
    assert plan.feasible and plan.scheme == "adaptive"
    assert plan.blocks[2].sum() == 0 and plan.x[2].sum() == 0 and plan.node_energy_j()[2] == 0
    s = build(config)
    assert (plan.blocks.sum(axis=1)[[0, 1, 3]] > 0).all()
    # the three live nodes still get their data, and the UAV no longer detours to the dead one
    assert (plan.node_bits()[[0, 1, 3]] >= config.sensors.data_bits).all()
    dead_at = config.sensor_positions_m()[2]
    full = plan_scheme(s, "adaptive")
    gap = np.linalg.norm(plan.trajectory_m - dead_at, axis=1).min()
    assert gap > np.linalg.norm(full.trajectory_m - dead_at, axis=1).min() + 50.0


def test_adaptive_on_equal_reported_batteries_is_the_papers_design():
    """B_k all equal: the lifetime objective is the paper's min max_k E_k (w = 1)."""
    config = load_config(PAPER, ["mission.duration_s=50.0"])
    s = build(config)
    paper = plan_scheme(s, "optimized", objective="energy")
    equal = replan(config, _report(config, energy=[7.5] * 4))
    np.testing.assert_array_equal(equal.blocks, paper.blocks)
    np.testing.assert_allclose(equal.trajectory_m, paper.trajectory_m, atol=1e-9)
    assert equal.theta_j == pytest.approx(paper.theta_j, rel=1e-7)  # LP solver tolerance


def test_closed_loop_with_real_replans_is_deterministic():
    """Same seed, same tables bit for bit, with several replans of the adaptive design."""
    config = load_config(
        PAPER,
        [
            "mission.duration_s=50.0",
            "battery.capacity_j=[1.0, 2.0, 2.0, 2.0]",
            "traffic={model: poisson, rate_hz: 0.003, packet_bits: 8000.0}",
            "simulation.missions=6",
            "simulation.replan={every_missions: 2, on_death: true, on_drift: null}",
        ],
    )
    sc = build(config)
    plans = [plan_scheme(sc, "adaptive"), plan_scheme(sc, "static")]
    (a, la), (b, lb) = simulate_closed_loop(config, plans), simulate_closed_loop(config, plans)
    assert len(a.replans) >= 2 and len(la["adaptive"].flown) >= 3
    for name in ("rounds", "lifetime", "summary", "delay"):
        pd.testing.assert_frame_equal(getattr(a, name), getattr(b, name), check_exact=True)
    keep = [c for c in a.replans.columns if c != "solve_s"]
    pd.testing.assert_frame_equal(a.replans[keep], b.replans[keep], check_exact=True)
    for (ra, pa), (rb, pb) in zip(la["adaptive"].flown, lb["adaptive"].flown, strict=True):
        assert ra == rb
        np.testing.assert_array_equal(pa.blocks, pb.blocks)
        np.testing.assert_array_equal(pa.trajectory_m, pb.trajectory_m)


@pytest.mark.parametrize("duration_s", [50.0, 100.0])
def test_a_warm_replan_of_an_unchanged_state_is_the_same_plan_in_no_more_iterations(duration_s):
    """At T = 50 s every node's weighted energy binds: the very same blocks. At T = 100 s
    the full nodes do not bind (node 0 on its bound sets max_k E_k / B_k) and the LP may
    give them any energy up to that: same trajectory and same objective, the non-binding
    nodes' blocks may differ (the weighted (P2) does not minimise them)."""
    config = load_config(
        PAPER, ["battery.capacity_j=[10.0, 20.0, 20.0, 20.0]", f"mission.duration_s={duration_s}"]
    )
    first = plan_scheme(build(config), "adaptive")
    warm = replan(config, _report(config), warm=first)
    np.testing.assert_allclose(warm.trajectory_m, first.trajectory_m, atol=0.01)  # m
    cap = np.array([10.0, 20.0, 20.0, 20.0])
    objective = [np.max(p.node_energy_j() / cap) for p in (first, warm)]
    assert objective[1] == pytest.approx(objective[0], rel=1e-9)
    # at a fixed point: a stalled step, then the confirming steps from the (P2) optimum and
    # from the spread LP's interior-point solution
    assert warm.outer_iterations <= min(3, first.outer_iterations)
    if duration_s == 50.0:
        np.testing.assert_array_equal(warm.blocks, first.blocks)


def test_the_drain_a_plan_predicts_is_the_datasheet_s():
    """ESP8266 (datasheet section 7.1): 0.9 mA asleep, 197 mA at +18.5 dBm, 60 mA for a
    2 ms wake-up, all at 3.3 V; the paper's radio draws only what it radiates."""
    config = load_config(
        PAPER, ["radio.profile=esp8266", "sensors.tx_power_w=0.0708", "simulation.period_s=1800"]
    )
    sleep_j = 0.9e-3 * 3.3 * 1800 + 2e-3 * 60e-3 * 3.3
    np.testing.assert_allclose(fixed_energy_j(build_world(config)), sleep_j, rtol=1e-12)
    ratio = (197e-3 * 3.3 - 0.9e-3 * 3.3) / 0.0708
    np.testing.assert_allclose(tx_draw_ratio(build_world(config)), ratio, rtol=2e-3)
    plan = plan_scheme(build(config), "static")
    np.testing.assert_allclose(
        mission_drain_j(build_world(config), plan),
        ratio * plan.node_energy_j() + sleep_j,
        rtol=2e-3,
    )
    paper = load_config(PAPER)
    assert (
        not fixed_energy_j(build_world(paper)).any()
        and tx_draw_ratio(build_world(paper)).tolist() == [1.0] * 4
    )


def test_drift_is_off_the_plans_course_beyond_the_gauges_rounding():
    plan_j = np.array([100.0, 200.0, 200.0, 200.0])
    step = np.array([2.0, 4.0, 4.0, 4.0])  # two 1 % gauge steps
    expected = plan_j - 10 * np.array([8.0, 9.0, 9.0, 9.0])  # ten missions on
    assert not drifted(expected, expected, plan_j, step, 0.1)
    # node 0 9 J off its course: within 10 % of the 100 J it had at the plan; 11 J is not
    assert not drifted(expected - [9.0, 0, 0, 0], expected, plan_j, step, 0.1)
    assert drifted(expected - [11.0, 0, 0, 0], expected, plan_j, step, 0.1)
    assert drifted(expected + np.array([0, 0, 21.0, 0]), expected, plan_j, step, 0.1)
    # near empty a gauge step is a large fraction: 1.5 J off 10 J is rounding, not drift
    assert not drifted(np.array([8.5]), np.array([10.0]), np.array([10.0]), step[:1], 0.1)


def test_a_start_replan_when_the_nodes_report_less_than_full_batteries():
    config = load_config(PAPER, ["battery.initial_soc=[0.5, 1.0, 1.0, 1.0]"])
    loop = AdaptiveLoop(config, plan_scheme(build(config), "static"), planner=FAST)
    cap = config.battery.capacity_j
    fresh = loop(_report(config, 0, energy=[cap / 2, cap, cap, cap]))
    assert fresh is not None and loop.rows[0]["trigger"] == "start" and loop.rows[0]["round"] == 1
    assert [first for first, _ in loop.flown] == [1] and loop.flown[0][1] is fresh
    full = AdaptiveLoop(load_config(PAPER), plan_scheme(build(config), "static"), planner=FAST)
    assert full(_report(config, 0, energy=[cap * 0.995] * 4)) is None and not full.rows


def test_the_alive_figure_names_per_node_capacities():
    from wsnsim.plots import alive_figure

    config = load_config(PAPER, ["battery.capacity_j=[10.0, 20.0, 20.0, 20.0]"])
    rounds = simulate(config, [plan_scheme(build(config), "static")]).rounds
    title = alive_figure(rounds).axes[0].get_title()
    assert "linear battery 10,20,20,20 J" in title
    config = load_config(PAPER)
    one = simulate(config, [plan_scheme(build(config), "static")]).rounds
    assert "linear battery 18720 J" in alive_figure(one).axes[0].get_title()


def test_lifetime_adaptive_mixed_config():
    config = load_config("configs/lifetime_adaptive_mixed.yaml")
    cap = config.battery.per_node("capacity_j", config.sensors.count)
    np.testing.assert_allclose(cap / cap.max(), [0.5, 1, 1, 1])
    assert config.radio.profile == "esp8266" and config.battery.kind == "kibam"
    assert config.traffic.model == "poisson" and config.traffic.arq_margin == "quantile"
    assert config.simulation.arq and config.link.outage_target > 0
    s = build(config)
    assert all(plan_scheme(s, scheme).feasible for scheme in ("straight", "static"))


def test_no_drift_replans_when_sleep_drains_a_small_battery_faster_than_its_share():
    """ESP8266: 10.7 J an hour asleep, whatever the plan. Node 0's half battery falls in
    proportion behind the others' every mission; that is the plan's own course, not drift
    (the rule once read it as drift and replanned ever harder against it)."""
    config = load_config(
        "configs/lifetime_adaptive_mixed.yaml",
        [
            "battery={kind: linear, capacity_j: [150.0, 300.0, 300.0, 300.0]}",
            "traffic={model: fixed}",
            "planner.schemes=[adaptive]",
        ],
    )
    result, _ = simulate_closed_loop(config, [plan_scheme(build(config), "adaptive")])
    assert result.lifetime["lnd_round"].iloc[0] > 15
    triggers = result.replans["trigger"].tolist()
    assert "death" in triggers and "drift" not in triggers
    # the proportions did part: node 0 reported under half the others' share
    r = result.rounds[result.rounds["round"] == result.lifetime["fnd_round"].iloc[0] - 1]
    share = r["battery_reported_j"].to_numpy() / np.array([150.0, 300.0, 300.0, 300.0])
    assert share[0] < 0.5 * share[1:].min()


def test_a_sweep_runs_the_adaptive_scheme_under_its_closed_loop(tmp_path):
    from wsnsim.sweep import run_sweep

    small = [
        "battery={kind: linear, capacity_j: [150.0, 300.0, 300.0, 300.0]}",
        "traffic={model: fixed}",
        "planner.schemes=[optimized, adaptive]",
    ]
    config = load_config(
        "configs/lifetime_adaptive_mixed.yaml",
        [*small, "sweep={simulate: true, axes: {mission.duration_s: [60.0]}}"],
    )
    table = run_sweep(config, tmp_path / "sweep")
    cell = load_config("configs/lifetime_adaptive_mixed.yaml", [*small, "mission.duration_s=60.0"])
    result, _ = simulate_closed_loop(cell, [plan_scheme(build(cell), s) for s in ("adaptive",)])
    row = table[(table["mission.duration_s"] == 60.0) & (table["scheme"] == "adaptive")].iloc[0]
    want = result.lifetime.iloc[0]
    assert (row["fnd_round"], row["lnd_round"]) == (want["fnd_round"], want["lnd_round"])
    replans = sorted((tmp_path / "sweep" / "cells").glob("*/replans.csv"))
    assert len(replans) == 1 and len(pd.read_csv(replans[0])) >= 1


def test_a_backlog_replan_once_the_queue_a_plan_was_sized_for_is_delivered():
    config = load_config(PAPER, ["simulation.replan={every_missions: null, on_death: true}"])
    loop = AdaptiveLoop(config, plan_scheme(build(config), "static"), planner=FAST)
    s = config.sensors.data_bits
    assert loop(_report(config, 0, backlog=[s] * 4)) is None
    dead = (False, True, True, True)
    queued = loop(_report(config, 1, alive=dead, backlog=[0, 1.4 * s, s, s]))
    assert queued is not None and loop.rows[-1]["trigger"] == "death"
    assert queued.node_bits()[1] >= 1.4 * s
    assert loop(_report(config, 2, alive=dead, backlog=[0, 1.1 * s, s, s])) is None  # not yet
    again = loop(_report(config, 3, alive=dead, backlog=[0, s, s, s]))
    assert again is not None and loop.rows[-1]["trigger"] == "backlog"
    assert again.node_bits()[1] < 1.4 * s
    assert loop(_report(config, 4, alive=dead, backlog=[0, s, s, s])) is None
