"""wsnsim's optimised design against fair cvxpy peers, in one process, on one scenario.

    python benchmarks/bench_ports.py [--repeat R] [--set KEY=VALUE ...] [--naive]

Times `wsnsim.planning.plan_scheme(scenario, "optimized")` and the peers of
`benchmarks/fair_port.py` (the straightforward rebuilt port and two build-once
DPP versions of (P4)) on the paper scenario, interleaved, the best of R runs
each after one warm-up run (imports and cvxpy's first-call costs are not
counted for anyone). `--naive` adds the old loop-per-slot port of
`benchmarks/naive_port.py` (about 10 minutes). Prints a markdown table with
theta, its distance to wsnsim's, outer iterations, wall time, solver time and
each peer's wall time over wsnsim's.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from collections.abc import Callable
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from benchmarks.fair_port import PEERS, fair_plan  # noqa: E402
from wsnsim.config import load_config  # noqa: E402
from wsnsim.planning import plan_scheme  # noqa: E402
from wsnsim.scenario import build  # noqa: E402

Run = Callable[[], tuple[float, int, float]]  # () -> (theta J, outer iterations, solver s)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    parser.add_argument("--naive", action="store_true", help="also the loop-per-slot port")
    args = parser.parse_args()
    s = build(load_config(ROOT / "configs" / "paper.yaml", args.set))
    tol = s.config.planner.tolerance

    def ours() -> tuple[float, int, float]:
        p = plan_scheme(s, "optimized")
        return p.theta_j, p.outer_iterations, p.solver_s

    def peer(name: str) -> Run:
        def run() -> tuple[float, int, float]:
            theta, outer, _, solver_s = fair_plan(s, tol, p4=name)
            return theta, outer, solver_s

        return run

    runs: dict[str, Run] = {"wsnsim": ours} | {f"fair port, P4 {n}": peer(n) for n in PEERS}
    if args.naive:
        from benchmarks.naive_port import naive_plan

        runs["naive loop-per-slot port"] = lambda: (*naive_plan(s, tol)[:2], float("nan"))
    best: dict[str, tuple[float, float, int, float]] = {}
    for run in runs.values():  # warm-up
        run()
    for _ in range(args.repeat):
        for name, run in runs.items():
            t0 = time.perf_counter()
            theta, outer, solver_s = run()
            wall = time.perf_counter() - t0
            if name not in best or wall < best[name][0]:
                best[name] = (wall, theta, outer, solver_s)
            print(f"{name}: {wall:.2f} s", file=sys.stderr)
    load = ", ".join(f"{x:.1f}" for x in os.getloadavg())
    print(
        f"paper scenario (K = {s.n_nodes}, M = {s.slots}, kappa = {tol:g}) "
        f"{' '.join(args.set)}; best of {args.repeat} after a warm-up; {os.cpu_count()} CPUs, "
        f"load average {load}\n"
    )
    print("| planner | theta J | vs wsnsim | outer it | wall s | solver s | wall / wsnsim |")
    print("|---|---|---|---|---|---|---|")
    base_wall, base_theta = best["wsnsim"][0], best["wsnsim"][1]
    for name, (wall, theta, outer, solver_s) in best.items():
        print(
            f"| {name} | {theta:.6f} | {(theta / base_theta - 1) * 100:+.3f} % | {outer} | "
            f"{wall:.3f} | {solver_s:.3f} | {wall / base_wall:.1f} |"
        )


if __name__ == "__main__":
    main()
