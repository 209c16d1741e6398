"""(P4) with the UAV's limits and energy budget, and the least-energy flight, for Clarabel's
own interface (no modelling layer), with second-order cones only.

Variables are scaled so that the solver sees numbers near 1: positions in km, speeds in
units of U = 10 m/s, energies in kJ. The propulsion-energy bound is `trajectory.energy_bound_j`'s
(Zeng, Xu & Zhang 2019, Sec. IV), written with the slacks of each moving slot m = 0 .. M-2:

    w[m] >= ||u[m]||^2                   u[m] = (q[m+1] - q[m]) / (delta_t U)
    y[m]^-2 <= L[m] = y_l^2 + 2 y_l (y[m] - y_l) + (U / v0)^2 (2 u_l[m] . u[m] - ||u_l[m]||^2)
    p[m] >= w[m]^(3/2)                   (>= ||u[m]||^3, the parasite term)
    e[m] >= (mass U^2 / 2) (w[m] - (2 u_l[m-1] . u[m-1] - ||u_l[m-1]||^2)),  e[m] >= 0

as rotated cones: y^-2 <= L is s^2 <= L with s y >= 1 (s = sqrt(L)); p >= w^(3/2) is
2 r p >= w^2 with r^2 <= w / 4 (r = sqrt(w) / 2), MOSEK Modeling Cookbook, Sec. 3.2.
Every constraint of a cone (t, x): ||x|| <= t is entered as s = b - A z in Clarabel's form.
cvxpy compiles the same bound (its power atoms) to cones about as many, but it costs more
than the solve at each SCA step and its answers need the fallback solver more often.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from wsnsim.planning.conic import Program, Terms
from wsnsim.planning.fast import node_rows, speed_cones, square_cones
from wsnsim.planning.trajectory import MARGIN, energy_linearisation
from wsnsim.scenario import Scenario

if TYPE_CHECKING:
    from wsnsim.planning.step import Linearised

__all__ = ["energy_bound_at", "least_energy_step", "sca_step"]

_KM = 1000.0  # m per km: positions in km
_U = 10.0  # m/s per speed unit
_KJ = 1000.0  # J per kJ


def _flight(prog: Program, s: Scenario, q: np.ndarray, speed: bool = True) -> None:
    """(10), the acceleration limit from rest to rest and, if `speed`, (9) on q (M, 2)
    columns, km (`_energy` poses (9) as a bound on its slack w otherwise)."""
    m_n = s.slots
    prog.add(
        "zero",
        4,
        1,
        [(0, np.arange(4), q[[0, 0, -1, -1], [0, 1, 0, 1]], 1.0)],
        -np.r_[s.start_m, s.end_m][:, None] / _KM,
    )
    if speed:
        speed_cones(prog, s, q)
    if s.max_accel_step_m is not None:
        # ||q[m+1] - 2 q[m] + q[m-1]|| for m = 0 .. M-1 with q[-1] = q[0], q[M] = q[M-1]
        padded = np.vstack([q[:1], q, q[-1:]])
        i = np.arange(m_n)
        const = np.zeros((m_n, 3))
        const[:, 0] = s.max_accel_step_m * (1 - MARGIN) / _KM
        terms: Terms = [
            (1 + d, i, col, coef)
            for d in range(2)
            for col, coef in ((padded[2:, d], 1.0), (padded[1:-1, d], -2.0), (padded[:-2, d], 1.0))
        ]
        prog.add("soc", m_n, 3, terms, const)


def _energy(
    prog: Program, s: Scenario, q: np.ndarray, local_m: np.ndarray, speed: bool = True
) -> tuple[np.ndarray, np.ndarray, float]:
    """Add the slacks of the bound on the propulsion energy (kJ) of q (M, 2 columns, km),
    tight at `local_m` (M, 2) m, and, if `speed`, (9) on its slack w; return the bound as
    (columns, kJ per unit, constant kJ)."""
    lin = energy_linearisation(s, local_m, _U)
    model, u_l, u2_l, y_l = lin.model, lin.u_l, lin.u2_l, lin.y_l
    dt, n = s.slot_s, s.slots - 1
    kq = _KM / (dt * _U)  # speed units per km of step
    cv = (_U / lin.v0_mps) ** 2
    w, y, s1, r, p, e = (prog.var(n) for _ in range(6))
    i = np.arange(n)

    def along(k: int, scale: np.ndarray) -> Terms:
        """Terms putting sum_d scale[:, d] u[m, d] into entry k, u = kq (q[m+1] - q[m])."""
        return [
            (k, i, col, sign * kq * scale[:, d])
            for d in range(2)
            for col, sign in ((q[1:, d], 1.0), (q[:-1, d], -1.0))
        ]

    # w >= ||u||^2: (w + 1, 2 u, w - 1)
    terms: Terms = [(0, i, w, 1.0), (3, i, w, 1.0)]
    for d in range(2):
        terms += [
            (1 + d, i, col, sign * 2 * kq) for col, sign in ((q[1:, d], 1.0), (q[:-1, d], -1.0))
        ]
    const = np.zeros((n, 4))
    const[:, 0], const[:, 3] = 1.0, -1.0
    prog.add("soc", n, 4, terms, const)
    if speed:  # (9) as w <= (V_max / U)^2: one row a slot instead of a cone
        vmax2 = (s.max_step_m / (dt * _U)) ** 2
        prog.add("nonneg", n, 1, [(0, i, w, -1.0)], np.full((n, 1), vmax2))
    # L = -y_l^2 + 2 y_l y + cv (2 u_l . u - ||u_l||^2); s1^2 <= L: (L + 1, 2 s1, L - 1)
    l_const = -(y_l**2) - cv * u2_l
    terms = [(1, i, s1, 2.0)]
    for k in (0, 2):
        terms += [(k, i, y, 2 * y_l), *along(k, 2 * cv * u_l)]
    const = np.column_stack([l_const + 1, np.zeros(n), l_const - 1])
    prog.add("soc", n, 3, terms, const)
    _power_cones(prog, y, s1, w, r, p)
    _kinetic_rows(prog, e, w, q, u_l, u2_l, 0.5 * model.mass_kg * _U**2 / _KJ, kq)
    unit = dt / _KJ
    cols = np.concatenate([w, y, p, e])
    vals = np.repeat(
        [
            unit * model.blade_power_w * 3 * _U**2 / model.tip_speed_mps**2,
            unit * model.induced_power_w,
            unit * 0.5 * model.fuselage_drag_ratio * model._rho_s_a * _U**3,
            1.0,
        ],
        n,
    )
    constant = unit * (n * model.blade_power_w + float(model.power_w(0.0)))  # + hover at q_F
    return cols, vals, constant


def _power_cones(
    prog: Program, y: np.ndarray, s1: np.ndarray, w: np.ndarray, r: np.ndarray, p: np.ndarray
) -> None:
    """s1 y >= 1 (so y^-2 <= s1^2) and p >= w^(3/2) (the parasite term), per moving slot."""
    n = len(y)
    i = np.arange(n)
    # s1 y >= 1: (y + s1, 2, y - s1)
    terms: Terms = [(0, i, y, 1.0), (0, i, s1, 1.0), (2, i, y, 1.0), (2, i, s1, -1.0)]
    prog.add("soc", n, 3, terms, np.column_stack([np.zeros(n), np.full(n, 2.0), np.zeros(n)]))
    # 2 r p >= w^2: (2 r + p, 2 w, 2 r - p)
    terms = [(0, i, r, 2.0), (0, i, p, 1.0), (1, i, w, 2.0), (2, i, r, 2.0), (2, i, p, -1.0)]
    prog.add("soc", n, 3, terms, np.zeros((n, 3)))
    # r^2 <= w / 4: (w / 4 + 1, 2 r, w / 4 - 1)
    terms = [(0, i, w, 0.25), (1, i, r, 2.0), (2, i, w, 0.25)]
    prog.add("soc", n, 3, terms, np.column_stack([np.ones(n), np.zeros(n), -np.ones(n)]))


def _kinetic_rows(
    prog: Program,
    e: np.ndarray,
    w: np.ndarray,
    q: np.ndarray,
    u_l: np.ndarray,
    u2_l: np.ndarray,
    ke: float,
    kq: float,
) -> None:
    """e >= 0 and e >= ke (w[m] - (2 u_l[m-1] . u[m-1] - ||u_l[m-1]||^2)), the UAV at rest
    before the mission: `ke` kJ per squared speed unit, `kq` speed units per km of step."""
    n = len(e)
    i = np.arange(n)
    prog.add("nonneg", n, 1, [(0, i, e, 1.0)], np.zeros((n, 1)))
    terms: Terms = [(0, i, e, 1.0), (0, i, w, -ke)]
    if n > 1:
        prev = np.arange(1, n)
        terms += [
            (0, prev, col[:-1], sign * 2 * ke * kq * u_l[:-1, d])
            for d in range(2)
            for col, sign in ((q[1:, d], 1.0), (q[:-1, d], -1.0))
        ]
    const = np.zeros(n)
    const[1:] = -ke * u2_l[:-1]
    prog.add("nonneg", n, 1, terms, const[:, None])


def energy_bound_at(s: Scenario, trajectory_m: np.ndarray, local_m: np.ndarray) -> float:
    """The bound (J) on the propulsion energy of `trajectory_m` (M, 2) m that the steps
    use, tight at `local_m` (M, 2) m: its slacks minimised with q fixed."""
    prog = Program()
    q = prog.var(2 * s.slots).reshape(s.slots, 2)
    fixed = np.asarray(trajectory_m, float).reshape(-1, 1) / _KM
    prog.add("zero", 2 * s.slots, 1, [(0, np.arange(2 * s.slots), q.ravel(), 1.0)], -fixed)
    cols, vals, constant = _energy(prog, s, q, local_m, speed=False)
    prog.objective = (cols, vals)
    z, _ = prog.solve("energy bound")
    return float((z[cols] @ vals + constant) * _KJ)


def least_energy_step(
    s: Scenario, local_m: np.ndarray, lin: Linearised | None = None
) -> tuple[np.ndarray, float]:
    """The flyable trajectory (M, 2) m minimising the energy bound tight at `local_m`, and
    seconds in Clarabel; with `lin` (the throughput bound at `local_m`), only among those
    on which it gives every node at least its data target (ratio >= 1), so that the
    schedule it was built for still serves them. Raises InfeasibleError or SolverError."""
    prog = Program()
    q = prog.var(2 * s.slots).reshape(s.slots, 2)
    _flight(prog, s, q, speed=False)
    if lin is not None:
        used, pos = np.unique(lin.m_idx, return_inverse=True)
        sq = prog.var(len(used))
        eta = prog.var(1)
        node_rows(prog, s, lin, q, sq[pos], eta)
        square_cones(prog, q[used], sq)
        prog.add("zero", 1, 1, [(0, 0, eta, 1.0)], -np.ones((1, 1)))
    cols, vals, _ = _energy(prog, s, q, local_m)
    prog.objective = (cols, vals)
    z, seconds = prog.solve("least energy")
    return _trajectory(s, z, q), seconds


def sca_step(
    s: Scenario, lin: Linearised, local_m: np.ndarray, budget_j: float | None
) -> tuple[float, np.ndarray, float]:
    """(P4) for the bound `lin` at Q^l = `local_m` (M, 2) m with the flight limits and,
    unless `budget_j` is None, the energy budget (J).

    Returns (eta_lb, Q^{l+1} (M, 2) m, seconds in Clarabel); raises InfeasibleError (a
    certificate that no flyable trajectory keeps the bound within the budget) or
    SolverError.
    """
    prog = Program()
    m_n = s.slots
    q = prog.var(2 * m_n).reshape(m_n, 2)
    # sq only in the slots some node uses (as `fast.sca_step`)
    used, pos = np.unique(lin.m_idx, return_inverse=True)
    sq = prog.var(len(used))
    eta = prog.var(1)
    _flight(prog, s, q, speed=budget_j is None)
    node_rows(prog, s, lin, q, sq[pos], eta)
    square_cones(prog, q[used], sq)
    if budget_j is not None:
        cols, vals, constant = _energy(prog, s, q, local_m)
        limit = budget_j * (1 - MARGIN) / _KJ - constant
        prog.add("nonneg", 1, 1, [(0, 0, cols, -vals)], np.array([[limit]]))
    prog.objective = (eta, -np.ones(1))
    z, seconds = prog.solve("P4 with the UAV budget" if budget_j is not None else "P4")
    return float(z[eta[0]]), _trajectory(s, z, q), seconds


def _trajectory(s: Scenario, z: np.ndarray, q: np.ndarray) -> np.ndarray:
    q_new = z[q] * _KM
    q_new[0], q_new[-1] = s.start_m, s.end_m  # exact end points, not to solver tolerance
    return q_new
