"""Figure of the packet delay distribution per scheme (Agg canvas, outside pyplot)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from wsnsim.plots import SCHEME_STYLE, new_figure, save_figure

if TYPE_CHECKING:
    from matplotlib.figure import Figure

__all__ = ["delay_figure", "plot_delay"]


def plot_delay(
    histograms: Mapping[str, Sequence[Any]],
    path: Path,
    backlog_growth_bits: Mapping[str, float] | None = None,
) -> Path:
    """Write `delay_figure` to `path` (PNG)."""
    return save_figure(delay_figure(histograms, backlog_growth_bits), path)


def delay_figure(
    histograms: Mapping[str, Sequence[Any]],
    backlog_growth_bits: Mapping[str, float] | None = None,
) -> Figure:
    """Empirical CDF of the delay of every delivered packet, all nodes pooled, per scheme.

    `histograms`: scheme -> per-node `wsnsim.sim.delay.LogHistogram`. Delays in hours
    on a linear axis: with hourly collections the distribution spans about one period.
    `backlog_growth_bits`: scheme -> the fastest significant backlog growth per mission
    over its nodes, bit (0: every queue stable), shown in the legend. Where queues grow,
    delays grow with the run, so a scheme whose nodes live longer shows longer delays.
    """
    fig = new_figure((6.4, 4.0))
    ax = fig.add_subplot()
    drawn, growing = False, False
    for scheme, hists in histograms.items():
        hists = [h for h in hists if h is not None and h.count]
        if not hists:
            continue
        counts = np.sum([h.histogram() for h in hists], axis=0)
        edges = hists[0].edges_s()
        used = np.flatnonzero(counts)
        lo, hi = used[0], used[-1] + 1
        cdf = np.cumsum(counts[lo:hi]) / counts.sum()
        color = SCHEME_STYLE.get(scheme, {}).get("color")  # one colour per scheme everywhere
        label = scheme
        growth = (backlog_growth_bits or {}).get(scheme)
        if growth is not None:
            growing |= growth > 0
            label += f" (backlog +{growth / 1e3:.3g} kbit/mission)" if growth > 0 else " (stable)"
        ax.step(edges[lo + 1 : hi + 1] / 3600.0, cdf, where="post", label=label, color=color)
        drawn = True
    ax.set_xlabel("delay, generation to delivery (h)")
    ax.set_ylabel("fraction of delivered packets")
    ax.set_ylim(0, 1.02)
    ax.grid(alpha=0.3)
    if growing:
        ax.set_title(
            "where backlogs grow, delays grow over the run:\nlonger-lived schemes show longer delays",
            fontsize=9,
        )
    if drawn:
        ax.legend(fontsize=8, loc="lower right")
    else:
        ax.text(0.5, 0.5, "no packet delivered", ha="center", transform=ax.transAxes)
    return fig
