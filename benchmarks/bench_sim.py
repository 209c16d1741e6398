"""Simulator throughput on the paper scenario next to its two limits, and a long lifetime run.

    python benchmarks/bench_sim.py [--missions 2000] [--lifetime-missions 10000]

Prints markdown tables, one row per scheme and transmit mode (`schedule`: every planned
block, the paper's path; `backlog`: only the bits held; each with and without the
per-packet delay statistics). Limits, measured in the same run:
- numpy: the same fading draws (per node and mission, same sizes) in a bare loop;
- SimPy: a bare ``yield env.timeout(...)`` loop, events per second;
- both: the mission rate if a mission cost only its draws at the numpy rate plus
  its events at the bare SimPy rate (the simulator can do no better than that).
"""

from __future__ import annotations

import argparse
import resource
import time
from collections.abc import Callable

import numpy as np
import simpy

from wsnsim.channel import fading_law
from wsnsim.config import Config, apply_overrides, parse_overrides, read_yaml, validate
from wsnsim.plan import Plan
from wsnsim.planning import plan_scheme
from wsnsim.scenario import build
from wsnsim.sim import simulate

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


def throughput(missions: int, modes: list[str]) -> None:
    base = load_config(PAPER)
    sc = build(base)
    np_rate, simpy_rate = None, simpy_events_per_s()
    print(f"\nPaper scenario ({PAPER}: paper radio profile, linear battery, fixed traffic), ")
    print(f"{missions} missions per scheme; best of 3.\n")
    print(
        "| scheme | mode | blocks/mission | events/mission | missions/s | fading blocks/s "
        "| numpy blocks/s | % of numpy | SimPy events/s | % of SimPy | % of both |"
    )
    print("|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
    for scheme in base.planner.schemes:
        plan = plan_scheme(sc, scheme)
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


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--missions", type=int, default=2000)
    parser.add_argument("--lifetime-missions", type=int, default=10_000)
    parser.add_argument("--modes", nargs="+", choices=list(MODES), default=list(MODES))
    args = parser.parse_args()
    throughput(args.missions, args.modes)
    lifetime(args.lifetime_missions)


if __name__ == "__main__":
    main()
