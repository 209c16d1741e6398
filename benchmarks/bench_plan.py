"""Planner benchmarks; prints markdown tables for benchmarks/README.md.

    python benchmarks/bench_plan.py [speed|tolerance|scale|all]

- speed: the paper scenario's optimised plan, wsnsim against the naive port
  (benchmarks/naive_port.py), and the share of wall time inside solvers;
- tolerance: theta against kappa for T = 40, 50, 100 s;
- scale: K random SNs x M slots, wall time and peak memory (each in its own
  process, so ru_maxrss is that run's peak);
- big: K = 200 and 500 random SNs, M = 4000 slots, default settings, each in
  its own process;
- convergence: theta against wall time for the paper layout at T = 40 and
  50 s and the slow random tail of issue 12, written to
  benchmarks/theta_vs_time.png.
"""

from __future__ import annotations

import json
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from benchmarks.naive_port import naive_plan  # noqa: E402
from wsnsim.config import apply_overrides, read_yaml, validate  # noqa: E402
from wsnsim.planning import plan_scheme  # noqa: E402
from wsnsim.scenario import build  # noqa: E402

PAPER = ROOT / "configs" / "paper.yaml"


def scenario(**overrides: object):
    return build(validate(apply_overrides(read_yaml(PAPER), overrides.items())))


def speed() -> None:
    s = scenario()
    t0 = time.perf_counter()
    plan = plan_scheme(s, "optimized")
    ours = time.perf_counter() - t0
    theta_naive, outer_naive, naive = naive_plan(s, s.config.planner.tolerance)
    print("| paper scenario, optimised plan | wall s | theta J | outer iterations |")
    print("|---|---|---|---|")
    print(f"| wsnsim | {ours:.2f} | {plan.theta_j:.6f} | {plan.outer_iterations} |")
    print(f"| naive cvxpy port | {naive:.2f} | {theta_naive:.6f} | {outer_naive} |")
    print(
        f"\nspeed-up {naive / ours:.1f}x; theta differs by "
        f"{abs(theta_naive / plan.theta_j - 1) * 100:.3f} %; "
        f"time inside solvers {plan.solver_s:.2f} s of {plan.solve_s:.2f} s "
        f"({plan.solver_s / plan.solve_s * 100:.0f} %)\n"
    )


def tolerance() -> None:
    kappas = [1e-2, 1e-3, 1e-4, 1e-5, 1e-6]
    print("| T (s) | " + " | ".join(f"kappa={k:g}" for k in kappas) + " |")
    print("|---|" + "---|" * len(kappas))
    for t in (40.0, 50.0, 100.0):
        cells = []
        for k in kappas:
            p = plan_scheme(
                scenario(**{"mission.duration_s": t, "planner.tolerance": k}), "optimized"
            )
            cells.append(f"{p.theta_j:.5f} ({p.outer_iterations} it, {p.solve_s:.1f} s)")
        print(f"| {t:g} | " + " | ".join(cells) + " |")
    print()


def _one(k: int, m: int, initial: str) -> dict:
    import resource

    s = scenario(
        **{
            "sensors.random": {"count": k, "side_m": 1600.0, "seed": 1},
            "mission.duration_s": m * 0.5,
            "sensors.data_bits": 40e6 / k,  # the paper's 40 Mbit in all, shared by K nodes
            "planner.initial_trajectory": initial,
        }
    )
    t0 = time.perf_counter()
    p = plan_scheme(s, "optimized")
    wall = time.perf_counter() - t0
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024  # KiB -> MiB
    ratio = p.theta_j / p.lower_bound_j if p.feasible else float("nan")
    return {
        "wall_s": wall,
        "peak_mib": peak,
        "outer": p.outer_iterations,
        "ratio": ratio,
        "converged": p.converged,
    }


def scale() -> None:
    print(
        "| K | M | straight start: wall s / peak MiB / outer it / theta:bound "
        "| tour start: wall s / peak MiB / outer it / theta:bound |"
    )
    print("|---|---|---|---|")
    for k in (4, 10, 20, 50):
        for m in (200, 800, 2000):
            cells = []
            for initial in ("straight", "tour"):
                out = subprocess.run(
                    [sys.executable, __file__, "_one", str(k), str(m), initial],
                    capture_output=True,
                    text=True,
                    check=True,
                )
                r = json.loads(out.stdout.strip().splitlines()[-1])
                flag = "" if r["converged"] else " (not converged)"
                cells.append(
                    f"{r['wall_s']:.1f} / {r['peak_mib']:.0f} / {r['outer']} / "
                    f"{r['ratio']:.4f}{flag}"
                )
            print(f"| {k} | {m} | " + " | ".join(cells) + " |", flush=True)
    print()


