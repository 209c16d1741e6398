"""Realised outage over >= 1e5 fading blocks: design = reality, and design != reality."""

import numpy as np
import pytest
from scipy import stats

from wsnsim.channel import RicianFading
from wsnsim.config import load_config
from wsnsim.planning import plan_scheme
from wsnsim.scenario import build
from wsnsim.simulation import simulate

PAPER = "configs/paper.yaml"
MISSIONS = ["simulation.missions=25"]  # x 4736 blocks of the straight plan, 7345 of the static
RICIAN = "link.fading={model: rician, k_factor: 10}"
# Rayleigh's F^{-1}(0.01) costs 20 dB: only the straight flight carries 2 Mbit per node.
RAYLEIGH = ["link.fading={model: rayleigh}", "sensors.data_bits=2e6"]


def _summary(planned: list[str], simulated: list[str]):
    sc = build(load_config(PAPER, planned))
    plans = [plan_scheme(sc, s) for s in ("straight", "static")]
    summary = simulate(load_config(PAPER, planned + simulated + MISSIONS), plans).summary
    return summary[summary["feasible"]]


@pytest.mark.parametrize("planned", [[RICIAN], RAYLEIGH], ids=["rician", "rayleigh"])
def test_outage_matches_the_target_when_the_law_is_right(planned):
    summary = _summary(planned, [])
    assert len(summary)
    for _, row in summary.iterrows():
        n, eps = row["blocks_sent"], row["outage_target"]
        assert n >= 1e5
        lo, hi = stats.binom.interval(0.999, n, eps)
        assert lo / n <= row["outage_rate"] <= hi / n
        assert row["outage_meets_target"]
        assert row["fading_planned"] == row["fading_real"]


def test_a_wrong_law_breaks_the_target_and_the_summary_says_so():
    summary = _summary([RICIAN], ["simulation.fading={model: rayleigh}"])
    assert len(summary) == 2
    for _, row in summary.iterrows():
        assert row["fading_planned"] == "rician(k=10)" and row["fading_real"] == "rayleigh"
        assert row["outage_rate"] > 10 * row["outage_target"]
        assert not row["outage_meets_target"]
        assert row["delivery_ratio"] < 0.9
    # a block is in outage iff |rho|^2 < F_rician^{-1}(eps), which a Rayleigh channel does with
    # probability 1 - exp(-F_rician^{-1}(eps)): about 0.21 instead of 0.01
    expected = 1 - np.exp(-RicianFading(10.0).ppf(0.01))
    np.testing.assert_allclose(summary["outage_rate"], expected, rtol=0.02)
