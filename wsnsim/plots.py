"""Figures from the result tables (matplotlib, Agg), each written to a PNG file (or the
formats `wsnsim.formats.figure_formats` chose).

Figures are drawn on `matplotlib.figure.Figure` with the Agg canvas, without pyplot
(no global figure registry to clean up, less start-up). Nodes are numbered from 0 as in
the tables' `node` column, `sensors.positions_m` and the Plan's arrays (the paper's SN k
is node k - 1).
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.ticker import MaxNLocator

from wsnsim.formats import figure_paths
from wsnsim.plan import Plan
from wsnsim.results import ENERGY_STATE_COLUMNS

__all__ = [
    "SCHEME_STYLE",
    "alive_figure",
    "energy_by_state_figure",
    "new_figure",
    "node_label",
    "plot_alive",
    "plot_energy_by_state",
    "plot_schedule",
    "plot_trajectories",
    "plot_trajectory_overlay",
    "save_figure",
    "schedule_figure",
]

SCHEME_STYLE: dict[str, dict[str, Any]] = {  # as in the public reproduction of the paper
    "static": dict(color="k", marker="+"),
    "straight": dict(color="tab:blue", marker="o", mfc="none"),
    "optimized": dict(color="tab:red", marker="x"),
    "adaptive": dict(color="tab:green", marker="s", mfc="none"),  # the closed loop
    "hover": dict(color="tab:purple", marker="D", mfc="none"),  # fly-hover-communicate
}
DPI = 120


def new_figure(figsize: tuple[float, float]) -> Figure:
    """A figure on the Agg canvas, outside pyplot."""
    fig = Figure(figsize=figsize)
    FigureCanvasAgg(fig)
    return fig


# no creation date in the vector formats: the same figure gives the same file
_METADATA: dict[str, dict[str, Any]] = {"pdf": {"CreationDate": None}, "svg": {"Date": None}}


def save_figure(fig: Figure, path: str | Path) -> Path:
    """Write `fig` (laid out) to `path` in each chosen format (`wsnsim.formats`, PNG by
    default): the suffix of `path` replaced by the format's, each file written under a
    temporary name and renamed, so none is left half-written. Returns the first file."""
    paths = figure_paths(path)
    for target in paths:
        fmt = target.suffix[1:]
        tmp = target.with_name(f".{target.name}.{os.getpid()}.tmp")
        try:
            if fmt == "png":
                fig.savefig(tmp, dpi=DPI, format="png")
            else:
                fig.savefig(tmp, dpi=DPI, format=fmt, metadata=_METADATA.get(fmt))
            os.replace(tmp, target)
        except BaseException:
            tmp.unlink(missing_ok=True)
            raise
    return paths[0]


def node_label(k: int) -> str:
    """How figures name node `k` (0-based, as the tables' `node` column)."""
    return f"node {k}"


def _color(scheme: object) -> dict[str, Any]:
    style = SCHEME_STYLE.get(str(scheme))
    return {"color": style["color"]} if style else {}


# --------------------------------------------------------------------------- planner
def plot_trajectories(
    plans: Sequence[Plan], path: Path, labels: Sequence[str] | None = None
) -> Path:
    """UAV ground tracks of feasible plans with the SNs, start and end (the paper's Fig. 1(a));
    infeasible schemes are named under the title, not drawn."""
    names = list(labels or [p.scheme for p in plans])
    if any(p.n_uavs > 1 for p in plans):
        from wsnsim.plots_multi import plot_fleet

        return plot_fleet(plans, path, names)
    tracks = pd.concat(
        [
            pd.DataFrame({"label": label, "x_m": p.trajectory_m[:, 0], "y_m": p.trajectory_m[:, 1]})
            for p, label in zip(plans, names, strict=True)
            if p.feasible
        ]
        or [pd.DataFrame(columns=["label", "x_m", "y_m"])],
        ignore_index=True,
    )
    cfg = plans[0].config
    title = f"UAV trajectories (T = {cfg.mission.duration_s:g} s)"
    failed = [label for p, label in zip(plans, names, strict=True) if not p.feasible]
    if failed:
        title += f"\ninfeasible, not drawn: {', '.join(failed)}"
    return plot_trajectory_overlay(
        tracks, cfg.sensor_positions_m(), cfg.uav.starts_m()[0], cfg.uav.ends_m()[0], path, title
    )


def _direction_arrows(ax: Axes, xy: np.ndarray, color: object) -> None:
    """Arrowheads at a third and two thirds of a track's length, pointing along the flight."""
    seg = np.linalg.norm(np.diff(xy, axis=0), axis=1)
    along = np.concatenate([[0.0], np.cumsum(seg)])
    for share in (1 / 3, 2 / 3):
        i = min(int(np.searchsorted(along, share * along[-1])), len(xy) - 1)
        j = max(i - 1, 0)
        while j > 0 and np.allclose(xy[j], xy[i]):  # a hover: look further back
            j -= 1
        if not np.allclose(xy[j], xy[i]):
            ax.annotate(
                "",
                xy=tuple(xy[i]),
                xytext=tuple(xy[j]),
                arrowprops=dict(arrowstyle="-|>", color=color, lw=0, mutation_scale=14),
            )


def plot_trajectory_overlay(
    data: pd.DataFrame,
    nodes_m: np.ndarray,
    start_m: Sequence[float],
    end_m: Sequence[float],
    path: Path,
    title: str = "UAV trajectories",
) -> Path:
    """UAV ground tracks of several cells with the SNs (Fig. 1(a) for several T), arrowheads
    along each track giving the direction of flight.

    Columns: label (one track per label, in order), x_m, y_m (m).
    """
    fig = new_figure((7.8, 5 + 0.2 * title.count("\n")))
    ax = fig.add_subplot()
    drawn: dict[bytes, str] = {}  # track -> the label drawn first with it
    for label, g in data.groupby("label", sort=False):
        xy = g[["x_m", "y_m"]].to_numpy(dtype=float)
        same = drawn.setdefault(xy.tobytes(), str(label))
        ls, name = ("-", label) if same == label else ("--", f"{label}\n(same as {same})")
        if np.ptp(xy, axis=0).max() < 1e-9:  # a hovering collector
            ax.plot(xy[0, 0], xy[0, 1], "s", ms=8, label=name, **_color(label))
        else:
            (line,) = ax.plot(xy[:, 0], xy[:, 1], ls=ls, lw=1.5, label=name, **_color(label))
            _direction_arrows(ax, xy, line.get_color())
    ax.plot(nodes_m[:, 0], nodes_m[:, 1], "k^", ms=9, label="SNs")
    for k, (x, y) in enumerate(nodes_m):
        ax.annotate(node_label(k), (x, y), textcoords="offset points", xytext=(6, 6))
    starts, ends = np.reshape(start_m, (-1, 2)), np.reshape(end_m, (-1, 2))  # one or per UAV
    ax.plot(starts[:, 0], starts[:, 1], "go", label="start")  # plain text: no mathtext (0.3 s)
    ax.plot(ends[:, 0], ends[:, 1], "ro", label="end")
    ax.set(xlabel="x (m)", ylabel="y (m)", title=title)
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(alpha=0.3)
    # outside the axes: inside, "best" still covers the nodes' labels
    ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.02, 1.0), borderaxespad=0.0)
    _margins_in(fig, left=0.8, right=1.95, top=0.35 + 0.2 * title.count("\n"), bottom=0.55)
    return save_figure(fig, path)


