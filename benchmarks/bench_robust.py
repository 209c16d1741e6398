"""Planner robustness over random scenarios; prints markdown for benchmarks/README.md.

    python benchmarks/bench_robust.py [--quick] [--count N] [--compare-every N] [--csv PATH]
                                      [--indices I,J,...]

Draws `--count` scenarios (default 200; `--quick` 20) from one seeded
generator: K 2-12 SNs uniform in a square of side 800-2000 m (layout seed
drawn too), T 30-200 s, S 1-40 Mbit per SN, outage target 1e-1 to 1e-3
(log-uniform), Rician K-factor 1-30 (log-uniform); q_0 and q_F as the
paper's (1600 m apart) unless T is too short to fly that; every other value from
configs/paper.yaml, with the planner's defaults (the paper config's explicit
straight start removed). For each it plans the three schemes in-process and
records: exceptions (a crash is any exception out of `make_plans`),
tracebacks, infeasible verdicts and whether each names its reason (an
"explained" verdict is one whose reason is not a planner error), wall time
per scheme, and anything written to stdout (fd 1).

On every `--compare-every`-th scenario (default 4; 1 in --quick) where the
optimised design is feasible it also plans from each single start (straight,
zigzag, tour) and with each LP solver (piqp, highs, clarabel): the default
should be within 1 % of the best start, and the solvers within 0.1 % of one
another (issue 11).
"""

from __future__ import annotations

import argparse
import csv
import itertools
import os
import sys
import tempfile
import time
import traceback
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from wsnsim.config import ConfigError, Planner, apply_overrides, read_yaml, validate  # noqa: E402
from wsnsim.pipeline import make_plans  # noqa: E402
from wsnsim.planning import plan_scheme  # noqa: E402
from wsnsim.scenario import build  # noqa: E402

PAPER = ROOT / "configs" / "paper.yaml"
DEFAULT_START = Planner.model_fields["initial_trajectory"].default


def draw(rng: np.random.Generator) -> dict[str, object]:
    """One random scenario as config overrides."""
    duration = round(float(rng.uniform(30.0, 200.0)) * 2) / 2  # whole slots
    # the paper's q_0, q_F 1600 m apart, moved closer where T is too short to fly it
    half = min(800.0, 0.49 * 50.0 * (duration - 0.5))
    return {
        "uav.start_m": [-half, 0.0],
        "uav.end_m": [half, 0.0],
        "sensors.random": {
            "count": int(rng.integers(2, 13)),
            "side_m": round(float(rng.uniform(800.0, 2000.0)), 1),
            "seed": int(rng.integers(0, 1_000_000)),
        },
        "mission.duration_s": duration,
        "sensors.data_bits": round(float(rng.uniform(1.0, 40.0)), 2) * 1e6,
        "link.outage_target": float(f"{10 ** rng.uniform(-3.0, -1.0):.3g}"),
        "link.fading.k_factor": float(f"{10 ** rng.uniform(0.0, np.log10(30.0)):.3g}"),
        "planner.initial_trajectory": DEFAULT_START,
    }


def draw_wide(rng: np.random.Generator) -> dict[str, object]:
    """One scenario of the second, wider set: K 2-30 and T from the least mission time the
    up-front bounds allow (the hover times, each SN served from directly above, and the
    flight q_0 -> q_F at V_max, whichever is longer) to three times it."""
    layout = {
        "count": int(rng.integers(2, 31)),
        "side_m": round(float(rng.uniform(800.0, 2000.0)), 1),
        "seed": int(rng.integers(0, 1_000_000)),
    }
    rest = {
        "sensors.data_bits": round(float(rng.uniform(1.0, 40.0)), 2) * 1e6,
        "link.outage_target": float(f"{10 ** rng.uniform(-3.0, -1.0):.3g}"),
        "link.fading.k_factor": float(f"{10 ** rng.uniform(0.0, np.log10(30.0)):.3g}"),
    }
    factor = float(rng.uniform(1.0, 3.0))
    probe = build(config({"sensors.random": layout, **rest, "mission.duration_s": 1000.0}))
    hover_s = float(np.sum(probe.required_bps_hz / probe.overhead_rates())) * probe.slot_s
    least_s = max(hover_s, 1600.0 / probe.config.uav.max_speed_mps + probe.slot_s)
    duration = max(1.0, np.ceil(factor * least_s * 2) / 2)  # whole slots
    return {
        "uav.start_m": [-800.0, 0.0],
        "uav.end_m": [800.0, 0.0],
        "sensors.random": layout,
        "mission.duration_s": float(duration),
        **rest,
        "planner.initial_trajectory": DEFAULT_START,
    }


def draws(count: int, seed: int, wide: bool) -> list[dict[str, object]]:
    """The first `count` scenarios of a draw set (index i always the same scenario)."""
    rng = np.random.default_rng(seed)
    return [(draw_wide if wide else draw)(rng) for _ in range(count)]


def config(overrides: dict[str, object]):
    return validate(apply_overrides(read_yaml(PAPER), overrides.items()))


