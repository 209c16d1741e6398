"""Fair peers of wsnsim's planner: Algorithm 2 as a careful user would write it with cvxpy.

Two peers, both written from the paper alone, sharing nothing with
`wsnsim.planning` but the scenario's numbers (`Scenario.rates`, node positions,
targets) and the Taylor terms (14)-(15) at the local trajectory:

- `fair_plan(..., p4="rebuilt")`, the straightforward port: (P2) and (P4) rebuilt
  at every iteration from whole-array expressions (no Python loop over slots
  or nodes). (P2) is the full K x M LP, rows scaled to O(1), solved by HiGHS
  (a simplex/IPM LP solver with crossover: vertex solutions); (P4) is the
  concave lower bound (13)-(16) over every (k, m) pair, lengths in km,
  solved by Clarabel. The paper's stopping rules, the same tolerance.
- `fair_plan(..., p4="dpp")`, the build-once peer: (P4) built once with cvxpy
  Parameters (DPP) for what changes between SCA steps, the sqrt-weighted
  distance coefficients sqrt(x_k[m] I_k[m] / r_k) and each node's constant
  term, and re-solved with new parameter values (cvxpy then skips
  canonicalisation). The throughput lower bound of node k is
  b_k - sum_m (sqrt(c_k[m]) ||q[m] - w_k||)^2, a sum of squares of
  parameter-affine expressions. (P2) is rebuilt as above: its R_k[m] enter
  as a K x M product with the variable, which costs more to compile under
  DPP than a fresh LP build. `p4="dpp-epigraph"` is a second DPP form: the
  weights c_k[m] as a K x M Parameter multiplying an epigraph variable of
  ||q[m]||^2 and q itself (fewer cones, a larger parameter tensor).

Both use the paper's stopping rules: an SCA step is kept unless it lowers the
true eta by more than round-off (keeping equal-eta steps matters: with vertex
LP solutions a step that cannot raise eta still moves q, and (P2) then finds
a lower theta; refusing it stalls Algorithm 2 at theta = 0.2347 J on the
paper scenario); Algorithm 2 stops when theta falls by less than kappa.

Both return (theta J, outer iterations, wall s, solver s).
"""

from __future__ import annotations

import os
import sys
import time
from collections.abc import Iterator
from contextlib import contextmanager

import cvxpy as cp
import numpy as np
import scipy.sparse as sp

from wsnsim.planning.trajectory import taylor_terms
from wsnsim.scenario import Scenario

__all__ = ["PEERS", "DppP4", "DppP4Epigraph", "FairP4", "fair_p2", "fair_plan"]

KM = 1000.0
LP_SOLVER = cp.HIGHS
LP_OPTIONS: dict = {"highs_options": {"output_flag": False}}
ACCEPT_RTOL = 1e-9  # an SCA step is kept unless it lowers eta by more than round-off


@contextmanager
def _quiet_stdout() -> Iterator[None]:
    """File descriptor 1 to /dev/null: HiGHS prints its banner there whatever the options."""
    sys.stdout.flush()
    saved = os.dup(1)
    null = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(null, 1)
        yield
    finally:
        os.dup2(saved, 1)
        os.close(saved)
        os.close(null)


def _solver_s(problem: cp.Problem) -> float:
    return float(problem.solver_stats.solve_time or 0.0)


def fair_p2(s: Scenario, rates: np.ndarray) -> tuple[float, np.ndarray, float]:
    """(P2) as one whole-array LP (HiGHS): (theta J, x (K, M), solver s)."""
    k_n, m_n = rates.shape
    rho = rates / s.required_bps_hz[:, None]  # each node's row scaled: sum_m x rho >= 1
    x = cp.Variable((k_n, m_n), nonneg=True)
    theta = cp.Variable()
    problem = cp.Problem(
        cp.Minimize(theta),
        [
            cp.multiply(s.slot_energy_j, cp.sum(x, axis=1)) <= theta,
            cp.sum(cp.multiply(rho, x), axis=1) >= 1.0,
            cp.sum(x, axis=0) <= 1.0,
        ],
    )
    with _quiet_stdout():
        problem.solve(solver=LP_SOLVER, **LP_OPTIONS)
    if problem.status != cp.OPTIMAL:
        raise RuntimeError(f"(P2): {problem.status}")
    return float(theta.value), np.clip(x.value, 0.0, 1.0), _solver_s(problem)


