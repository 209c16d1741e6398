"""The trajectories figure of several UAVs: one panel per scheme, one colour per UAV.

Each node is drawn in the colour of the UAV that collects most of its data, and where the
separation binds (two UAVs within 1 % of `uav.min_separation_m` of each other, flying
linearly between slot points) a dotted segment joins them, labelled with the distance.
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from matplotlib.axes import Axes

from wsnsim.plan import Plan
from wsnsim.plots import _direction_arrows, new_figure, node_label, save_figure

__all__ = ["plot_fleet"]

_COLOURS = ("tab:blue", "tab:orange", "tab:green", "tab:red", "tab:purple", "tab:brown",
            "tab:pink", "tab:olive", "tab:cyan", "tab:gray")  # fmt: skip


def _colour(u: int) -> str:
    return _COLOURS[u % len(_COLOURS)]


def _binding(q: np.ndarray, d_min: float) -> list[tuple[np.ndarray, np.ndarray, float]]:
    """For each pair of UAVs that comes within 1 % of d_min (m): their positions at the
    closest instant (linear flight between slot points) and the distance, m."""
    out = []
    for u, v in itertools.combinations(range(len(q)), 2):
        a0, a1 = q[u, :-1] - q[v, :-1], q[u, 1:] - q[v, 1:]
        d = a1 - a0
        dd = np.sum(d * d, axis=1)
        with np.errstate(invalid="ignore", divide="ignore"):
            t = np.clip(np.where(dd > 0, -np.sum(a0 * d, axis=1) / dd, 0.0), 0.0, 1.0)
        gap = np.linalg.norm(a0 + t[:, None] * d, axis=1)
        i = int(np.argmin(gap))
        if gap[i] <= d_min * 1.01:
            pos = q[:, i] + t[i] * (q[:, i + 1] - q[:, i])
            out.append((pos[u], pos[v], float(gap[i])))
    return out


def _panel(ax: Axes, plan: Plan, label: str) -> None:
    """One scheme's UAV tracks, nodes coloured by the UAV that collects most of their data."""
    q = plan.trajectories_m
    cfg = plan.config
    nodes = cfg.sensor_positions_m()
    bits = (plan.blocks_by_uav * plan.rates_by_uav).sum(axis=2)  # (K, U), in blocks x bps/Hz
    collector = np.argmax(bits, axis=1)
    for u, xy in enumerate(q):
        c = _colour(u)
        if np.ptp(xy, axis=0).max() < 1e-9:  # a hovering collector
            ax.plot(xy[0, 0], xy[0, 1], "s", ms=8, color=c, label=f"UAV {u}")
        else:
            ax.plot(xy[:, 0], xy[:, 1], lw=1.5, color=c, label=f"UAV {u}")
            _direction_arrows(ax, xy, c)
        ax.plot(*xy[0], "o", color=c, mec="k", ms=6)
        ax.plot(*xy[-1], "D", color=c, mec="k", ms=5)
    for k, (x, y) in enumerate(nodes):
        ax.plot(x, y, "^", ms=9, color=_colour(int(collector[k])), mec="k")
        ax.annotate(node_label(k), (x, y), textcoords="offset points", xytext=(5, 5), fontsize=7)
    d_min = cfg.uav.min_separation_m
    for a, b, gap in _binding(q, d_min) if d_min > 0 else []:
        ax.plot([a[0], b[0]], [a[1], b[1]], "k:", lw=2)
        ax.annotate(f"{gap:.3g} m", tuple((a + b) / 2), textcoords="offset points",
                    xytext=(6, -10), fontsize=7)  # fmt: skip
    ax.set(xlabel="x (m)", ylabel="y (m)", title=f"{label}: theta {plan.theta_j:.4g} J")
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(alpha=0.3)


def plot_fleet(plans: Sequence[Plan], path: Path, labels: Sequence[str]) -> Path:
    """The feasible plans of several UAVs, one panel each (circles: starts, diamonds: ends,
    triangles: nodes in their main collector's colour, dotted: separation where it binds);
    infeasible schemes named in the title."""
    shown = [(p, name) for p, name in zip(plans, labels, strict=True) if p.feasible]
    failed = [name for p, name in zip(plans, labels, strict=True) if not p.feasible]
    cols = max(min(len(shown), 2), 1)
    rows = max(-(-len(shown) // cols), 1)
    fig = new_figure((5.2 * cols, 4.4 * rows + 0.4))
    cfg = plans[0].config
    title = f"{cfg.uav.count} UAVs, T = {cfg.mission.duration_s:g} s"
    if failed:
        title += f"; infeasible, not drawn: {', '.join(failed)}"
    fig.suptitle(title, fontsize=10)
    for i, (plan, name) in enumerate(shown):
        ax = fig.add_subplot(rows, cols, i + 1)
        _panel(ax, plan, name)
        if i == 0:
            ax.legend(fontsize=7, loc="best")
    fig.tight_layout()
    return save_figure(fig, path)
