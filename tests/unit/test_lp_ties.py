"""The design's schedule does not depend on which LP solver found the optimum (issue 11).

(P2) is degenerate: many schedules x reach the optimal theta, and HiGHS
(simplex, a vertex) and PIQP / Clarabel (interior point, near the centre of
the optimal face) return different ones. Algorithm 2's trajectory step must
follow the same x whichever solved (P2).
"""

from __future__ import annotations

import numpy as np
import pytest

from tests.conftest import paper_config
from wsnsim.planning.schedule import solve_schedule, solve_throughput, spread_schedule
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
def test_spread_schedule_is_the_same_whichever_solver_found_theta(scenario, seed: int) -> None:
    s = scenario
    rates = _rates(s, seed)
    found = {lp: solve_schedule(s, rates, lp) for lp in SOLVERS}
    thetas = np.array([found[lp][0] for lp in SOLVERS])
    assert thetas.max() / thetas.min() - 1 < 1e-5  # one optimum ...
    # ... reached by different schedules (else this test would show nothing)
    assert max(np.abs(found[lp][1] - found["highs"][1]).max() for lp in SOLVERS) > 1e-3
    spread = {lp: spread_schedule(s, rates, found[lp][0])[0] for lp in SOLVERS}
    for lp in SOLVERS:  # the same vertex, moved only by the solvers' 1e-7 in theta
        np.testing.assert_array_equal(spread[lp] > 1e-7, spread["highs"] > 1e-7)
        np.testing.assert_allclose(spread[lp], spread["highs"], atol=1e-4)
    x = spread["highs"]
    ratio = (x * rates).sum(axis=1) / s.required_bps_hz
    assert np.all(ratio >= 1 - 1e-6)  # every target still met ...
    assert np.all(s.slot_energy_j * x.sum(axis=1) <= thetas.max() * (1 + 2e-6))  # ... within theta
    assert np.all(x.sum(axis=0) <= 1 + 1e-9)
    # the surplus is spread: the objective is the full LP's (only the best slots enter ours)
    best = _full_spread_optimum(s, rates, thetas.min())
    assert np.minimum(ratio, 2).sum() == pytest.approx(best, rel=1e-4)
    assert np.minimum(ratio, 2).sum() > s.n_nodes + 1e-3  # surplus for nodes below theta


@pytest.mark.parametrize("seed", range(2))
def test_throughput_spread_is_the_same_whichever_solver(scenario, seed: int) -> None:
    s = scenario
    rates = _rates(s, seed) * 0.02  # targets out of reach: eta < 1, as in the feasibility phase
    out = {lp: solve_throughput(s, rates, lp, spread=True) for lp in SOLVERS}
    assert 0 < out["highs"][0] < 1
    for lp in SOLVERS:
        assert out[lp][0] == pytest.approx(out["highs"][0], rel=1e-6)
        np.testing.assert_array_equal(out[lp][1] > 1e-7, out["highs"][1] > 1e-7)
        np.testing.assert_allclose(out[lp][1], out["highs"][1], atol=1e-4)
