"""The UAV's flight: its limits (speed, acceleration, energy budget), the propulsion-energy
bound, the least-energy flight, flyable starting points, and the terms of (14)-(15).

The trajectory step (P4) itself is in `step`; these are what it and Algorithm 2 need
of the flight. Lengths are in km inside the solvers.
"""

from __future__ import annotations

import functools
import math
from typing import TYPE_CHECKING, NamedTuple

import numpy as np

from wsnsim.energy.propulsion import RotaryWing, uav_energy_j
from wsnsim.planning.errors import PlanningError, SolverError
from wsnsim.planning.solve import QCQP_SOLVERS, solve
from wsnsim.scenario import Scenario

if TYPE_CHECKING:  # cvxpy is imported where a model is built: the paper's (P4) needs none
    import cvxpy as cp

__all__ = [
    "MARGIN",
    "EnergyLinearisation",
    "accel_steps_m",
    "energy_bound_j",
    "energy_linearisation",
    "flight_constraints",
    "flight_infeasibility",
    "flyable",
    "flyable_projection",
    "flyable_start",
    "least_energy_trajectory",
    "limited",
    "solver_order",
    "taylor_terms",
    "toward_straight",
    "within_limits",
    "zigzag_trajectory",
]

_KM = 1000.0
MARGIN = 1e-6  # constraints are posed this much (relative) tighter than the limits they keep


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


def toward_straight(scenario: Scenario, trajectory_m: np.ndarray) -> np.ndarray | None:
    """`trajectory_m` moved towards the straight flight q_s until it is flyable, (M, 2) m;
    itself when it is; None when q_s has no slack to give.

    The step and acceleration norms are convex in q, so lam q + (1 - lam) q_s keeps a
    limit L for lam = m / (m + v), v the excess of q over L and m the slack of q_s below
    it (both as fractions of L): no solver needed, and a pull of v / (m + v), small for
    the small excess of an extrapolated step. (With an acceleration limit q_s ramps at
    a_max: no slack where q exceeds that limit.)
    """
    s = scenario
    base = s.straight_trajectory()
    lam = 1.0
    for limit, norms in ((s.max_step_m, _step_norms_m), (s.max_accel_step_m, accel_steps_m)):
        if limit is None:
            continue
        excess = norms(trajectory_m).max(initial=0.0) / limit - 1.0
        if excess <= 0:
            continue
        slack = 1.0 - norms(base).max(initial=0.0) / limit
        if slack <= 1e-9:
            return None
        lam = min(lam, slack / (slack + excess))
    return trajectory_m if lam == 1.0 else lam * trajectory_m + (1.0 - lam) * base


def _step_norms_m(trajectory_m: np.ndarray) -> np.ndarray:
    return np.linalg.norm(np.diff(trajectory_m, axis=0), axis=1)


def flight_constraints(scenario: Scenario, q: cp.Variable) -> list[cp.Constraint]:
    """(9), (10) and, with `uav.max_accel_mps2`, the acceleration limit from rest to rest.

    `q` is the (M, 2) trajectory in km. All convex (second-order cones).
    """
    import cvxpy as cp

    s = scenario
    cons = [
        cp.norm(q[1:] - q[:-1], 2, axis=1) <= s.max_step_m / _KM,  # (9)
        q[0] == s.start_m / _KM,  # (10)
        q[-1] == s.end_m / _KM,
    ]
    if s.max_accel_step_m is not None:
        padded = cp.vstack([q[:1], q, q[-1:]])
        second = padded[2:] - 2 * padded[1:-1] + padded[:-2]
        cons.append(cp.norm(second, 2, axis=1) <= s.max_accel_step_m * (1 - MARGIN) / _KM)
    return cons


def flyable_projection(
    scenario: Scenario, trajectory_m: np.ndarray, solver: str = "clarabel"
) -> np.ndarray:
    """The flyable trajectory (`flight_constraints`) nearest to `trajectory_m` in the
    least-squares sense, (M, 2) m; `trajectory_m` itself when it already is flyable."""
    if flyable(scenario, trajectory_m):
        return trajectory_m
    import cvxpy as cp

    q = cp.Variable((scenario.slots, 2), name="q_km")
    problem = cp.Problem(
        cp.Minimize(cp.sum_squares(q - trajectory_m / _KM)), flight_constraints(scenario, q)
    )
    solve(problem, solver_order(solver))
    return solved_trajectory(scenario, q)


