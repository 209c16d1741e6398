"""Trajectory for a given schedule: the QCQP (P4) and Algorithm 1 (successive convex optimisation).

With the lower bound (13)-(16) at the local point Q^l, node k's throughput is

    sum_m x_k[m] R^lb_k[m] = g_k + sum_m c_k[m] (2 w_k . q[m] - ||q[m]||^2)

where c_k[m] = x_k[m] I_k[m] >= 0 and g_k = sum_m x_k[m] (A_k[m] + I_k[m]
(||q^l[m] - w_k||^2 - ||w_k||^2)). Only the (k, m) with x_k[m] > 0 enter, so
(P4) is built on that support (a few per slot) with ||q[m]||^2 as an epigraph
variable: its size grows with M, not K M. Lengths are in km inside the solver.

(P4) is rebuilt at each step from constants: the support changes with x, and
cvxpy's DPP compilation of K x M parameter products costs more than a fresh
build (it runs out of memory at K=50, M=2000).
"""

from __future__ import annotations

import cvxpy as cp
import numpy as np
import scipy.sparse as sp

from wsnsim.planning.solve import QCQP_SOLVERS, solve
from wsnsim.scenario import Scenario

__all__ = [
    "accel_steps_m",
    "flight_constraints",
    "flyable",
    "flyable_projection",
    "run_sca",
    "sca_step",
    "taylor_terms",
    "throughput_ratio",
]

_KM = 1000.0
_MARGIN = 1e-6  # constraints are posed this much (relative) tighter than the limits they keep


def accel_steps_m(trajectory_m: np.ndarray) -> np.ndarray:
    """||q[m+1] - 2 q[m] + q[m-1]|| (m) for m = 0 .. M-1, with q[-1] = q[0] and q[M] = q[M-1]
    (at rest before and after the mission): the first and last entries are the first and
    last step lengths. Shape (M,)."""
    q = np.vstack([trajectory_m[:1], trajectory_m, trajectory_m[-1:]])
    return np.linalg.norm(q[2:] - 2.0 * q[1:-1] + q[:-2], axis=1)


def flyable(scenario: Scenario, trajectory_m: np.ndarray, rtol: float = 1e-6) -> bool:
    """Within V_max and a_max (when set) to `rtol`, at q_0 and q_F: what every plan keeps."""
    s = scenario
    steps = np.linalg.norm(np.diff(trajectory_m, axis=0), axis=1)
    ok = steps.max(initial=0.0) <= s.max_step_m * (1 + rtol)
    ok &= bool(np.allclose(trajectory_m[[0, -1]], [s.start_m, s.end_m], rtol=0, atol=1e-9))
    if s.max_accel_step_m is not None:
        ok &= accel_steps_m(trajectory_m).max() <= s.max_accel_step_m * (1 + rtol)
    return bool(ok)


def flight_constraints(scenario: Scenario, q: cp.Variable) -> list[cp.Constraint]:
    """(9), (10) and, with `uav.max_accel_mps2`, the acceleration limit from rest to rest.

    `q` is the (M, 2) trajectory in km. All convex (second-order cones).
    """
    s = scenario
    cons = [
        cp.norm(q[1:] - q[:-1], 2, axis=1) <= s.max_step_m / _KM,  # (9)
        q[0] == s.start_m / _KM,  # (10)
        q[-1] == s.end_m / _KM,
    ]
    if s.max_accel_step_m is not None:
        padded = cp.vstack([q[:1], q, q[-1:]])
        second = padded[2:] - 2 * padded[1:-1] + padded[:-2]
        cons.append(cp.norm(second, 2, axis=1) <= s.max_accel_step_m * (1 - _MARGIN) / _KM)
    return cons


def flyable_projection(
    scenario: Scenario, trajectory_m: np.ndarray, solver: str = "clarabel"
) -> np.ndarray:
    """The flyable trajectory (`flight_constraints`) nearest to `trajectory_m` in the
    least-squares sense, (M, 2) m; `trajectory_m` itself when it already is flyable."""
    if flyable(scenario, trajectory_m):
        return trajectory_m
    q = cp.Variable((scenario.slots, 2), name="q_km")
    problem = cp.Problem(
        cp.Minimize(cp.sum_squares(q - trajectory_m / _KM)), flight_constraints(scenario, q)
    )
    solve(problem, _order(solver))
    q_new = q.value * _KM
    q_new[0], q_new[-1] = scenario.start_m, scenario.end_m
    return q_new


