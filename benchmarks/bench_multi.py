"""Several UAVs and fly-hover-communicate; prints markdown tables for benchmarks/README.md.

    python benchmarks/bench_multi.py [paper|scale|hover|all]

- paper: the paper layout at T = 40 s (one UAV: 2.45 times the lower bound), two UAVs
  from (-800, +-100) to (800, +-100), d_min 50 m, the trajectory step moving both UAVs
  at once (joint) and one after the other (per UAV);
- scale: K = 100 random nodes in a 2 km square (S_k = 2 Mbit, slot 1 s, T = 250 s, where
  one UAV ends far above the bound), U = 1, 2, 4 UAVs in lanes across the square from
  x = -1000 m to x = 1000 m, d_min 50 m, joint and per UAV;
- hover: fly-hover-communicate on the paper scenario at T = 100 s and 40 s, one UAV and
  the two of `paper`, against the optimised design's theta and UAV energy.

One run of each design (no repeats); the load average is printed.
"""

from __future__ import annotations

import os
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from wsnsim.config import apply_overrides, read_yaml, validate  # noqa: E402
from wsnsim.energy import uav_energy_j  # noqa: E402
from wsnsim.planning.design import optimize  # noqa: E402
from wsnsim.planning.errors import PlanningError  # noqa: E402
from wsnsim.planning.hover import plan_hover  # noqa: E402
from wsnsim.planning.multi import plan_multi  # noqa: E402
from wsnsim.scenario import build  # noqa: E402

PAPER = ROOT / "configs" / "paper.yaml"
SCALE = {
    "sensors.positions_m": None,
    "sensors.random": {"count": 100, "side_m": 2000.0, "seed": 7},
    "sensors.data_bits": 2e6,
    "mission.slot_s": 1.0,
    "mission.duration_s": 250.0,
    "uav.start_m": [-1000.0, 0.0],
    "uav.end_m": [1000.0, 0.0],
}
LANES = {1: [0.0], 2: [500.0, -500.0], 4: [750.0, 250.0, -250.0, -750.0]}
PAIR = (np.array([[-800.0, 100.0], [-800.0, -100.0]]), np.array([[800.0, 100.0], [800.0, -100.0]]))
HEADER = (
    "| case | U | step | start kept | theta J | theta / bound | outer iterations | "
    "separation m | UAV energy kJ (each) | wall s |\n|---|---|---|---|---|---|---|---|---|---|"
)


def scenario(**overrides: object):
    return build(validate(apply_overrides(read_yaml(PAPER), overrides.items())))


def _row(case: str, s, ends, step: str) -> str:
    t0 = time.perf_counter()
    d = plan_multi(s, *ends, 50.0, steps=(step,) if step else ("joint", "per UAV"))
    wall = time.perf_counter() - t0
    energy = " / ".join(f"{e / 1e3:.1f}" for e in d.uav_energy_j(s))
    return (
        f"| {case} | {d.n_uavs} | {step or 'both'} | {d.start} | "
        f"{d.theta_j:.6g} | {d.theta_j / s.lower_bound_j():.4f} | "
        f"{len(d.theta_history_j) - 1} | {d.separation_m():.1f} | {energy} | {wall:.2f} |"
    )


def bench_paper() -> None:
    s = scenario(**{"mission.duration_s": 40.0})
    t0 = time.perf_counter()
    single = optimize(s)
    print(f"one UAV (today's design): theta {single.theta_j:.6g} J = "
          f"{single.theta_j / s.lower_bound_j():.4f} x bound, {time.perf_counter() - t0:.2f} s")  # fmt: skip
    print(HEADER)
    for step in ("joint", "per UAV", ""):
        print(_row("paper, T = 40 s", s, PAIR, step), flush=True)


def bench_scale() -> None:
    s = scenario(**SCALE)
    print(f"K = 100, M = {s.slots}, lower bound {s.lower_bound_j():.6g} J")
    print(HEADER)
    for u_n, y in LANES.items():
        ends = (
            np.column_stack([np.full(u_n, -1000.0), y]),
            np.column_stack([np.full(u_n, 1000.0), y]),
        )
        for step in ("joint", "per UAV", "") if u_n > 1 else ("",):
            print(_row("K = 100, T = 250 s", s, ends, step), flush=True)


def bench_hover() -> None:
    print("| case | theta J | theta / bound | tour s | UAV energy kJ | optimised: theta / bound "
          "| optimised UAV energy kJ |\n|---|---|---|---|---|---|---|")  # fmt: skip
    for duration in (100.0, 40.0):
        s = scenario(**{"mission.duration_s": duration})
        opt = optimize(s)
        tail = f"{opt.theta_j / s.lower_bound_j():.4f} | {uav_energy_j(s.config, opt.trajectory_m) / 1e3:.1f}"
        for ends in (None, PAIR):
            case = f"T = {duration:g} s, {'one UAV' if ends is None else 'two UAVs'}"
            try:
                h = plan_hover(s) if ends is None else plan_hover(s, *ends, 50.0)
            except PlanningError as err:
                print(f"| {case} | infeasible: {err} | | | | {tail} |")
                continue
            if ends is None:
                energy, tour = f"{h.uav_energy_j / 1e3:.1f}", f"{h.tour_s:g}"
            else:
                energy = " / ".join(f"{e / 1e3:.1f}" for e in h.uav_energy_j(s))
                tour = ""
            print(f"| {case} | {h.theta_j:.6g} | {h.theta_j / s.lower_bound_j():.6f} | {tour} "
                  f"| {energy} | {tail} |")  # fmt: skip


def main(argv: list[str]) -> None:
    which = argv[0] if argv else "all"
    print(f"load average {os.getloadavg()[0]:.2f}")
    for name, bench in (("paper", bench_paper), ("scale", bench_scale), ("hover", bench_hover)):
        if which in (name, "all"):
            print(f"\n### {name}\n")
            bench()


if __name__ == "__main__":
    main(sys.argv[1:])
