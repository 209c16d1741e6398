"""Replicate statistics against hand calculations, scipy's t distribution and coverage."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import stats

from wsnsim.stats import mean_interval, replicate_statistics


def test_interval_of_one_to_five_by_hand() -> None:
    # mean 3, s = sqrt(2.5), t_{0.975, 4} = 2.776445 (printed tables), n = 5
    mean, std, low, high = mean_interval([1, 2, 3, 4, 5])
    half = 2.776445 * math.sqrt(2.5) / math.sqrt(5)
    assert mean == 3.0 and std == pytest.approx(math.sqrt(2.5))
    assert (low, high) == (pytest.approx(3 - half, abs=1e-6), pytest.approx(3 + half, abs=1e-6))


@settings(max_examples=50, deadline=None)
@given(
    st.lists(st.floats(-1e6, 1e6, allow_nan=False), min_size=2, max_size=30),
    st.sampled_from([0.8, 0.9, 0.95, 0.99]),
)
def test_interval_is_scipys_t_interval(values: list[float], confidence: float) -> None:
    x = np.asarray(values)
    mean, std, low, high = mean_interval(x, confidence)
    if std == 0:
        assert low == high == mean
        return
    want = stats.t.interval(confidence, len(x) - 1, loc=x.mean(), scale=stats.sem(x))
    assert (low, high) == (pytest.approx(want[0], rel=1e-9, abs=1e-9),
                           pytest.approx(want[1], rel=1e-9, abs=1e-9))  # fmt: skip


def test_interval_covers_the_true_mean_in_its_share_of_samples() -> None:
    rng = np.random.default_rng(5)
    covered = sum(
        low <= 10.0 <= high
        for low, high in (mean_interval(rng.normal(10.0, 3.0, 4))[2:] for _ in range(4000))
    )
    # 95 % of 4000, binomial standard deviation 13.8: within 4 of them
    assert abs(covered - 3800) < 4 * 13.8


def test_one_value_has_no_interval_and_none_is_nan() -> None:
    assert mean_interval([2.0])[0] == 2.0 and all(np.isnan(mean_interval([2.0])[1:]))
    assert all(np.isnan(mean_interval([])))


def test_statistics_over_feasible_replicates_only_say_how_many() -> None:
    table = pd.DataFrame(
        {
            "mission.duration_s": [60, 60, 60, 80, 80, 80],
            "scheme": ["straight"] * 6,
            "replicate": [0, 1, 2, 0, 1, 2],
            "seed": [1, 2, 3, 1, 2, 3],
            "feasible": [True, True, False, True, True, True],
            "theta_j": [1.0, 3.0, np.nan, 2.0, 4.0, 6.0],
            "solve_s": [0.1, 0.2, 0.3, 0.1, 0.1, 0.1],
        }
    )
    out = replicate_statistics(table, ["mission.duration_s"], skip=["solve_s"])
    assert list(out["n"]) == [3, 3] and list(out["n_feasible"]) == [2, 3]
    assert list(out["theta_j_mean"]) == [2.0, 4.0]
    assert "solve_s_mean" not in out and "seed_mean" not in out
    assert out.loc[1, "theta_j_ci_high"] == pytest.approx(4 + stats.t.ppf(0.975, 2) * 2 / 3**0.5)
