"""The command line's arguments: one parser, a sub-command each, with an example each.

`build_parser()` is all `wsnsim.cli` needs; each sub-parser records its command's name
(`args.command`), and `wsnsim.cli.main` runs the function of that name. No wsnsim module
is imported here but the light `wsnsim.formats` (checking `--format`), so `--help` and bad
arguments answer at once.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import NoReturn

__all__ = ["DESCRIPTION", "build_parser"]

DESCRIPTION = """\
wsnsim: plan and simulate energy-efficient UAV data collection from battery-powered
sensor nodes (Zhan, Zeng & Zhang, IEEE WCL 2018, and beyond).

Plan the UAV trajectory and the sensors' wake-up schedule of each scheme (optimized,
straight flight, static hovering), simulate them mission after mission on real batteries,
radios, fading and traffic, and sweep any config key. Every output folder gets tables (CSV,
Parquet), figures and a manifest.json; the column reference is docs/outputs.md.
"""

_EXAMPLES = {
    "plan": """examples:
  wsnsim plan configs/paper.yaml --out runs/plan
  wsnsim plan configs/paper.yaml --out runs/plan --figures --force   # with the figures
  wsnsim plan configs/paper.yaml --out runs/plan50 --set sensors.data_bits=50e6
  wsnsim plan configs/paper.yaml --out runs/rayleigh --set 'link.fading={model: rayleigh}'""",
    "simulate": """examples:
  wsnsim simulate configs/paper.yaml --plan runs/plan --out runs/sim --set simulation.missions=24
  wsnsim simulate configs/paper.yaml --plan runs/plan --out runs/life \\
      --set battery.capacity_j=50 --set simulation.missions=null --set simulation.until=first_dead""",
    "run": """examples:
  wsnsim run configs/paper.yaml --out runs/paper
  wsnsim run configs/lifetime.yaml --out runs/lifetime --set battery.capacity_j=500
  wsnsim run configs/paper.yaml --out runs/paper5 --replicates 5 --format png,pdf""",
    "sweep": """examples:
  wsnsim sweep configs/paper_fig2a.yaml --out runs/fig2a --workers 2
  wsnsim sweep configs/paper.yaml --out runs/eps \\
      --set 'sweep.axes={link.outage_target: [0.1, 0.01, 0.001]}'
  (a sweep resumes where it stopped: run the same command again)""",
    "config": """examples:
  wsnsim config configs/paper.yaml                        # every key with its value
  wsnsim config configs/paper.yaml --set mission.duration_s=50 --seed 7 > runs/t50.yaml""",
    "compare": """examples:
  wsnsim compare runs/paper tests/golden/paper             # exit 0 same, 1 different
  wsnsim compare runs/paper tests/golden/paper --rtol 1e-4 --tables summary lifetime
  wsnsim compare --update runs/paper tests/golden/paper    # write or refresh the golden""",
    "report": """examples:
  wsnsim report runs/paper     # redraw the figures of a plan/simulate/run folder
  wsnsim report runs/fig2a     # ... or of a sweep folder""",
}


