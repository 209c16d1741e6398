"""Planner at scale: one optimised design of K random SNs over M slots, in its own process.

    python benchmarks/bench_scale.py K M [T_s]

K SNs uniform in a 2 km square (layout seed 1), 0.1 Mbit each, T = M x 0.5 s unless
given, the default (best) start; prints one markdown row: K, M, wall s, peak MiB, outer
iterations, theta over the lower bound. The config's fixed guard on sensors x slots
(`wsnsim.config.base.MAX_NODE_SLOTS`) is lifted for this process only.
"""

from __future__ import annotations

import resource
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import wsnsim.config.root as config_root  # noqa: E402
from wsnsim.config import load_config  # noqa: E402
from wsnsim.planning import plan_scheme  # noqa: E402
from wsnsim.scenario import build  # noqa: E402


def main() -> None:
    k, m = int(sys.argv[1]), int(sys.argv[2])
    duration = float(sys.argv[3]) if len(sys.argv) > 3 else m * 0.5
    config_root.MAX_NODE_SLOTS = max(config_root.MAX_NODE_SLOTS, k * m)
    overrides = [
        f"sensors.random={{count: {k}, side_m: 2000, seed: 1}}",
        f"mission.duration_s={duration}",
        "sensors.data_bits=1e5",
        "planner.initial_trajectory=best",
        "simulation.missions=1",
    ]
    t0 = time.perf_counter()
    plan = plan_scheme(build(load_config(ROOT / "configs" / "paper.yaml", overrides)), "optimized")
    wall = time.perf_counter() - t0
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    ratio = plan.theta_j / plan.lower_bound_j if plan.feasible else float("nan")
    print(f"| {k} | {m} | {wall:.1f} | {peak:.0f} | {plan.outer_iterations} | {ratio:.4f} |")


if __name__ == "__main__":
    main()
