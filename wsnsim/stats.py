"""Statistics over replicates: mean, standard deviation and a Student-t confidence interval.

A sweep with `replicates: N` runs each cell N times with spawned seeds (other layouts,
other fading draws). Its statistics table has one row per cell's parameters and scheme:
`n` replicates, `n_feasible` of them feasible, and per metric `<metric>_mean`, `_std`,
`_ci_low`, `_ci_high`, computed over the feasible replicates only (an infeasible design
has no energy or lifetime), so `n_feasible < n` says the mean leaves replicates out.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import pandas as pd

__all__ = ["CONFIDENCE", "STAT_SUFFIXES", "mean_interval", "replicate_statistics"]

CONFIDENCE = 0.95
STAT_SUFFIXES = ("mean", "std", "ci_low", "ci_high")

# sweep columns that identify a replicate rather than measure it
_IDS = {"cell", "cell_id", "replicate", "seed"}


def mean_interval(
    values: Sequence[float] | np.ndarray, confidence: float = CONFIDENCE
) -> tuple[float, float, float, float]:
    """(mean, sample std, low, high) of the finite `values`, the interval Student t's:
    mean -/+ t_{(1+c)/2, n-1} s / sqrt(n). With one value std and the interval are NaN."""
    from scipy.stats import t

    x = np.asarray(values, dtype=float)
    x = x[np.isfinite(x)]
    n = len(x)
    if n == 0:
        return (np.nan,) * 4
    mean = float(x.mean())
    if n == 1:
        return mean, np.nan, np.nan, np.nan
    std = float(x.std(ddof=1))
    half = float(t.ppf(0.5 + confidence / 2, n - 1)) * std / np.sqrt(n)
    return mean, std, mean - half, mean + half


def _metrics(table: pd.DataFrame, params: Sequence[str], skip: Sequence[str]) -> list[str]:
    """Numeric, non-boolean columns that are neither parameters, ids nor `skip`."""
    out = []
    for c in table.columns:
        if c in params or c in _IDS or c in skip or c == "scheme":
            continue
        col = table[c]
        if pd.api.types.is_numeric_dtype(col) and not pd.api.types.is_bool_dtype(col):
            out.append(c)
    return out


def replicate_statistics(
    table: pd.DataFrame,
    params: Sequence[str],
    metrics: Sequence[str] | None = None,
    skip: Sequence[str] = (),
    confidence: float = CONFIDENCE,
) -> pd.DataFrame:
    """One row per (`params`..., scheme): n, n_feasible and each metric's mean, std and
    interval over the feasible replicates (rows with `feasible` true).

    `metrics` defaults to every numeric column that is not a parameter, an id (cell,
    cell_id, replicate, seed) or in `skip` (wall times, say).
    """
    keys = [*params, "scheme"]
    metrics = list(metrics) if metrics is not None else _metrics(table, params, skip)
    rows = []
    for key, g in table.groupby(keys, sort=False, dropna=False):
        ok = g[g["feasible"].astype(bool)] if "feasible" in g else g
        row: dict[str, object] = dict(zip(keys, key, strict=True))
        row |= {"n": len(g), "n_feasible": len(ok)}
        for m in metrics:
            values = pd.to_numeric(ok[m], errors="coerce").astype("float64")  # NA -> NaN
            stats = mean_interval(values.to_numpy(), confidence)
            row |= {f"{m}_{s}": v for s, v in zip(STAT_SUFFIXES, stats, strict=True)}
        rows.append(row)
    columns = [*keys, "n", "n_feasible", *(f"{m}_{s}" for m in metrics for s in STAT_SUFFIXES)]
    return pd.DataFrame(rows, columns=columns).astype({"n": "int64", "n_feasible": "int64"})