class _Stdout:
    """Capture what is written to file descriptor 1 (C libraries included)."""

    def __enter__(self) -> _Stdout:
        sys.stdout.flush()
        self._file = tempfile.TemporaryFile()
        self._saved = os.dup(1)
        os.dup2(self._file.fileno(), 1)
        return self

    def __exit__(self, *exc: object) -> None:
        sys.stdout.flush()
        os.dup2(self._saved, 1)
        os.close(self._saved)
        self._file.seek(0)
        self.text = self._file.read().decode(errors="replace")
        self._file.close()


def _refused(i: int, overrides: dict[str, object], err: ConfigError) -> dict[str, object]:
    """A scenario the config refuses before planning (a node no mission can reach): every
    scheme infeasible, explained by the config's message."""
    layout = overrides["sensors.random"]
    row: dict[str, object] = {"index": i, "K": layout["count"], "side_m": layout["side_m"],  # type: ignore[index]
                              "layout_seed": layout["seed"], "T_s": overrides["mission.duration_s"],  # type: ignore[index]
                              "S_bits": overrides["sensors.data_bits"],
                              "eps": overrides["link.outage_target"],
                              "rician_k": overrides["link.fading.k_factor"],
                              "crash": "", "stdout": "", "wall_s": 0.0, "outer": 0}  # fmt: skip
    for scheme in ("optimized", "straight", "static"):
        row |= {f"{scheme}_feasible": False, f"{scheme}_reason": f"refused: {err}",
                f"{scheme}_s": 0.0, f"{scheme}_theta_j": np.nan}  # fmt: skip
    return row


def run_one(i: int, overrides: dict[str, object], compare: bool) -> dict[str, object]:
    try:
        cfg = config(overrides)
    except ConfigError as err:
        return _refused(i, overrides, err)
    row: dict[str, object] = {
        "index": i,
        "K": cfg.sensors.count,
        "side_m": overrides["sensors.random"]["side_m"],
        "layout_seed": overrides["sensors.random"]["seed"],
        "T_s": cfg.mission.duration_s,
        "S_bits": cfg.sensors.data_bits,
        "eps": cfg.link.outage_target,
        "rician_k": cfg.link.fading.k_factor,
        "crash": "",
        "stdout": "",
    }
    t0 = time.perf_counter()
    with _Stdout() as out:
        try:
            plans = make_plans(cfg)
        except Exception:  # the benchmark counts crashes; it must not stop at one
            plans = []
            row["crash"] = traceback.format_exc(limit=3).replace("\n", " | ")
    row["stdout"] = out.text.strip()[:200]
    row["wall_s"] = time.perf_counter() - t0
    for p in plans:
        row[f"{p.scheme}_feasible"] = p.feasible
        row[f"{p.scheme}_reason"] = p.reason
        row[f"{p.scheme}_s"] = p.solve_s
        row[f"{p.scheme}_theta_j"] = p.theta_j
    opt = next((p for p in plans if p.scheme == "optimized"), None)
    row["lower_bound_j"] = opt.lower_bound_j if opt else np.nan
    row["outer"] = opt.outer_iterations if opt else 0
    if compare and opt is not None and opt.feasible:
        s = build(cfg)
        starts = {}
        for start in ("straight", "zigzag", "tour"):
            sc = build(config({**overrides, "planner.initial_trajectory": start}))
            if start == "tour" and s.tour_trajectory() is None:
                continue
            p = plan_scheme(sc, "optimized")
            starts[start] = p.theta_j if p.feasible else np.inf
        best = min([opt.theta_j, *starts.values()])
        row["default_over_best"] = opt.theta_j / best
        row.update({f"start_{k}_theta_j": v for k, v in starts.items()})
        solvers = {}
        for lp in ("piqp", "highs", "clarabel"):
            sc = build(config({**overrides, "planner.lp_solver": lp}))
            p = plan_scheme(sc, "optimized")
            solvers[lp] = p.theta_j if p.feasible else np.inf
            row[f"lp_{lp}_theta_j"] = solvers[lp]
            row[f"lp_{lp}_s"] = p.solve_s
        row["lp_spread"] = max(solvers.values()) / min(solvers.values()) - 1
    return row


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="20 scenarios, every one compared")
    ap.add_argument("--count", type=int, help="number of scenarios (default 200, quick 20)")
    ap.add_argument("--compare-every", type=int, help="compare starts/solvers every N-th")
    ap.add_argument("--seed", type=int, help="seed of the scenario generator (7; --wide 2026)")
    ap.add_argument("--wide", action="store_true", help="the second draw set (`draw_wide`)")
    ap.add_argument("--csv", type=Path, help="write one row per scenario here")
    ap.add_argument(
        "--indices",
        help="comma-separated scenario indices: run only those (of the same draws), compared",
    )
    ap.add_argument("--report", type=Path, help="only print the report of a CSV written before")
    args = ap.parse_args()
    if args.report:
        report(read_csv(args.report))
        return
    count = args.count or (20 if args.quick else 200)
    every = args.compare_every or (1 if args.quick else 4)
    seed = args.seed if args.seed is not None else (2026 if args.wide else 7)
    only = None if args.indices is None else {int(v) for v in args.indices.split(",")}
    if only:
        count = max(count, max(only) + 1)
    rows = []
    for i, overrides in enumerate(draws(count, seed, args.wide)):
        if only is not None and i not in only:
            continue
        rows.append(run_one(i, overrides, compare=only is not None or i % every == 0))
        if args.csv:  # after every scenario, so that an interrupted run keeps what it did
            write_csv(rows, args.csv)
        r = rows[-1]
        print(
            f"[{i + 1}/{count}] K={r['K']} T={r['T_s']:g} wall {r['wall_s']:.1f} s "
            f"opt {'ok' if r.get('optimized_feasible') else 'infeasible'}"
            + (f" CRASH {r['crash'][:100]}" if r["crash"] else ""),
            file=sys.stderr,
            flush=True,
        )
    report(rows)


