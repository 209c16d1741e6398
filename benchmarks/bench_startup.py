"""Start-up benchmark: whole `wsnsim` processes against `python -c "import cvxpy"`.

    python benchmarks/bench_startup.py [--runs N] [--hyperfine]

Times each command as a whole process (what a user waits for), N runs each,
interleaved round-robin so that other load on the machine hits every command
alike, and prints a markdown table of the median and minimum wall time and
the median CPU time (user + system of the child). `--hyperfine` times the same
commands with hyperfine (Debian package `hyperfine`) instead.

Targets (issue 12): `wsnsim plan configs/paper.yaml` at most 0.5 s above
`import cvxpy`; `wsnsim --help` and a config error at most 0.2 s.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import shlex
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
BIN = Path(sys.executable).parent
WSNSIM = str(BIN / "wsnsim") if (BIN / "wsnsim").exists() else "wsnsim"
PAPER = str(ROOT / "configs" / "paper.yaml")


def commands(out: Path) -> dict[str, list[str]]:
    """Name -> argv; `plan` writes a fresh folder under `out` each run (see `_argv`)."""
    return {
        "python -c pass": [sys.executable, "-c", "pass"],
        'python -c "import cvxpy"': [sys.executable, "-c", "import cvxpy"],
        "wsnsim --help": [WSNSIM, "--help"],
        "wsnsim plan (config error)": [
            WSNSIM,
            "plan",
            PAPER,
            "--out",
            str(out / "bad"),
            "--set",
            "uav.altitude_m=-1",
        ],
        "wsnsim plan configs/paper.yaml": [WSNSIM, "plan", PAPER, "--out", "{fresh}"],
    }


def _argv(argv: list[str], out: Path, run: int) -> list[str]:
    return [a.replace("{fresh}", str(out / f"plan_{run}")) for a in argv]


def time_once(argv: list[str]) -> tuple[float, float, int]:
    """(wall s, child CPU s, exit code) of one whole process."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    done = subprocess.run(argv, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, check=False)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return wall, cpu, done.returncode


def run_python(cmds: dict[str, list[str]], out: Path, runs: int) -> dict[str, dict[str, float]]:
    walls: dict[str, list[float]] = {n: [] for n in cmds}
    cpus: dict[str, list[float]] = {n: [] for n in cmds}
    codes: dict[str, set[int]] = {n: set() for n in cmds}
    for argv in cmds.values():  # one warm-up run each: file caches, .pyc
        time_once(_argv(argv, out, -1))
    for run in range(runs):
        for name, argv in cmds.items():
            wall, cpu, code = time_once(_argv(argv, out, run))
            walls[name].append(wall)
            cpus[name].append(cpu)
            codes[name].add(code)
    return {
        n: {
            "median": statistics.median(walls[n]),
            "min": min(walls[n]),
            "cpu": statistics.median(cpus[n]),
            "exit": max(codes[n]),
        }
        for n in cmds
    }


def run_hyperfine(cmds: dict[str, list[str]], out: Path, runs: int) -> dict[str, dict[str, float]]:
    exe = shutil.which("hyperfine")
    if exe is None:
        sys.exit("hyperfine is not installed (Debian: apt-get install hyperfine)")
    report = out / "hyperfine.json"
    argv = [exe, "-N", "--warmup", "1", "--runs", str(runs), "-i", "--export-json", str(report)]
    for name, cmd in cmds.items():
        cmd = [a.replace("{fresh}", str(out / "plan_hf")) for a in cmd]
        prepare = (
            f"rm -rf {shlex.quote(str(out / 'plan_hf'))}" if "plan_hf" in " ".join(cmd) else ""
        )
        argv += ["--prepare", prepare or "true", "-n", name, shlex.join(cmd)]
    subprocess.run(argv, check=True, stdout=sys.stderr)
    results = json.loads(report.read_text())["results"]
    return {
        r["command"]: {
            "median": r["median"],
            "min": r["min"],
            "cpu": r["user"] + r["system"],
            "exit": max(r.get("exit_codes", [0])),
        }
        for r in results
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=10)
    parser.add_argument("--hyperfine", action="store_true", help="time with hyperfine")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp)
        cmds = commands(out)
        timer = run_hyperfine if args.hyperfine else run_python
        stats = timer(cmds, out, args.runs)
    floor = stats['python -c "import cvxpy"']
    plan = stats["wsnsim plan configs/paper.yaml"]
    load = ", ".join(f"{x:.1f}" for x in os.getloadavg())
    tool = "hyperfine" if args.hyperfine else "python subprocess timer, interleaved"
    print(f"{args.runs} runs each ({tool}); {os.cpu_count()} CPUs, load average {load}\n")
    print("| command | exit | median wall s | min wall s | median CPU s |")
    print("|---|---|---|---|---|")
    for name, s in stats.items():
        print(
            f"| `{name}` | {s['exit']:.0f} | {s['median']:.3f} | {s['min']:.3f} | {s['cpu']:.3f} |"
        )
    print(
        f"\n`wsnsim plan` minus `import cvxpy`: median {plan['median'] - floor['median']:+.3f} s, "
        f"min {plan['min'] - floor['min']:+.3f} s, CPU {plan['cpu'] - floor['cpu']:+.3f} s "
        "(target <= 0.5 s)"
    )


if __name__ == "__main__":
    main()
