"""Wake-up schedules for a given trajectory: the LP (P2), a max-min throughput LP, and blocks."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import scipy.sparse as sp

from wsnsim.planning.errors import InfeasibleError, PlanningError
from wsnsim.planning.solve import interruptible, lp_order, no_stdout, solve_lp
from wsnsim.scenario import Scenario

__all__ = [
    "block_schedule",
    "interior_schedule",
    "solve_schedule",
    "solve_throughput",
    "spread_schedule",
    "throughput_bound",
]

# theta (eta) of a tie-break LP is relaxed by this fraction, which keeps it feasible
# against the solver's own tolerances
_MARGIN = 1e-6
# a max-min throughput ratio of at least this meets every data target
_TARGETS_MET = 1.0 - 1e-9
# the max-min LP's solvers where only its value and duals count: interior point first
_PROOF_LPS = ("highs-ipm", *lp_order("highs"))


def _normalised(scenario: Scenario, rates: np.ndarray) -> np.ndarray:
    # rows scaled to O(1): interior-point solvers stall on the raw rows, whose
    # scales differ by orders of magnitude (PIQP hit its iteration limit)
    return rates / scenario.required_bps_hz[:, None]


def _matrix(
    shape: tuple[int, int], *entries: tuple[np.ndarray, np.ndarray, np.ndarray]
) -> sp.csc_array:
    """A sparse matrix from (rows, cols, values) triplets in one pass (sp.vstack/hstack of
    blocks cost more than the LP solves they feed)."""
    rows, cols, vals = (np.concatenate(part) for part in zip(*entries, strict=True))
    return sp.csc_array((vals, (rows, cols)), shape=shape)


def solve_schedule(
    scenario: Scenario,
    rates: np.ndarray,
    solver: str = "highs",
    weights: np.ndarray | None = None,
    candidates: np.ndarray | None = None,
    near: bool = False,
) -> tuple[float, np.ndarray, float]:
    """(P2) for rates R_k[m] (K, M) bps/Hz: (theta J, x (K, M), seconds in the solver).

    min theta s.t. w_k E_k sum_m x_k[m] <= theta, sum_m x_k[m] R_k[m] >= r_k,
    sum_k x_k[m] <= 1, x >= 0 (x <= 1 follows). Raises InfeasibleError or
    SolverError. `weights` w_k (K,) default to 1 (the paper's min max_k E_k);
    w_k = max_j B_j / B_k gives the lifetime objective min max_k E_k / B_k,
    theta then in joules of the largest battery.

    Solved by column generation: an optimal x uses a few slots per node (71
    of 100,000 at K=50, M=2000), so the LP is solved over candidate (k, m)
    pairs, each node's best slots first, and pairs with a negative reduced
    cost (from the duals) are added until there are none: the same optimum
    as the full LP, certified by LP duality, at a fraction of its size.
    `candidates` (K, M) bool: pairs to start from besides each node's best
    slots (Algorithm 2 passes the support of the previous schedule, which
    leaves few pairs to add). The LP is built from constants at each call: with R as a K x M
    Parameter, cvxpy's DPP compilation costs more than it saves (0.55 s
    against 0.01 s at K=10, M=800) and runs out of memory at K=50, M=2000.
    `near`: raise InfeasibleError at once where the first candidates cannot meet the
    targets, for a caller that only wants a schedule near them (a line search's trial).
    """
    rho = _normalised(scenario, rates)
    k_n, m_n = rho.shape
    weighted_j = scenario.slot_energy_j * (1.0 if weights is None else np.asarray(weights, float))
    unit_j = float(weighted_j.max())
    energy = weighted_j / unit_j
    order = np.argsort(-rho, axis=1, kind="stable")
    # per node, the fewest best slots that could carry twice its data
    need = 1 + np.argmax(np.cumsum(np.take_along_axis(rho, order, axis=1), axis=1) >= 2.0, axis=1)
    count = np.maximum(need, 1)
    solvers, seconds = lp_order(solver), 0.0
    cand = np.zeros_like(rho, dtype=bool) if candidates is None else candidates & (rho > 0)
    proven = False  # whether the max-min throughput LP has shown (P2) feasible
    while True:
        cand[np.arange(k_n)[:, None], order[:, : count.max()]] |= (
            np.arange(min(count.max(), m_n))[None, :] < count[:, None]
        )
        try:
            theta, x, duals, t = _restricted_schedule(rho, energy, cand, solvers)
        except InfeasibleError:
            if cand.all() or near:
                raise
            if not proven:
                # the max-min throughput LP on few pairs settles whether (P2) is feasible at
                # all: proving it infeasible over every pair costs seconds at K = 30, and
                # Algorithm 2's line search asks that of many trajectories
                _, bound, t = _max_min(rho, order, _TARGETS_MET)
                seconds += t
                if bound < _TARGETS_MET:  # proven by the dual bound, not by a tolerance
                    raise InfeasibleError(
                        "the data targets cannot be met on this trajectory (max-min ratio "
                        f"at most {bound:.6g})"
                    ) from None
                proven = True
            count = np.minimum(2 * count, m_n)
            continue
        seconds += t
        mu, lam, nu = duals
        reduced = (energy * mu)[:, None] - lam[:, None] * rho + nu[None, :]
        new = ~cand & (reduced < -1e-9 * max(1.0, theta))
        if not new.any():
            return theta * unit_j, x, seconds
        cand |= new


def _restricted_schedule(
    rho: np.ndarray, energy: np.ndarray, cand: np.ndarray, solvers: list[str]
) -> tuple[float, np.ndarray, tuple[np.ndarray, np.ndarray, np.ndarray], float]:
    """(P2) over the candidate pairs only: (theta / max E, x (K, M), duals (mu, lam, nu), s)."""
    k_n, m_n = cand.shape
    k_idx, m_idx = np.nonzero(cand)
    n = len(k_idx)
    slots, slot_of = np.unique(m_idx, return_inverse=True)
    cols = np.arange(n)
    # columns [x (n), theta]; rows: w E_k sum x - theta <= 0, -sum rho x <= -1, sum_k x <= 1
    nodes = np.arange(k_n)
    a_ub = _matrix(
        (2 * k_n + len(slots), n + 1),
        (k_idx, cols, energy[k_idx]),
        (nodes, np.full(k_n, n), -np.ones(k_n)),
        (k_n + k_idx, cols, -rho[k_idx, m_idx]),
        (2 * k_n + slot_of, cols, np.ones(n)),
    )
    b_ub = np.r_[np.zeros(k_n), -np.ones(k_n), np.ones(len(slots))]
    c = np.r_[np.zeros(n), 1.0]
    lower = np.r_[np.zeros(n), -np.inf]
    z, u, seconds = solve_lp(c, a_ub, b_ub, lower, solvers)
    full = np.zeros(cand.shape)
    full[k_idx, m_idx] = np.clip(z[:n], 0.0, 1.0)
    nu = np.zeros(m_n)
    nu[slots] = u[2 * k_n :]
    return float(z[n]), full, (u[:k_n], u[k_n : 2 * k_n], nu), seconds


def solve_throughput(
    scenario: Scenario, rates: np.ndarray, solver: str = "highs", spread: bool = False
) -> tuple[float, np.ndarray, float]:
    """Max-min throughput LP: (eta, x (K, M), seconds in the solver).

    max eta s.t. sum_m x_k[m] R_k[m] / r_k >= eta, sum_k x_k[m] <= 1,
    0 <= x <= 1. eta >= 1 means the trajectory can meet every data target;
    the feasibility phase before Algorithm 2 uses it. `spread`: return
    instead, among the schedules reaching eta, one maximising
    sum_k min(ratio_k / eta, 2) (the nodes above the bottleneck get surplus
    that the trajectory step can trade; see `spread_schedule`) at eta
    relaxed by 1e-6; the eta returned is the max-min optimum's.
    """
    rho = _normalised(scenario, rates)
    k_n, m_n = rho.shape
    k_idx, m_idx = np.nonzero(rho > 0)
    n = len(k_idx)
    cols = np.arange(n)
    nodes = np.arange(k_n)
    a_ub = _matrix(
        (k_n + m_n, n + 1),
        (k_idx, cols, -rho[k_idx, m_idx]),
        (nodes, np.full(k_n, n), np.ones(k_n)),
        (k_n + m_idx, cols, np.ones(n)),
    )
    z, _, seconds = solve_lp(
        np.r_[np.zeros(n), -1.0],
        a_ub,
        np.r_[np.zeros(k_n), np.ones(m_n)],
        np.r_[np.zeros(n), -np.inf],
        lp_order(solver),
    )
    eta = float(z[n])
    if spread and eta > 0:
        # columns [x (n), y (K)]: -rho x / eta + y <= 0, slot sums <= 1, y <= 2, y >= 1
        a2 = _matrix(
            (2 * k_n + m_n, n + k_n),
            (k_idx, cols, -rho[k_idx, m_idx] / (eta * (1 - _MARGIN))),
            (nodes, n + nodes, np.ones(k_n)),
            (k_n + m_idx, cols, np.ones(n)),
            (k_n + m_n + nodes, n + nodes, np.ones(k_n)),
        )
        try:
            z, _, t = solve_lp(
                np.r_[np.zeros(n), -np.ones(k_n)],
                a2,
                np.r_[np.zeros(k_n), np.ones(m_n), np.full(k_n, 2.0)],
                np.r_[np.zeros(n), np.full(k_n, 1.0 - 1e-9)],
                lp_order(solver),
            )
            seconds += t
        except PlanningError:
            pass  # keep the max-min optimum itself
    x = np.zeros(rho.shape)
    x[k_idx, m_idx] = np.clip(z[:n], 0.0, 1.0)
    return eta, x, seconds


def throughput_bound(scenario: Scenario, rates: np.ndarray) -> tuple[float, float]:
    """Whether any schedule meets every data target on rates R_k[m] (K, M) bps/Hz:
    (an upper bound on the max-min ratio eta of `solve_throughput`, s). A bound below 1
    proves it cannot (exactly, by LP duality); one of 1 or more says only that the
    question was settled the other way (a schedule reaching 1 was found)."""
    rho = _normalised(scenario, rates)
    order = np.argsort(-rho, axis=1, kind="stable")
    _, bound, seconds = _max_min(rho, order, _TARGETS_MET)
    return bound, seconds


def _max_min(
    rho: np.ndarray, order: np.ndarray, target: float, solvers: Sequence[str] = _PROOF_LPS
) -> tuple[float, float, float]:
    """Whether max eta s.t. sum_m x_k[m] rho_k[m] >= eta, sum_k x_k[m] <= 1, x >= 0
    reaches `target`, by column generation as (P2) in `solve_schedule` (each node's
    best slots, as many as could carry twice its data, then the pairs of negative
    reduced cost): (an eta some x reaches, an upper bound on the optimum, s), stopped
    once either settles it or no pair is left to add (eta and the bound then agree to
    the solver's tolerance). `rho` (K, M) the rates over each node's target; `order`
    each row's slots, best first. Always feasible (x = 0).

    Any duals lam_k >= 0 of a restricted solve bound the optimum by
    sum_m max_k lam_k rho_k[m] / sum_k lam_k (weak duality: nu_m = max_k lam_k rho_k[m]
    is then dual feasible), exactly, whatever the solver's tolerance."""
    k_n, m_n = rho.shape
    cand = _best_pairs(rho, 2.0, order)
    seconds = 0.0
    while True:
        k_idx, m_idx = np.nonzero(cand)
        n = len(k_idx)
        slots, slot_of = np.unique(m_idx, return_inverse=True)
        cols = np.arange(n)
        # columns [x (n), eta]; rows: eta - sum rho x <= 0, sum_k x <= 1
        a_ub = _matrix(
            (k_n + len(slots), n + 1),
            (k_idx, cols, -rho[k_idx, m_idx]),
            (np.arange(k_n), np.full(k_n, n), np.ones(k_n)),
            (k_n + slot_of, cols, np.ones(n)),
        )
        b_ub = np.r_[np.zeros(k_n), np.ones(len(slots))]
        lower = np.r_[np.zeros(n), -np.inf]
        z, u, t = solve_lp(np.r_[np.zeros(n), -1.0], a_ub, b_ub, lower, solvers)
        seconds += t
        eta, lam = float(z[n]), u[:k_n]
        bound = float(np.max(lam[:, None] * rho, axis=0).sum() / lam.sum()) if lam.any() else np.inf
        nu = np.zeros(m_n)
        nu[slots] = u[k_n:]
        new = ~cand & (rho > 0) & (nu[None, :] - lam[:, None] * rho < -1e-9 * max(1.0, eta))
        if not new.any() or eta >= target or bound < target:
            return eta, bound, seconds
        cand |= new


def _best_pairs(rho: np.ndarray, carry: float, order: np.ndarray | None = None) -> np.ndarray:
    """(K, M) bool: each node's best slots (rho > 0), as few as could carry `carry` times
    its data (every slot where all of them cannot)."""
    k_n, m_n = rho.shape
    order = np.argsort(-rho, axis=1, kind="stable") if order is None else order
    total = np.cumsum(np.take_along_axis(rho, order, axis=1), axis=1)
    count = 1 + np.argmax(total >= carry, axis=1)
    count[total[:, -1] < carry] = m_n
    keep = np.zeros((k_n, m_n), bool)
    keep[np.arange(k_n)[:, None], order] = np.arange(m_n)[None, :] < count[:, None]
    return keep & (rho > 0)


def block_schedule(
    x: np.ndarray,
    rates: np.ndarray,
    required: np.ndarray,
    blocks: int,
    weights: np.ndarray | None = None,
) -> np.ndarray:
    """Whole fading blocks N_k[m] from a relaxed schedule, every data target still met.

    First a greedy rounding (`_greedy_blocks`); when it cannot meet a target
    (a relaxed schedule that fills every slot leaves no free block to repair
    a rounding-down), the exact integer program

        min max_k w_k sum_m N_k[m]  s.t.  sum_m N_k[m] R_k[m] >= r_k L,
        sum_k N_k[m] <= L,  N integer >= 0

    is solved with HiGHS (scipy.optimize.milp), first over the relaxed
    schedule's support and its neighbouring slots, then over every pair
    (k, m) with R_k[m] > 0. `x`, `rates` (K, M); `required` r_k (K,);
    `weights` w_k (K,) of the objective (default 1: fewest blocks for the
    busiest node); returns int (K, M). Raises InfeasibleError, naming the
    reason, when no whole-block schedule meets every target.
    """
    x, rates = np.asarray(x, float), np.asarray(rates, float)
    try:
        return _greedy_blocks(x, rates, required, blocks)
    except ValueError:
        pass
    w = np.ones(len(required)) if weights is None else np.asarray(weights, float)
    support = x > 1e-9
    near = (support | np.roll(support, 1, axis=1) | np.roll(support, -1, axis=1)) & (rates > 0)
    for mask, limit_s in ((near, 10.0), (rates > 0, 20.0)):
        n = _exact_blocks(mask, rates, required, blocks, w, limit_s)
        if n is not None:
            return n
    full = int(np.sum(x.sum(axis=0) >= 1.0 - 1e-6))
    raise InfeasibleError(
        f"no whole-block schedule meets every data target on this trajectory: the relaxed "
        f"schedule fills {full} of {x.shape[1]} slots, leaving no slack for {blocks} blocks "
        "per slot"
    )


def _exact_blocks(
    mask: np.ndarray,
    rates: np.ndarray,
    required: np.ndarray,
    blocks: int,
    weights: np.ndarray,
    limit_s: float,
) -> np.ndarray | None:
    """The integer block program over the pairs in `mask`, or None (infeasible / no answer)."""
    k_n, m_n = rates.shape
    k_idx, m_idx = np.nonzero(mask)
    n = len(k_idx)
    cols = np.arange(n)
    scale = weights / weights.max()
    data = sp.csr_array((rates[k_idx, m_idx], (k_idx, cols)), shape=(k_n, n + 1))
    slot = sp.csr_array((np.ones(n), (m_idx, cols)), shape=(m_n, n + 1))
    energy = sp.hstack(
        [sp.csr_array((scale[k_idx], (k_idx, cols)), shape=(k_n, n)), -np.ones((k_n, 1))]
    )
    from scipy.optimize import Bounds, LinearConstraint, milp  # only when greedy fails

    constraints = [
        LinearConstraint(data, np.asarray(required, float) * blocks * (1 - 1e-9), np.inf),
        LinearConstraint(slot, -np.inf, float(blocks)),
        LinearConstraint(energy, -np.inf, 0.0),
    ]
    with no_stdout():  # scipy's HiGHS takes no callback: an interrupted one runs to its limit
        res = interruptible(
            lambda _: milp(
                np.r_[np.zeros(n), 1.0],
                integrality=np.r_[np.ones(n), 0.0],
                bounds=Bounds(0.0, np.r_[np.full(n, float(blocks)), np.inf]),
                constraints=constraints,
                options={"time_limit": limit_s, "mip_rel_gap": 1e-3, "disp": False},
            ),
            3 * n,
        )
    if res.x is None:
        return None
    out = np.zeros((k_n, m_n), np.int64)
    out[k_idx, m_idx] = np.round(res.x[:n]).astype(np.int64)
    # integrality is to HiGHS's tolerance: accept only what meets the targets exactly
    ok = (out * rates).sum(axis=1) >= np.asarray(required) * blocks * (1 - 1e-9)
    return out if ok.all() and out.sum(axis=0).max() <= blocks else None


def _greedy_blocks(
    x: np.ndarray, rates: np.ndarray, required: np.ndarray, blocks: int
) -> np.ndarray:
    """Greedy rounding: N = round(L x), then repairs; ValueError when free blocks run out.

    Slots over L blocks lose their smallest rounding-ups; then each node short
    of r_k takes free blocks in its best-rate slots, and each node over it
    gives back blocks from its worst-rate slots while it still meets it.
    """
    L = blocks
    n = np.floor(L * np.asarray(x) + 0.5).astype(np.int64)
    # a slot may round over L: take back the blocks whose rounding-up was smallest
    for m in np.flatnonzero(n.sum(axis=0) > L):
        excess = n[:, m].sum() - L
        order = np.argsort(n[:, m] - L * x[:, m])[::-1]  # largest rounding-up first
        for k in order[:excess]:
            n[k, m] -= 1
    need = required * L  # targets in block-rate units: sum_m N R >= r L
    slack = 1e-9 * need
    for k in np.argsort(-(need - (n * rates).sum(axis=1)) / need):  # most short first
        deficit = need[k] - (n[k] * rates[k]).sum()
        if deficit > slack[k]:
            free = L - n.sum(axis=0)
            order = np.argsort(-rates[k], kind="stable")
            order = order[(free[order] > 0) & (rates[k, order] > 0)]
            gain = np.cumsum(free[order] * rates[k, order])
            j = int(np.searchsorted(gain, deficit - slack[k]))
            if j >= len(order):
                raise ValueError(f"node {k}: not enough free blocks to meet its data target")
            n[k, order[:j]] += free[order[:j]]
            before = gain[j - 1] if j else 0.0
            n[k, order[j]] += int(np.ceil((deficit - slack[k] - before) / rates[k, order[j]]))
        _trim(n[k], rates[k], need[k] - slack[k])
    return n


def _trim(n: np.ndarray, rate: np.ndarray, need: float) -> None:
    """Give back blocks, worst rate first, while sum(n * rate) stays >= need (in place)."""
    surplus = (n * rate).sum() - need
    order = np.argsort(rate, kind="stable")
    order = order[n[order] > 0]
    loss = np.cumsum(n[order] * rate[order])
    j = int(np.searchsorted(loss, surplus, side="right"))  # whole slots that can go
    n[order[:j]] = 0
    if j < len(order):
        left = surplus - (loss[j - 1] if j else 0.0)
        n[order[j]] -= min(int(left // rate[order[j]]), n[order[j]])


def interior_schedule(
    scenario: Scenario,
    rates: np.ndarray,
    weights: np.ndarray | None = None,
    support: np.ndarray | None = None,
) -> tuple[np.ndarray, float]:
    """An optimum of (P2) inside its optimal face: (x (K, M), seconds in the solver).

    (P2) as `solve_schedule`, over each node's best slots (as many as could carry four
    times its data, as `spread_schedule`) and `support` (K, M) bool, pairs added by the
    duals as there, solved by HiGHS's interior point without crossover: the iterates
    stop near the middle of the optimal face, so where a node can meet its target in many
    ways its time is spread over all its good slots, not put into the few a vertex
    binds. Optimal to the interior point's tolerance, not exactly.
    """
    keep = _best_pairs(_normalised(scenario, rates), 4.0)
    if support is not None:
        keep |= support
    _, x, seconds = solve_schedule(scenario, rates, "highs-interior", weights, candidates=keep)
    return x, seconds


def spread_schedule(
    scenario: Scenario,
    rates: np.ndarray,
    theta_j: float,
    weights: np.ndarray | None = None,
    solver: str = "highs",
    support: np.ndarray | None = None,
) -> tuple[np.ndarray, float]:
    """The schedule that gives every node the most data within energy theta: (x (K, M), s).

    max sum_k min(sum_m x_k[m] R_k[m] / r_k, 2) s.t. w_k E_k sum_m x_k[m] <= theta,
    sum_k x_k[m] <= 1, x >= 0, at theta the (P2) optimum (J) relaxed by 1e-6:
    an optimum of (P2) (each node still meets its target) that spends the
    energy the nodes below theta leave unused on surplus data. Algorithm 2
    takes its trajectory step from this x: the surplus is what the step can
    trade (moving towards one node at the cost of another's spare
    throughput); from a vertex solution of (P2), where every node has exactly
    its target, the step can barely move and Algorithm 2 stops early (HiGHS
    after 2 to 4 outer iterations). Only each node's best slots, as many as
    could carry four times its data, enter (a pair elsewhere carries little
    at this theta); where those cannot meet the targets, they and `support` (K, M) bool,
    the pairs of the (P2) optimum (feasible at this theta by construction), then every
    pair (an LP over all K M pairs runs for minutes at K = 1000).
    """
    rho = _normalised(scenario, rates)
    weighted_j = scenario.slot_energy_j * (1.0 if weights is None else np.asarray(weights, float))
    keep = _best_pairs(rho, 4.0)
    theta_j *= 1 + _MARGIN
    masks = [keep] if support is None else [keep, keep | (support & (rho > 0))]
    for mask in masks:
        try:
            return _spread_lp(rho, weighted_j, theta_j, mask, solver)
        except PlanningError:  # (P2) needs other pairs at this theta
            pass
    return _spread_lp(rho, weighted_j, theta_j, rho > 0, solver)


def _spread_lp(
    rho: np.ndarray, weighted_j: np.ndarray, theta_j: float, keep: np.ndarray, solver: str
) -> tuple[np.ndarray, float]:
    """The LP of `spread_schedule` over the pairs in `keep`: (x (K, M), s)."""
    k_n, m_n = rho.shape
    k_idx, m_idx = np.nonzero(keep)
    n = len(k_idx)
    cols = np.arange(n)
    # columns [x (n), y (K)], y_k <= ratio_k, y_k <= 2 (as rows: solve_lp takes lower
    # bounds only); max sum y
    nodes = np.arange(k_n)
    a_ub = _matrix(
        (3 * k_n + m_n, n + k_n),
        (k_idx, cols, weighted_j[k_idx] / theta_j),
        (k_n + m_idx, cols, np.ones(n)),
        (k_n + m_n + k_idx, cols, -rho[k_idx, m_idx]),
        (k_n + m_n + nodes, n + nodes, np.ones(k_n)),
        (2 * k_n + m_n + nodes, n + nodes, np.ones(k_n)),
    )
    b_ub = np.r_[np.full(k_n, 1.0 + 1e-9), np.ones(m_n), np.zeros(k_n), np.full(k_n, 2.0)]
    lower = np.r_[np.zeros(n), np.ones(k_n)]
    c = np.r_[np.zeros(n), -np.ones(k_n)]
    z, _, seconds = solve_lp(c, a_ub, b_ub, lower, lp_order(solver))
    x = np.zeros((k_n, m_n))
    x[k_idx, m_idx] = np.clip(z[:n], 0.0, 1.0)
    return x, seconds