def flyable_start(
    scenario: Scenario, trajectory_m: np.ndarray, solver: str = "clarabel"
) -> np.ndarray:
    """A starting trajectory for Algorithm 2 that every later iterate can improve on:
    `trajectory_m` made flyable (`flyable_projection`)."""
    return flyable_projection(scenario, np.asarray(trajectory_m, float), solver)


def _order(solver: str) -> list:
    return [QCQP_SOLVERS[solver], *(v for n, v in QCQP_SOLVERS.items() if n != solver)]


def taylor_terms(scenario: Scenario, trajectory_m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """A_{k,l}[m] (bps/Hz) and I_{k,l}[m] (bps/Hz per m^2) of (14)-(15) at Q^l, each (K, M)."""
    j = scenario.altitude_m**2 + np.sum(
        (trajectory_m[None, :, :] - scenario.nodes_m[:, None, :]) ** 2, axis=-1
    )  # J_{k,l}[m] (16), m^2
    half = scenario.exponent / 2.0
    gamma = scenario.snr_scale[:, None]  # F^{-1}(eps) P beta0 / (sigma^2 Gamma)
    a = np.log2(1.0 + gamma / j**half)
    i = gamma * half * np.log2(np.e) / (j * (j**half + gamma))
    return a, i


def throughput_ratio(scenario: Scenario, x: np.ndarray, trajectory_m: np.ndarray) -> float:
    """min_k sum_m x_k[m] R_k[m] / r_k along a trajectory: the objective eta of (P3)."""
    return float(
        np.min(np.sum(x * scenario.rates(trajectory_m), axis=1) / scenario.required_bps_hz)
    )


def sca_step(
    scenario: Scenario, x: np.ndarray, trajectory_m: np.ndarray, solver: str = "clarabel"
) -> tuple[float, np.ndarray, float]:
    """Solve (P4) at Q^l = trajectory_m for schedule x: (eta_lb, Q^{l+1} (M, 2) m, seconds)."""
    s = scenario
    k_idx, m_idx = np.nonzero(x > 0)
    a, i = taylor_terms(s, trajectory_m)
    a, i, xs = a[k_idx, m_idx], i[k_idx, m_idx], x[k_idx, m_idx]
    w = s.nodes_m[k_idx]
    d2 = np.sum((trajectory_m[m_idx] - w) ** 2, axis=1)
    g = np.bincount(k_idx, xs * (a + i * (d2 - np.sum(w**2, axis=1))), minlength=s.n_nodes)
    # per-node sums of c_j u_j as one sparse (K x support) matrix, scaled by 1/r_k
    c = xs * i * _KM**2
    agg = sp.csr_array(
        (c / s.required_bps_hz[k_idx], (k_idx, np.arange(len(k_idx)))),
        shape=(s.n_nodes, len(k_idx)),
    )

    q = cp.Variable((s.slots, 2), name="q_km")
    sq = cp.Variable(s.slots, name="sq_km2")  # >= ||q[m]||^2, tight where it matters
    eta = cp.Variable(name="eta_lb")
    u = 2.0 * cp.sum(cp.multiply(w / _KM, q[m_idx]), axis=1) - sq[m_idx]
    problem = cp.Problem(
        cp.Maximize(eta),
        [
            g / s.required_bps_hz + agg @ u >= eta,  # (17)
            cp.sum(cp.square(q), axis=1) <= sq,
            *flight_constraints(s, q),
        ],
    )
    seconds = solve(problem, _order(solver))
    q_new = q.value * _KM
    q_new[0], q_new[-1] = s.start_m, s.end_m  # exact end points, not to solver tolerance
    return float(eta.value), q_new, seconds


def run_sca(
    scenario: Scenario,
    x: np.ndarray,
    trajectory_m: np.ndarray,
    tolerance: float,
    max_iterations: int,
    solver: str = "clarabel",
) -> tuple[np.ndarray, list[float], float]:
    """Algorithm 1 from Q^0 = trajectory_m for fixed x.

    Stops when the fractional increase of the true (P3) objective is below
    `tolerance`. A step is accepted only if it does not lower that objective
    (the SCA guarantee, kept against solver inaccuracy).
    Returns (Q, true eta after each accepted step, seconds in the solver).
    """
    q = trajectory_m
    eta = throughput_ratio(scenario, x, q)
    history, seconds = [], 0.0
    for _ in range(max_iterations):
        _, q_new, t = sca_step(scenario, x, q, solver)
        seconds += t
        eta_new = throughput_ratio(scenario, x, q_new)
        if eta_new < eta:
            break
        gain = (eta_new - eta) / abs(eta) if eta else np.inf
        q, eta = q_new, eta_new
        history.append(eta)
        if gain < tolerance:
            break
    return q, history, seconds
