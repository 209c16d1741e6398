"""Planner pieces against closed forms: (P2), blocks, (P4) bound, Plan round trip."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from tests.conftest import paper_config
from wsnsim.plan import load_plan, save_plan
from wsnsim.planning import plan_scheme
from wsnsim.planning.design import lifetime_weights
from wsnsim.planning.errors import InfeasibleError
from wsnsim.planning.schedule import block_schedule, solve_schedule, solve_throughput
from wsnsim.planning.step import sca_step
from wsnsim.planning.trajectory import taylor_terms
from wsnsim.scenario import build


@pytest.fixture(scope="module")
def paper_scenario():
    return build(paper_config())


@pytest.mark.parametrize("solver", ["piqp", "highs", "clarabel"])
def test_lp_closed_form_for_constant_rates(paper_scenario, solver: str) -> None:
    # constant rate R in every slot: node k needs r_k / R slots, theta = E r / R
    s = paper_scenario
    rates = np.full((s.n_nodes, s.slots), 2.0)
    theta, x, _ = solve_schedule(s, rates, solver)
    assert theta == pytest.approx(s.slot_energy_j[0] * s.required_bps_hz[0] / 2.0, rel=1e-6)
    assert np.all(x.sum(axis=0) <= 1 + 1e-6)
    assert np.all((x * rates).sum(axis=1) >= s.required_bps_hz * (1 - 1e-6))


@pytest.mark.parametrize("solver", ["piqp", "highs", "clarabel"])
def test_solve_lp_primal_and_duals_by_hand(solver: str) -> None:
    # min x1 + 2 x2 + t s.t. -x1 - x2 <= -3, x1 <= 2, -t <= 1 (x >= 0, t free):
    # optimum x = (2, 1), t = -1 at cost 4 - 1 = 3; duals: u1 = 2 (x2 prices the
    # demand row), u2 = 1 (x1's reduced cost 1 - u1 + u2 = 0), u3 = 1 (t's cost 1 - u3 = 0)
    import scipy.sparse as sp

    from wsnsim.planning.solve import solve_lp

    a = sp.csc_array(np.array([[-1.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]]))
    x, u, _ = solve_lp(
        np.array([1.0, 2.0, 1.0]), a, np.array([-3.0, 2.0, 1.0]), np.r_[0.0, 0.0, -np.inf], [solver]
    )
    assert x == pytest.approx([2.0, 1.0, -1.0], abs=1e-6)
    assert u == pytest.approx([2.0, 1.0, 1.0], abs=1e-6)
    with pytest.raises(InfeasibleError):  # x1 >= 3 and x1 <= 2
        solve_lp(
            np.ones(1),
            sp.csc_array(np.array([[-1.0], [1.0]])),
            np.array([-3.0, 2.0]),
            np.zeros(1),
            [solver],
        )


def test_lp_infeasible_is_typed(paper_scenario) -> None:
    s = paper_scenario
    with pytest.raises(InfeasibleError):
        solve_schedule(s, np.full((s.n_nodes, s.slots), 0.05))
    eta, _, _ = solve_throughput(s, np.full((s.n_nodes, s.slots), 0.05))
    # 200 slots shared by 4 nodes at 0.05 bps/Hz against r_k = 20: eta = 200 * 0.05 / (4 * 20)
    assert eta == pytest.approx(0.125, rel=1e-6)


def test_taylor_bound_is_a_global_lower_bound_and_tight(paper_scenario) -> None:
    s = paper_scenario
    rng = np.random.default_rng(0)
    q_l = rng.uniform(-800, 800, (s.slots, 2))
    a, i = taylor_terms(s, q_l)
    assert np.allclose(a, s.rates(q_l))  # tight at the local point
    for _ in range(5):
        q = rng.uniform(-1000, 1000, (s.slots, 2))
        d2 = lambda p: np.sum((p[None] - s.nodes_m[:, None]) ** 2, axis=-1)  # noqa: E731
        lower = a - i * d2(q) + i * d2(q_l)
        assert np.all(lower <= s.rates(q) + 1e-12)


@pytest.mark.parametrize("paper", [True, False], ids=["native", "cvxpy"])
def test_sca_step_does_not_lower_the_throughput(paper_scenario, paper: bool) -> None:
    s = paper_scenario
    q0 = s.straight_trajectory()
    _, x, _ = solve_schedule(s, s.rates(q0))
    eta_lb, q1, _, _ = sca_step(s, x, q0, paper=paper)
    before = np.min((x * s.rates(q0)).sum(axis=1) / s.required_bps_hz)
    after = np.min((x * s.rates(q1)).sum(axis=1) / s.required_bps_hz)
    assert after >= eta_lb - 1e-6 and eta_lb >= before - 1e-6 and after > 1.05
    steps = np.linalg.norm(np.diff(q1, axis=0), axis=1)
    assert steps.max() <= s.max_step_m * (1 + 1e-6)


def test_block_schedule_rounds_repairs_and_trims() -> None:
    # the paper's own example: x = 0.25 / 0.75 in a slot with L = 100
    x = np.array([[0.25, 0.0], [0.75, 0.0]])
    rates = np.array([[4.0, 1.0], [4.0, 1.0]])
    n = block_schedule(x, rates, required=np.array([1.0, 3.0]), blocks=100)
    assert n[:, 0].tolist() == [25, 75] and n[:, 1].tolist() == [0, 0]
    # rounding down loses data: repaired from free blocks in the best slot
    x = np.array([[0.333, 0.2]])
    rates = np.array([[3.0, 1.0]])
    n = block_schedule(x, rates, required=np.array([1.2]), blocks=100)
    assert (n * rates).sum() / 100 >= 1.2 - 1e-9
    assert n.sum(axis=0).max() <= 100
    # surplus is given back from the worst slot first
    n = block_schedule(np.array([[1.0, 1.0]]), np.array([[3.0, 1.0]]), np.array([3.0]), 100)
    assert n.tolist() == [[100, 0]]


def test_block_schedule_never_overfills_a_slot() -> None:
    x = np.array([[0.505], [0.495]])
    n = block_schedule(x, np.ones((2, 1)), required=np.array([0.5, 0.49]), blocks=100)
    assert n.sum() <= 100


def test_plan_round_trip_is_lossless(tmp_path) -> None:
    cfg = paper_config(
        **{
            "mission.duration_s": 30.0,
            "uav.start_m": [-600, 0],
            "uav.end_m": [600, 0],
            "sensors.data_bits": 2e6,
        }
    )
    plan = plan_scheme(build(cfg), "optimized")
    assert plan.feasible and plan.outer_iterations >= 1
    back = load_plan(save_plan(plan, tmp_path / "p.npz"))
    assert back == plan
    assert back.config == cfg
    assert back.trajectory_m.dtype == plan.trajectory_m.dtype
    assert not back.x.flags.writeable
    assert back.eta_history.tolist() == plan.eta_history.tolist()


def test_infeasible_plan_round_trips(tmp_path) -> None:
    plan = plan_scheme(build(paper_config(**{"sensors.data_bits": 500e6})), "straight")
    assert not plan.feasible and "hover times" in plan.reason
    assert load_plan(save_plan(plan, tmp_path / "p.npz")) == plan


def _full_lp(s, rates: np.ndarray) -> float:
    import cvxpy as cp

    x = cp.Variable(rates.shape, nonneg=True)
    theta = cp.Variable()
    cons = [
        cp.multiply(s.slot_energy_j, cp.sum(x, axis=1)) <= theta,
        cp.sum(cp.multiply(rates / s.required_bps_hz[:, None], x), axis=1) >= 1,
        cp.sum(x, axis=0) <= 1,
    ]
    cp.Problem(cp.Minimize(theta), cons).solve(solver=cp.HIGHS)
    return float(theta.value)


@pytest.mark.parametrize("seed", range(6))
def test_column_generation_finds_the_full_lp_optimum(paper_scenario, seed: int) -> None:
    s = paper_scenario
    rng = np.random.default_rng(seed)
    # random rates with ties and near-ties, the case that makes candidate sets matter
    rates = np.round(rng.uniform(0.05, 1.5, (s.n_nodes, s.slots)), 1 + seed % 2)
    theta, x, _ = solve_schedule(s, rates)
    assert theta == pytest.approx(_full_lp(s, rates), rel=1e-6)
    assert np.all((x * rates).sum(axis=1) >= s.required_bps_hz * (1 - 1e-6))
    assert np.all(x.sum(axis=0) <= 1 + 1e-6)


def _max_min_oracle(rho: np.ndarray) -> float:
    """max eta s.t. sum_m x_k[m] rho_k[m] >= eta, sum_k x_k[m] <= 1, x >= 0 over every
    pair, by scipy's linprog (not the planner's code)."""
    from scipy.optimize import linprog

    k_n, m_n = rho.shape
    n = k_n * m_n
    a_data = np.zeros((k_n, n + 1))
    for k in range(k_n):
        a_data[k, k * m_n : (k + 1) * m_n] = -rho[k]
    a_data[:, n] = 1.0
    a_slot = np.hstack([np.tile(np.eye(m_n), k_n), np.zeros((m_n, 1))])
    res = linprog(
        np.r_[np.zeros(n), -1.0],
        A_ub=np.vstack([a_data, a_slot]),
        b_ub=np.r_[np.zeros(k_n), np.ones(m_n)],
        bounds=[(0, None)] * n + [(None, None)],
        method="highs",
    )
    return float(res.x[n])


@pytest.mark.parametrize("seed", range(4))
@pytest.mark.parametrize("eta", [0.5, 0.999, 1.001, 1.5])
def test_p2_is_infeasible_exactly_when_the_max_min_ratio_is_below_one(
    paper_scenario, seed: int, eta: float
) -> None:
    from wsnsim.planning.schedule import _max_min

    s = paper_scenario
    rng = np.random.default_rng(seed)
    # a few good slots per node (as along a trajectory) among many poor ones
    rates = rng.uniform(0.01, 0.1, (s.n_nodes, s.slots))
    good = rng.integers(0, s.slots, (s.n_nodes, 3))
    rates[np.arange(s.n_nodes)[:, None], good] = rng.uniform(2.0, 8.0, good.shape)
    # the LP is homogeneous in the rates: scaling them scales its optimum
    rates *= eta / _max_min_oracle(rates / s.required_bps_hz[:, None])
    rho = rates / s.required_bps_hz[:, None]
    reached, bound, _ = _max_min(rho, np.argsort(-rho, axis=1, kind="stable"), 1.0, ["highs"])
    assert reached <= eta * (1 + 1e-7) and bound >= eta * (1 - 1e-7)
    assert (reached >= 1.0) == (eta > 1.0) and (bound < 1.0) == (eta < 1.0)
    if eta < 1.0:
        with pytest.raises(InfeasibleError):
            solve_schedule(s, rates)
    else:
        theta, _, _ = solve_schedule(s, rates)
        assert theta == pytest.approx(_full_lp(s, rates), rel=1e-6)


def test_near_gives_up_where_the_best_slots_clash_and_exact_does_not(paper_scenario) -> None:
    s = paper_scenario
    # every node's best slots are the same four, which carry only half of all the data
    # (r_k = 20 each, 4 x 10); the other slots, at 0.5, carry the rest
    rates = np.full((s.n_nodes, s.slots), 0.5)
    rates[:, :4] = 10.0
    assert np.allclose(s.required_bps_hz, 20.0)
    with pytest.raises(InfeasibleError):
        solve_schedule(s, rates, near=True)
    theta, x, _ = solve_schedule(s, rates)
    assert theta == pytest.approx(_full_lp(s, rates), rel=1e-6)
    assert np.all((x * rates).sum(axis=1) >= s.required_bps_hz * (1 - 1e-6))


def test_tour_trajectory_visits_every_node_within_the_limits() -> None:
    s = build(paper_config(**{"sensors.random": {"count": 6, "seed": 5}}))
    q = s.tour_trajectory()
    assert np.array_equal(q[0], s.start_m) and np.allclose(q[-1], s.end_m)
    assert np.linalg.norm(np.diff(q, axis=0), axis=1).max() <= s.max_step_m * (1 + 1e-9)
    # it hovers over every SN for at least one slot
    gaps = np.linalg.norm(q[None, :, :] - s.nodes_m[:, None, :], axis=-1).min(axis=1)
    assert gaps.max() < 1e-6
    # too short a mission for the tour: None, and the planner starts from straight flight
    short = build(paper_config(**{"mission.duration_s": 40.0}))
    assert short.tour_trajectory() is None


def test_tour_start_reaches_the_bound_where_straight_gets_stuck() -> None:
    overrides = {
        "sensors.random": {"count": 20, "seed": 1},
        "sensors.data_bits": 2e6,
        "mission.duration_s": 400.0,
        "planner.schemes": ["optimized"],
    }
    tour = plan_scheme(
        build(paper_config(**overrides, **{"planner.initial_trajectory": "tour"})), "optimized"
    )
    assert tour.feasible and tour.theta_j <= tour.lower_bound_j * 1.001


def test_best_start_keeps_the_lower_theta() -> None:
    base = {"sensors.random": {"count": 10, "seed": 1}, "sensors.data_bits": 4e6}
    thetas = {
        start: plan_scheme(
            build(paper_config(**base, **{"planner.initial_trajectory": start})), "optimized"
        ).theta_j
        for start in ("straight", "tour", "best")
    }
    assert thetas["best"] == min(thetas["straight"], thetas["tour"])
    assert thetas["tour"] != thetas["straight"]


# three nodes, a long mission: from the straight start the spread steps stall at 1.62 times
# the lower bound; interior steps (as the paper's interior-point (P2) solutions) reach it
THREE_NODES = {
    "sensors.positions_m": [[811.6, 625.4], [-529.0, 53.4], [-657.8, 24.4]],
    "mission.duration_s": 198.5,
    "sensors.data_bits": 1.42e6,
    "link.outage_target": 0.00521,
    "link.fading.k_factor": 7.99,
    "uav.start_m": [-800.0, 0.0],
    "uav.end_m": [800.0, 0.0],
    "planner.initial_trajectory": "straight",
    "planner.schemes": ["optimized"],
}


def test_interior_first_steps_reach_the_bound_where_spread_steps_stall() -> None:
    plans = {
        steps: plan_scheme(
            build(paper_config(**THREE_NODES, **{"planner.first_steps": steps})), "optimized"
        )
        for steps in ("spread", "interior")
    }
    bound = plans["spread"].lower_bound_j  # P_k S_k / (B R_k(H)), closed form
    assert plans["interior"].converged
    assert plans["interior"].theta_j == pytest.approx(bound, rel=1e-4)
    assert plans["spread"].theta_j > 1.5 * bound


def test_best_start_runs_the_straight_flight_with_both_first_steps() -> None:
    # four random nodes, a tight mission: the tour, the zigzag and the straight flight with
    # spread steps all end at 1.455 J; the straight flight with interior steps at 1.348 J
    base = {
        "sensors.random": {"count": 4, "side_m": 1942.7, "seed": 583641},
        "mission.duration_s": 74.5,
        "sensors.data_bits": 32.87e6,
        "link.outage_target": 0.0191,
        "link.fading.k_factor": 5.84,
        "planner.schemes": ["optimized"],
    }
    theta = {
        (start, steps): plan_scheme(
            build(
                paper_config(
                    **base,
                    **{"planner.initial_trajectory": start, "planner.first_steps": steps},
                )
            ),
            "optimized",
        ).theta_j
        for start in ("straight", "best")
        for steps in ("spread", "interior")
    }
    # best runs the straight start with both first steps on a problem this small
    assert theta["best", "spread"] == theta["best", "interior"] == theta["straight", "interior"]
    assert theta["straight", "interior"] < theta["straight", "spread"] * 0.95


def test_block_schedule_when_the_relaxed_schedule_fills_every_slot() -> None:
    # issue 7: x fills both slots, so greedy rounding has no free block to repair with;
    # N = [[1, 2], [2, 1]] meets both targets exactly (A: 3 blocks at 1, B: 3 blocks at 4)
    x = np.full((2, 2), 0.5)
    rates = np.array([[1.0, 1.0], [4.0, 4.0]])
    n = block_schedule(x, rates, required=np.array([1.0, 4.0]), blocks=3)
    assert n.sum(axis=0).tolist() == [3, 3]
    assert (n * rates).sum(axis=1).tolist() == [3.0, 12.0]
    # A needs 5.5 -> 6 blocks, B 14.5 -> 15, 21 > 20: no whole-block schedule exists
    x = np.array([[0.55, 0.0], [0.45, 1.0]])
    with pytest.raises(InfeasibleError, match="fills 2 of 2 slots"):
        block_schedule(x, np.ones((2, 2)), required=np.array([0.55, 1.45]), blocks=10)


def test_full_slots_scenario_gives_every_scheme_a_row() -> None:
    # issue 7's example: (P2) succeeds with sum_k x_k[m] = 1 in every slot
    from wsnsim.pipeline import make_plans

    cfg = paper_config(
        **{
            "sensors.random": {"count": 12, "side_m": 1886.0, "seed": 559972},
            "sensors.data_bits": 9.0e6,
            "mission.duration_s": 64.0,
            "link.outage_target": 0.1,
            "link.fading.k_factor": 1.0,
        }
    )
    plans = {p.scheme: p for p in make_plans(cfg)}
    assert set(plans) == {"optimized", "straight", "static"}
    opt = plans["optimized"]
    assert opt.feasible and np.all(opt.blocks.sum(axis=0) <= 100)
    assert np.all(opt.node_bits() >= opt.config.per_node("data_bits") * (1 - 1e-9))
    assert opt.theta_block_j <= opt.theta_j * 1.01
    assert not plans["straight"].feasible and "straight" in plans["straight"].reason


def test_one_scheme_failing_leaves_the_others(monkeypatch) -> None:
    import wsnsim.planning.design as design
    from wsnsim.pipeline import make_plans

    def broken(*args, **kwargs):
        raise ZeroDivisionError("injected")

    monkeypatch.setattr(design, "optimize", broken)
    plans = {p.scheme: p for p in make_plans(paper_config())}
    assert not plans["optimized"].feasible
    assert "ZeroDivisionError: injected" in plans["optimized"].reason
    assert plans["straight"].feasible and plans["static"].feasible


def _full_weighted_lp(s, rates: np.ndarray, battery_j: np.ndarray) -> float:
    """min max_k E_k sum_m x_k[m] / B_k over the full (K, M) LP, written directly (J per J)."""
    import cvxpy as cp

    x = cp.Variable(rates.shape, nonneg=True)
    phi = cp.Variable()
    cons = [
        cp.multiply(s.slot_energy_j / battery_j, cp.sum(x, axis=1)) <= phi,
        cp.sum(cp.multiply(rates / s.required_bps_hz[:, None], x), axis=1) >= 1,
        cp.sum(x, axis=0) <= 1,
    ]
    cp.Problem(cp.Minimize(phi), cons).solve(solver=cp.HIGHS)
    return float(phi.value)


def test_weighted_lp_on_equal_batteries_is_the_papers_lp(paper_scenario) -> None:
    s = paper_scenario
    rates = s.rates(s.straight_trajectory())
    theta, x, _ = solve_schedule(s, rates)
    w = lifetime_weights(np.full(s.n_nodes, 7.5))
    assert w.tolist() == [1.0] * s.n_nodes
    theta_w, x_w, _ = solve_schedule(s, rates, weights=w)
    assert theta_w == pytest.approx(theta, rel=1e-9)
    assert np.allclose(x_w, x, atol=1e-9)


@pytest.mark.parametrize("seed", range(3))
def test_weighted_lp_is_min_max_energy_over_battery(paper_scenario, seed: int) -> None:
    s = paper_scenario
    rng = np.random.default_rng(seed)
    rates = rng.uniform(0.2, 3.0, (s.n_nodes, s.slots))
    battery = rng.uniform(0.3, 1.0, s.n_nodes) * 20.0
    theta, x, _ = solve_schedule(s, rates, weights=lifetime_weights(battery))
    # theta is in joules of the largest battery: phi = theta / max B
    assert theta / battery.max() == pytest.approx(_full_weighted_lp(s, rates, battery), rel=1e-6)
    assert np.max(s.slot_energy_j * x.sum(axis=1) / battery) <= theta / battery.max() * (1 + 1e-6)


def test_lifetime_objective_gives_a_weak_battery_less_energy() -> None:
    s = build(paper_config(**{"mission.duration_s": 50.0, "planner.tolerance": 1e-3}))
    battery = np.array([0.5, 1.0, 1.0, 1.0]) * 100.0
    paper = plan_scheme(s, "optimized", battery_j=battery, objective="energy")
    life = plan_scheme(s, "optimized", battery_j=battery, objective="lifetime")
    straight = plan_scheme(s, "straight", battery_j=battery, objective="lifetime")
    assert straight.theta_j == pytest.approx(plan_scheme(s, "straight").theta_j, rel=1e-9)
    first_dead = [np.min(battery / p.node_energy_j()) for p in (paper, life)]
    # the paper's design spends alike on every node: the half battery dies first
    assert np.ptp(paper.node_energy_j()) <= 0.01 * paper.theta_j
    # the weighted one spends half as much on it (all run out together) and lives longer
    e = life.node_energy_j()
    assert e[0] == pytest.approx(0.5 * e[1:].max(), rel=0.02)
    assert first_dead[1] > 1.3 * first_dead[0]
    with pytest.raises(ValueError, match="battery_j"):
        plan_scheme(s, "optimized", battery_j=np.array([1.0, 0.0, 1.0, 1.0]), objective="lifetime")


def test_lifetime_objective_counts_the_initial_charge() -> None:
    # half charged is, for the design, half the battery: the same weights, the same plan
    common = {
        "mission.duration_s": 50.0,
        "planner.tolerance": 1e-3,
        "planner.objective": "lifetime",
    }
    soc = build(paper_config(**common, **{"battery.initial_soc": [0.5, 1.0, 1.0, 1.0]}))
    half = plan_scheme(soc, "optimized", battery_j=np.array([0.5, 1.0, 1.0, 1.0]))
    e = plan_scheme(soc, "optimized").node_energy_j()
    assert e == pytest.approx(half.node_energy_j(), rel=1e-9)
    assert e[0] == pytest.approx(0.5 * e[1:].max(), rel=0.02)


_EVERY_SOLVER_PATH = r"""
import sys
import cvxpy as cp
import numpy as np
import scipy.sparse as sp
from tests.conftest import paper_config
from wsnsim.planning import solve as solve_mod, step
from wsnsim.planning.schedule import block_schedule, solve_schedule, solve_throughput
from wsnsim.scenario import build

