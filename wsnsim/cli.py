"""The `wsnsim` command: each sub-command a thin shell over the library API (its arguments
and help: `wsnsim.cli_parser`); exit codes as `wsnsim --help` lists them."""

from __future__ import annotations

import argparse
import signal
import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING

from wsnsim.cli_parser import build_parser

if TYPE_CHECKING:  # imported where used: `--help` and bad arguments need neither
    from wsnsim.config import Config
    from wsnsim.plan import Plan
    from wsnsim.simulation import SimulationResult

__all__ = ["COMMANDS", "build_parser", "main"]


def _config(args: argparse.Namespace) -> Config:
    from wsnsim.config import load_config

    seed = [] if args.seed is None else [f"seed={args.seed}"]  # after --set: --seed wins
    return load_config(args.config, [*args.set, *seed])


def cmd_config(args: argparse.Namespace) -> int:
    from wsnsim.config import dump_yaml

    print(dump_yaml(_config(args)), end="", flush=True)
    return 0


def _plan(config: Config, folder: Path, figures: bool = True, say: bool = True) -> list[Plan]:
    """Plan every scheme into `folder` (with its figures if `figures`), print the summary
    (if `say`)."""
    from wsnsim.pipeline import make_plans, write_plans
    from wsnsim.progress import debug, plan_progress
    from wsnsim.results import plan_summary

    reason = _precheck(config)
    plans = make_plans(config, plan_progress)
    for plan in plans:
        debug(f"planned {plan.scheme} in {plan.solve_s:.3g} s (feasible: {plan.feasible})")
    write_plans(plans, folder, figures)
    if say:
        _print_summary(plan_summary(plans), reason)
    return plans


NO_FEASIBLE_SCHEME = 3  # exit code: the command ran, but no scheme has a feasible design


def _done(plans: Sequence[Plan], out: Path, planned_in: Path | None = None) -> int:
    """List the outputs; exit code 0, or NO_FEASIBLE_SCHEME with one line saying so."""
    _print_outputs(out)
    if any(p.feasible for p in plans):
        return 0
    where = Path(planned_in or out) / "plan_summary.csv"
    print(
        f"wsnsim: no scheme is feasible, nothing simulated (the reasons: {where})", file=sys.stderr
    )
    return NO_FEASIBLE_SCHEME


def cmd_plan(args: argparse.Namespace) -> int:
    config = _config(args)  # before the heavy imports: a bad config fails fast
    from wsnsim.outputs import staged_output

    with staged_output(args.out, config, "plan", args.force, argv=args.argv) as tmp:
        plans = _plan(config, tmp, args.figures)
    return _done(plans, args.out)


def _table(table) -> str:
    return table.to_string(index=False, float_format=lambda v: f"{v:.6g}")


def _say(text: str) -> None:
    """Results on stdout, unless --quiet."""
    from wsnsim.progress import verbosity

    if verbosity() >= 1:
        print(text, flush=True)


def _simulate(config: Config, plans, out: Path, say: bool = True) -> SimulationResult | None:
    """Simulate the feasible `plans` into `out`, print the tables (if `say`); None when no
    plan is feasible."""
    from wsnsim.pipeline import run
    from wsnsim.progress import mission_progress
    from wsnsim.sim import write_simulation

    missions = config.simulation.missions
    feasible = sum(p.feasible for p in plans)
    if not feasible:  # no table of NaN and no empty figure: plan_summary.csv says why
        return None
    total = missions * feasible if missions and not config.simulation.until else None
    with mission_progress(total) as bar:
        result, loops = run(config, plans, progress=bar.update)
    if loops:  # the adaptive scheme's closed loop: every plan it flew
        from wsnsim.adaptive import save_flown_plans

        save_flown_plans(loops, out)
    write_simulation(result, out)
    if say:
        _print_simulation(result)
    return result


def _print_simulation(result: SimulationResult) -> None:
    # like with like: the design theta is a max over nodes of the radiated (TX) energy
    cols = [
        "scheme",
        "theta_design_j",
        "energy_tx_max_j",
        "energy_max_j",
        "energy_mean_j",
        "delivery_ratio",
        "outage_rate",
    ]
    summary = result.summary
    _say(
        "energy per node and mission, J: the design theta (max over nodes, radiated) next to "
        "the simulated max over nodes while transmitting (energy_tx_max_j: drawn from the "
        "battery, so above theta unless radio.profile is paper) and in all radio states "
        "(energy_max_j); energy_mean_j is the mean over nodes"
    )
    _say(_table(summary[[c for c in cols if c in summary]]))
    life = result.lifetime
    cols = ["scheme", "fnd_round", "hnd_round", "lnd_round", "fnd_days", "lnd_days"]
    _say("lifetime: rounds (missions) until the first, half and last node died (<NA>: not reached)")
    _say(_table(life[[c for c in cols if c in life]]))


