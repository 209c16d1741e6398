"""Scenario: planner.tie_break on the paper's layout at T = 100 s, where every node can be
served from directly above and the flight between the hovers is free (many optimal designs)."""

from __future__ import annotations

import pytest

from tests.conftest import paper_config
from wsnsim.energy.propulsion import uav_energy_j
from wsnsim.planning import plan_scheme
from wsnsim.scenario import build


def _design(start: str, tie_break: str):
    over = {"initial_trajectory": start, "tie_break": tie_break, "tolerance": 1e-4}
    cfg = paper_config(**{f"planner.{k}": v for k, v in over.items()})
    plan = plan_scheme(build(cfg), "optimized")
    return plan, uav_energy_j(cfg, plan.trajectory_m)


@pytest.fixture(scope="module")
def designs():
    return {
        (start, tie): _design(start, tie)
        for start in ("best", "straight")
        for tie in ("none", "uav_energy")
    }


def test_tie_break_takes_the_least_uav_energy_from_any_start(designs) -> None:
    (best, e_best), (_, e_straight) = (
        designs["best", "uav_energy"],
        designs["straight", "uav_energy"],
    )
    assert e_best == pytest.approx(e_straight, rel=1e-3)
    kappa = best.config.planner.tolerance
    for start in ("best", "straight"):
        plan, energy = designs[start, "uav_energy"]
        off, e_off = designs[start, "none"]
        assert plan.theta_j <= off.theta_j * (1 + kappa)
        assert energy <= e_off * (1 + 1e-3)


def test_without_tie_break_the_energy_depends_on_the_start(designs) -> None:
    # the reason for the key: equal thetas, UAV energies far apart
    (best, e_best), (straight, e_straight) = designs["best", "none"], designs["straight", "none"]
    assert best.theta_j == pytest.approx(straight.theta_j, rel=best.config.planner.tolerance)
    assert e_best > 1.2 * e_straight
    assert best.theta_history_j[-1] == best.theta_j