s = build(paper_config(**{"mission.duration_s": 30.0, "uav.start_m": [-600, 0], "uav.end_m": [600, 0]}))
q = s.straight_trajectory()
rates = s.rates(q)
# cvxpy path, each solver and a fallback past a solver that is not there
x = cp.Variable(2)
problem = cp.Problem(cp.Minimize(cp.sum(x)), [x >= 1])
for names in (["HIGHS"], ["PIQP"], ["CLARABEL"], ["SCS"], ["NO_SUCH_SOLVER", "HIGHS"]):
    solve_mod.solve(problem, names)
# native LPs, each solver first, and a fallback past a solver that raises
for lp in ("highs", "piqp", "clarabel"):
    theta, xs, _ = solve_schedule(s, rates, lp)
    solve_throughput(s, rates, lp, spread=True)
def broken(*args):
    raise RuntimeError("injected")
solve_mod._LP["piqp"] = broken
solve_mod.solve_lp(np.ones(1), sp.csc_array(-np.ones((1, 1))), -np.ones(1), np.zeros(1), ["piqp", "highs"])
# (P4): native Clarabel and both cvxpy solvers
step.sca_step(s, xs, q)
step.sca_step(s, xs, q, paper=False)
step.sca_step(build(paper_config(**{"mission.duration_s": 30.0, "uav.start_m": [-600, 0],
    "uav.end_m": [600, 0], "planner.qcqp_solver": "scs"})), xs, q)
