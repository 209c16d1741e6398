"""The UAV energy budget in (P4) (Zeng 2019's slack reformulation), its pre-check, uav.battery_j."""

from __future__ import annotations

import subprocess
import sys
import warnings
from pathlib import Path

import cvxpy as cp
import numpy as np
import pytest

from tests.conftest import paper_config, zeng_rotary_w
from tests.unit.test_flyable import SMALL
from wsnsim.energy import uav_energy_j
from wsnsim.planning import budgeted, plan_scheme, step
from wsnsim.planning.errors import InfeasibleError, SolverError
from wsnsim.planning.trajectory import energy_bound_j, flyable, least_energy_trajectory
from wsnsim.scenario import build

MASS_KG = 20.0 / 9.80665


def _small(**extra):
    return build(paper_config(**(SMALL | {"planner.tolerance": 1e-3} | extra)))


def _bound_at(s, q_value, local):
    q = cp.Variable((s.slots, 2))
    bound, cons = energy_bound_j(s, q, local)
    problem = cp.Problem(cp.Minimize(bound), [*cons, q == q_value / 1000.0])
    with warnings.catch_warnings():  # "Solution may be inaccurate": the tolerance below says how
        warnings.simplefilter("ignore", UserWarning)
        problem.solve(solver=cp.CLARABEL)
    return problem.value


# the bound as cvxpy compiles it (power atoms) and as the SCA steps pose it to Clarabel
# (second-order cones only, km / 10 m/s / kJ units; cvxpy's answer is often "inaccurate")
@pytest.mark.parametrize(
    ("bound_at", "rel"),
    [(_bound_at, 1e-4), (budgeted.energy_bound_at, 1e-6)],
    ids=["cvxpy", "native"],
)
def test_energy_bound_is_an_upper_bound_tight_at_the_local_point(bound_at, rel):
    s = _small()
    rng = np.random.default_rng(3)
    line = s.straight_trajectory()
    for spread in (1.0, 6.0):
        local = line + np.vstack([[0, 0], rng.normal(0, spread, (s.slots - 2, 2)), [0, 0]])
        other = line + np.vstack([[0, 0], rng.normal(0, spread, (s.slots - 2, 2)), [0, 0]])
        assert bound_at(s, local, local) == pytest.approx(uav_energy_j(s.config, local), rel=rel)
        assert bound_at(s, other, local) >= uav_energy_j(s.config, other) * (1 - 1e-7)
    # hovering, a dash near V_max, hovering: both ends of the induced and parasite terms
    steps = int(np.ceil(np.linalg.norm(s.end_m - s.start_m) / (0.99 * s.max_step_m)))
    where = np.clip(np.arange(s.slots) - 20, 0, steps) / steps
    dash = s.start_m + where[:, None] * (s.end_m - s.start_m)
    assert bound_at(s, dash, dash) == pytest.approx(uav_energy_j(s.config, dash), rel=rel)


def test_budgeted_step_native_and_through_cvxpy_agree(monkeypatch):
    # the same (P4) with the budget: Clarabel's own interface and, when it fails, cvxpy;
    # the budget binds at Q^l (within 0.1 %), so both solve (P4) with it straight away
    q_l = _small().straight_trajectory()
    budget = uav_energy_j(_small().config, q_l) * (1 + 5e-4)
    s = _small(**{"planner.uav_energy_budget_j": budget})
    x = plan_scheme(_small(), "straight").x
    eta, q_native, _, _ = step.sca_step(s, x, q_l)

    def fail(*args, **kwargs):
        raise SolverError("clarabel (P4 with the UAV budget): status NumericalError")

    monkeypatch.setattr(budgeted, "sca_step", fail)
    eta_cvxpy, q_cvxpy, _, _ = step.sca_step(s, x, q_l)
    assert eta == pytest.approx(eta_cvxpy, rel=1e-4)
    assert budgeted.energy_bound_at(s, q_native, q_l) == pytest.approx(budget, rel=3e-6)
    for q in (q_native, q_cvxpy):
        assert uav_energy_j(s.config, q) <= budget and flyable(s, q)


def test_budget_below_the_least_energy_is_a_certificate_of_infeasibility():
    # the energy bound is at least the true energy, and no flight uses less than the least
    s = _small()
    least = least_energy_trajectory(s)[1]
    q_l = s.straight_trajectory()
    x = plan_scheme(s, "straight").x
    k_idx, m_idx = np.nonzero(x > 0)
    lin = step.Linearised(k_idx, m_idx, np.ones(s.n_nodes), np.full(len(k_idx), 1e-3))
    with pytest.raises(InfeasibleError, match="infeasible"):
        budgeted.sca_step(s, lin, q_l, 0.98 * least)
    _, q, _ = budgeted.sca_step(s, lin, q_l, 1.02 * least)
    assert uav_energy_j(s.config, q) <= 1.02 * least and flyable(s, q)


