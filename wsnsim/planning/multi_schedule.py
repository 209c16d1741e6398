"""Wake-up schedules of several UAVs: (P2), the max-min throughput LP and the spread LP.

U UAVs, each on its own channel of bandwidth B (no interference between them), share
the K nodes. x_{k,u}[m] is the share of slot m in which node k sends to UAV u, at the
rate R_{k,u}[m] of the distance from node k to UAV u. In each slot a UAV hears at most
one node, sum_k x_{k,u}[m] <= 1, and a node sends to at most one UAV,
sum_u x_{k,u}[m] <= 1 (Wu, Zeng and Zhang, IEEE TWC 2018). With U = 1 these are the
single-UAV LPs of `schedule`.

Every LP is solved by column generation, as `schedule.solve_schedule`: an optimal x
uses few (k, u, m) triples, so the LP is solved over candidate triples (each node's
best ones first) and triples of negative reduced cost are added until there are none:
the optimum of the full LP, certified by its duals. Rates and schedules are (K, U, M).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import scipy.sparse as sp

from wsnsim.planning.errors import InfeasibleError
from wsnsim.planning.solve import lp_order, solve_lp
from wsnsim.scenario import Scenario

__all__ = ["multi_schedule", "multi_spread", "multi_throughput"]

_MARGIN = 1e-6  # theta of the spread LP relaxed by this fraction (feasible to solver tolerance)


class _Restricted(NamedTuple):
    """A restricted LP's answer: objective (in the LP's own units), x (K, U, M) and the
    multipliers of the energy rows (K,), data rows (K,), UAV-slot rows (U, M) and
    node-slot rows (K, M)."""

    value: float
    x: np.ndarray
    mu: np.ndarray
    lam: np.ndarray
    nu: np.ndarray
    pi: np.ndarray
    seconds: float


def _normalised(scenario: Scenario, rates: np.ndarray) -> np.ndarray:
    """R_{k,u}[m] / r_k (K, U, M): every data row of order 1."""
    rates = np.asarray(rates, float)
    if rates.ndim != 3 or rates.shape[0] != scenario.n_nodes:
        raise ValueError(f"rates must have shape (K, U, M) with K = {scenario.n_nodes}")
    return rates / scenario.required_bps_hz[:, None, None]


def _restricted(
    rho: np.ndarray, cand: np.ndarray, kind: str, energy: np.ndarray, solvers: list[str]
) -> _Restricted:
    """The LP `kind` over the candidate triples `cand` (K, U, M) bool.

    Columns [x (one per candidate), extra]; `kind`:
    - "p2": extra theta; energy_k sum x - theta <= 0, -sum rho x <= -1; min theta;
    - "eta": extra eta; -sum rho x + eta <= 0; max eta;
    - "spread": extra y (K); energy_k sum x <= 1, -sum rho x + y <= 0, y <= 2, y >= 1;
      max sum y (`energy` then E_k / theta);
    and for all: sum_k x_{k,u}[m] <= 1, sum_u x_{k,u}[m] <= 1 (the latter only where a
    node has two candidates in a slot: elsewhere it is implied by the former).
    """
    k_n, u_n, m_n = rho.shape
    k, u, m = np.nonzero(cand)
    n, cols, nodes = len(k), np.arange(len(k)), np.arange(k_n)
    extra = k_n if kind == "spread" else 1
    uav_slots, uav_row = np.unique(u * m_n + m, return_inverse=True)
    node_slot = k * m_n + m
    _, node_row, counts = np.unique(node_slot, return_inverse=True, return_counts=True)
    keep = counts[node_row] > 1
    node_slots, node_row = np.unique(node_slot[keep], return_inverse=True)
    energy_rows = 0 if kind == "eta" else k_n
    data0 = energy_rows
    slot0 = data0 + k_n + (k_n if kind == "spread" else 0)
    node0 = slot0 + len(uav_slots)
    parts = [
        (data0 + k, cols, -rho[k, u, m]),
        (slot0 + uav_row, cols, np.ones(n)),
        (node0 + node_row, cols[keep], np.ones(len(node_row))),
    ]
    b = [np.zeros(energy_rows), np.zeros(k_n)]
    if kind != "eta":
        parts.append((k, cols, energy[k]))
    if kind == "p2":
        parts.append((nodes, np.full(k_n, n), -np.ones(k_n)))
        b[1] = -np.ones(k_n)
    elif kind == "eta":
        parts.append((data0 + nodes, np.full(k_n, n), np.ones(k_n)))
    else:
        b[0] = np.full(k_n, 1.0 + 1e-9)
        parts.append((data0 + nodes, n + nodes, np.ones(k_n)))  # y <= ratio
        parts.append((data0 + k_n + nodes, n + nodes, np.ones(k_n)))  # y <= 2
        b.append(np.full(k_n, 2.0))
    rows, cs, vals = (np.concatenate(p) for p in zip(*parts, strict=True))
    a_ub = sp.csc_array((vals, (rows, cs)), shape=(node0 + len(node_slots), n + extra))
    b_ub = np.concatenate([*b, np.ones(len(uav_slots) + len(node_slots))])
    c = np.r_[np.zeros(n), (1.0 if kind == "p2" else -1.0) * np.ones(extra)]
    lower = np.r_[np.zeros(n), np.full(extra, 1.0 - 1e-9 if kind == "spread" else -np.inf)]
    z, mult, seconds = solve_lp(c, a_ub, b_ub, lower, solvers)
    x = np.zeros(rho.shape)
    x[k, u, m] = np.clip(z[:n], 0.0, 1.0)
    nu, pi = np.zeros(u_n * m_n), np.zeros(k_n * m_n)
    nu[uav_slots] = mult[slot0:node0]
    pi[node_slots] = mult[node0:]
    mu = mult[:k_n] if kind != "eta" else np.zeros(k_n)
    lam = mult[data0 : data0 + k_n]
    value = float(z[n]) if kind != "spread" else float(z[n:].sum())
    return _Restricted(value, x, mu, lam, nu.reshape(u_n, m_n), pi.reshape(k_n, m_n), seconds)


def _generate(
    rho: np.ndarray,
    kind: str,
    energy: np.ndarray,
    carry: float,
    candidates: np.ndarray | None,
    solver: str,
) -> _Restricted:
    """Column generation of the LP `kind` (`_restricted`): each node's best triples, as
    many as could carry `carry` times its data, and `candidates`, then every triple of
    negative reduced cost, until there are none. Raises InfeasibleError, SolverError."""
    k_n = rho.shape[0]
    flat = rho.reshape(k_n, -1)
    order = np.argsort(-flat, axis=1, kind="stable")
    best = np.cumsum(np.take_along_axis(flat, order, axis=1), axis=1)
    count = 1 + np.argmax(best >= carry, axis=1)
    cand = np.zeros(rho.shape, bool) if candidates is None else candidates & (rho > 0)
    solvers, seconds = lp_order(solver), 0.0
    while True:
        top = np.zeros(flat.shape, bool)
        top[np.arange(k_n)[:, None], order] = np.arange(flat.shape[1])[None, :] < count[:, None]
        cand |= top.reshape(rho.shape) & (rho > 0)
        try:
            lp = _restricted(rho, cand, kind, energy, solvers)
        except InfeasibleError:
            if cand.all() or np.all(count >= flat.shape[1]):
                raise
            count = np.minimum(2 * count, flat.shape[1])
            continue
        seconds += lp.seconds
        reduced = (
            (energy * lp.mu)[:, None, None]
            - lp.lam[:, None, None] * rho
            + lp.nu[None, :, :]
            + lp.pi[:, None, :]
        )
        new = ~cand & (rho > 0) & (reduced < -1e-9 * max(1.0, abs(lp.value)))
        if not new.any():
            return lp._replace(seconds=seconds)
        cand |= new


def multi_schedule(
    scenario: Scenario,
    rates: np.ndarray,
    solver: str = "highs",
    candidates: np.ndarray | None = None,
) -> tuple[float, np.ndarray, float]:
    """(P2) of U UAVs for rates R_{k,u}[m] (K, U, M) bps/Hz: (theta J, x (K, U, M), s).

    min theta s.t. E_k sum_{u,m} x_{k,u}[m] <= theta, sum_{u,m} x_{k,u}[m] R_{k,u}[m]
    >= r_k, sum_k x_{k,u}[m] <= 1, sum_u x_{k,u}[m] <= 1, x >= 0. `candidates`
    (K, U, M) bool: triples to start from (the previous schedule's support). Raises
    InfeasibleError or SolverError.
    """
    rho = _normalised(scenario, rates)
    unit_j = float(scenario.slot_energy_j.max())
    lp = _generate(rho, "p2", scenario.slot_energy_j / unit_j, 2.0, candidates, solver)
    return lp.value * unit_j, lp.x, lp.seconds


def multi_throughput(
    scenario: Scenario, rates: np.ndarray, solver: str = "highs"
) -> tuple[float, np.ndarray, float]:
    """Max-min throughput of U UAVs: (eta, x (K, U, M), s): max eta s.t.
    sum_{u,m} x_{k,u}[m] R_{k,u}[m] / r_k >= eta and the slot rows of `multi_schedule`.
    eta >= 1: (P2) is feasible on these trajectories."""
    rho = _normalised(scenario, rates)
    lp = _generate(rho, "eta", np.zeros(scenario.n_nodes), 2.0, None, solver)
    return lp.value, lp.x, lp.seconds


def multi_spread(
    scenario: Scenario, rates: np.ndarray, theta_j: float, solver: str = "highs"
) -> tuple[np.ndarray, float]:
    """The schedule giving every node the most data within energy theta: (x (K, U, M), s).

    max sum_k min(ratio_k, 2) over the (P2) optima at theta (J) relaxed by 1e-6, as
    `schedule.spread_schedule`: the surplus of the nodes below theta is what the
    trajectory step can trade. Raises InfeasibleError where theta is out of reach.
    """
    rho = _normalised(scenario, rates)
    energy = scenario.slot_energy_j / (theta_j * (1 + _MARGIN))
    lp = _generate(rho, "spread", energy, 4.0, None, solver)
    return lp.x, lp.seconds
