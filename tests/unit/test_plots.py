"""Figures say what they show: labels, legends without zero states, integer node counts."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from tests.conftest import PAPER_DEFAULTS
from wsnsim.config import load_config
from wsnsim.planning import plan_scheme
from wsnsim.plots import (
    alive_figure,
    energy_by_state_figure,
    plot_alive,
    plot_energy_by_state,
    schedule_figure,
)
from wsnsim.scenario import build
from wsnsim.simulation import simulate

PAPER = str(PAPER_DEFAULTS)


@pytest.fixture(scope="module")
def straight():
    return plan_scheme(build(load_config(PAPER, ["mission.duration_s=40"])), "straight")


def _rounds(plan, *overrides: str) -> pd.DataFrame:
    config = load_config(PAPER, ["mission.duration_s=40", *overrides])
    return simulate(config, [plan]).rounds


def test_schedule_panels_name_the_node_and_the_awake_share(straight) -> None:
    fig = schedule_figure(straight)
    axes = fig.get_axes()
    assert [ax.get_ylabel() for ax in axes] == [f"node {k}" for k in range(straight.n_nodes)]
    assert "awake share of each slot" in fig._supylabel.get_text()


def test_energy_legend_lists_only_states_that_draw_energy(straight) -> None:
    paper = energy_by_state_figure(_rounds(straight, "simulation.missions=2"))
    assert not paper.legends  # paper radio: TX only, named by the axis, no legend column
    assert paper.get_axes()[0].get_ylabel().startswith("TX energy per node and mission")
    assert "by radio state" in paper._suptitle.get_text()
    radio = {  # a custom radio drawing TX and sleep power only
        "profile": "custom",
        "pa_efficiency": 1.0,
        "tx_circuit_power_w": 0.0,
        "idle_power_w": 0.0,
        "sleep_power_w": 1e-3,
        "wakeup_receiver_power_w": 0.0,
        "wakeup_s": 0.0,
        "wakeup_power_w": 0.0,
    }
    custom = _rounds(straight, "simulation.missions=2", f"radio={radio}")
    labels = [t.get_text() for t in energy_by_state_figure(custom).legends[0].get_texts()]
    assert sorted(labels) == ["sleep", "tx"]
    # the legend is a figure legend, beside the panels, not over a bar
    assert not any(ax.get_legend() for ax in energy_by_state_figure(custom).get_axes())


def test_alive_counts_whole_nodes_from_mission_zero(straight) -> None:
    rounds = _rounds(
        straight, "battery.capacity_j=3", "simulation.missions=null", "simulation.until=all_dead"
    )
    fig = alive_figure(rounds)
    ax = fig.get_axes()[0]
    fig.canvas.draw()
    ticks = [t for t in ax.get_yticks() if -0.2 <= t <= straight.n_nodes + 0.2]
    assert ticks and all(float(t).is_integer() for t in ticks)
    step = ax.get_lines()[0]
    assert step.get_xdata()[0] == 0 and step.get_ydata()[0] == straight.n_nodes
    markers = ax.get_lines()[1]
    assert markers.get_ydata()[-1] == 0  # everyone dead, marked
    assert np.all(np.diff(markers.get_ydata()) < 0)


def test_plots_write_png(straight, tmp_path: Path) -> None:
    rounds = _rounds(straight, "simulation.missions=1")
    for path in (
        plot_alive(rounds, tmp_path / "a.png"),
        plot_energy_by_state(rounds, tmp_path / "e.png"),
    ):
        assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_delay_legend_says_whose_backlog_grows(straight) -> None:
    from wsnsim.plots_delay import delay_figure
    from wsnsim.sim.engine import _backlog_growth_bits

    config = load_config(
        PAPER, ["mission.duration_s=40", "simulation.missions=30", "simulation.delay=true"]
    )
    result = simulate(config, [straight])
    growth = _backlog_growth_bits(result.summary)
    d = result.delay
    unstable = d.loc[~d["queue_stable"].eq(True), "backlog_growth_bits"]
    assert growth == {"straight": max(0.0, unstable.max()) if len(unstable) else 0.0}
    fig = delay_figure(result.delay_histograms, growth)
    (label,) = [t.get_text() for t in fig.get_axes()[0].get_legend().get_texts()]
    assert growth["straight"] > 0  # the paper design delivers S less its outages: queues grow
    assert label == f"straight (backlog +{growth['straight'] / 1e3:.3g} kbit/mission)"
    assert "longer-lived schemes show longer delays" in fig.get_axes()[0].get_title()
    fig = delay_figure(result.delay_histograms, {"straight": 0.0})
    assert fig.get_axes()[0].get_legend().get_texts()[0].get_text() == "straight (stable)"
    assert fig.get_axes()[0].get_title() == ""


def test_alive_names_a_scheme_whose_curve_another_already_draws(straight) -> None:
    rounds = _rounds(straight, "simulation.missions=3")
    twin = rounds.assign(scheme="adaptive")
    ax = alive_figure(pd.concat([rounds, twin], ignore_index=True)).get_axes()[0]
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert labels == ["straight", "adaptive (same as straight)"]
    steps = [line for line in ax.get_lines() if line.get_label() in labels]
    assert [line.get_linestyle() for line in steps] == ["-", "--"]


def test_trajectories_show_direction_duration_and_what_was_not_drawn(
    straight, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    from dataclasses import replace

    from matplotlib.text import Annotation

    import wsnsim.plots as plots

    drawn = []
    monkeypatch.setattr(plots, "save_figure", lambda fig, path: drawn.append(fig))
    failed = replace(straight, scheme="static", feasible=False, reason="test")
    plots.plot_trajectories([straight, failed], tmp_path / "t.png")
    ax = drawn[0].get_axes()[0]
    assert ax.get_title() == "UAV trajectories (T = 40 s)\ninfeasible, not drawn: static"
    arrows = [a for a in ax.texts if isinstance(a, Annotation) and a.arrow_patch is not None]
    assert len(arrows) == 2  # along the one feasible track
    (tail, head) = (np.array(arrows[0].xyann), np.array(arrows[0].xy))
    assert head[0] > tail[0]  # straight flight goes from x = -800 to x = +800


def test_sweep_figure_draws_intervals_and_rings_a_mean_without_infeasible_replicates(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    import wsnsim.plots_sweep as plots_sweep

    drawn = []
    monkeypatch.setattr(plots_sweep, "save_figure", lambda fig, path: drawn.append(fig))
    table = pd.DataFrame(
        {
            "mission.duration_s": [60.0] * 3 + [80.0] * 3,
            "scheme": "straight",
            "replicate": [0, 1, 2] * 2,
            "feasible": [True, True, False, True, True, True],
            "theta_j": [1.0, 3.0, np.nan, 2.0, 4.0, 6.0],
            "lower_bound_j": 0.5,
        }
    )
    plots_sweep.plot_theta(table, "mission.duration_s", tmp_path / "t.png")
    ax = drawn[0].get_axes()[0]
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert "mean of 3 replicates, 95 % interval" in labels
    assert any(label.startswith("ringed") for label in labels)
    rings = [ln for ln in ax.get_lines() if ln.get_marker() == "o" and ln.get_markersize() == 13]
    assert [list(r.get_xdata()) for r in rings if len(r.get_xdata())] == [[60.0]]
    line = next(ln for ln in ax.get_lines() if ln.get_label() == "straight")
    assert list(line.get_ydata()) == [2.0, 4.0]  # means over the feasible replicates


def test_lifetime_with_one_period_is_one_panel_with_days_on_the_right(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    import wsnsim.plots_sweep as plots_sweep

    drawn = []
    monkeypatch.setattr(plots_sweep, "save_figure", lambda fig, path: drawn.append(fig))
    table = pd.DataFrame(
        {
            "battery.kind": ["linear", "kibam"],
            "scheme": "optimized",
            "feasible": True,
            "fnd_round": [1560, 1340],
            "fnd_days": [65.0, 55.8],
            "period_s": 3600.0,
        }
    )
    plots_sweep.plot_lifetime(table, "battery.kind", tmp_path / "l.png")
    (ax,) = drawn[0].get_axes()
    (right,) = ax.child_axes  # the secondary axis
    assert ax.get_yscale() == "linear"  # 1340 to 1560 spans less than a decade
    assert right.get_ylabel() == "days (one mission every 1 h)"
    assert right.get_ylim() == pytest.approx(tuple(v / 24 for v in ax.get_ylim()))
    plots_sweep.plot_lifetime(
        table.assign(period_s=[3600.0, 600.0]), "battery.kind", tmp_path / "l"
    )
    assert len(drawn[1].get_axes()) == 2  # periods differ: missions and days both shown


def test_theta_against_budget_styles_each_series_and_draws_baselines_at_their_own_energy(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    import wsnsim.plots_sweep as plots_sweep

    drawn = []
    monkeypatch.setattr(plots_sweep, "save_figure", lambda fig, path: drawn.append(fig))
    budgets = [15e3, 20e3, 30e3]
    rows = [
        {
            "planner.uav_energy_budget_j": b,
            "scheme": scheme,
            "series": series,
            "feasible": True,
            "theta_j": theta,
            "lower_bound_j": 0.18,
            "uav_energy_j": energy,
        }
        for series in ("T = 100 s", "T = 60 s")
        for b in budgets
        for scheme, theta, energy in (("optimized", 0.5 - b / 1e5, b), ("straight", 0.66, 18e3))
    ]
    plots_sweep.plot_theta(pd.DataFrame(rows), "planner.uav_energy_budget_j", tmp_path / "t.png")
    ax = drawn[0].get_axes()[0]
    lines = {ln.get_label(): ln for ln in ax.get_lines()}
    straight = lines["straight (not budgeted), T = 100 s"]
    assert list(straight.get_xdata()) == [20.0, 30.0]  # kJ: not at 15 kJ, below its own 18
    styles = {(ln.get_color(), ln.get_linestyle(), ln.get_markerfacecolor()) for ln in lines.values()
              if not ln.get_label().startswith("lower bound")}  # fmt: skip
    assert len(styles) == 4  # two schemes x two mission durations, no two alike
