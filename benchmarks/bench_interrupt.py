"""Ctrl-C latency: how long a long `wsnsim` command takes to end after SIGINT.

    python benchmarks/bench_interrupt.py [--later F] [--repeat R]

Starts each command as its own process (the console script, as a user runs it),
sends SIGINT a few seconds later (`CASES`, times `--later`), when it is deep in its
work (inside a solver call of the design, among the missions, among the cells), and times the process's end from the signal. Prints a
markdown table: latency (median and worst of the repeats), exit code, the last
line on stderr, and what is left: no output folder (nothing half-written), or for a sweep
its finished cells (it resumes from them).
"""

from __future__ import annotations

import argparse
import shutil
import signal
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PAPER = str(ROOT / "configs" / "paper.yaml")

# name -> (seconds before SIGINT: into the design, the missions, the cells), argv
CASES = {
    "1,000-node design (M = 2000 slots)": (4.0, [
        "plan", PAPER, "--set", "sensors.positions_m=null",
        "--set", "sensors.random={count: 1000, side_m: 2000, seed: 1}",
        "--set", "sensors.data_bits=1e5", "--set", "mission.duration_s=1000",
        "--set", "planner.schemes=[optimized]",
    ]),
    "1e6-mission simulation": (10.0, [
        "run", PAPER, "--set", "simulation.missions=1000000", "--set", "simulation.until=null",
        "--set", "simulation.delay=false", "--set", "battery.capacity_j=1e9",
        "--set", "planner.schemes=[static]",
    ]),
    "5,000-cell sweep": (20.0, [
        "sweep", PAPER, "--set", "sweep.axes={seed: {start: 0, stop: 4999, num: 5000}}",
        "--set", "planner.schemes=[static]", "--set", "mission.duration_s=40",
    ]),
}  # fmt: skip


def once(argv: list[str], after_s: float) -> tuple[float, int, str, bool]:
    """(seconds from SIGINT to exit, exit code, last stderr line, output folder absent)."""
    out = Path(tempfile.mkdtemp(prefix="wsnsim-interrupt-")) / "out"
    cmd = [sys.executable, "-m", "wsnsim.cli", *argv, "--out", str(out)]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    time.sleep(after_s)
    if proc.poll() is not None:
        raise SystemExit(f"{argv[0]} ended before the signal: lower --later")
    sent = time.perf_counter()
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    latency = time.perf_counter() - sent
    last = (err.strip().splitlines() or [""])[-1]
    absent = not out.exists()
    shutil.rmtree(out.parent, ignore_errors=True)
    return latency, proc.returncode, last, absent


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--later", type=float, default=1.0, help="scale the seconds before SIGINT")
    ap.add_argument("--repeat", type=int, default=3)
    a = ap.parse_args()
    print(
        "| command | SIGINT to exit, median (worst) | exit code | last stderr line | folder left |"
    )
    print("|---|---|---|---|---|")
    for name, (after_s, argv) in CASES.items():
        runs = [once(argv, after_s * a.later) for _ in range(a.repeat)]
        times = [r[0] for r in runs]
        codes = sorted({r[1] for r in runs})
        if all(r[3] for r in runs):
            left = "no folder"
        else:
            left = "its finished cells (resumable)" if argv[0] == "sweep" else "a FOLDER"
        print(f"| {name} | {statistics.median(times):.2f} s ({max(times):.2f} s) | "
              f"{', '.join(map(str, codes))} | `{runs[-1][2][:70]}` | {left} |")  # fmt: skip


if __name__ == "__main__":
    main()