def _big(k: int, m: int) -> dict:
    import resource

    s = scenario(
        **{
            "sensors.random": {"count": k, "side_m": 1600.0, "seed": 1},
            "mission.duration_s": m * 0.5,
            "sensors.data_bits": 40e6 / k,
            "planner.initial_trajectory": "best",  # the default (paper.yaml pins straight)
            "planner.schemes": ["optimized"],
            "simulation.missions": 1,  # planning only: no lifetime run to bound
        }
    )
    t0 = time.perf_counter()
    p = plan_scheme(s, "optimized")
    wall = time.perf_counter() - t0
    return {
        "wall_s": wall,
        "peak_mib": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
        "outer": p.outer_iterations,
        "ratio": p.theta_j / p.lower_bound_j if p.feasible else float("nan"),
        "tour_fits": s.tour_trajectory() is not None,
        "feasible": p.feasible,
        "reason": p.reason,
    }


def big() -> None:
    print("| K | M | tour fits | wall s | peak MiB | outer it | theta:bound |")
    print("|---|---|---|---|---|---|---|")
    for k in (200, 500):
        out = subprocess.run(
            [sys.executable, __file__, "_big", str(k), "4000"],
            capture_output=True,
            text=True,
        )
        if out.returncode:
            print(f"| {k} | 4000 | failed: {out.stderr.strip().splitlines()[-1]} |")
            continue
        r = json.loads(out.stdout.strip().splitlines()[-1])
        print(
            f"| {k} | 4000 | {r['tour_fits']} | {r['wall_s']:.1f} | {r['peak_mib']:.0f} | "
            f"{r['outer']} | {r['ratio']:.5f} |",
            flush=True,
        )
    print()


TAIL = {
    "sensors.random": {"count": 7, "side_m": 1930.0, "seed": 411606},
    "sensors.data_bits": 28.5e6,
    "mission.duration_s": 175.0,
    "link.outage_target": 1e-2,
    "link.fading.k_factor": 3.0,
}


def convergence() -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    cases = {
        "paper layout, T = 40 s": {"mission.duration_s": 40.0},
        "paper layout, T = 50 s": {"mission.duration_s": 50.0},
        "issue 12 tail (K = 7, T = 175 s)": TAIL,
    }
    fig, ax = plt.subplots(figsize=(6.4, 4.0))
    print("| case | wall s | theta J | outer it | converged |")
    print("|---|---|---|---|---|")
    for label, overrides in cases.items():
        s = scenario(**overrides)
        stamps: list[tuple[float, float]] = []
        t0 = time.perf_counter()

        def record(r: int, th: float, stamps=stamps, t0=t0) -> None:
            stamps.append((time.perf_counter() - t0, th))

        p = plan_scheme(s, "optimized", progress=record)
        wall = time.perf_counter() - t0
        t, th = np.array(stamps).T
        ax.step(t, th / p.lower_bound_j, where="post", marker="o", ms=3, label=label)
        print(f"| {label} | {wall:.2f} | {p.theta_j:.5f} | {p.outer_iterations} | {p.converged} |")
    ax.set_xlabel("wall time since the start of the design (s)")
    ax.set_ylabel("theta / lower bound")
    ax.set_xscale("log")
    ax.grid(True, alpha=0.3)
    ax.legend()
    ax.set_title("Algorithm 2: theta against time (after the feasibility phase)")
    fig.tight_layout()
    fig.savefig(ROOT / "benchmarks" / "theta_vs_time.png", dpi=120)
    print()


if __name__ == "__main__":
    what = sys.argv[1] if len(sys.argv) > 1 else "all"
    if what == "_one":
        print(json.dumps(_one(int(sys.argv[2]), int(sys.argv[3]), sys.argv[4])))
    elif what == "_big":
        print(json.dumps(_big(int(sys.argv[2]), int(sys.argv[3]))))
    else:
        for name, fn in (
            ("speed", speed),
            ("tolerance", tolerance),
            ("scale", scale),
            ("big", big),
            ("convergence", convergence),
        ):
            if what in (name, "all"):
                fn()