def _margins_in(
    fig: Figure, left: float, right: float, top: float, bottom: float, hspace_in: float = 0.0
) -> None:
    """Fixed margins in inches: the plan figures' layout is known, and `tight_layout`
    (measuring every label) cost more than drawing them."""
    w, h = fig.get_size_inches()
    rows = max(len(fig.axes), 1)
    height = h - top - bottom
    fig.subplots_adjust(
        left=left / w,
        right=1 - right / w,
        top=1 - top / h,
        bottom=bottom / h,
        hspace=hspace_in * rows / max(height - hspace_in * (rows - 1), 1e-3),
    )


def plot_schedule(plan: Plan, path: Path) -> Path:
    """Wake-up schedule of each SN against time (the paper's Fig. 1(b)), to `path`."""
    return save_figure(schedule_figure(plan), path)


def schedule_figure(plan: Plan) -> Figure:
    """Wake-up schedule of each SN against time (the paper's Fig. 1(b)): the share of each
    slot it is awake and transmitting, N_k[m] / L of the block schedule."""
    k = plan.n_nodes
    fig = new_figure((7, 1.4 + 0.9 * k))
    axes = fig.subplots(k, 1, sharex=True, squeeze=False)[:, 0]
    t = plan.time_s
    share = plan.blocks / plan.config.mission.blocks_per_slot
    for i, ax in enumerate(axes):
        ax.fill_between(t, share[i], step="post", alpha=0.25, lw=0, **_color(plan.scheme))
        ax.step(t, share[i], where="post", lw=1.2, **_color(plan.scheme))
        ax.set_ylim(-0.05, 1.05)
        ax.set_yticks([0, 0.5, 1])
        ax.set_ylabel(node_label(i))
        ax.grid(alpha=0.3)
    axes[0].set_title(f"Wake-up schedule ({plan.scheme}, T = {plan.config.mission.duration_s:g} s)")
    axes[-1].set_xlabel("time (s)")
    fig.supylabel("awake share of each slot, Nₖ[m] / L", fontsize=10, x=0.1 / fig.get_figwidth())
    _margins_in(fig, left=1.05, right=0.15, top=0.35, bottom=0.5, hspace_in=0.12)
    return fig


