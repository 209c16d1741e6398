"""`wsnsim` command line: a thin shell over `wsnsim.pipeline` and friends.

Exit codes: 0 done; 2 bad config or arguments (one line naming the key);
1 anything else.
"""

from __future__ import annotations

import argparse
import signal
import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:  # imported where used: `--help` and bad arguments need neither
    from tqdm import tqdm

    from wsnsim.config import Config
    from wsnsim.plan import Plan

__all__ = ["main"]


def _progress(scheme: str, total: int) -> Callable[[int, float], None] | None:
    """A tqdm counter of Algorithm 2's outer iterations, `total` at most (baselines have none).

    Open-ended: the iteration cap is a limit, not an estimate of when it converges.
    """
    if scheme != "optimized":
        return None
    from tqdm import tqdm

    bar = tqdm(
        desc=f"plan {scheme} (at most {total} it)",
        unit="it",
        leave=False,
        file=sys.stderr,
        disable=None,
    )

    def update(iteration: int, theta_j: float) -> None:
        bar.n = iteration
        bar.set_postfix_str(f"theta={theta_j:.6g} J")
        bar.refresh()

    return update


def _config(args: argparse.Namespace) -> Config:
    from wsnsim.config import load_config

    return load_config(args.config, args.set)


def _plan(config: Config, folder: Path) -> list[Plan]:
    """Plan every scheme into `folder` and print the summary."""
    from wsnsim.pipeline import make_plans, write_plans
    from wsnsim.results import plan_summary

    reason = _precheck(config)
    plans = make_plans(config, _progress)
    write_plans(plans, folder)
    _print_summary(plan_summary(plans), reason)
    return plans


def cmd_plan(args: argparse.Namespace) -> int:
    config = _config(args)  # before the heavy imports: a bad config fails fast
    from wsnsim.pipeline import staged_output

    with staged_output(args.out, config, "plan", args.force) as tmp:
        _plan(config, tmp)
    return 0


def _mission_bar(config: Config, n_plans: int) -> tqdm:
    """A tqdm bar over simulated missions (open-ended when the run stops on deaths)."""
    from tqdm import tqdm

    missions = config.simulation.missions
    total = missions * n_plans if missions and not config.simulation.until else None
    return tqdm(total=total, desc="simulate", unit="mission", file=sys.stderr, disable=None)


def _simulate(config: Config, plans, out: Path) -> None:
    from wsnsim.sim import simulate, write_simulation

    with _mission_bar(config, sum(p.feasible for p in plans)) as bar:
        if any(p.scheme == "adaptive" for p in plans):  # the closed loop (traffic helper)
            from wsnsim.adaptive import save_flown_plans, simulate_closed_loop

            result, loops = simulate_closed_loop(config, plans, progress=bar.update)
            save_flown_plans(loops, out)
        else:
            result = simulate(config, plans, progress=bar.update)
    write_simulation(result, out)
    cols = ["scheme", "theta_design_j", "energy_mean_j", "delivery_ratio", "outage_rate"]
    summary = result.summary
    print(
        summary[[c for c in cols if c in summary]].to_string(
            index=False, float_format=lambda v: f"{v:.6g}"
        )
    )
    life = result.lifetime
    print(
        life[
            [c for c in ("scheme", "fnd_round", "hnd_round", "lnd_round", "fnd_days") if c in life]
        ].to_string(index=False)
    )


def cmd_simulate(args: argparse.Namespace) -> int:
    config = _config(args)
    from wsnsim.pipeline import load_plans, staged_output

    saved = load_plans(args.plan) if args.plan else None
    inputs = [args.plan] if args.plan else []
    with staged_output(args.out, config, "simulate", args.force, inputs) as tmp:
        _simulate(config, saved or _plan(config, tmp), tmp)
    return 0


def cmd_run(args: argparse.Namespace) -> int:
    config = _config(args)
    from wsnsim.pipeline import staged_output

    with staged_output(args.out, config, "run", args.force) as tmp:
        _simulate(config, _plan(config, tmp), tmp)
    return 0


