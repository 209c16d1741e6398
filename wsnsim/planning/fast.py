"""(P4) handed to Clarabel's own interface: the trajectory step without a modelling layer.

The same conic program as `trajectory.sca_step` (see there for the bound and
the support): variables z = [q (M x 2, km, row-major), sq (the slots S that x uses), eta];

    min -eta  s.t.  q[0] = q_0, q[M-1] = q_F                       (zero cone)
                    eta <= g_k / r_k + sum_j a_kj (2 w_j . q[m_j] - sq[m_j])  (K rows)
                    ||(2 q[m], sq[m] - 1)|| <= sq[m] + 1, m in S      (||q[m]||^2 <= sq[m])
                    ||q[m+1] - q[m]|| <= D_max                       (9)

built from sparse arrays in one pass (no per-slot Python objects but the
cone list). cvxpy's compilation of (P4) costs about twenty times Clarabel's
solve at the paper's sizes; this form is used where (P4) has only the
paper's constraints (`applies`), and `trajectory.sca_step` everywhere else.
"""

from __future__ import annotations

import time

import clarabel
import numpy as np
import scipy.sparse as sp

from wsnsim.planning.errors import SolverError
from wsnsim.planning.solve import no_stdout
from wsnsim.planning.trajectory import taylor_terms
from wsnsim.scenario import Scenario

__all__ = ["applies", "sca_step"]

_KM = 1000.0


def applies(scenario: Scenario) -> bool:
    """True when (P4) without a UAV-energy budget has only the paper's constraints (no
    acceleration limit) and Clarabel is the (P4) solver. With a budget, the caller keeps
    this step only when it is within the budget (as `trajectory.sca_step` does first)."""
    uav, planner = scenario.config.uav, scenario.config.planner
    return getattr(uav, "max_accel_mps2", None) is None and planner.qcqp_solver == "clarabel"


