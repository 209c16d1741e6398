"""Simulator throughput on the paper scenario next to its two limits, a long lifetime run,
and (with --baseline) the same plans flown by an older checkout of the simulator.

    python benchmarks/bench_sim.py [--missions 2000] [--lifetime-missions 10000]
    python benchmarks/bench_sim.py --plans a.npz b.npz ...   # fly these plan files
    python benchmarks/bench_sim.py --baseline /tmp/old [--only-baseline]

Prints markdown tables, one row per scheme and transmit mode (`schedule`: every planned
block, the paper's path; `backlog`: only the bits held; each with and without the
per-packet delay statistics). Limits, measured in the same run:
- numpy: the same fading draws (per node and mission, same sizes) in a bare loop;
- SimPy: a bare ``yield env.timeout(...)`` loop, events per second;
- both: the mission rate if a mission cost only its draws at the numpy rate plus
  its events at the bare SimPy rate (the simulator can do no better than that).

Old against new (--baseline DIR, a checkout of an older wsnsim, e.g. made with
``git worktree add /tmp/old 2ab87ee``; it needs no install, only the same Python
packages): the baseline's planner plans configs/paper.yaml (or --plans gives the files),
and the SAME plan files are flown by the baseline's simulator (its defaults) and by this
checkout's in each mode, every run in a fresh interpreter (`python -c`, with PYTHONPATH
set to the checkout), after a 20-mission warm-up; runs interleaved round-robin, best of
--repeat and the median of the paired ratios (run r of a side against run r of the
baseline, so that a drift in the machine's speed cancels), on the same machine in one go. Both sides read their own configs/paper.yaml
less its simulator sections (paper radio, linear battery, fixed traffic). The load
average is printed with the table: on a shared machine read the ratios.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable

import numpy as np
import simpy

from wsnsim.channel import fading_law
from wsnsim.config import Config, apply_overrides, parse_overrides, read_yaml, validate
from wsnsim.plan import Plan, load_plan
from wsnsim.planning import plan_scheme
from wsnsim.scenario import build
from wsnsim.simulation import simulate

PAPER = "configs/paper.yaml"
SIMULATOR_SECTIONS = ("radio", "battery", "traffic", "simulation")


def load_config(path: str, overrides: list[str] | None = None) -> Config:
    """The paper scenario with the simulator's own defaults (paper radio, default battery):
    configs/paper.yaml less its simulator sections, which its main job sets."""
    data = {k: v for k, v in read_yaml(path).items() if k not in SIMULATOR_SECTIONS}
    return validate(apply_overrides(data, parse_overrides(overrides or [])))


def _best(run: Callable[[], object], repeat: int = 3) -> float:
    """Least wall time of `repeat` runs, s."""
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        run()
        times.append(time.perf_counter() - t)
    return min(times)


def numpy_blocks_per_s(config: Config, plan: Plan, missions: int) -> float:
    """The simulator's draws without the simulator: one sample per node and mission."""
    law = fading_law(config.link.fading)
    sizes = plan.blocks.sum(axis=1).tolist()
    rngs = [np.random.default_rng(s) for s in np.random.SeedSequence(0).spawn(len(sizes))]

    def draw() -> None:
        for _ in range(missions):
            for rng, n in zip(rngs, sizes, strict=True):
                law.sample(rng, n)

    return missions * sum(sizes) / _best(draw)


def simpy_events_per_s(events: int = 300_000) -> float:
    """A bare SimPy timeout loop."""

    def loop() -> None:
        env = simpy.Environment()

        def tick(env: simpy.Environment):
            for _ in range(events):
                yield env.timeout(1.0)

        env.process(tick(env))
        env.run()

    return events / _best(loop)


def events_per_mission(config: Config, plan: Plan, missions: int = 50) -> float:
    """SimPy events the simulator processes per mission (counted, not timed)."""
    steps = 0
    step = simpy.Environment.step

    def counting(env: simpy.Environment) -> None:
        nonlocal steps
        steps += 1
        step(env)

    simpy.Environment.step = counting
    try:
        simulate(config.model_copy(update={"simulation": _missions(config, missions)}), [plan])
    finally:
        simpy.Environment.step = step
    return steps / missions


def _missions(config: Config, n: int):
    return config.simulation.model_copy(update={"missions": n, "until": None, "duration_s": None})


MODES = {  # label -> overrides
    "schedule, no delay": ["simulation.transmit=schedule", "simulation.delay=false"],
    "backlog, no delay": ["simulation.transmit=backlog", "simulation.delay=false"],
    "backlog, delay": ["simulation.transmit=backlog", "simulation.delay=true"],
}