# exact block rounding (HiGHS MILP)
block_schedule(np.full((2, 2), 0.5), np.array([[1.0, 1.0], [4.0, 4.0]]), np.array([1.0, 4.0]), 3)
print("done")
"""


def test_no_solver_writes_to_stdout(tmp_path) -> None:
    # a fresh process: HiGHS prints its banner from C, once, at its first use in a process
    import subprocess
    import sys
    from pathlib import Path

    root = Path(__file__).resolve().parents[2]
    out = subprocess.run(
        [sys.executable, "-c", _EVERY_SOLVER_PATH],
        cwd=root,
        capture_output=True,
        text=True,
        timeout=300,
        env={"PYTHONPATH": str(root), "PATH": "/usr/bin:/bin"},
    )
    assert out.returncode == 0, out.stderr
    assert out.stdout == "done\n"


def test_zigzag_trajectory_fits_and_widens_to_the_tour() -> None:
    from wsnsim.planning.trajectory import zigzag_trajectory

    for duration, nodes_hit in ((40.0, False), (400.0, True)):
        s = build(paper_config(**{"mission.duration_s": duration}))
        q = zigzag_trajectory(s)
        assert np.array_equal(q[0], s.start_m) and np.array_equal(q[-1], s.end_m)
        assert np.linalg.norm(np.diff(q, axis=0), axis=1).max() <= s.max_step_m * (1 + 1e-9)
        gaps = np.linalg.norm(q[None] - s.nodes_m[:, None], axis=-1).min(axis=1)
        # a long mission passes over every SN (within one slot's flight); a short one cannot
        assert (gaps.max() <= s.max_step_m) == nodes_hit


@pytest.mark.slow
def test_feasibility_phase_escapes_a_stall() -> None:
    # issue 7: from straight flight the max-min throughput alternation stalls at 0.89,
    # yet a trajectory with theta = 1.970 J exists; the design must find one
    s = build(
        paper_config(
            **{
                "sensors.random": {"count": 10, "side_m": 1584.0, "seed": 29761},
                "sensors.data_bits": 19.3e6,
                "mission.duration_s": 94.0,
                "link.outage_target": 0.1,
                "link.fading.k_factor": 1.0,
            }
        )
    )
    plan = plan_scheme(s, "optimized")
    assert plan.feasible, plan.reason
    assert plan.theta_j <= 1.970
    assert np.all(plan.node_bits() >= s.data_bits * (1 - 1e-9))
    assert np.linalg.norm(np.diff(plan.trajectory_m, axis=0), axis=1).max() <= s.max_step_m * (
        1 + 1e-6
    )


def test_best_start_keeps_a_further_start_that_needs_the_feasibility_phase() -> None:
    """Robustness scenario 40 (issue 11): straight and tour end at 2.229 J, zigzag (which
    (P2) cannot serve before its own feasibility phase) at 1.691 J; `best` must keep it."""
    overrides = {
        "sensors.random": {"count": 3, "side_m": 1347.8, "seed": 252774},
        "sensors.data_bits": 2.663e7,
        "mission.duration_s": 94.5,
        "link.outage_target": 1.59e-3,
        "link.fading.k_factor": 3.65,
    }
    plans = {
        start: plan_scheme(
            build(paper_config(**overrides, **{"planner.initial_trajectory": start})),
            "optimized",
        )
        for start in ("best", "zigzag", "straight")
    }
    assert plans["zigzag"].theta_j < 0.9 * plans["straight"].theta_j  # the case is real
    assert plans["best"].theta_j <= plans["zigzag"].theta_j * (1 + 1e-6)


_LARGE = [
    "--set",
    "sensors.random={count: 1000, side_m: 2000, seed: 1}",
    "--set",
    "sensors.data_bits=1e5",
    "--set",
    "mission.duration_s=1000",  # M = 2000 slots
    "--set",
    "planner.schemes=[optimized]",
    "--set",
    "simulation.missions=1",
]


@pytest.mark.slow
@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_a_signal_inside_a_large_design_ends_it_at_once(tmp_path, sig: int) -> None:
    # the first outer iteration's spread LP over every (node, slot) pair runs for minutes
    # inside HiGHS, where Python runs no signal handler: the solvers run in a worker
    # thread, and HiGHS polls for the stop the handler's exception sets
    root = Path(__file__).resolve().parents[2]
    cmd = [sys.executable, "-m", "wsnsim.cli", "plan", "configs/paper.yaml", *_LARGE]
    env = {**os.environ, "PYTHONPATH": str(root), "WSNSIM_PROGRESS_S": "0"}
    proc = subprocess.Popen(
        [*cmd, "--out", str(tmp_path / "o")],
        cwd=root,
        env=env,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
    )
    stderr = proc.stderr
    assert stderr is not None
    lines: list[tuple[float, str]] = []

    def read() -> None:
        lines.extend((time.monotonic(), line) for line in stderr)

    reader = threading.Thread(target=read, daemon=True)
    reader.start()
    deadline = time.monotonic() + 120
    while not any(" 0 it" in line for _, line in lines):  # Algorithm 2 has begun
        assert proc.poll() is None and time.monotonic() < deadline, lines
        time.sleep(0.05)
    time.sleep(2.0)  # inside the first outer iteration's spread LP
    assert proc.poll() is None, lines
    t0 = time.monotonic()
    proc.send_signal(sig)
    try:
        code = proc.wait(timeout=10)
    finally:
        proc.kill()
    reader.join(5)
    said = [(t - t0, line) for t, line in lines if "plan optimized" not in line]
    assert code == 128 + sig, said
    assert [line for _, line in said] == [f"wsnsim: interrupted ({signal.Signals(sig).name})\n"]
    assert said[0][0] < 2.5, f"{said[0][0]:.1f} s from the signal to its message"
    assert not (tmp_path / "o").exists()


def test_a_stalled_spread_step_is_confirmed_from_the_other_schedules(monkeypatch) -> None:
    # Algorithm 2 stops only after the steps from the (P2) vertex and from the spread LP's
    # interior-point schedule also stall, and the gain it tests is the step's own: the
    # spread schedule's eta before the step is 1 + its margin, which must not count
    from wsnsim.planning import design

    calls: list[tuple[str, float, float]] = []
    block_step = design._block_step

    def recording(scenario, d, rates, weights, r, schedule="spread"):
        out = block_step(scenario, d, rates, weights, r, schedule)
        calls.append((schedule, out[1], d.eta_history[-1] if d.eta_history else np.nan))
        return out

    monkeypatch.setattr(design, "_block_step", recording)
    s = build(paper_config(**{"mission.duration_s": 40.0}))
    d = design.optimize(s)
    assert d.converged and [c[0] for c in calls[-3:]] == list(design._STEP_SCHEDULES)
    tol = s.config.planner.tolerance
    assert all(gain < tol for _, gain, _ in calls[-3:])
    # a spread step's last eta is above 1 by about the margin, its gain is not
    schedule, gain, eta_last = calls[-3]
    assert schedule == "spread" and eta_last - 1.0 > gain


def test_spread_schedule_falls_back_on_the_p2_support_before_every_pair(monkeypatch) -> None:
    from wsnsim.planning import schedule
    from wsnsim.planning.errors import PlanningError

    s = build(paper_config())
    rates = s.rates(s.straight_trajectory())
    theta, x, _ = solve_schedule(s, rates)
    masks: list[int] = []
    spread_lp = schedule._spread_lp

    def first_fails(rho, weighted_j, theta_j, keep, solver):
        masks.append(int(keep.sum()))
        if len(masks) == 1:
            raise PlanningError("restricted pairs cannot meet the targets")
        return spread_lp(rho, weighted_j, theta_j, keep, solver)

    monkeypatch.setattr(schedule, "_spread_lp", first_fails)
    xs, _ = schedule.spread_schedule(s, rates, theta, support=x > 0)
    assert len(masks) == 2 and masks[1] < int((rates > 0).sum())
    assert np.all((xs * rates).sum(axis=1) >= s.required_bps_hz * (1 - 1e-6))
    assert np.all(s.slot_energy_j * xs.sum(axis=1) <= theta * (1 + 2e-6))
    assert np.all(xs.sum(axis=0) <= 1 + 1e-9)


def test_a_signal_during_a_small_direct_solver_call_is_raised_after_it() -> None:
    """A small call runs on the main thread, where its solver's callbacks run Python: a
    signal's exception raised in them would be printed and dropped by the native code, so
    the signal only stops the solver, and is raised once the call has returned."""
    import os
    import signal

    from wsnsim.planning.solve import interruptible

    seen = []

    def call(stop) -> int:
        os.kill(os.getpid(), signal.SIGINT)
        for _ in range(10_000):  # bytecodes, as a callback runs: the handler must not raise
            pass
        seen.append(stop.is_set())
        return 7

    with pytest.raises(KeyboardInterrupt):
        interruptible(call, 10)
    assert seen == [True]
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler  # restored
