"""UAV-energy benchmarks (issue 9); prints markdown tables for benchmarks/README.md.

    python benchmarks/bench_uav.py [paper|scale|all] [--max-outer N] [--repeat N]

The budgeted design (`planner.uav_energy_budget_j`: Zeng 2019's slack
reformulation inside (P4), solved by successive convex approximation, each
step through Clarabel's own interface) against the strongest straightforward
peer, the same Algorithm 2 without the budget (the paper's (P4), Clarabel's own
interface, same tolerance kappa = 1e-5 and the same straight starting trajectory):

- paper: the paper scenario (K = 4, M = 200), no budget, budgets 16, 30 and
  60 kJ, and 1e9 J (a budget that never binds: it must give the unbudgeted theta);
- scale: K = 20 random SNs, M = 800 slots (T = 400 s), no budget and a budget
  halfway between the least energy of any flight and the unbudgeted design's.

Each design runs to convergence (or `--max-outer` outer iterations) and its
wall time is the best of `--repeat` runs, the least-energy flight (cached
between calls in one process) recomputed in each; the load average is printed.
"""

from __future__ import annotations

import argparse
import itertools
import os
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from wsnsim.config import apply_overrides, read_yaml, validate  # noqa: E402
from wsnsim.energy import uav_energy_j  # noqa: E402
from wsnsim.plan import Plan  # noqa: E402
from wsnsim.planning import plan_scheme  # noqa: E402
from wsnsim.planning.trajectory import least_energy_trajectory  # noqa: E402
from wsnsim.scenario import build  # noqa: E402

PAPER = ROOT / "configs" / "paper.yaml"
SCALE = {
    "sensors.positions_m": None,
    "sensors.random": {"count": 20, "side_m": 1600.0, "seed": 1},
    "mission.duration_s": 400.0,
    "sensors.data_bits": 2e6,  # the paper's 40 Mbit in all, as in bench_plan.py scale
}
HEADER = (
    "| design | wall s | in solvers s | outer iterations | s per outer iteration "
    "| theta J | UAV energy kJ | within budget |\n|---|---|---|---|---|---|---|---|"
)


def scenario(**overrides: object):
    return build(validate(apply_overrides(read_yaml(PAPER), overrides.items())))


def _design(repeat: int, **overrides: object) -> tuple[Plan, float]:
    """The optimised plan of the fastest of `repeat` runs, and its wall time (s)."""
    best, plan = float("inf"), None
    for _ in range(repeat):
        s = scenario(**overrides)
        least_energy_trajectory.cache_clear()
        t0 = time.perf_counter()
        run = plan_scheme(s, "optimized")
        wall = time.perf_counter() - t0
        if wall < best:
            best, plan = wall, run
    return plan, best


def _row(label: str, repeat: int, **overrides: object) -> tuple[float, float]:
    """Print one table row; return (theta J, UAV energy J)."""
    plan, wall = _design(repeat, **overrides)
    if not plan.feasible:
        print(f"| {label} | {wall:.2f} | infeasible: {plan.reason} | | | | | |", flush=True)
        return float("nan"), float("nan")
    energy = uav_energy_j(plan.config, plan.trajectory_m)
    budget = plan.config.planner.uav_energy_budget_j
    within = "-" if budget is None else ("yes" if energy <= budget + 1e-3 else "NO")
    outer = max(plan.outer_iterations, 1)
    converged = "" if plan.converged else " (not converged)"
    print(
        f"| {label} | {wall:.2f} | {plan.solver_s:.2f} | {plan.outer_iterations}{converged} | "
        f"{wall / outer:.3f} | {plan.theta_j:.4f} | {energy / 1e3:.2f} | {within} |",
        flush=True,
    )
    return plan.theta_j, energy


def paper(repeat: int, max_outer: int | None) -> None:
    cap = {} if max_outer is None else {"planner.max_outer_iterations": max_outer}
    print(HEADER)
    free, _ = _row("paper, no budget", repeat, **cap)
    thetas = []
    for budget in (16e3, 30e3, 60e3):
        theta, _ = _row(
            f"paper, budget {budget / 1e3:g} kJ",
            repeat,
            **cap,
            **{"planner.uav_energy_budget_j": budget},
        )
        thetas.append(theta)
    loose, _ = _row("paper, budget 1e9 J", repeat, **cap, **{"planner.uav_energy_budget_j": 1e9})
    print(
        f"\nbudget 1e9 J against no budget: theta differs by {abs(loose / free - 1):.2e} "
        f"(relative); thetas non-increasing in the budget: "
        f"{all(b <= a for a, b in itertools.pairwise(thetas))}"
    )


def scale(repeat: int, max_outer: int | None) -> None:
    base = dict(SCALE)
    if max_outer is not None:
        base["planner.max_outer_iterations"] = max_outer
    cap = "" if max_outer is None else f" (<= {max_outer} outer)"
    print(HEADER)
    _, free = _row(f"K=20, M=800, no budget{cap}", repeat, **base)
    least_energy_trajectory.cache_clear()
    t0 = time.perf_counter()
    _, least = least_energy_trajectory(scenario(**base))
    least_s = time.perf_counter() - t0
    budget = (least + free) / 2
    _row(
        f"K=20, M=800, budget {budget / 1e3:.1f} kJ{cap}",
        repeat,
        **base,
        **{"planner.uav_energy_budget_j": budget},
    )
    print(
        f"\nleast energy of any flight q_0 -> q_F in 400 s: {least / 1e3:.2f} kJ "
        f"(found in {least_s:.2f} s); lower bound on theta: "
        f"{scenario(**base).lower_bound_j():.4f} J"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("what", nargs="?", default="all", choices=["paper", "scale", "all"])
    parser.add_argument("--max-outer", type=int, default=None, help="default: to convergence")
    parser.add_argument("--repeat", type=int, default=3, help="best of N wall times")
    args = parser.parse_args()
    print(f"load average at start: {' '.join(f'{x:.2f}' for x in os.getloadavg())}\n")
    if args.what in ("paper", "all"):
        paper(args.repeat, args.max_outer)
        print()
    if args.what in ("scale", "all"):
        scale(args.repeat, args.max_outer)
    print(f"\nload average at end: {' '.join(f'{x:.2f}' for x in os.getloadavg())}")


if __name__ == "__main__":
    main()
