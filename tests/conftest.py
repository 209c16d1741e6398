"""Shared fixtures: configs built from the shipped paper config."""

from __future__ import annotations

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
