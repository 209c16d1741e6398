"""Design quality against other starts and release 2ab87ee; prints markdown, writes a CSV.

    python benchmarks/bench_quality.py --old /path/to/2ab87ee [--wide] [--indices I,J,...]
        [--every N] [--count N] [--random N] [--csv PATH]

On the scenarios of `bench_robust.py`'s draw sets (`--wide`: the second) where the
optimised design is feasible, it designs with this planner from the default start and
from the straight start (the paper's, as configs/paper.yaml), from it with
`planner.first_steps: interior`, from `--random` random
starts (two random waypoints in the layout's square, made flyable), and, in one
subprocess on the checkout `--old` (release 2ab87ee, whose default is the straight
start), with each LP solver. It reports the default's and the straight start's ratio to
the best theta any of them reached and the straight start's ratio to 2ab87ee's with
PIQP, its default solver. Wall times are in-process, per design.
"""

from __future__ import annotations

import argparse
import csv
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

from bench_robust import config, draws  # noqa: E402

from wsnsim.config import ConfigError  # noqa: E402
from wsnsim.planning import plan_scheme  # noqa: E402
from wsnsim.planning.trajectory import flyable_start  # noqa: E402
from wsnsim.scenario import build  # noqa: E402

# run by the old checkout's interpreter path: one line of JSON per scenario
_OLD = """
import json, sys, math
from wsnsim.config import apply_overrides, read_yaml, validate
from wsnsim.scenario import build
from wsnsim.planning import plan_scheme
base = read_yaml("configs/paper.yaml")
for line in sys.stdin:
    ov = json.loads(line)
    ov.pop("planner.initial_trajectory", None)
    out = {}
    for lp in ("piqp", "highs", "clarabel"):
        cfg = validate(apply_overrides(base, [*ov.items(), ("planner.lp_solver", lp),
                                              ("planner.initial_trajectory", "straight")]))
        try:
            p = plan_scheme(build(cfg), "optimized")
            out[lp] = p.theta_j if p.feasible else math.inf
        except Exception as err:
            out[lp] = math.inf
    print(json.dumps(out), flush=True)
"""


def random_start(scenario, rng: np.random.Generator) -> np.ndarray:
    """q_0 -> two random points in the nodes' bounding square -> q_F at constant speed."""
    lo, hi = scenario.nodes_m.min(axis=0), scenario.nodes_m.max(axis=0)
    pts = np.vstack([scenario.start_m, rng.uniform(lo, hi, (2, 2)), scenario.end_m])
    seg = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    at = np.linspace(0.0, seg.sum(), scenario.slots)
    cum = np.r_[0.0, np.cumsum(seg)]
    q = np.column_stack([np.interp(at, cum, pts[:, d]) for d in range(2)])
    return flyable_start(scenario, q, "clarabel")


def design(scenario, start_m=None) -> tuple[float, float]:
    t0 = time.perf_counter()
    p = plan_scheme(scenario, "optimized", start_m=start_m)
    return (p.theta_j if p.feasible else np.inf), time.perf_counter() - t0