def write_csv(rows: list[dict[str, object]], path: Path) -> None:
    keys = sorted({k for r in rows for k in r}, key=lambda k: (k not in rows[0], k))
    with path.open("w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=keys)
        w.writeheader()
        w.writerows(rows)


def read_csv(path: Path) -> list[dict[str, object]]:
    """Rows written by `write_csv`, numbers and booleans parsed back, blanks dropped."""

    def parse(v: str) -> object:
        if v in ("True", "False"):
            return v == "True"
        try:
            return float(v)
        except ValueError:
            return v

    with path.open() as f:
        return [
            {
                k: (v if k in ("crash", "stdout") or k.endswith("reason") else parse(v))
                for k, v in r.items()
                if v != "" or k in ("crash", "stdout")
            }
            for r in csv.DictReader(f)
        ]


def report(rows: list[dict[str, object]]) -> None:
    n = len(rows)
    crashes = sum(bool(r["crash"]) for r in rows)
    printed = sum(bool(r["stdout"]) for r in rows)
    print(f"{n} random scenarios: {crashes} crashes (exceptions out of make_plans), ", end="")
    print(f"{printed} with output on stdout\n")
    print("| scheme | feasible | infeasible | explained | planner errors | worst s | median s |")
    print("|---|---|---|---|---|---|---|")
    for scheme in ("optimized", "straight", "static"):
        feas = [r for r in rows if r.get(f"{scheme}_feasible") is True]
        infeas = [r for r in rows if r.get(f"{scheme}_feasible") is False]
        errors = [r for r in infeas if str(r[f"{scheme}_reason"]).startswith("planner error")]
        explained = [r for r in infeas if r[f"{scheme}_reason"] and r not in errors]
        times = [float(r[f"{scheme}_s"]) for r in rows if f"{scheme}_s" in r]
        print(
            f"| {scheme} | {len(feas)} | {len(infeas)} | {len(explained)} | {len(errors)} | "
            f"{max(times):.2f} | {np.median(times):.2f} |"
        )
    worst = sorted(rows, key=lambda r: -float(r.get("optimized_s", 0.0)))[:5]
    print("\nSlowest optimised designs:\n")
    print("| K | side m | layout seed | T s | S Mbit | eps | Rician K | outer it | s |")
    print("|---|---|---|---|---|---|---|---|---|")
    for r in worst:
        print(
            f"| {int(r['K'])} | {r['side_m']} | {int(r['layout_seed'])} | {r['T_s']:g} | "
            f"{r['S_bits'] / 1e6:g} | {r['eps']:.3g} | {r['rician_k']:.3g} | {int(r['outer'])} | "
            f"{float(r.get('optimized_s', np.nan)):.2f} |"
        )
    reasons: dict[str, int] = {}
    for r in rows:
        if r.get("optimized_feasible") is False:
            # the words before the first number or parenthesis: one group per kind of reason
            words = str(r["optimized_reason"]).split()
            key = " ".join(
                itertools.takewhile(lambda w: not w[0].isdigit() and "(" not in w, words)
            )
            reasons[key] = reasons.get(key, 0) + 1
    if reasons:
        print("\nWhy the optimised design is infeasible (first words of the reason):\n")
        for key, c in sorted(reasons.items(), key=lambda kv: -kv[1]):
            print(f"- {c} x {key}")
    cmp = [r for r in rows if "default_over_best" in r]
    if cmp:
        ratio = np.array([r["default_over_best"] for r in cmp])
        spread = np.array([r["lp_spread"] for r in cmp])
        print(
            f"\nCompared on {len(cmp)} feasible scenarios: default start / best single start "
            f"worst {ratio.max():.5f} (within 1 %: {int(np.sum(ratio <= 1.01))}/{len(cmp)}); "
            f"LP solvers piqp/highs/clarabel worst spread {spread.max() * 100:.4f} % "
            f"(within 0.1 %: {int(np.sum(spread <= 1e-3))}/{len(cmp)})"
        )


if __name__ == "__main__":
    main()