def cmd_simulate(args: argparse.Namespace) -> int:
    from wsnsim.config import check_simulation

    config = check_simulation(_config(args))  # what only simulating needs, before any work
    from wsnsim.outputs import staged_output
    from wsnsim.pipeline import load_plans

    saved = load_plans(args.plan, config) if args.plan else None
    inputs = [args.plan] if args.plan else []
    with staged_output(args.out, config, "simulate", args.force, inputs, args.argv) as tmp:
        plans = saved or _plan(config, tmp)
        _simulate(config, plans, tmp)
    return _done(plans, args.out, args.plan)


def cmd_run(args: argparse.Namespace) -> int:
    from wsnsim.config import check_simulation

    config = check_simulation(_config(args))
    from wsnsim.outputs import staged_output

    if args.replicates != 1:
        return _run_replicates(config, args)
    with staged_output(args.out, config, "run", args.force, argv=args.argv) as tmp:
        plans = _plan(config, tmp)
        _simulate(config, plans, tmp)
    return _done(plans, args.out)


def _run_replicates(config: Config, args: argparse.Namespace) -> int:
    """`run --replicates N`: each replicate's run in `replicate_<r>/`, the replicates' rows
    and their statistics at the top (`wsnsim.replicates`)."""
    import pandas as pd

    from wsnsim.outputs import staged_output
    from wsnsim.progress import info
    from wsnsim.replicates import (
        REPLICATE_FOLDER,
        REPLICATES_TABLE,
        STATISTICS_TABLE,
        replicate_cells,
        replicate_rows,
        replicate_summary,
    )

    cells = replicate_cells(config, args.replicates)  # a bad N fails before any work
    with staged_output(args.out, config, "run", args.force, argv=args.argv) as tmp:
        rows = []
        for cell in cells:
            r, seed = cell.params["replicate"], cell.params["seed"]
            info(f"replicate {r} ({r + 1} of {len(cells)}, seed {seed})")
            folder = tmp / REPLICATE_FOLDER.format(r)
            plans = _plan(cell.config, folder, say=False)
            rows.append(replicate_rows(cell, plans, _simulate(cell.config, plans, folder, False)))
        table = pd.concat(rows, ignore_index=True)
        table.to_csv(tmp / REPLICATES_TABLE, index=False)
        stats = replicate_summary(table)
        stats.to_csv(tmp / STATISTICS_TABLE, index=False)
    _print_replicates(table, stats)
    _print_outputs(args.out)
    if table["feasible"].astype(bool).any():
        return 0
    print(
        f"wsnsim: no scheme is feasible in any replicate, nothing simulated (the reasons: "
        f"{Path(args.out) / REPLICATES_TABLE})",
        file=sys.stderr,
    )
    return NO_FEASIBLE_SCHEME


_REPLICATE_METRICS = ("theta_j", "energy_max_j", "delivery_ratio", "outage_rate", "fnd_round",
                      "lnd_round", "fnd_days", "lnd_days")  # fmt: skip


def _print_replicates(table, stats) -> None:
    """The replicates' rows and, per scheme and metric, the mean with its 95 % interval."""
    import pandas as pd

    cols = ["replicate", "seed", "scheme", "feasible", *_REPLICATE_METRICS]
    _say("per replicate (seed: the scenario seed it ran with; <NA>: not reached)")
    _say(_table(_infeasible_said(table, [c for c in cols if c in table], ["theta_j"])))
    long = [
        {"scheme": row["scheme"], "n": row["n"], "n_feasible": row["n_feasible"], "metric": m}
        | {s: row[f"{m}_{s}"] for s in ("mean", "ci_low", "ci_high")}
        for _, row in stats.iterrows()
        for m in _REPLICATE_METRICS
        if f"{m}_mean" in stats
    ]
    _say(
        f"over the {int(stats['n'].max())} replicates: mean and 95 % interval (Student t), "
        "feasible replicates only (statistics.csv: every metric)"
    )
    _say(_table(pd.DataFrame(long)))