# --------------------------------------------------------------------------- simulation
def _battery_text(rounds: pd.DataFrame) -> str:
    """`linear 1332 J, a mission every 1 h` from the parameters every row repeats."""
    first = rounds.iloc[0]
    period_h = float(first["period_s"]) / 3600.0
    cap = str(first["battery_capacity_j"])  # one value, or one per node as "10,20,20,20"
    cap = f"{float(cap):g}" if "," not in cap else cap
    return (
        f"{first['battery']} battery {cap} J, "
        f"{first['radio_profile']} radio, a mission every {period_h:g} h"
    )


def plot_alive(rounds: pd.DataFrame, path: Path) -> Path:
    """`alive_figure(rounds)` to `path`."""
    return save_figure(alive_figure(rounds), path)


def alive_figure(rounds: pd.DataFrame) -> Figure:
    """Alive nodes against missions flown, one step line per scheme; a marker where nodes die.

    Starts at mission 0 with every node alive; each later point is a round's end.
    """
    fig = new_figure((6.5, 4.2))
    ax = fig.add_subplot()
    k = rounds["node"].nunique() if not rounds.empty else 0
    drawn: dict[tuple, str] = {}  # curve -> the scheme drawn first with it
    for scheme, df in rounds.groupby("scheme", sort=False):
        alive = df.groupby("round")["alive"].sum()
        x = np.concatenate([[0], alive.index.to_numpy()])
        y = np.concatenate([[k], alive.to_numpy()])
        style = SCHEME_STYLE.get(str(scheme), {})
        key = (tuple(x), tuple(y))
        # a scheme whose curve another already draws would hide it, or be hidden: dashed
        # over it and named as the same
        same = drawn.setdefault(key, str(scheme))
        label, ls = (str(scheme), "-") if same == scheme else (f"{scheme} (same as {same})", "--")
        ax.step(x, y, where="post", label=label, lw=1.5, ls=ls, color=style.get("color"))
        # the end of each round in which nodes died, and the last round
        change = np.flatnonzero(np.diff(y) != 0) + 1
        marks = np.unique(np.concatenate([change, [len(x) - 1]]))
        ax.plot(x[marks], y[marks], ls="none", ms=7, mew=1.5, **style)
    ax.yaxis.set_major_locator(MaxNLocator(integer=True))
    ax.xaxis.set_major_locator(MaxNLocator(integer=True))
    ax.set_ylim(-0.2, k + 0.2)
    ax.set_xlim(left=0)
    title = "Alive sensor nodes"
    if not rounds.empty:
        text = _battery_text(rounds)
        if len(text) > 60:  # per-node capacities: the radio on a line of its own
            text = text.replace(" J, ", " J,\n", 1)
        title += f"\n({text})"
    ax.set(xlabel="missions flown", ylabel="alive nodes", title=title)
    ax.grid(alpha=0.3)
    ax.legend(loc="lower left")
    fig.tight_layout()
    return fig


def _state_label(column: str) -> str:
    return column.removeprefix("energy_").removesuffix("_j")


def plot_energy_by_state(rounds: pd.DataFrame, path: Path) -> Path:
    """`energy_by_state_figure(rounds)` to `path`."""
    return save_figure(energy_by_state_figure(rounds), path)


def energy_by_state_figure(rounds: pd.DataFrame) -> Figure:
    """Mean energy per node and whole round, stacked by radio state, one panel per scheme.

    States that draw nothing in any scheme (all but TX with the paper radio) are left out.
    """
    whole = rounds[rounds["alive"] & (rounds["round_s"] >= rounds["period_s"])]
    schemes = list(dict.fromkeys(rounds["scheme"]))
    states = [c for c in ENERGY_STATE_COLUMNS if (whole[c] > 0).any()] or ENERGY_STATE_COLUMNS[:1]
    n = max(len(schemes), 1)
    fig = new_figure((3.6 * n + 1.4, 4))
    axes = fig.subplots(1, n, sharey=True, squeeze=False)[0]
    for ax, scheme in zip(axes, schemes, strict=False):
        mean = whole[whole["scheme"] == scheme].groupby("node")[states].mean()
        bottom = np.zeros(len(mean))
        for i, column in enumerate(states):
            ax.bar(
                mean.index, mean[column], bottom=bottom, label=_state_label(column), color=f"C{i}"
            )
            bottom += mean[column].to_numpy()
        ax.set(xlabel="node", title=str(scheme))
        ax.set_xticks(mean.index)
        ax.grid(alpha=0.3, axis="y")
    fig.suptitle("Energy per node and mission by radio state (mean over whole missions)")
    if len(states) == 1:  # a one-entry legend would take a column: the label names the state
        axes[0].set_ylabel(f"{_state_label(states[0]).upper()} energy per node and mission (J)")
        fig.tight_layout()
        return fig
    axes[0].set_ylabel("energy per node and mission (J)")
    handles, labels = axes[0].get_legend_handles_labels()
    fig.tight_layout(rect=(0, 0, 1 - 1.3 / fig.get_figwidth(), 1))
    fig.legend(handles[::-1], labels[::-1], title="radio state", loc="center right")
    return fig