def solved_trajectory(scenario: Scenario, q: cp.Variable) -> np.ndarray:
    """The trajectory (M, 2) m of a solved (M, 2) km variable, with the exact end points
    (not to solver tolerance)."""
    q_new = np.asarray(q.value) * _KM
    q_new[0], q_new[-1] = scenario.start_m, scenario.end_m
    return q_new


class EnergyLinearisation(NamedTuple):
    """The local point of the propulsion-energy bound: what both its forms share."""

    model: RotaryWing
    v0_mps: float  # hover induced velocity
    u_l: np.ndarray  # (M-1, 2) the speeds at Q^l, in units of `unit` m/s
    u2_l: np.ndarray  # (M-1,) their squares
    y_l: np.ndarray  # (M-1,) the true induced factor at Q^l


def energy_linearisation(
    scenario: Scenario, local_m: np.ndarray, unit: float = 1.0
) -> EnergyLinearisation:
    """The propulsion model and the speeds and induced factors of trajectory `local_m`
    (M, 2) m, speeds in units of `unit` m/s.

    The induced factor of a slot at speed V is (sqrt(1 + V^4 / (4 v0^4)) - V^2 / (2 v0^2))
    ^(1/2) = (sqrt(1 + X^2) + X)^(-1/2) with X = V^2 / (2 v0^2). The bound is written twice
    on this one local point: as cvxpy atoms in m/s (`energy_bound_j`) and as the cones of
    Clarabel's own interface in units of 10 m/s (`budgeted`). The two stay separate forms:
    cvxpy's power atoms compile to cones of its own choosing, and one rewritten as the
    other would move every budgeted design at rounding level; the speeds are divided by
    `dt * unit` so that unit 1 is exactly the m/s form.
    """
    model = RotaryWing(**scenario.config.uav.propulsion.model_dump())
    v0 = model.hover_induced_velocity_mps
    u_l = np.diff(local_m, axis=0) / (scenario.slot_s * unit)
    u2_l = np.sum(u_l**2, axis=1)
    x = u2_l * unit**2 / (2 * v0**2)
    y_l = np.sqrt(1.0 / (np.sqrt(1.0 + x * x) + x))
    return EnergyLinearisation(model, v0, u_l, u2_l, y_l)


def energy_bound_j(
    scenario: Scenario, q: cp.Variable, local_m: np.ndarray
) -> tuple[cp.Expression, list[cp.Constraint]]:
    """A convex upper bound (J) on `uav_energy_j` of trajectory `q` (M, 2, km), tight at `local_m`.

    Zeng, Xu & Zhang (2019), Sec. IV: the induced term Pi (sqrt(1 + V^4/(4 v0^4)) -
    V^2/(2 v0^2))^(1/2) of slot m is replaced by Pi y[m] with the slack
    y[m] >= 0 subject to y[m]^-2 <= y[m]^2 + V[m]^2 / v0^2; its right-hand side,
    convex, is replaced by its first-order expansion at the local point, which
    only shrinks the feasible set, so y[m] is at least the true induced factor
    (equal at the local point). The kinetic-energy gain of slot m,
    max(0, V[m]^2 - V[m-1]^2) m / 2, gets a slack e[m] with V[m-1]^2 replaced by
    its (lower) linearisation. Blade and parasite terms are convex as they are.
    Returns (the bound in J, the slack constraints).
    """
    import cvxpy as cp

    model, v0, v_l, v2_l, y_l = energy_linearisation(scenario, local_m)
    dt, n = scenario.slot_s, scenario.slots - 1
    v = (q[1:] - q[:-1]) * (_KM / dt)  # (M-1, 2), m/s
    v2 = cp.sum(cp.square(v), axis=1)
    v2_lin = 2 * cp.sum(cp.multiply(v_l, v), axis=1) - v2_l  # <= ||v||^2, tight at Q^l
    y = cp.Variable(n, name="induced")
    e = cp.Variable(n, nonneg=True, name="kinetic_j")
    previous = cp.hstack([np.zeros(1), v2_lin[:-1]]) if n > 1 else np.zeros(1)
    cons = [
        cp.power(y, -2) <= y_l**2 + cp.multiply(2 * y_l, y - y_l) + v2_lin / v0**2,
        e >= 0.5 * model.mass_kg * (v2 - previous),
    ]
    parasite = 0.5 * model.fuselage_drag_ratio * model._rho_s_a
    power = (
        model.blade_power_w * (1 + 3 * v2 / model.tip_speed_mps**2)
        + model.induced_power_w * y
        + parasite * cp.power(cp.norm(v, 2, axis=1), 3)
    )
    hover_w = float(model.power_w(0.0))  # the last slot, over q_F
    return dt * (cp.sum(power) + hover_w) + cp.sum(e), cons