def run_new(overrides: dict, n_random: int, seed: int) -> dict[str, float] | None:
    try:
        s = build(config(overrides))
    except ConfigError:
        return None
    row: dict[str, float] = {}
    row["default"], row["default_s"] = design(s)
    if not np.isfinite(row["default"]):
        return None
    straight = build(config({**overrides, "planner.initial_trajectory": "straight"}))
    row["straight"], row["straight_s"] = design(straight)
    interior = {"planner.initial_trajectory": "straight", "planner.first_steps": "interior"}
    row["interior"], row["interior_s"] = design(build(config({**overrides, **interior})))
    rng = np.random.default_rng(seed)
    for j in range(n_random):
        try:
            row[f"random{j}"], _ = design(s, random_start(s, rng))
        except Exception:  # a random start the planner refuses counts as no design
            row[f"random{j}"] = np.inf
    return row


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--old", type=Path, required=True, help="checkout of release 2ab87ee")
    ap.add_argument("--wide", action="store_true", help="bench_robust's second draw set")
    ap.add_argument("--count", type=int, default=200)
    ap.add_argument("--every", type=int, default=1, help="every N-th scenario")
    ap.add_argument("--indices", help="comma-separated indices (instead of --every)")
    ap.add_argument("--random", type=int, default=0, help="random starts per scenario")
    ap.add_argument("--csv", type=Path)
    args = ap.parse_args()
    sets = draws(args.count, 2026 if args.wide else 7, args.wide)
    picked = (
        [int(v) for v in args.indices.split(",")]
        if args.indices
        else list(range(0, args.count, args.every))
    )
    rows = []
    for i in picked:
        r = run_new(sets[i], args.random, i)
        print(f"[{i}] {'infeasible' if r is None else r}", file=sys.stderr, flush=True)
        if r is not None:
            rows.append({"index": i, **r})
    env = {**os.environ, "PYTHONPATH": str(args.old)}
    feed = "".join(json.dumps(sets[r["index"]]) + "\n" for r in rows)
    old = subprocess.run(
        [sys.executable, "-c", _OLD], input=feed, capture_output=True, text=True,
        cwd=args.old, env=env, check=True,
    )  # fmt: skip
    for r, line in zip(rows, old.stdout.splitlines(), strict=True):
        r.update({f"old_{k}": v for k, v in json.loads(line).items()})
    if args.csv:
        with args.csv.open("w", newline="") as f:
            w = csv.DictWriter(f, fieldnames=sorted({k for r in rows for k in r}))
            w.writeheader()
            w.writerows(rows)
    report(rows)


def report(rows: list[dict]) -> None:
    n = len(rows)
    best = np.array([min(v for k, v in r.items() if k != "index" and not k.endswith("_s"))
                     for r in rows])  # fmt: skip
    default = np.array([r["default"] for r in rows]) / best
    straight = np.array([r["straight"] for r in rows])
    paper = straight / np.array([r["old_piqp"] for r in rows])
    lps = np.array([[r[f"old_{lp}"] for lp in ("piqp", "highs", "clarabel")] for r in rows])
    times = np.array([r["default_s"] for r in rows])
    print(f"{n} feasible scenarios compared:\n")
    print("| | within 1 % | worst ratio |")
    print("|---|---|---|")
    print(f"| default start / best of all | {np.sum(default <= 1.01)}/{n} | {default.max():.4f} |")
    dvs = np.array([r["default"] for r in rows]) / straight
    print(f"| default / straight start | {np.sum(dvs <= 1.01)}/{n} | {dvs.max():.4f} |")
    print(f"| straight start / best of all | {np.sum(straight / best <= 1.01)}/{n} | "
          f"{(straight / best).max():.4f} |")  # fmt: skip
    print(f"| straight start / 2ab87ee straight (piqp) | {np.sum(paper <= 1.01)}/{n} | "
          f"{paper.max():.4f} |")  # fmt: skip
    inner = np.array([r["interior"] for r in rows])
    vs_old = inner / np.array([r["old_piqp"] for r in rows])
    print(f"| straight, interior first steps / best of all | {np.sum(inner / best <= 1.01)}/{n} "
          f"| {(inner / best).max():.4f} |")  # fmt: skip
    print(f"| straight, interior first steps / 2ab87ee straight (piqp) | "
          f"{np.sum(vs_old <= 1.01)}/{n} | {vs_old.max():.4f} |")  # fmt: skip
    # a draw 2ab87ee finds infeasible with every solver has no spread to measure
    finite = np.isfinite(lps).all(axis=1)
    spread = lps[finite].max(axis=1) / lps[finite].min(axis=1) - 1
    worst = f"{spread.max():.3g}" if finite.any() else "n/a"
    print(f"\n2ab87ee's LP solvers spread up to {worst} (relative, on the {finite.sum()} draws "
          f"all three solve; {np.sum(~finite)} with "
          f"an infeasible verdict from one or more); default design wall time median "
          f"{np.median(times):.3f} s, worst {times.max():.2f} s")  # fmt: skip


if __name__ == "__main__":
    main()