def cmd_sweep(args: argparse.Namespace) -> int:
    config = _config(args)
    from wsnsim.progress import Progress
    from wsnsim.sweep import run_sweep

    with Progress("sweep", unit="cell") as bar:

        def progress(done: int, total: int, left_s: float | None) -> None:
            bar.set(done, total)

        table = run_sweep(
            config,
            args.out,
            workers=args.workers,
            scheduler=args.scheduler,
            dask=args.dask,
            progress=progress,
            force=args.force,
            argv=args.argv,
        )
    axes = list(config.sweep.axes) if config.sweep else []
    replicated = config.sweep is not None and config.sweep.replicates > 1
    ids = ["replicate", "seed"] if replicated else []
    cols = [c for c in ("cell", *axes, *ids, "scheme", "feasible", "theta_j") if c in table]
    _say(_table(_infeasible_said(table, cols, ["theta_j"])))
    if replicated:
        import pandas as pd

        from wsnsim.sweep import STATISTICS_TABLE

        stats = pd.read_csv(Path(args.out) / STATISTICS_TABLE)  # as run_sweep wrote it
        stats_cols = [*axes, "scheme", "n", "n_feasible", "theta_j_mean", "theta_j_ci_low",
                      "theta_j_ci_high"]  # fmt: skip
        _say("over the replicates: theta's mean and 95 % interval, feasible replicates only")
        _say(_table(stats[[c for c in stats_cols if c in stats]]))
    failed = table[~table["feasible"].astype(bool)] if "feasible" in table else table.iloc[:0]
    if len(failed):
        _say(
            f"{len(failed)} rows infeasible or failed (see the reason column of sweep.csv/parquet)"
        )
    _print_outputs(args.out, listed=False)
    return 0


def cmd_report(args: argparse.Namespace) -> int:
    from wsnsim.config import ConfigError
    from wsnsim.report import report

    try:
        paths = report(args.folder)
    except (ValueError, OSError, KeyError) as err:  # a table there is broken (ArrowInvalid too)
        if isinstance(err, ConfigError):
            raise
        first = (str(err).splitlines() or [type(err).__name__])[0][:160]
        raise ConfigError(f"{args.folder}: cannot redraw its figures: {first}") from None
    for path in paths:
        _say(str(path))
    return 0


def cmd_compare(args: argparse.Namespace) -> int:
    """Exit 0 when RUN matches GOLDEN, 1 when a table differs (2: they do not compare)."""
    from wsnsim.compare import ATOL, RTOL, compare_folders, update_golden

    if args.update:
        files = update_golden(args.run, args.golden)
        _say(f"updated {args.golden} from {args.run}: {len(files)} files and manifest.json")
        return 0
    rtol = RTOL if args.rtol is None else args.rtol
    atol = ATOL if args.atol is None else args.atol
    result = compare_folders(
        args.run, args.golden, rtol, atol, args.tables, args.allow_config_change
    )
    _say(result.render())  # -q: the exit code alone says it
    return 0 if result.same else 1


def _precheck(config: Config) -> str | None:
    """Say before solving when no trajectory at all can meet the targets."""
    from wsnsim.scenario import build

    reason = build(config).infeasibility()
    if reason:
        from wsnsim.progress import info

        info(f"no trajectory can meet the data targets: {reason}")
    return reason


def _infeasible_said(table, cols: list[str], results: list[str]):
    """`table[cols]` for printing, the `results` of infeasible rows saying so, not NaN."""
    shown = table[cols].astype(object)
    if "feasible" in table:
        shown.loc[~table["feasible"].astype(bool), results] = "infeasible"
    return shown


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
    _say("design per scheme (theta: min-max energy per node and mission, J)")
    _say(_table(_infeasible_said(table, cols, ["theta_j", "theta_block_j"])))
    if not reason:
        for row in table.itertuples():
            if not row.feasible:
                _say(f"{row.scheme}: infeasible: {row.reason}")


_OUTPUTS = {
    "plan_summary.csv": "design of each scheme: theta, lower bound, iterations, solve time",
    "trajectories.png": "the UAV trajectories of every scheme over the sensors",
    "summary.csv": "simulated energy, delivery and outage of each scheme",
    "lifetime.csv": "rounds and days until the first, half and last node died",
    "rounds.parquet": "one row per scheme, round and node: energy by radio state, bits, battery",
    "alive.png": "alive nodes against rounds",
    "energy_by_state.png": "energy per radio state and scheme",
    "delay.csv": "per scheme and node: packet delay, age of information, queue stability",
    "delay.png": "distribution of packet delays per scheme",
    "nodes.csv": "per scheme and node: position, planned and true capacity, failure, death",
    "uavs.csv": "several UAVs: per scheme and UAV, propulsion energy and depletion",
    "trace.parquet": "one row per radio-state interval of a node: time, state, energy, bits, battery",
    "replans.csv": "each replan of the adaptive scheme: round, trigger, theta, solve time",
    "replan_nodes.csv": "per replan of the adaptive scheme and node: what the loop estimated",
    "sweep.parquet": "one row per cell and scheme (sweep.csv too when small)",
    "statistics.csv": "per swept point (or run) and scheme: n, n_feasible, mean, std, "
    "95 % interval",
    "replicates.csv": "one row per replicate and scheme: seed, design, energy, lifetime",
    "manifest.json": "config, versions, seed, times and the files of this run",
}
_SCHEME_FILES = {
    "trajectory.csv": "UAV position per slot",
    "schedule.parquet": "wake-up share, blocks and rate per slot and node scheduled",
    "plan.npz": "the plan (for simulate --plan)",
    "schedule.png": "the wake-up schedule",
}


