"""Planner at scale: a whole `wsnsim plan` of K random SNs over M slots, in its own process.

    python benchmarks/bench_scale.py K M [T_s]

K SNs uniform in a 2 km square (layout seed 1), 0.1 Mbit each, T = M x 0.5 s unless given,
the default (best) start, the paper's three schemes (optimized, straight, static), written
to a temporary folder as `wsnsim plan` does (`wsnsim.cli.main`, in this process). Prints
one markdown row: K, M, design s (make_plans), write s (write_plans), the write's share of
the total, total s (the process from its start, imports included), its CPU s (user and
system: less moved by other processes on a shared machine than the wall times), peak RSS MiB
(getrusage), the files per scheme (plan.npz and schedule.parquet, kB, summed over the
schemes), the optimised design's outer iterations and theta over the lower bound. The peak
RSS of these rows is what `wsnsim.config.base.design_bytes` is fitted to.
"""

from __future__ import annotations

import time

T0 = time.perf_counter()  # before the imports: the process's whole time

import functools  # noqa: E402
import resource  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
from collections.abc import Callable  # noqa: E402
from pathlib import Path  # noqa: E402
from typing import Any  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import pandas as pd  # noqa: E402

import wsnsim.pipeline as pipeline  # noqa: E402
from wsnsim.cli import main as wsnsim_main  # noqa: E402

SPENT: dict[str, float] = {}


def _timed(name: str, fn: Callable[..., Any]) -> Callable[..., Any]:
    @functools.wraps(fn)
    def run(*args: Any, **kwargs: Any) -> Any:
        t0 = time.perf_counter()
        try:
            return fn(*args, **kwargs)
        finally:
            SPENT[name] = SPENT.get(name, 0.0) + time.perf_counter() - t0

    return run


def main() -> None:
    k, m = int(sys.argv[1]), int(sys.argv[2])
    duration = float(sys.argv[3]) if len(sys.argv) > 3 else m * 0.5
    overrides = [
        f"sensors.random={{count: {k}, side_m: 2000, seed: 1}}",
        f"mission.duration_s={duration}",
        "sensors.data_bits=1e5",
        "planner.initial_trajectory=best",
        "simulation.missions=1",
    ]
    # the CLI imports these from the module when it runs: timed where it calls them
    pipeline.make_plans = _timed("design", pipeline.make_plans)
    pipeline.write_plans = _timed("write", pipeline.write_plans)
    with tempfile.TemporaryDirectory(prefix="bench_scale") as tmp:
        out = Path(tmp) / "plan"
        sets = [a for o in overrides for a in ("--set", o)]
        code = wsnsim_main(
            ["plan", str(ROOT / "configs" / "paper.yaml"), *sets, "--out", str(out), "-q"]
        )
        total = time.perf_counter() - T0
        usage = resource.getrusage(resource.RUSAGE_SELF)
        cpu, peak = usage.ru_utime + usage.ru_stime, usage.ru_maxrss / 1024
        npz = sum(p.stat().st_size for p in out.glob("*/plan.npz")) / 1e3
        parquet = sum(p.stat().st_size for p in out.glob("*/schedule.parquet")) / 1e3
        row = pd.read_csv(out / "plan_summary.csv").set_index("scheme").loc["optimized"]
    assert code == 0, code
    design, write = SPENT["design"], SPENT["write"]
    ratio = row.theta_j / row.lower_bound_j
    print(
        f"| {k} | {m} | {design:.1f} | {write:.2f} | {write / total:.1%} | {total:.1f} | "
        f"{cpu:.1f} | {peak:.0f} | {npz:.0f} | {parquet:.0f} | {row.outer_iterations} | {ratio:.4f} |"
    )


if __name__ == "__main__":
    main()
