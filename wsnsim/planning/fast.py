"""(P4) with only the paper's constraints, for Clarabel's own interface (no modelling layer).

The conic program of the trajectory step (see `step` for the bound and its support):
variables z = [q (M x 2, km, row-major), sq (the slots S that x uses), eta];

    min -eta  s.t.  q[0] = q_0, q[M-1] = q_F                       (zero cone)
                    eta <= g_k + sum_j a_kj (2 w_j . q[m_j] - sq[m_j])  (K rows)
                    ||(2 q[m], sq[m] - 1)|| <= sq[m] + 1, m in S      (||q[m]||^2 <= sq[m])
                    ||q[m+1] - q[m]|| <= D_max                       (9)

built from sparse arrays in one pass (`conic.Program`). cvxpy's compilation of (P4)
costs about twenty times Clarabel's solve at the paper's sizes; `step.sca_step` uses
this form where (P4) has only the paper's constraints (`applies`).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from wsnsim.planning.conic import Program
from wsnsim.scenario import Scenario

if TYPE_CHECKING:
    from wsnsim.planning.step import Linearised

__all__ = ["applies", "node_rows", "sca_step", "speed_cones", "square_cones"]

_KM = 1000.0


def applies(scenario: Scenario) -> bool:
    """True when (P4) without a UAV-energy budget has only the paper's constraints (no
    acceleration limit) and Clarabel is the (P4) solver."""
    uav, planner = scenario.config.uav, scenario.config.planner
    return getattr(uav, "max_accel_mps2", None) is None and planner.qcqp_solver == "clarabel"


def sca_step(scenario: Scenario, lin: Linearised) -> tuple[float, np.ndarray, float]:
    """(P4) for the bound `lin` at Q^l: (eta_lb, Q^{l+1} (M, 2) m, seconds). Raises
    SolverError on any status but Solved or AlmostSolved."""
    s = scenario
    m_n = s.slots
    prog = Program()
    q = prog.var(2 * m_n).reshape(m_n, 2)
    # sq only in the slots some node uses: elsewhere it would sit in its own cone alone
    used, pos = np.unique(lin.m_idx, return_inverse=True)
    sq = prog.var(len(used))
    eta = prog.var(1)
    ends = np.r_[s.start_m, s.end_m][:, None] / _KM
    prog.add("zero", 4, 1, [(0, np.arange(4), q[[0, 0, -1, -1], [0, 1, 0, 1]], -1.0)], ends)
    node_rows(prog, s, lin, q, sq[pos], eta)
    square_cones(prog, q[used], sq)
    speed_cones(prog, s, q)
    prog.objective = (eta, -np.ones(1))
    # with iterative refinement, and a failure of any kind (an infeasibility certificate
    # too) sends the step to the next backend
    z, seconds = prog.solve("native P4", refinements=(True,), certify=False)
    q_new = z[q] * _KM
    q_new[0], q_new[-1] = s.start_m, s.end_m  # exact end points, not to solver tolerance
    return float(z[eta[0]]), q_new, seconds


def node_rows(
    prog: Program, s: Scenario, lin: Linearised, q: np.ndarray, sq: np.ndarray, eta: np.ndarray
) -> None:
    """eta <= g_k + sum_j coef_j (2 w_j . q[m_j] - sq_j) for every node k: `sq` the columns
    of ||q[m_j]||^2 per support entry j, q the (M, 2) columns (km)."""
    w = s.nodes_m[lin.k_idx] / _KM
    terms = [(0, lin.k_idx, q[lin.m_idx, d], 2 * lin.coef * w[:, d]) for d in range(2)]
    terms += [(0, lin.k_idx, sq, -lin.coef), (0, np.arange(s.n_nodes), eta, -1.0)]
    prog.add("nonneg", s.n_nodes, 1, terms, lin.g[:, None])


def square_cones(prog: Program, q: np.ndarray, sq: np.ndarray) -> None:
    """||q[m]||^2 <= sq[m] as the cones (sq + 1, 2 q, sq - 1): q (S, 2), sq (S,) columns."""
    i = np.arange(len(sq))
    terms = [(0, i, sq, 1.0), (1, i, q[:, 0], 2.0), (2, i, q[:, 1], 2.0), (3, i, sq, 1.0)]
    const = np.zeros((len(sq), 4))
    const[:, 0], const[:, 3] = 1.0, -1.0
    prog.add("soc", len(sq), 4, terms, const)


def speed_cones(prog: Program, s: Scenario, q: np.ndarray) -> None:
    """(9) as the cones (D_max, q[m+1] - q[m]): q the (M, 2) columns (km)."""
    m_n = s.slots
    i = np.arange(m_n - 1)
    const = np.zeros((m_n - 1, 3))
    const[:, 0] = s.max_step_m / _KM
    terms = [
        (1 + d, i, col, sign) for d in range(2) for col, sign in ((q[1:, d], 1), (q[:-1, d], -1))
    ]
    prog.add("soc", m_n - 1, 3, terms, const)