def _terms(s: Scenario, x: np.ndarray, q_l: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(c (K, M) per km^2, b (K,)): node k's bound / r_k is b_k - sum_m c_km ||q_m - w_k||^2_km."""
    a, i = taylor_terms(s, q_l)
    d2_l = np.sum((q_l[None] - s.nodes_m[:, None]) ** 2, axis=-1)  # m^2
    r = s.required_bps_hz[:, None]
    c = x * i * KM**2 / r
    b = np.sum(x * (a + i * d2_l) / r, axis=1)
    return c, b


class FairP4:
    """(P4) rebuilt at every call from whole arrays."""

    def __init__(self, s: Scenario) -> None:
        self.s = s

    def __call__(self, x: np.ndarray, q_l: np.ndarray) -> tuple[np.ndarray, float]:
        s = self.s
        c, b = _terms(s, x, q_l)
        w = s.nodes_m / KM
        q = cp.Variable((s.slots, 2))
        eta = cp.Variable()
        sq = cp.sum(cp.square(q), axis=1)  # ||q[m]||^2, km^2
        # sum_m c_km ||q_m - w_k||^2 = c @ ||q||^2 - 2 w_k . (c @ q)_k + ||w_k||^2 sum_m c_km
        quad = c @ sq - 2.0 * cp.sum(cp.multiply(w, c @ q), axis=1) + c.sum(1) * np.sum(w**2, 1)
        problem = cp.Problem(
            cp.Maximize(eta),
            [
                b - quad >= eta,
                cp.norm(q[1:] - q[:-1], 2, axis=1) <= s.max_step_m / KM,
                q[0] == s.start_m / KM,
                q[-1] == s.end_m / KM,
            ],
        )
        problem.solve(solver=cp.CLARABEL)
        if problem.status not in (cp.OPTIMAL, cp.OPTIMAL_INACCURATE):
            raise RuntimeError(f"(P4): {problem.status}")
        return q.value * KM, _solver_s(problem)


class DppP4:
    """(P4) built once; each call only sets the Parameters and solves."""

    def __init__(self, s: Scenario) -> None:
        self.s = s
        k_n, m_n = s.n_nodes, s.slots
        self.sqrt_c = cp.Parameter((k_n * m_n, 1), nonneg=True)  # node-major: row k*M + m
        self.b = cp.Parameter(k_n)
        self.q = cp.Variable((m_n, 2))
        self.eta = cp.Variable()
        repeat = sp.csr_array(sp.vstack([sp.eye_array(m_n)] * k_n))  # q[m] for each (k, m)
        w_rep = np.repeat(s.nodes_m / KM, m_n, axis=0)
        per_node = sp.csr_array(sp.kron(sp.eye_array(k_n), np.ones((1, m_n))))
        dist = cp.multiply(self.sqrt_c, repeat @ self.q - w_rep)  # sqrt(c_km) (q_m - w_k)
        self.problem = cp.Problem(
            cp.Maximize(self.eta),
            [
                self.b - per_node @ cp.sum(cp.square(dist), axis=1) >= self.eta,
                cp.norm(self.q[1:] - self.q[:-1], 2, axis=1) <= s.max_step_m / KM,
                self.q[0] == s.start_m / KM,
                self.q[-1] == s.end_m / KM,
            ],
        )
        assert self.problem.is_dpp()

    def __call__(self, x: np.ndarray, q_l: np.ndarray) -> tuple[np.ndarray, float]:
        c, b = _terms(self.s, x, q_l)
        self.sqrt_c.value = np.sqrt(c).reshape(-1, 1)
        self.b.value = b
        self.problem.solve(solver=cp.CLARABEL)
        if self.problem.status not in (cp.OPTIMAL, cp.OPTIMAL_INACCURATE):
            raise RuntimeError(f"(P4): {self.problem.status}")
        return self.q.value * KM, _solver_s(self.problem)


class DppP4Epigraph:
    """(P4) built once, weights c as a K x M Parameter on an epigraph of ||q[m]||^2."""

    def __init__(self, s: Scenario) -> None:
        self.s = s
        k_n, m_n = s.n_nodes, s.slots
        self.c = cp.Parameter((k_n, m_n), nonneg=True)
        self.b = cp.Parameter(k_n)
        self.q = cp.Variable((m_n, 2))
        sq = cp.Variable(m_n)
        self.eta = cp.Variable()
        w = s.nodes_m / KM
        lin = 2.0 * cp.sum(cp.multiply(w, self.c @ self.q), axis=1)
        self.problem = cp.Problem(
            cp.Maximize(self.eta),
            [
                self.b - self.c @ sq + lin >= self.eta,
                cp.sum(cp.square(self.q), axis=1) <= sq,
                cp.norm(self.q[1:] - self.q[:-1], 2, axis=1) <= s.max_step_m / KM,
                self.q[0] == s.start_m / KM,
                self.q[-1] == s.end_m / KM,
            ],
        )
        assert self.problem.is_dpp()

    def __call__(self, x: np.ndarray, q_l: np.ndarray) -> tuple[np.ndarray, float]:
        c, b = _terms(self.s, x, q_l)
        self.c.value = c
        self.b.value = b - c.sum(1) * np.sum((self.s.nodes_m / KM) ** 2, 1)
        self.problem.solve(solver=cp.CLARABEL)
        if self.problem.status not in (cp.OPTIMAL, cp.OPTIMAL_INACCURATE):
            raise RuntimeError(f"(P4): {self.problem.status}")
        return self.q.value * KM, _solver_s(self.problem)


def _eta(s: Scenario, x: np.ndarray, q: np.ndarray) -> float:
    return float(np.min((x * s.rates(q)).sum(axis=1) / s.required_bps_hz))


PEERS = {"rebuilt": FairP4, "dpp": DppP4, "dpp-epigraph": DppP4Epigraph}
"""(P4) formulations: name -> class built once per plan, called once per SCA step."""


def fair_plan(
    s: Scenario, tolerance: float, p4: str = "rebuilt", max_outer: int = 2000, max_inner: int = 50
) -> tuple[float, int, float, float]:
    """Algorithm 2 with Algorithm 1 inside, the paper's stopping rules, (P4) from `PEERS[p4]`.

    Returns (theta J, outer iterations, wall s, seconds inside the solvers).
    """
    t0 = time.perf_counter()
    step = PEERS[p4](s)
    q = s.straight_trajectory()
    theta, x, solver_s = fair_p2(s, s.rates(q))
    outer = 0
    for outer in range(1, max_outer + 1):  # noqa: B007 (reported after the loop)
        eta = _eta(s, x, q)
        for _ in range(max_inner):  # Algorithm 1: SCA steps, each accepted if eta does not drop
            q_new, t = step(x, q)
            solver_s += t
            eta_new = _eta(s, x, q_new)
            if eta_new < eta * (1.0 - ACCEPT_RTOL):
                break
            gain = (eta_new - eta) / eta
            q, eta = q_new, eta_new
            if gain < tolerance:
                break
        theta_new, x_new, t = fair_p2(s, s.rates(q))
        solver_s += t
        done = (theta - theta_new) / theta < tolerance
        if theta_new <= theta:
            theta, x = theta_new, x_new
        if done:
            break
    return theta, outer, time.perf_counter() - t0, solver_s
