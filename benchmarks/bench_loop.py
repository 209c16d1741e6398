"""What the closed loop earns where the plan's model of the world is wrong, and what it costs
where it is right.

    python benchmarks/bench_loop.py [--seeds 5] [--case capacity channel traffic]

Cases (configs/loop_*.yaml: paper layout, T = 50 s, paper radio, linear 36.45 J rated,
hourly missions until the last node is dead), each also without its mismatch:

- capacity: true capacities spread 25 % around the rated one (`simulation.capacity_spread`);
- channel: planned Rician K = 10 with the ARQ margin, real Rayleigh (`simulation.fading`);
- traffic: node 0 offers 1.5 times the Poisson load (`simulation.traffic_scale`).

Schemes: `energy` (optimized, the paper's min max E_k), `lifetime` (optimized, min max
E_k / B_k on the nominal values: the open-loop baseline with the loop's objective and
knowledge), `adaptive` (the closed loop) and `oracle` (the lifetime objective told the
truth: the true capacities, each node's real load, and for a channel unlike the plan's,
rates for the real law at the outage target the loop's rule picks,
`wsnsim.estimators.goodput_eps`). Every scheme of a seed flies the same draws. Prints,
per case and scheme, the mean and standard deviation over the seeds (seed = 2018 + i),
then the targets' ratios. No figure is tuned here: the
configs are those shipped, and the seeds are the first `--seeds` from the configs' own.
"""

from __future__ import annotations

import argparse
import dataclasses
import time

import numpy as np
import pandas as pd

from wsnsim.adaptive import simulate_closed_loop
from wsnsim.channel import fading_law
from wsnsim.config import Config, load_config
from wsnsim.estimators import Estimates, goodput_eps, period_bits
from wsnsim.planning import plan_scheme
from wsnsim.scenario import build
from wsnsim.simulation import draw_truth

CASES = {
    "capacity": ("configs/loop_capacity.yaml", ["simulation.capacity_spread=0"]),
    "channel": ("configs/loop_channel.yaml", ["simulation.fading=null"]),
    "traffic": ("configs/loop_traffic.yaml", ["simulation.traffic_scale=1"]),
}
SCHEMES = ("energy", "lifetime", "adaptive", "oracle")


def oracle_config(config: Config) -> Config:
    """The config told the truth the simulator runs: capacities, per-node loads and the
    outage rate at the planned rates (`wsnsim.estimators.margin_bits`)."""
    truth, sim = draw_truth(config), config.simulation
    data = config.model_dump()
    data["battery"]["capacity_j"] = [float(c) for c in truth.capacity_true_j]
    load = Estimates.nominal(config).load_in_use * truth.traffic_scale
    bits = period_bits(config, load)
    if sim.fading is not None:
        # rates for the real law at the outage target that delivers the most bits per joule
        # under it (the loop's rule, `goodput_eps`, over the blocks of the planned design;
        # eps = 1 % under Rayleigh is infeasible at T = 50 s), its ARQ margin for that eps
        plan = plan_scheme(build(config), "optimized", objective="lifetime")
        threshold = fading_law(config.link.fading).ppf(config.link.outage_target)
        snr = np.expm1(np.log(2.0) * plan.rate_bps_hz) / threshold
        eps = goodput_eps(fading_law(sim.fading), snr, plan.blocks)
        data["link"] |= {"fading": sim.fading.model_dump(), "outage_target": eps}
    data["sensors"]["data_bits"] = [float(b) for b in bits]
    data["traffic"]["design"] = "data_bits"
    data["simulation"] |= {"capacity_spread": 0.0, "traffic_scale": 1.0}
    return Config.model_validate(data)


def _plans(config: Config) -> tuple[list, dict[str, float]]:
    """The four schemes' first designs, named as above, and their planning times, s."""
    made, times = [], {}
    scenario = build(config)
    todo = {
        "energy": lambda: plan_scheme(scenario, "optimized", objective="energy"),
        "lifetime": lambda: plan_scheme(scenario, "optimized", objective="lifetime"),
        "adaptive": lambda: plan_scheme(scenario, "adaptive"),
        "oracle": lambda: plan_scheme(
            build(oracle_config(config)), "optimized", objective="lifetime"
        ),
    }
    for name, make in todo.items():
        t = time.perf_counter()
        plan = make()
        times[name] = time.perf_counter() - t
        if name != "adaptive":
            plan = dataclasses.replace(plan, scheme=name)
        if name == "oracle":  # flown in the real config, like the others
            plan = dataclasses.replace(plan, config=config)
        made.append(plan)
    return made, times


