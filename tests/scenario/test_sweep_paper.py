"""Scenario regression: cells of the paper's Fig. 2(a) and 2(b) sweeps against golden tables.

Set WSNSIM_UPDATE_GOLDEN=1 to rewrite the golden tables from the current code.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from tests.conftest import ROOT
from wsnsim.config import load_config
from wsnsim.sweep import run_sweep
from wsnsim.testing import assert_frame_matches

GOLDEN = ROOT / "tests" / "scenarios"
COMPARED = ["theta_j", "theta_block_j", "lower_bound_j"]
RTOL = {"straight": 1e-6, "static": 1e-6, "optimized": 1e-3}  # LPs vs Algorithm 2 (SCA)


def sweep(name: str, out: Path, *overrides: str) -> pd.DataFrame:
    return run_sweep(load_config(ROOT / "configs" / f"paper_{name}.yaml", overrides), out)


@pytest.fixture(scope="module")
def fig2a(tmp_path_factory) -> pd.DataFrame:
    tmp = tmp_path_factory.mktemp("fig2a")
    baselines = sweep("fig2a", tmp / "b", "planner.schemes=[straight, static]",
                      "sweep.axes.sensors.data_bits=[1.0e6, 10.0e6, 20.0e6]")  # fmt: skip
    optimized = sweep("fig2a", tmp / "o", "planner.schemes=[optimized]",
                      "sweep.axes.sensors.data_bits=[10.0e6, 20.0e6]")  # fmt: skip
    return pd.concat([baselines, optimized], ignore_index=True)


@pytest.fixture(scope="module")
def fig2b(tmp_path_factory) -> pd.DataFrame:
    tmp = tmp_path_factory.mktemp("fig2b")
    eps = "sweep.axes.link.outage_target={start: 0.1, stop: 0.001, num: 3, log: true}"
    baselines = sweep("fig2b", tmp / "b", "planner.schemes=[straight, static]", eps)
    optimized = sweep("fig2b", tmp / "o", "planner.schemes=[optimized]",
                      "sweep.axes.link.outage_target=[1.0e-3]")  # fmt: skip
    return pd.concat([baselines, optimized], ignore_index=True)


def check_golden(table: pd.DataFrame, key: str, name: str) -> None:
    got = table[[key, "scheme", "feasible", *COMPARED]].sort_values(
        ["scheme", key], ignore_index=True
    )
    path = GOLDEN / f"{name}.csv"
    if os.environ.get("WSNSIM_UPDATE_GOLDEN"):
        got.to_csv(path, index=False)
    want = pd.read_csv(path)
    # rows by position (both sorted): the swept values, schemes and feasibility, then theta
    # and the bound per scheme with its tolerance
    cells = [key, "scheme", "feasible"]
    assert_frame_matches(got[cells], want[cells], "sweep", rtol=1e-12, atol=0.0, keys=())
    for scheme, rtol in RTOL.items():
        rows, golden = got[got["scheme"] == scheme], want[want["scheme"] == scheme]
        assert_frame_matches(rows, golden, "sweep", rtol=rtol, atol=0.0, keys=())


def theta(table: pd.DataFrame, key: str, value: float) -> dict[str, float]:
    rows = table[np.isclose(table[key], value)]
    return dict(zip(rows["scheme"], rows["theta_j"], strict=True))


def test_fig2a_golden(fig2a) -> None:
    check_golden(fig2a, "sensors.data_bits", "sweep_fig2a")


def test_fig2b_golden(fig2b) -> None:
    check_golden(fig2b, "link.outage_target", "sweep_fig2b")


def test_fig2a_ordering_magnitudes_and_linearity(fig2a) -> None:
    assert fig2a["feasible"].all()
    at10 = theta(fig2a, "sensors.data_bits", 10e6)
    assert at10["static"] == pytest.approx(1.12, rel=5e-3)
    assert at10["straight"] == pytest.approx(0.664, rel=5e-3)
    assert at10["optimized"] == pytest.approx(0.178, rel=5e-3)
    for s in (10e6, 20e6):
        row = fig2a[np.isclose(fig2a["sensors.data_bits"], s)]
        lb = row["lower_bound_j"].iloc[0]
        t = theta(fig2a, "sensors.data_bits", s)
        assert lb * (1 - 1e-6) <= t["optimized"] <= lb * 1.002  # on the lower bound
        assert t["optimized"] < t["straight"] < t["static"]
    for scheme in ("straight", "static"):  # the LP baselines grow linearly in S
        rows = fig2a[fig2a["scheme"] == scheme]
        per_bit = rows["theta_j"] / rows["sensors.data_bits"]
        np.testing.assert_allclose(per_bit, per_bit.iloc[0], rtol=1e-2)
    bound = fig2a["lower_bound_j"] / fig2a["sensors.data_bits"]
    np.testing.assert_allclose(bound, bound.iloc[0], rtol=1e-12)  # exactly linear


def test_fig2b_grows_as_eps_falls(fig2b) -> None:
    assert fig2b["feasible"].all()
    for scheme in ("straight", "static"):
        rows = fig2b[fig2b["scheme"] == scheme].sort_values("link.outage_target", ascending=False)
        assert np.all(np.diff(rows["theta_j"]) > 0)
    at3 = theta(fig2b, "link.outage_target", 1e-3)
    assert at3["optimized"] < at3["straight"] < at3["static"]
    assert at3["optimized"] > theta(fig2b, "link.outage_target", 1e-1)["straight"] / 3