def sca_step(
    scenario: Scenario,
    x: np.ndarray,
    trajectory_m: np.ndarray,
    trust_m: float | None = None,
    binding: np.ndarray | None = None,
) -> tuple[float, np.ndarray, float]:
    """(P4) at Q^l = trajectory_m for schedule x: (eta_lb, Q^{l+1} (M, 2) m, seconds).

    `trust_m`: if given, also ||q[m] - q^l[m]|| <= trust_m in every slot (a
    trust region; None for the paper's step). `binding` (K,) bool: the nodes
    whose throughput ratio is maximised (eta); the others need only keep
    ratio >= 1 (their energy is below theta, so raising their throughput
    cannot lower theta: with a vertex solution of (P2) they would cap eta at
    1 and stop Algorithm 2). None: every node, as in the paper. Raises
    SolverError.
    """
    s = scenario
    m_n, k_n = s.slots, s.n_nodes
    k_idx, m_idx = np.nonzero(x > 0)
    a, i = taylor_terms(s, trajectory_m)
    a, i, xs = a[k_idx, m_idx], i[k_idx, m_idx], x[k_idx, m_idx]
    w = s.nodes_m[k_idx]
    d2 = np.sum((trajectory_m[m_idx] - w) ** 2, axis=1)
    req = s.required_bps_hz
    g = np.bincount(k_idx, xs * (a + i * (d2 - np.sum(w**2, axis=1))), minlength=k_n) / req
    coef = xs * i * _KM**2 / req[k_idx]  # a_kj, per unit of (2 w.q - sq) in km^2
    # sq only in the slots some node uses: elsewhere it would sit in its own cone alone
    used, pos = np.unique(m_idx, return_inverse=True)
    n = 2 * m_n + len(used) + 1
    qcol = lambda m, d: 2 * m + d  # noqa: E731
    sqcol = lambda j: 2 * m_n + j  # noqa: E731  (j: index into `used`)
    eta_col = n - 1

    rows, cols, vals, b, cones = [], [], [], [], []
    # zero cone: end points
    r0 = 0
    for d in range(2):
        rows += [r0 + d, r0 + 2 + d]
        cols += [qcol(0, d), qcol(m_n - 1, d)]
        vals += [1.0, 1.0]
    b += [*(s.start_m / _KM), *(s.end_m / _KM)]
    cones.append(clarabel.ZeroConeT(4))
    r = 4
    # node rows: eta - sum_j a_kj (2 w_j . q - sq) <= g_k
    wk = w / _KM
    rr = np.concatenate([k_idx, k_idx, k_idx, np.arange(k_n)]) + r
    cc = np.concatenate([qcol(m_idx, 0), qcol(m_idx, 1), sqcol(pos), np.full(k_n, eta_col)])
    on = np.ones(k_n) if binding is None else np.asarray(binding, float)
    vv = np.concatenate([-2 * coef * wk[:, 0], -2 * coef * wk[:, 1], coef, on])
    rows, cols, vals = [np.asarray(rows), rr], [np.asarray(cols), cc], [np.asarray(vals), vv]
    b = [np.asarray(b), g - (1.0 - on)]
    cones.append(clarabel.NonnegativeConeT(k_n))
    r += k_n
    # ||q[m]||^2 <= sq[m] as SOC(4): (sq + 1, 2 q0, 2 q1, sq - 1), s = b - A z
    j = np.arange(len(used))
    base = r + 4 * j
    ones = np.ones(len(used))
    rows.append(np.concatenate([base, base + 1, base + 2, base + 3]))
    cols.append(np.concatenate([sqcol(j), qcol(used, 0), qcol(used, 1), sqcol(j)]))
    vals.append(np.concatenate([-ones, -2 * ones, -2 * ones, -ones]))
    bb = np.zeros(4 * len(used))
    bb[0::4], bb[3::4] = 1.0, -1.0
    b.append(bb)
    cones += [clarabel.SecondOrderConeT(4)] * len(used)
    r += 4 * len(used)
    # speed limit (9) as SOC(3): (D, q[m+1] - q[m])
    mm = np.arange(m_n - 1)
    base = r + 3 * mm
    rows.append(np.concatenate([base + 1, base + 1, base + 2, base + 2]))
    cols.append(np.concatenate([qcol(mm + 1, 0), qcol(mm, 0), qcol(mm + 1, 1), qcol(mm, 1)]))
    vals.append(
        np.concatenate([-np.ones(m_n - 1), np.ones(m_n - 1), -np.ones(m_n - 1), np.ones(m_n - 1)])
    )
    bb = np.zeros(3 * (m_n - 1))
    bb[0::3] = s.max_step_m / _KM
    b.append(bb)
    cones += [clarabel.SecondOrderConeT(3)] * (m_n - 1)
    r += 3 * (m_n - 1)
    if trust_m is not None:
        # ||q[m] - q^l[m]|| <= trust as SOC(3): (t, q - q^l), s = b - A z
        m = np.arange(m_n)
        base = r + 3 * m
        rows.append(np.concatenate([base + 1, base + 2]))
        cols.append(np.concatenate([qcol(m, 0), qcol(m, 1)]))
        vals.append(-np.ones(2 * m_n))
        bb = np.zeros(3 * m_n)
        bb[0::3] = trust_m / _KM
        bb[1::3], bb[2::3] = -trajectory_m[:, 0] / _KM, -trajectory_m[:, 1] / _KM
        b.append(bb)
        cones += [clarabel.SecondOrderConeT(3)] * m_n
        r += 3 * m_n
    a_mat = sp.csc_matrix(
        (np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(r, n)
    )
    c = np.zeros(n)
    c[eta_col] = -1.0
    settings = clarabel.DefaultSettings()
    settings.verbose = False
    t0 = time.perf_counter()
    with no_stdout():
        sol = clarabel.DefaultSolver(
            sp.csc_matrix((n, n)), c, a_mat, np.concatenate(b), cones, settings
        ).solve()
    seconds = time.perf_counter() - t0
    if str(sol.status) not in ("Solved", "AlmostSolved"):
        raise SolverError(f"clarabel (native P4): status {sol.status}")
    z = np.asarray(sol.x)
    q_new = z[: 2 * m_n].reshape(m_n, 2) * _KM
    q_new[0], q_new[-1] = s.start_m, s.end_m
    return float(z[eta_col]), q_new, seconds
