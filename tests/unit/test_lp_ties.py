"""The design does not depend on which LP solver `planner.lp_solver` names (issue 11).

(P2) is degenerate: many schedules x reach the optimal theta, and HiGHS
(simplex, a vertex) and PIQP / Clarabel (interior point, near the centre of
the optimal face) return different ones. Algorithm 2's trajectory step
follows the x it is given into different local optima, so its iterates are
HiGHS's whatever the choice, and the chosen solver solves (P2) on the result.
"""

from __future__ import annotations

import numpy as np
import pytest

from tests.conftest import paper_config
from wsnsim.planning import plan_scheme
from wsnsim.planning.schedule import (
    interior_schedule,
    solve_schedule,
    solve_throughput,
    spread_schedule,
)
from wsnsim.scenario import build

SOLVERS = ("highs", "piqp", "clarabel")


@pytest.fixture(scope="module")
def scenario():
    return build(paper_config())


def _rates(s, seed: int) -> np.ndarray:
    # continuous random rates (as along a trajectory): (P2) still has many optima, since
    # the nodes below theta can take their data from many slot mixes
    rng = np.random.default_rng(seed)
    return rng.uniform(0.05, 1.5, (s.n_nodes, s.slots))


def _full_spread_optimum(s, rates: np.ndarray, theta_j: float) -> float:
    """max sum_k min(ratio_k, 2) over every pair, by cvxpy: an independent oracle."""
    import cvxpy as cp

    x = cp.Variable(rates.shape, nonneg=True)
    ratio = cp.sum(cp.multiply(rates / s.required_bps_hz[:, None], x), axis=1)
    cons = [
        cp.multiply(s.slot_energy_j, cp.sum(x, axis=1)) <= theta_j * (1 + 1e-6),
        cp.sum(x, axis=0) <= 1,
        ratio >= 1,
    ]
    problem = cp.Problem(cp.Maximize(cp.sum(cp.minimum(ratio, 2))), cons)
    problem.solve(solver=cp.CLARABEL)
    return float(problem.value)


@pytest.mark.parametrize("seed", range(3))
def test_spread_schedule_is_a_spread_optimum_of_p2(scenario, seed: int) -> None:
    s = scenario
    rates = _rates(s, seed)
    found = {lp: solve_schedule(s, rates, lp) for lp in SOLVERS}
    thetas = np.array([found[lp][0] for lp in SOLVERS])
    assert thetas.max() / thetas.min() - 1 < 1e-5  # one optimum ...
    # ... reached by different schedules (else this test would show nothing)
    assert max(np.abs(found[lp][1] - found["highs"][1]).max() for lp in SOLVERS) > 1e-3
    x = spread_schedule(s, rates, thetas.min())[0]
    ratio = (x * rates).sum(axis=1) / s.required_bps_hz
    assert np.all(ratio >= 1 - 1e-6)  # every target still met ...
    assert np.all(s.slot_energy_j * x.sum(axis=1) <= thetas.max() * (1 + 2e-6))  # ... within theta
    assert np.all(x.sum(axis=0) <= 1 + 1e-9)
    # the surplus is spread: the objective is the full LP's (only the best slots enter ours)
    best = _full_spread_optimum(s, rates, thetas.min())
    assert np.minimum(ratio, 2).sum() == pytest.approx(best, rel=1e-4)
    assert np.minimum(ratio, 2).sum() > s.n_nodes + 1e-3  # surplus for nodes below theta


@pytest.mark.parametrize("seed", range(2))
def test_throughput_spread_keeps_the_max_min_optimum(scenario, seed: int) -> None:
    s = scenario
    rates = _rates(s, seed) * 0.02  # targets out of reach: eta < 1, as in the feasibility phase
    eta, x, _ = solve_throughput(s, rates, spread=True)
    eta_vertex, x_vertex, _ = solve_throughput(s, rates)
    assert 0 < eta == eta_vertex < 1
    ratio = (x * rates).sum(axis=1) / s.required_bps_hz
    assert np.all(ratio >= eta * (1 - 2e-6))  # every node keeps the bottleneck's eta ...
    assert np.all(x.sum(axis=0) <= 1 + 1e-9)
    vertex = (x_vertex * rates).sum(axis=1) / s.required_bps_hz
    # ... and the surplus beyond it is at least the max-min vertex's
    assert np.minimum(ratio / eta, 2).sum() >= np.minimum(vertex / eta, 2).sum() - 1e-6


# two random scenarios of benchmarks/bench_robust.py (indices 86 and 129) whose designs
# were 1 % and 7 % apart between LP solvers when every iterate took the chosen solver's x
RANDOM = {
    86: {"count": 3, "side_m": 1095.4, "seed": 682913, "T": 40.5, "S": 26.09e6,
         "eps": 0.00567, "k": 8.73},
    129: {"count": 6, "side_m": 1325.5, "seed": 139523, "T": 73.0, "S": 24.5e6,
          "eps": 0.0743, "k": 1.64},
}  # fmt: skip


@pytest.mark.parametrize("index", sorted(RANDOM))
def test_the_design_is_the_same_whichever_lp_solver(index: int) -> None:
    r = RANDOM[index]
    plans = {}
    for lp in SOLVERS:
        cfg = paper_config(
            **{
                "uav.start_m": [-800.0, 0.0],
                "uav.end_m": [800.0, 0.0],
                "sensors.random": {k: r[k] for k in ("count", "side_m", "seed")},
                "mission.duration_s": r["T"],
                "sensors.data_bits": r["S"],
                "link.outage_target": r["eps"],
                "link.fading.k_factor": r["k"],
                "planner.initial_trajectory": "best",
                "planner.lp_solver": lp,
            }
        )
        plans[lp] = plan_scheme(sc := build(cfg), "optimized")
    ref = plans["highs"]
    assert ref.feasible
    for lp in SOLVERS:  # one trajectory; theta and schedule each solver's own (P2) on it
        p = plans[lp]
        np.testing.assert_array_equal(p.trajectory_m, ref.trajectory_m)
        assert p.theta_j == pytest.approx(ref.theta_j, rel=1e-6)
        assert np.all((p.x * p.rate_bps_hz).sum(axis=1) >= sc.required_bps_hz * (1 - 1e-6))
        assert np.all(sc.slot_energy_j * p.x.sum(axis=1) <= p.theta_j * (1 + 1e-6))


def test_interior_schedule_is_optimal_and_spreads_each_node(scenario) -> None:
    # constant rates: node k needs its data in c_k = r_k / R_k slots, theta = max_k E_k c_k
    # (closed form); any c_k of the many equal slots is optimal, and a vertex uses few
    s = scenario
    k, m = s.n_nodes, s.slots
    per_slot = 2 * k * s.required_bps_hz / m * (1 + np.arange(k))  # node k: c_k = m/(2k(k+1))
    rates = np.repeat(per_slot[:, None], m, axis=1)
    theta = float(np.max(s.slot_energy_j * s.required_bps_hz / per_slot))
    x, _ = interior_schedule(s, rates)
    assert np.max(s.slot_energy_j * x.sum(axis=1)) == pytest.approx(theta, rel=1e-9)
    assert np.all((x * rates).sum(axis=1) >= s.required_bps_hz * (1 - 1e-9))
    assert np.all(x.sum(axis=0) <= 1 + 1e-9) and np.all(x >= -1e-12)
    _, vertex, _ = solve_schedule(s, rates, "highs")
    spread, at_vertex = (x > 1e-9).sum(axis=1), (vertex > 1e-9).sum(axis=1)
    assert np.all(spread >= 2 * at_vertex), (spread, at_vertex)