def run(config: Config) -> pd.DataFrame:
    """One seed of one case: a row per scheme."""
    plans, times = _plans(config)
    result, _ = simulate_closed_loop(config, plans)
    rounds, life, summ = result.rounds, result.lifetime, result.summary
    replans = result.replans if result.replans is not None else pd.DataFrame()
    nodes, delay = result.nodes, result.delay
    rows = []
    for name in SCHEMES:
        lt = life[life["scheme"] == name].iloc[0]
        sm = summ[summ["scheme"] == name].iloc[0]
        rd = rounds[rounds["scheme"] == name]
        fnd = lt["fnd_round"]
        before = rd if pd.isna(fnd) else rd[rd["round"] < fnd]
        mine = replans[replans["scheme"] == name] if len(replans) else replans
        nd = nodes[nodes["scheme"] == name].set_index("node")
        dl = delay[delay["scheme"] == name].set_index("node")
        rows.append(
            {
                "scheme": name,
                "fnd": fnd,
                "hnd": lt["hnd_round"],
                "lnd": lt["lnd_round"],
                "others_fnd": nd.loc[nd.index != 0, "death_round"].min(),
                "mbit_before_fnd": before["bits_delivered"].sum() / 1e6,
                "delivery": sm["delivery_ratio"],
                "stable": bool(sm["queues_stable"]),
                "node0_stable": bool(dl.loc[0, "queue_stable"]),
                "nj_per_bit": rd["energy_j"].sum() / rd["bits_delivered"].sum() * 1e9,
                "replans": len(mine),
                "plan_s": times[name] + (mine["solve_s"].sum() if len(mine) else 0.0),
            }
        )
    return pd.DataFrame(rows)


def table(frames: list[pd.DataFrame]) -> pd.DataFrame:
    """Mean and standard deviation over the seeds, per scheme (booleans: the share True)."""
    df = pd.concat(frames).astype({"fnd": float, "hnd": float, "lnd": float, "others_fnd": float})
    g = df.groupby("scheme", sort=False)
    mean, sd = g.mean(numeric_only=True), g.std(numeric_only=True)
    out = pd.DataFrame(index=mean.index)
    for c in mean.columns:
        if c in ("stable", "node0_stable"):
            out[c] = mean[c].map(lambda v: f"{v:.0%}")
        else:
            out[c] = [f"{m:.4g} ± {s:.2g}" for m, s in zip(mean[c], sd[c], strict=True)]
    return out.reset_index()


def markdown(df: pd.DataFrame) -> str:
    """`df` as a markdown table."""
    lines = ["| " + " | ".join(df.columns) + " |", "|" + "---|" * len(df.columns)]
    lines += ["| " + " | ".join(str(v) for v in row) + " |" for row in df.itertuples(index=False)]
    return "\n".join(lines)


def targets(name: str, frames: list[pd.DataFrame]) -> list[str]:
    """The ratios the case is judged by, on the means over seeds."""
    df = pd.concat(frames).astype({"fnd": float, "others_fnd": float})
    m = df.groupby("scheme").mean(numeric_only=True)
    a, lt, orc = m.loc["adaptive"], m.loc["lifetime"], m.loc["oracle"]
    lines = [
        f"adaptive / lifetime first death {a['fnd'] / lt['fnd']:.3f}, / oracle "
        f"{a['fnd'] / orc['fnd']:.3f}; energy per delivered bit {a['nj_per_bit'] / lt['nj_per_bit']:.3f}"
        f" x lifetime; replans {a['replans']:.1f} (max {df[df.scheme == 'adaptive'].replans.max()})"
    ]
    if name.startswith("traffic"):
        lines.append(
            f"others' first death adaptive / lifetime {a['others_fnd'] / lt['others_fnd']:.3f}"
        )
    return lines


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=5)
    parser.add_argument("--case", nargs="*", default=list(CASES), choices=list(CASES))
    args = parser.parse_args()
    for case in args.case:
        path, plain = CASES[case]
        for name, extra in ((case, []), (f"{case}, no mismatch", plain)):
            frames = []
            for i in range(args.seeds):
                config = load_config(path, extra)
                config = load_config(path, [*extra, f"seed={config.seed + i}"])
                frames.append(run(config))
            print(f"\n### {name} ({args.seeds} seeds: mean ± sd)\n")
            print(markdown(table(frames)))
            for line in targets(name, frames):
                print(f"\n- {line}")


if __name__ == "__main__":
    main()
