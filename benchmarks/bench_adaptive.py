"""What the closed loop costs and what it keeps.

    python benchmarks/bench_adaptive.py [--missions 10000] [--repeat 1] [--skip-long]

1. Planning cost: one long run (default 10,000 missions) of the mixed case
   (configs/lifetime_adaptive_mixed.yaml, batteries 100 x larger so that the nodes last
   about that long), open loop (`optimized`: one design, then the simulator) against
   closed loop (`adaptive` under `simulation.replan`'s default rule), interleaved, best
   of `--repeat`: wall times (design + simulation), their ratio, replans and planning time.
2. Gain kept: first / half / last node dead, replans and planning time of the adaptive
   scheme under several rules (the default, every mission, deaths only, never) on the two
   lifetime configs, next to open-loop `optimized` with the paper's energy objective and
   with the lifetime objective the adaptive scheme plans with (the gain of the objective
   alone: on these configs the planner is told the true batteries, so the loop has
   nothing to learn; benchmarks/bench_loop.py measures it where the plan is wrong).

Prints markdown tables. The peer of the closed loop is the open-loop optimised design the
same code makes, planned once for fresh batteries with the same objective.
"""

from __future__ import annotations

import argparse
import os
import time

from wsnsim.adaptive import simulate_closed_loop
from wsnsim.config import Config, load_config
from wsnsim.pipeline import make_plans
from wsnsim.simulation import simulate

MIXED = "configs/lifetime_adaptive_mixed.yaml"
PAPER = "configs/lifetime_adaptive.yaml"
RULES = {
    "default (death, drift 0.1)": [],
    "every 500, death, drift 0.1": [
        "simulation.replan={every_missions: 500, on_death: true, on_drift: 0.1}"
    ],
    "every mission": ["simulation.replan={every_missions: 1, on_death: true, on_drift: null}"],
    "deaths only": ["simulation.replan={every_missions: null, on_death: true, on_drift: null}"],
    "never (open-loop lifetime design)": [
        "simulation.replan={every_missions: null, on_death: false, on_drift: null}"
    ],
}


def _run(config: Config, closed: bool) -> tuple[float, object]:
    """Design and simulate, wall time in s, and the result."""
    t = time.perf_counter()
    plans = make_plans(config)
    result = simulate_closed_loop(config, plans)[0] if closed else simulate(config, plans)
    return time.perf_counter() - t, result


def planning_cost(missions: int, repeat: int) -> None:
    base = [
        "battery.capacity_j=[66600.0, 133200.0, 133200.0, 133200.0]",
        f"simulation.missions={missions}",
        "simulation.until=null",
    ]
    open_cfg = load_config(MIXED, [*base, "planner.schemes=[optimized]"])
    closed_cfg = load_config(MIXED, [*base, "planner.schemes=[adaptive]"])
    best = {"open": float("inf"), "closed": float("inf")}
    res = {}
    for _ in range(repeat):
        for name, cfg in (("open", open_cfg), ("closed", closed_cfg)):
            wall, res[name] = _run(cfg, name == "closed")
            best[name] = min(best[name], wall)
    rp = res["closed"].replans
    life = {n: res[n].lifetime.iloc[0] for n in res}
    print(f"\n### Planning cost, {missions} missions (load average {os.getloadavg()[0]:.2f})\n")
    print("| run | wall s | replans | planning s | first dead | half dead |")
    print("|---|---:|---:|---:|---:|---:|")
    for name, label in (("open", "open loop (optimized)"), ("closed", "closed loop (adaptive)")):
        n = len(rp) if name == "closed" else 0
        plan_s = rp["solve_s"].sum() if name == "closed" else float("nan")
        lf = life[name]
        print(
            f"| {label} | {best[name]:.1f} | {n} | {plan_s:.2f} | {lf.fnd_round} | {lf.hnd_round} |"
        )
    print(f"\nratio closed / open: {best['closed'] / best['open']:.2f}")
    print("replans by trigger:", dict(rp["trigger"].value_counts()))


def gain_kept() -> None:
    print(f"\n### Gain kept by the rule (load average {os.getloadavg()[0]:.2f})\n")
    print("| config | scheme / rule | first | half | last | replans | planning s |")
    print("|---|---|---:|---:|---:|---:|---:|")
    for path in (PAPER, MIXED):
        for objective in ("energy", "lifetime"):
            cfg = load_config(
                path, ["planner.schemes=[optimized]", f"planner.objective={objective}"]
            )
            lf = simulate(cfg, make_plans(cfg)).lifetime.iloc[0]
            print(
                f"| {path} | optimized, {objective} objective (open loop) | {lf.fnd_round} | "
                f"{lf.hnd_round} | {lf.lnd_round} | 0 | |"
            )
        for rule, extra in RULES.items():
            cfg = load_config(path, ["planner.schemes=[adaptive]", *extra])
            result, _ = simulate_closed_loop(cfg, make_plans(cfg))
            lf, rp = result.lifetime.iloc[0], result.replans
            print(
                f"| {path} | adaptive, {rule} | {lf.fnd_round} | {lf.hnd_round} | "
                f"{lf.lnd_round} | {len(rp)} | {rp['solve_s'].sum():.2f} |"
            )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--missions", type=int, default=10_000)
    ap.add_argument("--repeat", type=int, default=1)
    ap.add_argument("--skip-long", action="store_true", help="only the gain-kept table")
    args = ap.parse_args()
    gain_kept()
    if not args.skip_long:
        planning_cost(args.missions, args.repeat)


if __name__ == "__main__":
    main()
