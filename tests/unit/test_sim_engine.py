"""simulate(): the paper's energy, exact battery death, determinism, stopping, outputs."""

import math

import numpy as np
import pandas as pd
import pytest

from tests.conftest import AFFINE_RADIO, PAPER_DEFAULTS
from wsnsim.config import load_config
from wsnsim.planning import plan_scheme
from wsnsim.scenario import build
from wsnsim.sim import write_simulation
from wsnsim.simulation import simulate

PAPER = str(PAPER_DEFAULTS)  # the paper scenario, simulator sections at their defaults


@pytest.fixture(scope="module")
def plans():
    sc = build(load_config(PAPER))
    return [plan_scheme(sc, s) for s in ("optimized", "straight", "static")]


def test_paper_profile_tx_energy_is_the_plans(plans):
    result = simulate(
        load_config(PAPER, ["simulation.missions=3", "simulation.transmit=schedule"]), plans
    )
    for plan in plans:
        rows = result.rounds[result.rounds["scheme"] == plan.scheme]
        tx = rows.pivot(index="round", columns="node", values="energy_tx_j").to_numpy()
        np.testing.assert_allclose(tx, np.tile(plan.node_energy_j(), (3, 1)), rtol=1e-9)
        assert tx.max() == pytest.approx(plan.theta_block_j, rel=1e-9)
        assert (rows["energy_j"] == rows["energy_tx_j"]).all()
        summary = result.summary.set_index("scheme").loc[plan.scheme]
        assert summary["energy_tx_max_j"] == pytest.approx(summary["theta_design_j"], rel=1e-9)
        assert summary["uav_energy_j"] > 0


def test_linear_battery_under_constant_load_dies_at_e0_over_p(plans):
    p, e0 = 0.1, 0.1 * (3600.0 + 42.0)  # empties in the middle of the second mission
    overrides = [
        "sensors.tx_power_w=0.1",
        "radio.profile=custom",
        "radio.pa_efficiency=1",
        "radio.tx_circuit_power_w=0",
        *(f"radio.{k}={p}" for k in ("idle_power_w", "sleep_power_w", "wakeup_power_w")),
        "radio.wakeup_receiver_power_w=0",
        "radio.wakeup_s=0.01",
        f"battery.capacity_j={e0}",
        "simulation.missions=3",
    ]
    life = simulate(load_config(PAPER, overrides), plans).lifetime
    for column in ("fnd_s", "lnd_s"):
        np.testing.assert_allclose(life[column], e0 / p, rtol=1e-13)
    assert (life["fnd_round"] == 2).all()


def test_same_seed_same_tables_other_seed_other_draws(plans):
    config = load_config(PAPER, ["simulation.missions=2", *AFFINE_RADIO])
    a, b = simulate(config, plans[1:]), simulate(config, plans[1:])
    for name in ("rounds", "lifetime", "summary"):
        pd.testing.assert_frame_equal(getattr(a, name), getattr(b, name), check_exact=True)
    other = simulate(config.model_copy(update={"seed": config.seed + 1}), plans[1:])
    assert not np.array_equal(a.rounds["blocks_outage"], other.rounds["blocks_outage"])
    assert not np.array_equal(a.rounds["bits_delivered"], other.rounds["bits_delivered"])


def test_no_fading_no_outage(plans):
    config = load_config(PAPER, ["simulation.fading.model=none"])  # no randomness at all
    result = simulate(config, plans[1:])
    assert (result.rounds["blocks_outage"] == 0).all()


@pytest.mark.parametrize(("until", "dead"), [("first_dead", 1), ("half_dead", 2), ("all_dead", 4)])
def test_stops_at_deaths(plans, until, dead):
    config = load_config(
        PAPER, ["battery.capacity_j=3", "simulation.missions=null", f"simulation.until={until}"]
    )
    result = simulate(config, [plans[2]])
    last = result.rounds[result.rounds["round"] == result.rounds["round"].max()]
    assert (~last["alive"]).sum() == dead
    stop_s = result.lifetime[
        {"first_dead": "fnd_s", "half_dead": "hnd_s", "all_dead": "lnd_s"}[until]
    ]
    assert last["time_s"].iloc[0] + last["round_s"].iloc[0] == pytest.approx(stop_s.iloc[0])


def test_stops_at_a_time_mid_mission(plans):
    # cut the second mission in the middle of the plan's transmissions (wherever the
    # schedule puts them): slot `mid` is the one by which half of the blocks are sent
    per_slot = plans[2].blocks.sum(axis=0)
    mid = int(np.searchsorted(np.cumsum(per_slot), per_slot.sum() / 2))
    cut_s = float(plans[2].time_s[mid]) + 0.25
    config = load_config(
        PAPER, ["simulation.missions=null", f"simulation.duration_s={3600 + cut_s}"]
    )
    rounds = simulate(config, [plans[2]]).rounds
    assert rounds["round"].max() == 2
    assert rounds["round_s"].iloc[-1] == pytest.approx(cut_s)
    assert 0 < rounds[rounds["round"] == 2]["energy_tx_j"].sum() < plans[2].node_energy_j().sum()


def test_infeasible_plans_get_a_summary_row(plans):
    bad = plans[1].__class__(**{**plans[1].__dict__, "feasible": False, "reason": "no way"})
    result = simulate(load_config(PAPER), [bad, plans[1]])
    assert list(result.summary["scheme"]) == [bad.scheme, plans[1].scheme]
    assert result.summary["reason"].iloc[0] == "no way" and not result.summary["feasible"].iloc[0]
    assert set(result.rounds["scheme"]) == {plans[1].scheme}


def test_plan_for_another_scenario_is_refused(plans):
    with pytest.raises(ValueError, match="another scenario"):
        simulate(load_config(PAPER, ["mission.blocks_per_slot=50"]), [plans[1]])


def test_progress_counts_missions(plans):
    calls = []
    simulate(load_config(PAPER, ["simulation.missions=3"]), plans[1:], progress=calls.append)
    assert calls == [1] * 6


def test_write_simulation(plans, tmp_path):
    result = simulate(
        load_config(PAPER, ["simulation.missions=2", "simulation.delay=true"]), plans[1:]
    )
    written = write_simulation(result, tmp_path / "out")
    names = {p.name for p in written}
    assert names == {
        "rounds.parquet",
        "lifetime.csv",
        "summary.csv",
        "delay.csv",
        "nodes.csv",
        "alive.png",
        "energy_by_state.png",
        "delay.png",
    }
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == sorted(names)  # no temporaries
    pd.testing.assert_frame_equal(
        pd.read_parquet(tmp_path / "out" / "rounds.parquet"), result.rounds
    )
    assert math.isclose(
        pd.read_csv(tmp_path / "out" / "summary.csv")["theta_design_j"].iloc[0],
        result.summary["theta_design_j"].iloc[0],
    )


def test_delay_statistics_are_opt_in(plans):
    result = simulate(load_config(PAPER, ["simulation.missions=2"]), plans[2:])
    assert result.delay["packets_delivered"].isna().all()  # delay.csv: rows, no statistics
    assert not any(result.delay_histograms.values())  # and no delay.png
    assert result.rounds["aoi_s"].isna().all()
