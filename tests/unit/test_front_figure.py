"""The sweep figure kind 'front' (issue 9): theta against the UAV's energy per mission."""

from __future__ import annotations

import pandas as pd
from matplotlib.image import imread

from wsnsim.config import Sweep, SweepFigure, load_config
from wsnsim.plots_sweep import plot_front
from wsnsim.report import figure_name


def _table() -> pd.DataFrame:
    rows = []
    for series, scale in (("T = 100 s", 1.0), ("T = 60 s", 1.3)):
        for energy, theta in ((15e3, 0.61), (30e3, 0.29), (99e3, 0.178)):
            rows.append(("optimized", True, theta * scale, energy, series))
        rows += [("straight", True, 0.66 * scale, 14.75e3, series)] * 3
        rows += [("static", True, 1.12 * scale, 16.85e3, series)] * 3
        rows.append(("optimized", False, float("nan"), float("nan"), series))  # below the least
    table = pd.DataFrame(rows, columns=["scheme", "feasible", "theta_j", "uav_energy_j", "series"])
    return table.assign(lower_bound_j=0.178)


def test_plot_front_writes_a_png(tmp_path):
    path = plot_front(_table(), tmp_path / "front.png", title="front")
    image = imread(path)
    assert image.shape[0] > 300 and image.shape[1] > 400
    assert image[..., :3].std() > 0.05  # not a blank canvas


def test_pareto_config_asks_for_the_front():
    sweep = load_config("configs/pareto.yaml").sweep
    assert isinstance(sweep, Sweep)
    front = next(f for f in sweep.figures if f.kind == "front")
    assert front.x == "planner.uav_energy_budget_j" and figure_name(front, sweep) == "front"
    assert set(sweep.axes) == {"mission.duration_s", "planner.uav_energy_budget_j"}
    default = SweepFigure(kind="front", x="planner.uav_energy_budget_j")
    assert figure_name(default, sweep) == "front_uav_energy_budget_j"
