"""UAV-energy benchmarks (issue 9); prints a markdown table for benchmarks/README.md.

    python benchmarks/bench_uav.py [paper|scale|all] [--max-outer N]

The budgeted design (`planner.uav_energy_budget_j`: Zeng 2019's slack
reformulation inside (P4), solved by successive convex approximation) against
the strongest straightforward peer, the same Algorithm 2 without the budget
(the paper's (P4), cvxpy + Clarabel, same tolerance and starting trajectory):

- paper: the paper scenario (K = 4, M = 200), budgets 16, 30 and 60 kJ;
- scale: K = 20 random SNs, M = 800 slots (T = 400 s), budget halfway between the
  least energy of any flight and the unbudgeted design's; `--max-outer` caps
  Algorithm 2's outer iterations of both (the time per outer iteration is shown).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from wsnsim.config import apply_overrides, read_yaml, validate  # noqa: E402
from wsnsim.energy import uav_energy_j  # noqa: E402
from wsnsim.planning import plan_scheme  # noqa: E402
from wsnsim.planning.trajectory import least_energy_trajectory  # noqa: E402
from wsnsim.scenario import build  # noqa: E402

PAPER = ROOT / "configs" / "paper.yaml"


def scenario(**overrides: object):
    return build(validate(apply_overrides(read_yaml(PAPER), overrides.items())))


def _row(label: str, **overrides: object) -> dict[str, float]:
    s = scenario(**overrides)
    t0 = time.perf_counter()
    plan = plan_scheme(s, "optimized")
    wall = time.perf_counter() - t0
    energy = uav_energy_j(s.config, plan.trajectory_m) if plan.feasible else float("nan")
    outer = max(plan.outer_iterations, 1)
    print(
        f"| {label} | {wall:.1f} | {plan.solver_s:.1f} | {plan.outer_iterations} | "
        f"{wall / outer:.2f} | {plan.theta_j:.4f} | {energy / 1e3:.2f} |",
        flush=True,
    )
    return {"energy": energy}


HEADER = (
    "| design | wall s | in solvers s | outer iterations | s per outer iteration "
    "| theta J | UAV energy kJ |\n|---|---|---|---|---|---|---|"
)


def paper() -> None:
    print(HEADER)
    _row("paper, no budget")
    for budget in (16e3, 30e3, 60e3):
        _row(f"paper, budget {budget / 1e3:g} kJ", **{"planner.uav_energy_budget_j": budget})


def scale(max_outer: int) -> None:
    base = {
        "sensors.positions_m": None,
        "sensors.random": {"count": 20, "side_m": 1600.0, "seed": 1},
        "mission.duration_s": 400.0,
        "sensors.data_bits": 2e6,  # the paper's 40 Mbit in all, as in bench_plan.py scale
        "planner.max_outer_iterations": max_outer,
    }
    print(HEADER)
    free = _row(f"K=20, M=800, no budget (<= {max_outer} outer)", **base)
    _, least = least_energy_trajectory(scenario(**base))
    budget = (least + free["energy"]) / 2
    _row(
        f"K=20, M=800, budget {budget / 1e3:.1f} kJ (<= {max_outer} outer)",
        **base,
        **{"planner.uav_energy_budget_j": budget},
    )
    print(f"\nleast energy of any flight q_0 -> q_F in 400 s: {least / 1e3:.2f} kJ")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("what", nargs="?", default="all", choices=["paper", "scale", "all"])
    parser.add_argument("--max-outer", type=int, default=10)
    args = parser.parse_args()
    if args.what in ("paper", "all"):
        paper()
    if args.what in ("scale", "all"):
        scale(args.max_outer)


if __name__ == "__main__":
    main()
