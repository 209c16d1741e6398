"""A plan laid out in time: blocks, bursts and radio segments."""

import numpy as np
import pytest

from wsnsim.config import load_config
from wsnsim.planning import plan_scheme
from wsnsim.scenario import build
from wsnsim.sim.bursts import block_offsets, bursts
from wsnsim.sim.radio_states import IDLE, TX, WAKEUP
from wsnsim.sim.uav import Uav
from wsnsim.simulation import build_world


def test_offsets_hand_over_from_the_earlier_burst():
    blocks = np.array([[0, 60, 30], [100, 40, 0], [0, 0, 70]])
    off = block_offsets(blocks)
    assert off[1, 0] == 0
    assert (off[1, 1], off[0, 1]) == (0, 40)  # node 1's burst began first
    assert (off[0, 2], off[2, 2]) == (0, 30)


@pytest.fixture(scope="module", params=["straight", "static"])
def laid_out(request):
    # a datasheet radio (wake-up 2 ms) at a power it has, 18.5 dBm
    config = load_config(
        "configs/paper.yaml", ["radio.profile=esp8266", "sensors.tx_power_w=0.0708"]
    )
    sc = build(config)
    plan = plan_scheme(sc, request.param)
    world = build_world(config)
    return plan, sc, world.radio, bursts(plan, world.link, world.radio)


def test_bursts_cover_the_schedule(laid_out):
    plan, sc, radio, bs = laid_out
    tau = sc.slot_s / sc.blocks_per_slot
    for k in range(sc.n_nodes):
        mine = [b for b in bs if b.node == k]
        assert sum(b.blocks for b in mine) == plan.blocks[k].sum()
        assert [b.first_block for b in mine] == list(np.cumsum([0] + [b.blocks for b in mine])[:-1])
        for b in mine:
            tx = b.duration_s[b.state == TX].sum()
            assert tx == pytest.approx(b.blocks * tau)
            assert b.duration_s.sum() == pytest.approx(b.end_s - b.wake_s)
            assert b.state[0] == WAKEUP and b.duration_s[0] == radio.wakeup_s
            assert set(b.state[1:]) <= {TX, IDLE}
            assert b.block_end_s[-1] == pytest.approx(b.end_s - b.wake_s)


def test_no_two_nodes_transmit_at_once(laid_out):
    _, sc, _, bs = laid_out
    ends = np.concatenate([b.wake_s + b.block_end_s for b in bs])
    assert len(np.unique(np.round(ends / (sc.slot_s / sc.blocks_per_slot)))) == len(ends)


def test_uav_commands_wake_and_sleep_every_burst(laid_out):
    _, _, _, bs = laid_out
    cmds = Uav.for_bursts(bs).commands
    times = [t for t, _ in cmds]
    assert times == sorted(times)
    flat = [c for _, group in cmds for c in group]
    assert sum(burst >= 0 for _, burst in flat) == len(bs) == sum(burst < 0 for _, burst in flat)