def _described(name: str, known: dict[str, str]) -> str:
    """What the output `name` holds (a figure in any format: as its PNG)."""
    stem, _, suffix = name.rpartition(".")
    return known.get(name) or (known.get(f"{stem}.png", "") if suffix in ("pdf", "svg") else "")


def _print_outputs(out: Path, listed: bool = True) -> None:
    """Where each output is, with what it holds (columns: docs/outputs.md)."""
    from wsnsim.outputs import owned_files

    files = (owned_files(out) if listed else None) or sorted(
        p.name for p in Path(out).iterdir() if not p.name.startswith(".") and p.is_file()
    )
    replicates = sorted({f.split("/")[0] for f in files if f.startswith("replicate_")})
    files = [f for f in files if f.split("/")[0] not in replicates]
    top = [f for f in files if "/" not in f] + ["manifest.json"] * ("manifest.json" not in files)
    schemes = sorted({f.split("/")[0] for f in files if f.count("/") == 1})
    lines = [f"outputs in {out}/ (every column is explained in docs/outputs.md):"]
    width = max([len(f) for f in top] + [len("<scheme>/") + 14])
    for name in top:
        lines.append(f"  {name:<{width}}  {_described(name, _OUTPUTS)}".rstrip())
    if replicates:
        lines.append(
            f"  {'replicate_<r>/':<{width}}  one folder per replicate, "
            f"{replicates[0]} ... {replicates[-1]}: what `wsnsim run --seed <seed>` writes"
        )
    if schemes:
        lines.append(f"  {'<scheme>/':<{width}}  one folder per scheme: {', '.join(schemes)}")
        names = sorted({f.split("/")[1] for f in files if f.count("/") == 1})
        for name in names:
            lines.append(f"    {name:<{width - 2}}  {_described(name, _SCHEME_FILES)}".rstrip())
    if any(f.startswith("adaptive_plans/") for f in files):
        lines.append(
            f"  {'adaptive_plans/':<{width}}  every plan the adaptive scheme flew "
            "(round_<r>/plan.npz: from round r on)"
        )
    if Path(out, "cells").is_dir():
        lines.append(f"  {'cells/':<{width}}  one folder per sweep cell (resumable)")
    _say("\n".join(lines))


def _interrupted(err: KeyboardInterrupt) -> int:
    signum = getattr(err, "signum", signal.SIGINT)
    print(f"wsnsim: interrupted ({signal.Signals(signum).name})", file=sys.stderr)
    return 128 + signum


def _interrupt_behind(err: BaseException) -> KeyboardInterrupt | None:
    """The Ctrl-C or SIGTERM during whose unwinding `err` was raised, if any."""
    seen: set[int] = set()
    e: BaseException | None = err.__context__
    while e is not None and id(e) not in seen:
        if isinstance(e, KeyboardInterrupt):
            return e
        seen.add(id(e))
        e = e.__context__
    return None


COMMANDS: dict[str, Callable[[argparse.Namespace], int]] = {
    "plan": cmd_plan,
    "simulate": cmd_simulate,
    "run": cmd_run,
    "sweep": cmd_sweep,
    "config": cmd_config,
    "report": cmd_report,
    "compare": cmd_compare,
}


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the `wsnsim` console script; returns the exit code."""
    try:
        args = build_parser().parse_args(argv)
    except SystemExit as stop:  # --help, --version, bad arguments
        return stop.code if isinstance(stop.code, int) else 2
    from wsnsim.config import ConfigError
    from wsnsim.formats import figure_formats
    from wsnsim.outputs import OutputError
    from wsnsim.progress import set_verbosity, terminate_like_interrupt

    args.argv = ["wsnsim", *(sys.argv[1:] if argv is None else argv)]  # for the manifests
    set_verbosity(0 if args.quiet else 2 if args.verbose else 1)
    try:
        with terminate_like_interrupt(), figure_formats(getattr(args, "format", None) or "png"):
            return COMMANDS[args.command](args)
    except (ConfigError, OutputError) as err:
        print(f"wsnsim: error: {err}", file=sys.stderr)
        return 2
    except KeyboardInterrupt as err:
        return _interrupted(err)
    except MemoryError:
        print("wsnsim: error: out of memory", file=sys.stderr)
        return 1
    except OSError as err:  # e.g. a full disk while writing
        cause = _interrupt_behind(err)
        if cause is not None:  # cleanup after Ctrl-C or SIGTERM failed: still an interrupt
            return _interrupted(cause)
        where = f": {err.filename}" if err.filename else ""
        print(f"wsnsim: error: {err.strerror or err}{where}", file=sys.stderr)
        return 1
    finally:
        set_verbosity(1)


if __name__ == "__main__":
    sys.exit(main())
