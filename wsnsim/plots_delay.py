"""Figure of the packet delay distribution per scheme (Agg canvas, outside pyplot)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from wsnsim.plots import SCHEME_STYLE, new_figure, save_figure

__all__ = ["plot_delay"]


def plot_delay(histograms: Mapping[str, Sequence[Any]], path: Path) -> Path:
    """Empirical CDF of the delay of every delivered packet, all nodes pooled, per scheme.

    `histograms`: scheme -> per-node `wsnsim.sim.delay.LogHistogram`. Delays in hours
    on a linear axis: with hourly collections the distribution spans about one period.
    """
    fig = new_figure((6.4, 4.0))
    ax = fig.add_subplot()
    drawn = False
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
        ax.step(edges[lo + 1 : hi + 1] / 3600.0, cdf, where="post", label=scheme, color=color)
        drawn = True
    ax.set_xlabel("delay, generation to delivery (h)")
    ax.set_ylabel("fraction of delivered packets")
    ax.set_ylim(0, 1.02)
    ax.grid(alpha=0.3)
    if drawn:
        ax.legend()
    else:
        ax.text(0.5, 0.5, "no packet delivered", ha="center", transform=ax.transAxes)
    return save_figure(fig, path)
