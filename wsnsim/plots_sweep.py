"""Sweep figures drawn from tidy tables: theta against a swept key (the paper's Fig. 2),
trajectories of several cells overlaid (Fig. 1(a) for several T), and lifetimes.

Every function takes the table it draws (columns named in its docstring) and a path,
and returns the path.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import pandas as pd
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.ticker import FuncFormatter, LogLocator, MaxNLocator, NullFormatter

from wsnsim.plots import SCHEME_STYLE, new_figure, save_figure
from wsnsim.stats import replicate_statistics

__all__ = [
    "axis_label",
    "legend_label",
    "plot_front",
    "plot_lifetime",
    "plot_theta",
    "plot_uav_energy",
]

# swept key -> (axis label, legend template, scale from SI to the unit shown)
_AXES: dict[str, tuple[str, str, float]] = {
    "sensors.data_bits": ("data size Sₖ (Mbit)", "Sₖ = {:g} Mbit", 1e-6),
    "link.outage_target": ("outage probability target ε", "ε = {:g}", 1.0),
    "mission.duration_s": ("mission time T (s)", "T = {:g} s", 1.0),
    "uav.altitude_m": ("altitude H (m)", "H = {:g} m", 1.0),
    "uav.count": ("UAVs U", "U = {:g}", 1.0),
    "sensors.tx_power_w": ("transmit power Pₖ (W)", "Pₖ = {:g} W", 1.0),
    "radio.sleep_power_w": ("SN sleep power (W)", "sleep {:g} W", 1.0),
    "simulation.period_s": ("mission period (h)", "period {:g} h", 1 / 3600),
    "battery.kind": ("battery model", "{}", 1.0),
    "battery.capacity_j": ("battery capacity (J)", "{:g} J", 1.0),
    "planner.uav_energy_budget_j": ("UAV energy budget (kJ)", "budget {:g} kJ", 1e-3),
}


def axis_label(key: str) -> tuple[str, float]:
    """(axis label, scale to apply to the SI values) of a swept config key."""
    label, _, scale = _AXES.get(key, (key, "", 1.0))
    return label, scale


def legend_label(key: str, value: object) -> str:
    """`T = 50 s` for (mission.duration_s, 50); `key = value` for keys without a known unit."""
    if key in _AXES and isinstance(value, int | float):
        _, template, scale = _AXES[key]
        return template.format(value * scale)
    return f"{key.rsplit('.', 1)[-1]} = {value}"


def _numeric(values: pd.Series) -> bool:
    return pd.api.types.is_numeric_dtype(values) and not pd.api.types.is_bool_dtype(values)


def _x_axis(ax: Axes, data: pd.DataFrame, x: str, log_x: bool, reverse_x: bool) -> pd.Series:
    """Label the x axis; return the plotted x (scaled, or category positions for text values)."""
    label, scale = axis_label(x)
    ax.set_xlabel(label)
    if not _numeric(data[x]):
        categories = list(dict.fromkeys(data[x]))
        ax.set_xticks(range(len(categories)), [str(c) for c in categories])
        return data[x].map({c: i for i, c in enumerate(categories)})
    if log_x:
        ax.set_xscale("log")
    if reverse_x:
        ax.invert_xaxis()
    if pd.api.types.is_integer_dtype(data[x]) and not log_x:  # a count (UAVs, nodes): no 2.5
        ax.xaxis.set_major_locator(MaxNLocator(integer=True))
    return data[x] * scale


def _series(data: pd.DataFrame) -> pd.Series:
    return data["series"] if "series" in data else pd.Series("", index=data.index)


def _series_style(i: int, joined: bool) -> dict[str, Any]:
    """The i-th series' line style and marker fill: the scheme gives the colour and marker,
    the series (the other swept keys) the dashes, so no two lines look alike."""
    if i == 0:
        return {}
    style: dict[str, Any] = {"mfc": "white"} if i % 2 else {}
    if joined:
        style["ls"] = ("--", ":", "-.")[(i - 1) % 3]
    return style


def _lines(ax: Axes, data: pd.DataFrame, xs: pd.Series, y: str, joined: bool = True) -> None:
    """One line per (series, scheme): the mean over replicates of `y`, feasible cells only;
    markers alone when not `joined` (categories on the x axis). Where cells have several
    replicates, their 95 % interval is shaded (or drawn as error bars); a ring marks a mean
    over fewer feasible replicates than were run. The legend says both."""
    data = data.assign(_x=xs, _series=_series(data))
    line: dict[str, Any] = (
        dict(ls="-", lw=1.3, zorder=3) if joined else dict(ls="none", ms=9, mew=2, zorder=3)
    )
    replicates, partial = 1, False
    order = list(dict.fromkeys(data["_series"]))
    for (series, scheme), g in data.groupby(["_series", "scheme"], sort=False):
        st = replicate_statistics(g, ["_x"], metrics=[y]).sort_values("_x")
        st = st[st["n_feasible"] > 0]
        x, mean = st["_x"].to_numpy(), st[f"{y}_mean"].to_numpy()
        label = f"{scheme}, {series}" if series else scheme
        style = SCHEME_STYLE.get(str(scheme).split(" ")[0], {}) | _series_style(
            order.index(series), joined
        )
        (drawn,) = ax.plot(x, mean, label=label, **(line | style))
        replicates = max(replicates, int(st["n"].max()) if len(st) else 1)
        low, high = st[f"{y}_ci_low"].to_numpy(), st[f"{y}_ci_high"].to_numpy()
        if joined:
            ax.fill_between(x, low, high, color=drawn.get_color(), alpha=0.15, lw=0, zorder=2)
        else:
            ax.errorbar(x, mean, yerr=[mean - low, high - mean], fmt="none",
                        ecolor=drawn.get_color(), capsize=3, zorder=2)  # fmt: skip
        fewer = (st["n_feasible"] < st["n"]).to_numpy()
        if fewer.any():
            partial = True
            ax.plot(x[fewer], mean[fewer], ls="none", marker="o", ms=13, mfc="none", mew=1.2,
                    color=drawn.get_color(), zorder=4)  # fmt: skip
    if replicates > 1:
        ax.fill_between([], [], [], color="0.5", alpha=0.3, lw=0,
                        label=f"mean of {replicates} replicates, 95 % interval")  # fmt: skip
    if partial:
        ax.plot([], [], ls="none", marker="o", ms=13, mfc="none", mew=1.2, color="0.3",
                label="ringed: infeasible replicates left out")  # fmt: skip


def _legend_beside(ax: Axes, offset: float = 1.02) -> None:
    """The legend right of the axes (`offset` in axes widths): inside, it covers lines."""
    ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(offset, 1.0), borderaxespad=0.0)


def _finish(fig: Figure, ax: Axes, ylabel: str, title: str | None, path: Path) -> Path:
    """A line figure against a swept key: its y label and title, y from 0, the grid, the
    legend beside the axes; saved to `path`."""
    ax.set(ylabel=ylabel, title=title or "")
    ax.set_ylim(bottom=0)
    ax.grid(alpha=0.3, which="both")
    _legend_beside(ax)
    fig.tight_layout()
    return save_figure(fig, path)


def plot_theta(
    data: pd.DataFrame, x: str, path: Path, log_x: bool = False, reverse_x: bool = False,
    title: str | None = None,
) -> Path:  # fmt: skip
    """Min-max energy theta (J) per scheme against swept key `x`, lower bound dashed.

    Columns: `x`, scheme, feasible, theta_j, lower_bound_j, optionally series
    (a label for the other swept keys: one line per series and scheme).
    """
    data = _within_own_budget(data, x)
    fig = new_figure((8.2, 4.5))
    ax = fig.add_subplot()
    xs = _x_axis(ax, data, x, log_x, reverse_x)
    # the bound under the schemes: wide, pale and dashed, so the optimised line (which
    # meets it) stays visible on top
    bound = data.assign(_x=xs, _series=_series(data)).groupby(["_series", "_x"])["lower_bound_j"]
    for i, (series, g) in enumerate(bound.mean().groupby(level=0, sort=False)):
        label = "lower bound" + (f", {series}" if series else "")
        ax.plot(g.index.get_level_values(1), g.to_numpy(), "--", color="m", alpha=0.45 - 0.1 * i,
                lw=3.5, zorder=1, label=label)  # fmt: skip
    _lines(ax, data, xs, "theta_j", joined=_numeric(data[x]))
    return _finish(fig, ax, "min-max energy consumption θ (J)", title, path)


def plot_uav_energy(
    data: pd.DataFrame, x: str, path: Path, log_x: bool = False, reverse_x: bool = False,
    title: str | None = None,
) -> Path:  # fmt: skip
    """The UAVs' propulsion energy per mission (kJ, summed over the UAVs) per scheme against
    swept key `x`. Columns: `x`, scheme, feasible, uav_energy_j, optionally series."""
    data = data.assign(uav_energy_kj=pd.to_numeric(data["uav_energy_j"], errors="coerce") * 1e-3)
    fig = new_figure((8.2, 4.5))
    ax = fig.add_subplot()
    xs = _x_axis(ax, data, x, log_x, reverse_x)
    _lines(ax, data, xs, "uav_energy_kj", joined=_numeric(data[x]))
    return _finish(fig, ax, "UAV propulsion energy per mission (kJ)", title, path)


BUDGET_KEY = "planner.uav_energy_budget_j"


def _within_own_budget(data: pd.DataFrame, x: str) -> pd.DataFrame:
    """Against the UAV energy budget, only the optimised design is constrained: a baseline
    is drawn only at budgets that cover its own UAV energy (its label says it is not
    budgeted)."""
    if x != BUDGET_KEY or "uav_energy_j" not in data:
        return data
    free = data["scheme"] != "optimized"
    budget = pd.to_numeric(data[x], errors="coerce")
    keep = ~free | (budget >= pd.to_numeric(data["uav_energy_j"], errors="coerce"))
    scheme = data["scheme"].where(~free, data["scheme"] + " (not budgeted)")
    return data.assign(scheme=scheme)[keep]


def plot_lifetime(
    data: pd.DataFrame, x: str, path: Path,
    metrics: Sequence[tuple[str, str]] = (("fnd_round", "missions"), ("fnd_days", "days")),
    log_x: bool = False, reverse_x: bool = False, title: str | None = None,
) -> Path:  # fmt: skip
    """Network lifetime (first node dead) per scheme against swept key `x`, one panel a metric.

    With one mission period for every row (a `period_s` column with one value, `x` another
    key), days are missions rescaled: one panel in missions, days on its right axis.
    Columns: `x`, scheme, feasible, each metric's column, optionally series and period_s.
    """
    metrics = [(c, unit) for c, unit in metrics if c in data]
    period_s = _fixed_period_s(data, x)
    if period_s is not None and any(unit == "missions" for _, unit in metrics):
        metrics = [(c, unit) for c, unit in metrics if unit == "missions"]
    fig = new_figure((5.5 * len(metrics) + 2.4, 4.2))
    axes = fig.subplots(1, len(metrics), squeeze=False)
    for ax, (column, unit) in zip(axes[0], metrics, strict=True):
        xs = _x_axis(ax, data, x, log_x, reverse_x)
        _lines(ax, data, xs, column, joined=_numeric(data[x]))
        ax.set(ylabel=f"lifetime, first node dead ({unit})")
        _lifetime_scale(ax, pd.to_numeric(data[column], errors="coerce"))
        ax.grid(alpha=0.3, which="both")
        if period_s is not None and unit == "missions":
            days = period_s / 86400.0
            scale = (lambda m, f=days: m * f, lambda d, f=days: d / f)
            right = ax.secondary_yaxis("right", functions=scale)
            right.set_ylabel(f"days (one mission every {period_s / 3600:g} h)")
    _legend_beside(axes[0][-1], offset=1.17 if period_s is not None else 1.02)
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    return save_figure(fig, path)


def _fixed_period_s(data: pd.DataFrame, x: str) -> float | None:
    """The one mission period of every row, unless the period is what is swept."""
    if x == "simulation.period_s" or "period_s" not in data:
        return None
    periods = pd.to_numeric(data["period_s"], errors="coerce").dropna().unique()
    return float(periods[0]) if len(periods) == 1 else None


def _lifetime_scale(ax: Axes, values: pd.Series) -> None:
    """Log scale where lifetimes span a decade or more, with plain numbers at 1, 2, 5 x 10^n;
    linear below that (a log axis over less than a decade may show one tick label)."""
    positive = values[values > 0]
    if positive.empty or positive.max() < 10 * positive.min():
        ax.set_ylim(bottom=0)
        return
    ax.set_yscale("log")
    ax.yaxis.set_major_locator(LogLocator(subs=(1.0, 2.0, 5.0)))
    ax.yaxis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:g}"))
    ax.yaxis.set_minor_formatter(NullFormatter())


def plot_front(data: pd.DataFrame, path: Path, title: str | None = None) -> Path:
    """The SN-versus-UAV energy trade-off: theta (J) against the UAV's propulsion energy
    per mission (kJ). The optimised designs as a line per series (sorted by UAV energy),
    the straight and static schemes as markers, the lower bound dashed.

    Columns: scheme, feasible, theta_j, uav_energy_j, lower_bound_j, optionally series.
    """
    data = data.assign(_series=_series(data))
    data = data[data["feasible"].astype(bool)].astype({"theta_j": float, "uav_energy_j": float})
    fig = new_figure((9.0, 4.6))
    ax = fig.add_subplot()
    colors = [f"C{i}" for i in range(10)]
    for i, (series, g) in enumerate(data.groupby("_series", sort=False)):
        suffix = f", {series}" if series else ""
        color = colors[i % len(colors)] if series else "tab:red"
        opt = g[g["scheme"] == "optimized"].sort_values("uav_energy_j")
        ax.plot(opt["uav_energy_j"] * 1e-3, opt["theta_j"], "-x", color=color, lw=1.3,
                label=f"optimized (budgeted){suffix}")  # fmt: skip
        for scheme, marker in (("straight", "o"), ("static", "s")):
            b = g[g["scheme"] == scheme]
            if not b.empty:
                ax.plot(b["uav_energy_j"].mean() * 1e-3, b["theta_j"].mean(), marker, ms=8,
                        mfc="none", mew=1.6, color=color, label=f"{scheme}{suffix}")  # fmt: skip
        ax.axhline(g["lower_bound_j"].mean(), ls="--", color=color, alpha=0.6, lw=1.0,
                   label=f"lower bound{suffix}")  # fmt: skip
    ax.set(xlabel="UAV propulsion energy per mission (kJ)",
           ylabel="min-max SN energy θ (J)", title=title or "")  # fmt: skip
    ax.set_ylim(bottom=0)
    ax.grid(alpha=0.3)
    _legend_beside(ax)
    fig.tight_layout()
    return save_figure(fig, path)