def cmd_sweep(args: argparse.Namespace) -> int:
    config = _config(args)
    from tqdm import tqdm

    from wsnsim.sweep import run_sweep

    with tqdm(desc="sweep", unit="cell", file=sys.stderr, disable=None) as bar:

        def progress(done: int, total: int, left_s: float | None) -> None:
            bar.total, bar.n = total, done
            if left_s is not None:
                bar.set_postfix_str(f"~{left_s:.0f} s left")
            bar.refresh()

        table = run_sweep(
            config,
            args.out,
            workers=args.workers,
            scheduler=args.scheduler,
            dask=args.dask,
            progress=progress,
            force=args.force,
        )
    cols = [
        c
        for c in (
            "cell",
            *(config.sweep.axes if config.sweep else ()),
            "scheme",
            "feasible",
            "theta_j",
        )
        if c in table
    ]
    print(table[cols].to_string(index=False, float_format=lambda v: f"{v:.6g}"))
    failed = table[~table["feasible"].astype(bool)] if "feasible" in table else table.iloc[:0]
    if len(failed):
        print(
            f"{len(failed)} rows infeasible or failed (see the reason column of sweep.csv/parquet)"
        )
    return 0


def cmd_report(args: argparse.Namespace) -> int:
    from wsnsim.report import report

    for path in report(args.folder):
        print(path)
    return 0


def _precheck(config: Config) -> str | None:
    """Say before solving when no trajectory at all can meet the targets."""
    from wsnsim.scenario import build

    reason = build(config).infeasibility()
    if reason:
        print(f"wsnsim: no trajectory can meet the data targets: {reason}", file=sys.stderr)
    return reason


def _print_summary(table, reason: str | None) -> None:
    cols = [
        "scheme",
        "feasible",
        "theta_j",
        "theta_block_j",
        "lower_bound_j",
        "outer_iterations",
        "solve_s",
    ]
    print(table[cols].to_string(index=False, float_format=lambda v: f"{v:.6g}"))
    if not reason:
        for row in table.itertuples():
            if not row.feasible:
                print(f"{row.scheme}: infeasible: {row.reason}")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="wsnsim", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)

    def common(p: argparse.ArgumentParser) -> None:
        p.add_argument("config", type=Path, help="YAML config file")
        p.add_argument(
            "--set",
            action="append",
            default=[],
            metavar="KEY=VALUE",
            help="override a config key (VALUE parsed as YAML); repeatable",
        )
        p.add_argument("--out", type=Path, required=True, help="output folder")
        p.add_argument(
            "--force",
            action="store_true",
            help="replace an output folder made from a different config",
        )

    p = sub.add_parser("plan", help="design the trajectory and wake-up schedule of each scheme")
    common(p)
    p.set_defaults(func=cmd_plan)

    p = sub.add_parser("simulate", help="execute plans in the discrete-event simulation")
    common(p)
    p.add_argument("--plan", type=Path, help="folder of saved plans (default: plan first)")
    p.set_defaults(func=cmd_simulate)

    p = sub.add_parser("run", help="plan, simulate and report in one folder")
    common(p)
    p.set_defaults(func=cmd_run)

    p = sub.add_parser("sweep", help="run the config's sweep grid (resumable)")
    common(p)
    p.add_argument("--workers", type=int, default=1, help="worker processes (default 1)")
    p.add_argument("--dask", action="store_true", help="run on a local Dask cluster of --workers")
    p.add_argument("--scheduler", metavar="ADDRESS", help="run on a running Dask cluster")
    p.set_defaults(func=cmd_sweep)

    p = sub.add_parser("report", help="redraw the figures of an output folder from its tables")
    p.add_argument("folder", type=Path)
    p.set_defaults(func=cmd_report)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the `wsnsim` console script."""
    from wsnsim.pipeline import terminate_like_interrupt

    args = build_parser().parse_args(argv)
    from wsnsim.config import ConfigError

    try:
        with terminate_like_interrupt():
            return args.func(args)
    except ConfigError as err:
        print(f"wsnsim: error: {err}", file=sys.stderr)
        return 2
    except KeyboardInterrupt as err:
        signum = getattr(err, "signum", signal.SIGINT)
        print(f"wsnsim: interrupted ({signal.Signals(signum).name})", file=sys.stderr)
        return 128 + signum


if __name__ == "__main__":
    sys.exit(main())