def test_budgeted_plans_import_no_cvxpy():
    # the paper's plans and a budgeted one go to the solvers' own interfaces
    code = (
        "import sys\n"
        "from tests.conftest import paper_config\n"
        "from tests.unit.test_flyable import SMALL\n"
        "from wsnsim.planning import plan_scheme\n"
        "from wsnsim.scenario import build\n"
        "for k in ('optimized', 'straight', 'static'):\n"
        "    assert plan_scheme(build(paper_config()), k).feasible\n"
        "budget = {'planner.uav_energy_budget_j': 10000.0, 'planner.tolerance': 1e-3}\n"
        "assert plan_scheme(build(paper_config(**(SMALL | budget))), 'optimized').feasible\n"
        "print('cvxpy' in sys.modules)\n"
    )
    root = Path(__file__).resolve().parents[2]
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True, cwd=root
    )
    assert out.stdout.strip() == "False"


def test_least_energy_of_the_paper_flight_by_hand():
    # 1600 m in 199 slots of 0.5 s: constant speed is least (P is convex above ~10.2 m/s,
    # Jensen), one start from rest, and the last slot hovers over q_F
    s = build(paper_config())
    v = 1600.0 / 99.5
    want = 99.5 * zeng_rotary_w(v) + 0.5 * zeng_rotary_w(0.0) + 0.5 * MASS_KG * v**2
    _, least = least_energy_trajectory(s)
    assert least == pytest.approx(want, rel=1e-9)
    # with an acceleration limit it can only cost more, and still reach q_F
    s5 = build(paper_config(**{"uav.max_accel_mps2": 5.0}))
    q5, least5 = least_energy_trajectory(s5)
    assert least5 > least and flyable(s5, q5)


def test_budget_below_the_least_energy_is_said_before_solving():
    s = _small()
    _, least = least_energy_trajectory(s)
    plan = plan_scheme(_small(**{"planner.uav_energy_budget_j": 0.9 * least}), "optimized")
    assert not plan.feasible
    assert "below the least propulsion energy" in plan.reason and f"{least:.6g} J" in plan.reason
    assert plan.outer_iterations == 0 and plan.solver_s == 0.0
    # the baselines are not designed for the budget
    assert plan_scheme(_small(**{"planner.uav_energy_budget_j": 0.9 * least}), "straight").feasible


@pytest.mark.slow
def test_budgeted_design_within_budget_and_between_the_baselines():
    base = {"uav.max_accel_mps2": 3.0}
    free = plan_scheme(_small(**base), "optimized")
    straight = plan_scheme(_small(**base), "straight")
    e_free = uav_energy_j(free.config, free.trajectory_m)
    e_straight = uav_energy_j(straight.config, straight.trajectory_m)
    assert e_straight < e_free
    budget = (e_straight + e_free) / 2
    s = _small(**base, **{"planner.uav_energy_budget_j": budget})
    plan = plan_scheme(s, "optimized")
    assert plan.feasible
    assert uav_energy_j(s.config, plan.trajectory_m) <= budget + 1e-3
    assert free.theta_j * (1 - 1e-6) <= plan.theta_j <= straight.theta_j * (1 + 1e-6)
    assert np.all(np.diff(plan.theta_history_j) <= 0)
    assert flyable(s, plan.trajectory_m)


def test_a_budget_that_does_not_bind_changes_nothing():
    free = plan_scheme(_small(), "optimized")
    loose = plan_scheme(_small(**{"planner.uav_energy_budget_j": 1e9}), "optimized")
    # the unbudgeted design runs Clarabel's own interface, the budgeted one cvxpy: the
    # trajectories may differ where theta does not depend on them, theta may not
    assert loose.theta_j == pytest.approx(free.theta_j, rel=1e-6)


def test_battery_too_small_is_a_reason_for_every_scheme():
    s = _small()
    need = {
        k: uav_energy_j(s.config, plan_scheme(s, k).trajectory_m) for k in ("straight", "static")
    }
    small = _small(**{"uav.battery_j": 0.99 * min(need.values())})
    for scheme in ("optimized", "straight", "static"):
        plan = plan_scheme(small, scheme)
        assert not plan.feasible and "uav.battery_j" in plan.reason
    assert "needs" in plan_scheme(small, "straight").reason
    assert plan_scheme(_small(**{"uav.battery_j": 1.01 * need["straight"]}), "straight").feasible


@pytest.mark.slow
def test_paper_scenario_budgets_between_the_baselines_and_monotone():
    # issue 9's must-show: 16 kJ (just above straight flight's 14.4 kJ), 30 and 60 kJ
    free = plan_scheme(build(paper_config()), "optimized")
    straight = plan_scheme(build(paper_config()), "straight")
    thetas = []
    for budget in (16e3, 30e3, 60e3, 1e9):
        s = build(paper_config(**{"planner.uav_energy_budget_j": budget}))
        plan = plan_scheme(s, "optimized")
        assert plan.feasible and flyable(s, plan.trajectory_m)
        assert uav_energy_j(s.config, plan.trajectory_m) <= budget + 1e-3
        assert np.all(np.diff(plan.theta_history_j) <= 0)
        thetas.append(plan.theta_j)
    assert free.theta_j * (1 - 1e-9) <= min(thetas) and max(thetas) <= straight.theta_j
    assert np.all(np.diff(thetas) <= 0)
    assert thetas[-1] == pytest.approx(free.theta_j, rel=1e-3)
