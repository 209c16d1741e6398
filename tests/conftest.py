"""Shared fixtures: configs built from the shipped paper config."""

from __future__ import annotations

import math
import tempfile
from pathlib import Path

import pytest
import yaml
from hypothesis import settings

from wsnsim.config import Config, apply_overrides, read_yaml, validate

# Property tests draw the same examples on every run (CI and here alike): a red CI then
# means a change broke something, never an unlucky draw. `--hypothesis-profile=explore`
# draws afresh, for hunting new failures.
settings.register_profile("ci", derandomize=True)
settings.register_profile("explore", derandomize=False)
settings.load_profile("ci")

ROOT = Path(__file__).resolve().parents[1]
PAPER = ROOT / "configs" / "paper.yaml"

# configs/paper.yaml without the sections only the simulator reads (its main job sets a
# realistic radio, a small battery and runs to all nodes dead): the paper's scenario with
# the simulator's defaults (paper radio, default battery, one mission), which the simulator
# tests are written against. Written once per test session, so it never drifts.
SIMULATOR_SECTIONS = ("radio", "battery", "traffic", "simulation")
_TMP = tempfile.TemporaryDirectory(prefix="wsnsim-tests-")
PAPER_DEFAULTS = Path(_TMP.name) / "paper_defaults.yaml"
PAPER_DEFAULTS.write_text(
    yaml.safe_dump(
        {k: v for k, v in read_yaml(PAPER).items() if k not in SIMULATOR_SECTIONS},
        sort_keys=False,
    )
)


def paper_config(**overrides: object) -> Config:
    """The paper config with dotted-key overrides, e.g. paper_config(**{"mission.duration_s": 50})."""
    return validate(apply_overrides(read_yaml(PAPER), overrides.items()))


@pytest.fixture
def paper() -> Config:
    return paper_config()


# an affine radio with every state drawing power (the former `realistic` numbers, as custom)
AFFINE_RADIO = [
    "radio.profile=custom",
    "radio.pa_efficiency=0.425",
    "radio.tx_circuit_power_w=0.0884",
    "radio.idle_power_w=0.00462",
    "radio.sleep_power_w=5.7e-6",
    "radio.wakeup_receiver_power_w=5.71e-6",
    "radio.wakeup_s=0.000194",
    "radio.wakeup_power_w=0.062",
]


def zeng_rotary_w(v: float) -> float:
    """Rotary-wing propulsion power P(V), W, at speed v (m/s): Zeng, Xu, Zhang (IEEE TWC
    2019) eq. (12) written out again with Table I's values, independent of wsnsim.energy."""
    p0 = 0.012 / 8 * 1.225 * 0.05 * 0.503 * 300**3 * 0.4**3
    pi = 1.1 * 20**1.5 / math.sqrt(2 * 1.225 * 0.503)
    return (
        p0 * (1 + 3 * v**2 / 120**2)
        + pi * math.sqrt(math.sqrt(1 + v**4 / (4 * 4.03**4)) - v**2 / (2 * 4.03**2))
        + 0.5 * 0.6 * 1.225 * 0.05 * 0.503 * v**3
    )