@functools.lru_cache(maxsize=8)
def least_energy_trajectory(
    scenario: Scenario, solver: str = "clarabel", tolerance: float = 1e-7, max_iterations: int = 50
) -> tuple[np.ndarray, float]:
    """The least propulsion energy (J) of a flyable flight q_0 -> q_F in T, and that flight (M, 2) m.

    Successive convex approximation on `energy_bound_j` from the straight
    flight: each step minimises an upper bound tight at the current point, so
    the true energy never rises; stops when it falls by less than `tolerance`
    (relative). A local optimum in general; on a straight line at an average
    speed above the least-power speed (about 10.2 m/s with Zeng's values) it is
    the least energy any trajectory can use, see the tests.
    """
    q_l = scenario.straight_trajectory()
    energy_l = uav_energy_j(scenario.config, q_l)
    for _ in range(max_iterations):
        try:
            q_new = _least_energy_step(scenario, q_l, solver)
        except PlanningError:
            break
        energy = uav_energy_j(scenario.config, q_new)
        if energy >= energy_l or not flyable(scenario, q_new):
            break
        done = (energy_l - energy) / energy_l < tolerance
        q_l, energy_l = q_new, energy
        if done:
            break
    q_l = np.array(q_l)
    q_l.setflags(write=False)
    return q_l, energy_l


def _least_energy_step(scenario: Scenario, local_m: np.ndarray, solver: str) -> np.ndarray:
    """The flyable trajectory (M, 2) m minimising `energy_bound_j` tight at `local_m`:
    Clarabel's own interface (`budgeted`), cvxpy with the fallback solvers otherwise."""
    if solver == "clarabel":
        from wsnsim.planning import budgeted

        try:
            return budgeted.least_energy_step(scenario, local_m)[0]
        except SolverError:
            pass
    import cvxpy as cp

    q = cp.Variable((scenario.slots, 2), name="q_km")
    bound, cons = energy_bound_j(scenario, q, local_m)
    problem = cp.Problem(cp.Minimize(bound / _KM), [*cons, *flight_constraints(scenario, q)])
    solve(problem, solver_order(solver))
    return solved_trajectory(scenario, q)


def flight_infeasibility(scenario: Scenario, solver: str = "clarabel") -> str | None:
    """Why no trajectory flies q_0 -> q_F in T within the UAV limits and the energy budget."""
    reason = scenario.straight_infeasibility()
    budget = scenario.config.planner.uav_energy_budget_j
    if reason or budget is None:
        return reason
    _, least = least_energy_trajectory(scenario, solver)
    if budget < least:
        return (
            f"planner.uav_energy_budget_j = {budget:.6g} J is below the least propulsion energy "
            f"of any flight from q_0 to q_F in {scenario.slots * scenario.slot_s:g} s: {least:.6g} J"
        )
    return None


def flyable_start(
    scenario: Scenario, trajectory_m: np.ndarray, solver: str = "clarabel"
) -> np.ndarray:
    """A starting trajectory for Algorithm 2 that every later iterate can improve on:
    `trajectory_m` made flyable (`flyable_projection`), or the least-energy flight
    when that needs more than `planner.uav_energy_budget_j`."""
    q = flyable_projection(scenario, np.asarray(trajectory_m, float), solver)
    budget = scenario.config.planner.uav_energy_budget_j
    if budget is not None and uav_energy_j(scenario.config, q) > budget * (1 - MARGIN):
        q = np.array(least_energy_trajectory(scenario, solver)[0])
    return q