def throughput(missions: int, modes: list[str], plan_files: list[str] | None = None) -> None:
    base = load_config(PAPER)
    sc = build(base)
    plans = (
        [load_plan(f) for f in plan_files]
        if plan_files
        else [plan_scheme(sc, s) for s in base.planner.schemes]
    )
    np_rate, simpy_rate = None, simpy_events_per_s()
    print(f"\nPaper scenario ({PAPER}: paper radio profile, linear battery, fixed traffic), ")
    source = "plan files " + ", ".join(plan_files) if plan_files else "this checkout's planner"
    print(f"{missions} missions per scheme, plans from {source}; best of 3.\n")
    print(
        "| scheme | mode | blocks/mission | events/mission | missions/s | fading blocks/s "
        "| numpy blocks/s | % of numpy | SimPy events/s | % of SimPy | % of both |"
    )
    print("|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
    for plan in plans:
        scheme = plan.scheme
        for mode in modes:
            config = load_config(PAPER, MODES[mode])
            run_config = config.model_copy(update={"simulation": _missions(config, missions)})
            t = _best(lambda run_config=run_config, plan=plan: simulate(run_config, [plan]))
            blocks = int(plan.blocks.sum())
            events = events_per_mission(config, plan)
            np_rate = numpy_blocks_per_s(config, plan, missions)
            mission_rate, block_rate = missions / t, missions * blocks / t
            both = 1.0 / (blocks / np_rate + events / simpy_rate)
            print(
                f"| {scheme} | {mode} | {blocks} | {events:.1f} | {mission_rate:,.0f} "
                f"| {block_rate:,.3g} | {np_rate:,.3g} | {100 * block_rate / np_rate:.0f} % "
                f"| {simpy_rate:,.3g} | {100 * mission_rate * events / simpy_rate:.0f} % "
                f"| {100 * mission_rate / both:.0f} % |"
            )


def lifetime(missions: int) -> None:
    # a datasheet radio on the paper's link at a power it runs (+18.5 dBm)
    config = load_config(
        PAPER, ["radio.profile=esp8266", "sensors.tx_power_w=0.0708", "simulation.delay=false"]
    )
    config = config.model_copy(update={"simulation": _missions(config, missions)})
    sc = build(config)
    plans = [plan_scheme(sc, s) for s in config.planner.schemes]
    rss0 = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    t = time.perf_counter()
    result = simulate(config, plans)
    wall = time.perf_counter() - t
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss  # KiB on Linux
    print(
        f"\nLifetime run: {missions:,} missions of each scheme, paper scenario with the ESP8266 "
        f"radio profile at +18.5 dBm and the default battery (linear, {config.battery.capacity_j:g} J), "
        f"hourly missions, transmit: {config.simulation.transmit}, no delay statistics.\n"
    )
    print(
        f"Wall time {wall:.1f} s for {len(plans) * missions:,} missions "
        f"({len(plans) * missions / wall:,.0f} missions/s); peak RSS {rss / 1024:.0f} MiB "
        f"({(rss - rss0) / 1024:+.0f} MiB during the run); rounds table "
        f"{len(result.rounds):,} rows, {result.rounds.memory_usage(deep=True).sum() / 2**20:.0f} MiB.\n"
    )
    life = result.lifetime.set_index("scheme")
    print("| scheme | FND round | HND round | LND round | FND days | LND days |")
    print("|---|---:|---:|---:|---:|---:|")
    for scheme, row in life.iterrows():
        print(
            f"| {scheme} | {row['fnd_round']} | {row['hnd_round']} | {row['lnd_round']} "
            f"| {row['fnd_days']:.1f} | {row['lnd_days']:.1f} |"
        )


# Runs in a fresh interpreter against either checkout: only APIs both versions have.
_FLY = r"""
import json, sys, time
import simpy
from wsnsim.config import apply_overrides, parse_overrides, read_yaml, validate
from wsnsim.plan import load_plan

try:
    from wsnsim.simulation import simulate
except ImportError:  # a checkout from before the world was built once from the config
    from wsnsim.sim import simulate

a = json.loads(sys.argv[1])
data = {k: v for k, v in read_yaml(a["config"]).items() if k not in a["strip"]}
config = validate(apply_overrides(data, parse_overrides(a["overrides"])))
plan = load_plan(a["plan"])


def run(n):
    sim = config.simulation.model_copy(update={"missions": n, "until": None, "duration_s": None})
    simulate(config.model_copy(update={"simulation": sim}), [plan])


run(20)  # warm-up: imports, caches
out = {"blocks": int(plan.blocks.sum())}
if a["events"]:
    steps, step = 0, simpy.Environment.step

    def counting(env):
        global steps
        steps += 1
        step(env)

    simpy.Environment.step = counting
    run(50)
    simpy.Environment.step = step
    out["events"] = steps / 50
wall, cpu = time.perf_counter(), time.process_time()
run(a["missions"])
out["wall_s"], out["cpu_s"] = time.perf_counter() - wall, time.process_time() - cpu
print(json.dumps(out))
"""

COMPARED = ["backlog, delay", "backlog, no delay", "schedule, no delay"]  # current modes


def _fly(checkout: str, plan: str, missions: int, overrides: list[str], events: bool) -> dict:
    """Time one run of `plan` in a fresh interpreter importing wsnsim from `checkout`."""
    env = {**os.environ, "PYTHONPATH": os.path.abspath(checkout)}
    args = {
        "config": os.path.join(os.path.abspath(checkout), PAPER),
        "strip": list(SIMULATOR_SECTIONS),
        "overrides": overrides,
        "plan": plan,
        "missions": missions,
        "events": events,
    }
    done = subprocess.run(
        [sys.executable, "-c", _FLY, json.dumps(args)],
        env=env,
        capture_output=True,
        text=True,
        check=True,
        cwd=os.path.abspath(checkout),
    )
    return json.loads(done.stdout.strip().splitlines()[-1])


def _baseline_plans(baseline: str, folder: str) -> list[str]:
    """The baseline planner's plans of configs/paper.yaml, saved in `folder`."""
    code = (
        "import sys\n"
        "from wsnsim.config import read_yaml, validate\n"
        "from wsnsim.plan import save_plan\n"
        "from wsnsim.planning import plan_scheme\n"
        "from wsnsim.scenario import build\n"
        f"strip = {list(SIMULATOR_SECTIONS)!r}\n"
        f"c = validate({{k: v for k, v in read_yaml({PAPER!r}).items() if k not in strip}})\n"
        "sc = build(c)\n"
        "for s in c.planner.schemes:\n"
        "    print(save_plan(plan_scheme(sc, s), f'{sys.argv[1]}/{s}.npz'))\n"
    )
    env = {**os.environ, "PYTHONPATH": os.path.abspath(baseline)}
    done = subprocess.run(
        [sys.executable, "-c", code, folder],
        env=env,
        capture_output=True,
        text=True,
        check=True,
        cwd=os.path.abspath(baseline),
    )
    return done.stdout.split()


def compare(baseline: str, missions: int, repeat: int, plan_files: list[str] | None) -> None:
    """Old simulator (`baseline` checkout) against this one on the same plan files."""
    here = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    with tempfile.TemporaryDirectory() as folder:
        plans = plan_files or _baseline_plans(baseline, folder)
        sides = [("baseline", baseline, [])] + [("current: " + m, here, MODES[m]) for m in COMPARED]
        best: dict[tuple[str, str], dict] = {}
        cpu_runs: dict[tuple[str, str], list[float]] = {}
        load = [os.getloadavg()]
        for r in range(repeat):
            for plan in plans:
                for label, checkout, overrides in sides:
                    got = _fly(checkout, os.path.abspath(plan), missions, overrides, r == 0)
                    key = (plan, label)
                    cpu_runs.setdefault(key, []).append(got["cpu_s"])
                    prev = best.get(key)
                    if prev is None:
                        best[key] = got
                    else:
                        prev["wall_s"] = min(prev["wall_s"], got["wall_s"])
                        prev["cpu_s"] = min(prev["cpu_s"], got["cpu_s"])
            load.append(os.getloadavg())
    print(
        f"\nOld against new on the same plans: {missions} missions each, best of {repeat}, "
        f"interleaved; baseline {baseline}; plans "
        + ("given" if plan_files else "from the baseline's planner")
        + f". Load average (1 min) {min(x[0] for x in load):.2f} to {max(x[0] for x in load):.2f}"
        f" on {os.cpu_count()} CPUs.\n"
    )
    print(
        "| scheme | simulator | blocks/mission | events/mission | missions/s | vs baseline "
        "| CPU missions/s | CPU vs baseline | median of paired CPU ratios |"
    )
    print("|---|---|---:|---:|---:|---:|---:|---:|---:|")
    for plan in plans:
        scheme = os.path.splitext(os.path.basename(plan))[0]
        ref, ref_cpu = (missions / best[(plan, "baseline")][k] for k in ("wall_s", "cpu_s"))
        for label, _, _ in sides:
            b = best[(plan, label)]
            rate, cpu = missions / b["wall_s"], missions / b["cpu_s"]
            # run r of a side against run r of the baseline (one round apart at most):
            # robust to the machine's speed drifting over the benchmark
            pairs = np.divide(cpu_runs[(plan, "baseline")], cpu_runs[(plan, label)])
            print(
                f"| {scheme} | {label} | {b['blocks']} | {b['events']:.1f} | {rate:,.0f} "
                f"| {100 * rate / ref:.0f} % | {cpu:,.0f} | {100 * cpu / ref_cpu:.0f} % "
                f"| {100 * float(np.median(pairs)):.0f} % |"
            )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--missions", type=int, default=2000)
    parser.add_argument("--lifetime-missions", type=int, default=10_000)
    parser.add_argument("--modes", nargs="+", choices=list(MODES), default=list(MODES))
    parser.add_argument("--plans", nargs="+", help="fly these plan files (wsnsim plan --out)")
    parser.add_argument("--baseline", help="an older wsnsim checkout to compare with")
    parser.add_argument("--repeat", type=int, default=3, help="runs per side (best is kept)")
    parser.add_argument(
        "--only-baseline", action="store_true", help="with --baseline: only the comparison"
    )
    args = parser.parse_args()
    if args.baseline:
        compare(args.baseline, args.missions, args.repeat, args.plans)
        if args.only_baseline:
            return
    throughput(args.missions, args.modes, args.plans)
    lifetime(args.lifetime_missions)


if __name__ == "__main__":
    main()
