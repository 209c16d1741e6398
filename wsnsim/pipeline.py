"""The staged pipeline behind the command line: load -> validate -> build -> plan -> write.

Each output folder is written in a sibling temporary folder and moved into
place only when complete, with a `manifest.json` describing the run, so a
failed or interrupted run leaves nothing half-written.
"""

from __future__ import annotations

import json
import os
import platform
import shutil
import subprocess
import tempfile
import time
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from datetime import datetime, timezone
from importlib import metadata
from pathlib import Path

import pandas as pd

from wsnsim import __version__
from wsnsim.config import Config, ConfigError
from wsnsim.plan import Plan, load_plan, save_plan
from wsnsim.planning import plan_scheme
from wsnsim.results import plan_summary, schedule_table, trajectory_table
from wsnsim.scenario import build

__all__ = ["load_plans", "make_plans", "manifest", "staged_output", "write_plans"]

ProgressFactory = Callable[[str, int], Callable[[int, float], None] | None]

_DEPENDENCIES = (
    "numpy",
    "scipy",
    "pandas",
    "cvxpy",
    "piqp",
    "clarabel",
    "highspy",
    "simpy",
    "pydantic",
)


def make_plans(
    config: Config,
    progress: ProgressFactory | None = None,
    battery_j: Sequence[float] | None = None,
) -> list[Plan]:
    """One Plan per configured scheme; `progress(scheme, max_iterations)` may give a callback.

    `battery_j` (K,), J: the nodes' remaining usable energy for the lifetime
    objective (`planner.objective: lifetime`, scheme adaptive); see `plan_scheme`.
    """
    scenario = build(config)
    plans = []
    for scheme in config.planner.schemes:
        callback = progress(scheme, config.planner.max_outer_iterations) if progress else None
        plans.append(plan_scheme(scenario, scheme, progress=callback, battery_j=battery_j))
    return plans


def write_plans(plans: Sequence[Plan], out: Path, figures: bool = True) -> None:
    """`plan_summary.csv`, per scheme `trajectory.csv`, `schedule.csv`, `plan.npz`, and figures.

    `figures=False` skips the PNGs (about 0.6 s for three schemes), as sweeps do by default.
    """
    if figures:  # matplotlib only when drawing: sweep cells and workers never import it
        from wsnsim.plots import plot_schedule, plot_trajectories

    plan_summary(plans).to_csv(out / "plan_summary.csv", index=False)
    for plan in plans:
        d = out / plan.scheme
        d.mkdir(exist_ok=True)
        trajectory_table(plan).to_csv(d / "trajectory.csv", index=False)
        schedule_table(plan).to_csv(d / "schedule.csv", index=False)
        save_plan(plan, d / "plan.npz")
        if figures and plan.feasible:
            plot_schedule(plan, d / "schedule.png")
    if figures:
        plot_trajectories(plans, out / "trajectories.png")


def load_plans(folder: Path) -> list[Plan]:
    """Plans saved by `write_plans` (one sub-folder per scheme, summary order)."""
    folder = Path(folder)
    paths = sorted(folder.glob("*/plan.npz"))
    if not paths:
        raise ConfigError(f"--plan {folder}: no saved plans (*/plan.npz) there")
    plans = [load_plan(p) for p in paths]
    summary = folder / "plan_summary.csv"
    if summary.exists():
        order = list(pd.read_csv(summary)["scheme"])
        plans.sort(key=lambda p: order.index(p.scheme) if p.scheme in order else len(order))
    return plans


def _git_revision() -> str | None:
    try:
        out = subprocess.run(
            ["git", "rev-parse", "HEAD"],
            capture_output=True,
            text=True,
            timeout=5,
            cwd=Path(__file__).resolve().parent,
        )
    except (OSError, subprocess.SubprocessError):
        return None
    return out.stdout.strip() or None


def manifest(config: Config, command: str, started: float, ended: float) -> dict:
    """What a run was: resolved config, versions, seeds, git revision, times."""
    versions = {}
    for name in _DEPENDENCIES:
        try:
            versions[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            versions[name] = None
    iso = lambda t: datetime.fromtimestamp(t, timezone.utc).isoformat()  # noqa: E731
    return {
        "command": command,
        "wsnsim": __version__,
        "python": platform.python_version(),
        "dependencies": versions,
        "git_revision": _git_revision(),
        "seed": config.seed,
        "config": config.model_dump(mode="json"),
        "started": iso(started),
        "ended": iso(ended),
        "wall_s": ended - started,
    }


def _same_config(folder: Path, config: Config) -> bool:
    try:
        old = json.loads((folder / "manifest.json").read_text())["config"]
    except (OSError, ValueError, KeyError):
        return False
    return old == config.model_dump(mode="json")


@contextmanager
def staged_output(out: Path, config: Config, command: str, force: bool = False) -> Iterator[Path]:
    """Yield a temporary folder; on success move it to `out` with a manifest.

    Refuses (ConfigError) to replace an existing non-empty `out` made from a
    different config unless `force`. On an exception the temporary folder is
    removed and `out` is left as it was.
    """
    out = Path(out)
    if out.exists() and any(out.iterdir()) and not force and not _same_config(out, config):
        raise ConfigError(
            f"--out {out}: folder exists and holds results of a different config (use --force)"
        )
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.", dir=out.parent))
    started = time.time()
    try:
        yield tmp
        (tmp / "manifest.json").write_text(
            json.dumps(manifest(config, command, started, time.time()), indent=2)
        )
        if out.exists():
            old = out.with_name(f".{out.name}.old-{os.getpid()}")
            out.rename(old)
            tmp.rename(out)
            shutil.rmtree(old)
        else:
            tmp.rename(out)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
