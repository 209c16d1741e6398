"""Sweep execution benchmark: serial against 2 workers, local processes and Dask.

    python benchmarks/bench_sweep.py [CONFIG] [--set KEY=VALUE ...] [--workers N] [--repeat R]

Runs the same sweep (default: configs/paper_fig2a.yaml, 20 cells of the three
schemes) in a fresh folder per engine and prints a markdown table of wall times,
speed-up and parallel efficiency (serial / (workers x parallel)), the best of
R runs (the machine may be shared). "Dask, own cluster" includes starting a
LocalCluster; "Dask, running cluster" does not. Every engine's table is
checked equal to the serial one.

Then the machine's ceiling (N independent serial copies started together: what the
hardware gives N processes that share nothing) and where the parallel time goes: the serial run's compute time per cell
(its imbalance bound on N workers taking cells in grid order), the figures
drawn once at the end (serial in every engine), the pickled size of a cell's
output, and the import a freshly started worker pays (forkserver, spawn, Dask;
forked workers do not).
"""

from __future__ import annotations

import argparse
import os
import pickle
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

from wsnsim.config import load_config  # noqa: E402
from wsnsim.sweep import compute_cell, deterministic, expand, run_sweep  # noqa: E402


def _makespan(costs: list[float], workers: int) -> float:
    """Greedy list scheduling in the given order: each cell to the first free worker."""
    free = [0.0] * workers
    for cost in costs:
        free[free.index(min(free))] += cost
    return max(free)


def _import_s() -> float:
    code = (
        "import time; t = time.perf_counter(); import wsnsim.sweep, pyarrow.parquet; "
        "print(time.perf_counter() - t)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT)
    return float(out.stdout)


_COPY = """
import sys, time
from pathlib import Path
sys.path.insert(0, {root!r})
from wsnsim.config import load_config
from wsnsim.sweep import run_sweep
config = load_config({config!r}, {sets!r})
print("ready", flush=True)
sys.stdin.readline()  # every copy starts at once, after its imports
t0 = time.perf_counter()
run_sweep(config, Path({out!r}), workers=1)
print(time.perf_counter() - t0, flush=True)
"""


def _copies(config: str, sets: list[str], n: int, tmp: str, tag: int) -> float:
    """Wall time (s) of `n` independent serial sweeps started together in `n` processes:
    what the machine gives `n` copies of the same work, the ceiling of any engine on it."""
    codes = [
        _COPY.format(root=str(ROOT), config=str(config), sets=sets, out=f"{tmp}/copy_{tag}_{i}")
        for i in range(n)  # a fresh folder each: nothing is reused
    ]
    procs = [
        subprocess.Popen(
            [sys.executable, "-c", code], stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True
        )
        for code in codes
    ]
    for proc in procs:
        assert proc.stdout.readline().strip() == "ready"
    for proc in procs:
        proc.stdin.write("go\n")
        proc.stdin.flush()
    return max(float(proc.communicate()[0].strip()) for proc in procs)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("config", nargs="?", default=ROOT / "configs" / "paper_fig2a.yaml")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--repeat", type=int, default=1)
    args = parser.parse_args()
    config = load_config(args.config, args.set)
    n = args.workers
    from dask.distributed import LocalCluster

    rows, tables = [], {}
    with tempfile.TemporaryDirectory() as tmp:

        def timed(name: str, workers: int, **engine: object) -> None:
            walls = []
            for r in range(args.repeat):  # a fresh folder each time: nothing is reused
                t0 = time.perf_counter()
                out = Path(tmp) / f"{name.replace(' ', '_')}_{r}"
                tables[name] = run_sweep(config, out, workers=workers, **engine)
                walls.append(time.perf_counter() - t0)
            rows.append((name, workers, min(walls)))
            print(f"{name}: {', '.join(f'{w:.1f}' for w in walls)} s", file=sys.stderr)

        stamps: list[float] = []
        t0 = time.perf_counter()
        run_sweep(
            config,
            Path(tmp) / "probe",
            progress=lambda d, t, left: stamps.append(time.perf_counter()),
        )
        probe_wall = time.perf_counter() - t0
        t1 = time.perf_counter()
        from wsnsim.report import report

        report(Path(tmp) / "probe")
        report_s = time.perf_counter() - t1
        cell_s = list(np.diff(stamps))  # the first stamp: before the first cell
        figs = ("png",) if config.sweep.cell_figures else ()
        output = compute_cell(expand(config)[0], config.sweep.simulate, figs)
        pickled = len(pickle.dumps(output))
        t2 = time.perf_counter()
        pickle.loads(pickle.dumps(output))
        pickle_s = time.perf_counter() - t2
        import_s = _import_s()
        timed("serial", 1)
        copies = min(_copies(args.config, args.set, n, tmp, r) for r in range(args.repeat))
        timed("local processes", n)
        timed("Dask, own cluster", n, dask=True)
        with LocalCluster(
            n_workers=n, threads_per_worker=1, processes=True, host="127.0.0.1",
            dashboard_address="127.0.0.1:0",
        ) as cluster:  # fmt: skip
            timed("Dask, running cluster", n, scheduler=cluster.scheduler_address)

    serial = deterministic(tables["serial"])
    for name, table in tables.items():
        pd.testing.assert_frame_equal(deterministic(table), serial, check_exact=True, obj=name)
    cells = len(expand(config))
    load = ", ".join(f"{x:.1f}" for x in os.getloadavg())
    print(f"{Path(args.config).name} {' '.join(args.set)}: {cells} cells, {os.cpu_count()} CPUs "
          f"(load average {load} at the end); every engine's table equals the serial one\n")  # fmt: skip
    total = sum(cell_s)
    print(
        f"Serial probe run: {probe_wall:.2f} s, of which cells {total:.2f} s "
        f"({min(cell_s):.2f} to {max(cell_s):.2f} s each) and the final figures about "
        f"{report_s:.2f} s (serial in every engine). On {n} workers in grid order the cells "
        f"take at least {_makespan(cell_s, n):.2f} s against {total / n:.2f} s if perfectly "
        f"balanced (imbalance {_makespan(cell_s, n) / (total / n) - 1:.0%}). A cell's output "
        f"pickles to {pickled / 1e3:.0f} kB ({pickle_s * 1e3:.1f} ms there and back). A worker "
        f"started fresh imports for {import_s:.2f} s before its first cell (forked ones: 0).\n"
    )
    print("| engine | workers | wall s | s per cell | speed-up | parallel efficiency |")
    print("|---|---|---|---|---|---|")
    base = rows[0][2]
    for name, workers, wall in rows:
        print(f"| {name} | {workers} | {wall:.1f} | {wall / cells:.2f} | {base / wall:.2f} | "
              f"{base / (workers * wall):.0%} |")  # fmt: skip
    print(
        f"\nThe machine's own ceiling: {n} independent serial copies of this sweep started "
        f"together in {n} processes take {copies:.1f} s each against {base:.1f} s alone, i.e. "
        f"{base / copies:.0%} of perfect scaling for work that shares nothing."
    )


if __name__ == "__main__":
    main()