def solver_order(solver: str) -> list[str]:
    """The cvxpy solvers for `planner.qcqp_solver` = `solver`: it first, then the others."""
    return [QCQP_SOLVERS[solver], *(v for n, v in QCQP_SOLVERS.items() if n != solver)]


def taylor_terms(scenario: Scenario, trajectory_m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """A_{k,l}[m] (bps/Hz) and I_{k,l}[m] (bps/Hz per m^2) of (14)-(15) at Q^l, each (K, M)."""
    j = scenario.altitude_m**2 + np.sum(
        (trajectory_m[None, :, :] - scenario.nodes_m[:, None, :]) ** 2, axis=-1
    )  # J_{k,l}[m] (16), m^2
    half = scenario.exponent / 2.0
    gamma = scenario.snr_scale[:, None]  # F^{-1}(eps) P beta0 / (sigma^2 Gamma)
    a = np.log2(1.0 + gamma / j**half)
    i = gamma * half * math.log2(math.e) / (j * (j**half + gamma))
    return a, i


def limited(scenario: Scenario) -> bool:
    """True when (P4) carries UAV limits: `uav.max_accel_mps2` or `planner.uav_energy_budget_j`."""
    return (
        scenario.max_accel_step_m is not None
        or scenario.config.planner.uav_energy_budget_j is not None
    )


def within_limits(scenario: Scenario, trajectory_m: np.ndarray) -> bool:
    """An Algorithm 1 step may be accepted: flyable (`flyable`) and, with a budget, its true
    propulsion energy (`uav_energy_j`) within `planner.uav_energy_budget_j`."""
    budget = scenario.config.planner.uav_energy_budget_j
    if scenario.max_accel_step_m is not None and not flyable(scenario, trajectory_m):
        return False
    return budget is None or uav_energy_j(scenario.config, trajectory_m) <= budget


def zigzag_trajectory(scenario: Scenario) -> np.ndarray:
    """The widest zigzag through the SNs that fits in T, (M, 2), m.

    Each SN w_k is moved towards its projection p_k on the segment q_0 -> q_F,
    to p_k + a (w_k - p_k), and the UAV flies q_0 -> those points (in their
    order along the segment) -> q_F at constant speed; `a` in [0, 1] is the
    largest (bisection) whose path fits in (M - 1) slots at V_max. a = 0 is
    straight flight, a = 1 a tour through every SN without hovering: a start
    for Algorithm 2 and its feasibility phase when the tour does not fit.
    """
    s = scenario
    start, end = s.start_m, s.end_m
    axis = end - start
    length2 = float(axis @ axis)
    t = (
        np.clip((s.nodes_m - start) @ axis / length2, 0.0, 1.0)
        if length2 > 0
        else np.zeros(s.n_nodes)
    )
    order = np.argsort(t, kind="stable")
    proj = start + t[order, None] * axis
    w = s.nodes_m[order]
    budget = s.max_step_m * (s.slots - 1) * (1 - 1e-9)

    def path(a: float) -> np.ndarray:
        return np.vstack([start, proj + a * (w - proj), end])

    def length(points: np.ndarray) -> float:
        return float(np.linalg.norm(np.diff(points, axis=0), axis=1).sum())

    lo, hi = 0.0, 1.0
    if length(path(hi)) > budget:
        for _ in range(40):
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if length(path(mid)) <= budget else (lo, mid)
    else:
        lo = 1.0
    points = path(lo)
    seg = np.linalg.norm(np.diff(points, axis=0), axis=1)
    arc = np.r_[0.0, np.cumsum(seg)]
    where = np.linspace(0.0, arc[-1], s.slots)
    q = np.column_stack([np.interp(where, arc, points[:, 0]), np.interp(where, arc, points[:, 1])])
    q[0], q[-1] = start, end
    return q
