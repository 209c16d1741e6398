"""The simulated UAV: its on-board energy (uav.battery_j) and warnings about the plan it flies."""

from __future__ import annotations

import math

import numpy as np
import pytest

from tests.conftest import paper_config
from wsnsim.energy import RotaryWing, uav_energy_j
from wsnsim.planning import plan_scheme
from wsnsim.scenario import build
from wsnsim.sim import uav
from wsnsim.simulation import build_world, simulate


def depletion_s(config, trajectory_m):
    return uav.depletion_s(build_world(config).uav, trajectory_m)


def plan_warnings(config, trajectory_m):
    return uav.plan_warnings(build_world(config).uav, trajectory_m)


HOVER_W = RotaryWing().power_w(0.0)


def test_depletion_time_by_hand():
    c = paper_config(**{"uav.battery_j": 10.25 * 0.5 * float(HOVER_W)})
    hover = np.zeros((c.mission.slots, 2))
    assert depletion_s(c, hover) == pytest.approx(5.125)
    assert depletion_s(paper_config(), hover) == math.inf
    assert depletion_s(paper_config(**{"uav.battery_j": 1e9}), hover) == math.inf
    # from rest to 10 m/s in the first slot: the kinetic gain is spent in slot 0
    q = np.column_stack([np.arange(c.mission.slots) * 5.0, np.zeros(c.mission.slots)])
    first = 0.5 * float(RotaryWing().power_w(10.0)) + 0.5 * RotaryWing().mass_kg * 100.0
    c1 = paper_config(**{"uav.battery_j": first / 2})
    assert depletion_s(c1, q) == pytest.approx(0.25)


@pytest.fixture(scope="module")
def straight():
    return plan_scheme(build(paper_config()), "straight")


def test_a_uav_running_out_mid_mission_is_in_the_summary(straight):
    need = uav_energy_j(straight.config, straight.trajectory_m)
    short = paper_config(**{"uav.battery_j": 0.5 * need, "simulation.missions": 2})
    result = simulate(short, [straight])
    row = result.summary.iloc[0]
    assert row["uav_depleted_missions"] == 2
    t = depletion_s(short, straight.trajectory_m)
    assert row["uav_depleted_s"] == pytest.approx(t) and 0 < t < 100.0
    assert "uav.battery_j" in row["uav_warning"]
    full = simulate(paper_config(**{"simulation.missions": 2}), [straight]).summary.iloc[0]
    assert full["uav_depleted_missions"] == 0 and math.isnan(full["uav_depleted_s"])
    assert full["uav_warning"] == ""
    # the SNs it no longer wakes deliver nothing in that mission
    assert row["delivery_ratio"] < full["delivery_ratio"]


def test_a_plan_made_without_the_acceleration_limit_is_flagged():
    plan = plan_scheme(build(paper_config()), "optimized")  # jumps to 50 m/s in one slot
    limited = paper_config(**{"uav.max_accel_mps2": 5.0})
    warning = plan_warnings(limited, plan.trajectory_m)
    assert "uav.max_accel_mps2 = 5" in warning
    assert simulate(limited, [plan]).summary.iloc[0]["uav_warning"] == warning
    assert plan_warnings(paper_config(), plan.trajectory_m) == ""