class _Parser(argparse.ArgumentParser):
    """Bad arguments: one line and exit 2, like bad config values."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"wsnsim: error: {message} (see `{self.prog} --help`)\n")


def _version() -> str:
    from wsnsim import __version__

    return f"wsnsim {__version__} (Python {sys.version.split()[0]})"


_RAW = argparse.RawDescriptionHelpFormatter
_EPILOG = (
    "examples:\n  wsnsim run configs/paper.yaml --out runs/paper\n  wsnsim plan --help\n\n"
    "exit codes: 0 done; 2 bad config, arguments or files (one line naming the key or\n"
    "file); 3 ran, but no scheme has a feasible design; 1 anything else; 130/143\n"
    "interrupted by Ctrl-C/SIGTERM (the output folder is then left as it was)"
)


def build_parser() -> argparse.ArgumentParser:
    """The `wsnsim` parser; `args.command` names the sub-command chosen."""
    parser = _Parser(prog="wsnsim", description=DESCRIPTION, formatter_class=_RAW,
                     epilog=_EPILOG)  # fmt: skip
    parser.add_argument("--version", action="version", version=_version())
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    _planning_commands(sub)
    _other_commands(sub)
    return parser


def _command(sub: argparse._SubParsersAction, name: str, help: str, description: str):
    return sub.add_parser(
        name, help=help, description=description, epilog=_EXAMPLES[name], formatter_class=_RAW
    )


def _loudness(p: argparse.ArgumentParser) -> None:
    g = p.add_mutually_exclusive_group()
    g.add_argument(
        "-q", "--quiet", action="store_true", help="print nothing but errors (no progress)"
    )
    g.add_argument(
        "-v", "--verbose", action="store_true", help="also log each step, and progress every second"
    )


def _configured(p: argparse.ArgumentParser) -> None:
    p.add_argument("config", type=Path, help="YAML config file, e.g. configs/paper.yaml")
    p.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override a config key; VALUE is YAML, so write a section as "
        "'{model: rayleigh}' with a space after each colon; repeatable",
    )
    p.add_argument(
        "--seed",
        type=int,
        metavar="N",
        help="the scenario seed (layouts, fading draws), overriding the config's: the "
        "same as --set seed=N",
    )


def _common(p: argparse.ArgumentParser) -> None:
    _configured(p)
    p.add_argument(
        "--out",
        type=Path,
        required=True,
        help="output folder (created; its parents too). wsnsim only ever replaces the "
        "files its manifest.json lists there",
    )
    p.add_argument(
        "--force",
        action="store_true",
        help="replace results of a different config, or add wsnsim's files to a folder "
        "it did not write (nothing of yours is deleted)",
    )
    _loudness(p)


def _formats(text: str) -> tuple[str, ...]:
    from wsnsim.formats import parse_formats  # light: no matplotlib

    try:
        return parse_formats(text)
    except ValueError as err:
        raise argparse.ArgumentTypeError(str(err)) from None


def _drawing(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--format",
        type=_formats,
        metavar="png,pdf,svg",
        help="the figures' file formats, comma separated (default png): each figure is "
        "written in every one (trajectories.png, trajectories.svg, ...)",
    )


def _planning_commands(sub: argparse._SubParsersAction) -> None:
    """plan, simulate, run and sweep: a config in, an output folder out."""
    p = _command(
        sub,
        "plan",
        "design the trajectory and wake-up schedule of each scheme",
        "Design each scheme's UAV trajectory and sensor wake-up schedule (Algorithm 2 for "
        "optimized), write the tables and the plans (and with --figures their figures).",
    )
    _common(p)
    _drawing(p)
    p.add_argument(
        "--figures",
        action="store_true",
        help="also draw trajectories.png and each scheme's schedule.png (matplotlib: about "
        "1 s more; `wsnsim report FOLDER` draws them later, `run` always does)",
    )
    p = _command(
        sub,
        "simulate",
        "execute plans in the discrete-event simulation",
        "Simulate missions of saved plans (--plan) or of plans made first, on the config's "
        "batteries, radios, fading and traffic; write rounds, summary and lifetime tables.",
    )
    _common(p)
    _drawing(p)
    p.add_argument(
        "--plan",
        type=Path,
        metavar="FOLDER",
        help="output folder of `wsnsim plan` (or run) whose plans to simulate; they must be "
        "made for the same scenario (default: plan first)",
    )
    p = _command(
        sub,
        "run",
        "plan, simulate and report in one folder",
        "Plan every scheme, simulate the plans and draw the figures, all in one output folder.",
    )
    _common(p)
    _drawing(p)
    p.add_argument(
        "--replicates",
        type=int,
        default=1,
        metavar="N",
        help="run N times, with seeds seed, seed + 1, ... (other random layouts and fading "
        "draws, as a sweep's replicates): each run in replicate_<r>/, and replicates.csv and "
        "statistics.csv (mean and 95 %% interval per scheme) at the top",
    )
    p = _command(
        sub,
        "sweep",
        "run the config's sweep grid (resumable)",
        "Run every cell of the config's sweep section (each combination of the swept keys, "
        "times replicates); finished cells are kept, so a stopped sweep resumes.",
    )
    _common(p)
    _drawing(p)
    p.add_argument(
        "--workers",
        type=int,
        default=1,
        help="worker processes (default 1); never more than the cells left to compute, and "
        "refused beyond 4 per CPU core",
    )
    p.add_argument("--dask", action="store_true", help="run on a local Dask cluster of --workers")
    p.add_argument(
        "--scheduler", metavar="ADDRESS", help="run on a running Dask cluster, e.g. tcp://host:8786"
    )


def _other_commands(sub: argparse._SubParsersAction) -> None:
    """config, report and compare: a config or output folders in, text out."""
    p = _command(
        sub,
        "config",
        "print the resolved config as YAML",
        "Print the config with the --set and --seed overrides applied and every default filled "
        "in, as YAML that loads back to the same config (docs/config.md explains each key).",
    )
    _configured(p)
    p.set_defaults(quiet=False, verbose=False)
    p = _command(
        sub,
        "report",
        "redraw the figures of an output folder from its tables",
        "Redraw every figure of an output folder of plan, simulate, run or sweep from the "
        "tables in it (nothing is recomputed).",
    )
    p.add_argument(
        "folder", type=Path, help="an output folder of wsnsim plan, simulate, run or sweep"
    )
    _drawing(p)
    _loudness(p)
    p = _command(
        sub,
        "compare",
        "compare a run with a golden run, table by table (regression tests)",
        "Compare every table of RUN with GOLDEN (output folders of the same command and "
        "config): exact columns (counts, flags, rounds, ids) must be equal, floats equal "
        "within the tolerances, wall times are ignored. Exit 0 same, 1 different, 2 not "
        "comparable. With --update, write or refresh GOLDEN from RUN instead.",
    )
    _compare_arguments(p)
    _loudness(p)


def _compare_arguments(p: argparse.ArgumentParser) -> None:
    """The arguments of `wsnsim compare`."""
    p.add_argument("run", type=Path, metavar="RUN", help="output folder to check")
    p.add_argument("golden", type=Path, metavar="GOLDEN", help="output folder it must match")
    p.add_argument("--rtol", type=float, help="relative tolerance of floats (default 1e-6)")
    p.add_argument("--atol", type=float, help="absolute tolerance of floats (default 1e-9)")
    p.add_argument(
        "--tables",
        nargs="+",
        metavar="TABLE",
        help="compare only these (e.g. summary lifetime optimized/trajectory.csv)",
    )
    p.add_argument(
        "--allow-config-change",
        action="store_true",
        help="compare runs of different configs (the keys that differ are printed)",
    )
    p.add_argument(
        "--update",
        action="store_true",
        help="copy RUN's files and manifest to GOLDEN (created, or refreshed if wsnsim wrote it)",
    )
