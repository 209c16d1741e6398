"""The pipeline behind the command line, sweeps and notebooks: load -> validate -> build ->
plan -> simulate (open or closed loop) -> write.

Loading and validating is `wsnsim.config.load_config`; the output folders these stages write
into (staged whole, with a manifest, never through a symbolic link) are `wsnsim.outputs`.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import pandas as pd

from wsnsim.config import Config, ConfigError
from wsnsim.outputs import MANIFEST, read_manifest
from wsnsim.plan import Plan, load_plan, save_plan
from wsnsim.planning import plan_scheme
from wsnsim.results import plan_summary, schedule_table, trajectory_table
from wsnsim.scenario import build

if TYPE_CHECKING:  # the simulator is imported where used: planning alone never loads SimPy
    from wsnsim.adaptive import AdaptiveLoop
    from wsnsim.sim import SimulationResult

__all__ = ["load_plans", "make_plans", "run", "write_plans"]

ProgressFactory = Callable[[str, int], Callable[[int, float], None] | None]


def make_plans(
    config: Config,
    progress: ProgressFactory | None = None,
    battery_j: np.ndarray | None = None,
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


def write_plans(plans: Sequence[Plan], out: str | Path, figures: bool = True) -> None:
    """`plan_summary.csv`, per scheme `trajectory.csv`, `schedule.parquet`, `plan.npz`, and figures,
    into the folder `out` (made if missing).

    `figures=False` skips the PNGs (about 0.6 s for three schemes), as sweeps do by default.
    """
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    if figures:  # matplotlib only when drawing: sweep cells and workers never import it
        from wsnsim.plots import plot_schedule, plot_trajectories

    plan_summary(plans).to_csv(out / "plan_summary.csv", index=False)
    for plan in plans:
        d = out / plan.scheme
        d.mkdir(exist_ok=True)
        trajectory_table(plan).to_csv(d / "trajectory.csv", index=False)
        schedule_table(plan).to_parquet(d / "schedule.parquet", index=False)
        save_plan(plan, d / "plan.npz")
        if figures and plan.feasible:
            plot_schedule(plan, d / "schedule.png")
    if figures:
        plot_trajectories(plans, out / "trajectories.png")


_MAX_SUMMARY_BYTES = 16 << 20


def _planned_scenario(config: Config) -> dict:
    """What a plan depends on: the layout, data, powers, UAV path limits, mission and link."""
    uav = config.uav.model_dump(mode="json")
    uav.pop("propulsion", None)
    return {
        "sensors.positions_m": config.sensor_positions_m().tolist(),
        "sensors.data_bits": config.per_node("data_bits").tolist(),
        "sensors.tx_power_w": config.per_node("tx_power_w").tolist(),
        "uav": uav,
        "mission": config.mission.model_dump(mode="json"),
        "link": config.link.model_dump(mode="json"),
    }


def load_plans(folder: str | Path, config: Config | None = None) -> list[Plan]:
    """Plans saved by `write_plans` (one sub-folder per scheme, summary order).

    Refuses (ConfigError, naming the file) a folder without plans, a broken manifest.json or
    plan_summary.csv, any plan file `load_plan` refuses, and, given `config`, plans made for
    another scenario (layout, data, powers, UAV, mission or link differ).
    """
    folder = Path(folder)
    if not folder.is_dir():
        raise ConfigError(f"--plan {folder}: no such folder")
    if (folder / MANIFEST).exists() and read_manifest(folder) is None:
        raise ConfigError(f"--plan {folder}: {MANIFEST} is not a readable wsnsim manifest")
    paths = sorted(folder.glob("*/plan.npz"))
    if not paths:
        raise ConfigError(f"--plan {folder}: no saved plans (*/plan.npz) there")
    plans = [load_plan(p) for p in paths]
    for plan, path in zip(plans, paths, strict=True):
        if plan.scheme != path.parent.name:
            raise ConfigError(f"{path}: holds the plan of scheme {plan.scheme!r}")
        if config is not None:
            mine, theirs = _planned_scenario(config), _planned_scenario(plan.config)
            differ = [k for k in mine if mine[k] != theirs[k]]
            if differ:
                raise ConfigError(
                    f"--plan: plan {plan.scheme!r} was made for another scenario "
                    f"({', '.join(differ)} differ from the config)"
                )
    summary = folder / "plan_summary.csv"
    if summary.exists():
        try:
            if summary.stat().st_size > _MAX_SUMMARY_BYTES:
                raise ValueError("too large")
            order = list(pd.read_csv(summary, usecols=["scheme"], dtype=str)["scheme"])
        except (ValueError, OSError, UnicodeDecodeError, pd.errors.ParserError) as err:
            raise ConfigError(
                f"{summary}: not a wsnsim plan summary ({str(err).splitlines()[0][:80]})"
            ) from None
        if sorted(order) != sorted(p.scheme for p in plans):
            raise ConfigError(f"{summary}: its schemes do not match the saved plans")
        plans.sort(key=lambda p: order.index(p.scheme))
    return plans


def run(
    config: Config, plans: Sequence[Plan], progress: Callable[[int], None] | None = None
) -> tuple[SimulationResult, dict[str, AdaptiveLoop]]:
    """Simulate `plans` under `config`: the closed loop when a plan is scheme `adaptive`
    (`wsnsim.adaptive.simulate_closed_loop`), otherwise `wsnsim.simulation.simulate`.

    Returns the result and the adaptive loops with the plans they flew (`loop.flown`, for
    `wsnsim.adaptive.save_flown_plans`; empty in open loop). `progress(1)` after each mission.
    """
    if any(p.scheme == "adaptive" for p in plans):
        from wsnsim.adaptive import simulate_closed_loop

        return simulate_closed_loop(config, plans, progress=progress)
    from wsnsim.simulation import simulate

    return simulate(config, plans, progress=progress), {}
