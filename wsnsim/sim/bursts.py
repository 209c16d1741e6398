"""A Plan laid out in time: the fading blocks of each slot, grouped into bursts.

Inside slot m the nodes with blocks take consecutive blocks from the slot's
start, the node whose burst began earlier first (ties by node index): a node
ending its burst hands over to the one starting, so handovers leave no gaps.
A *burst* is a maximal run of consecutive slots in which a node has blocks; the
node is woken ``wakeup_s`` before its first block, stays awake (IDLE between
its own blocks) and sleeps after its last. Times are seconds from the start of
the mission's slot 0; built once per plan, reused by every mission.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from wsnsim.channel import path_gain
from wsnsim.plan import Plan
from wsnsim.sim.link import outage_threshold
from wsnsim.sim.radio_states import IDLE, TX, WAKEUP, RadioProfile
from wsnsim.sim.world import Link

__all__ = ["Burst", "block_offsets", "bursts"]


@dataclass(frozen=True, eq=False)
class Burst:
    """One node's burst: its blocks and its radio states from wake-up to sleep."""

    node: int
    first_block: int  # index of its first block among the node's blocks of a mission
    wake_s: float  # the UAV's beacon: WAKEUP begins
    end_s: float  # the last block ends: back to SLEEP
    block_end_s: np.ndarray  # (n,) end of each block, s after wake_s
    block_bits: np.ndarray  # (n,) bits a block carries, B delta_t / L R_k[m]
    threshold: np.ndarray  # (n,) least |rho|^2 for which a block is not in outage
    state: np.ndarray  # (S,) radio state of each segment (radio.TX, IDLE, WAKEUP)
    duration_s: np.ndarray  # (S,) segment lengths, s

    @property
    def blocks(self) -> int:
        return len(self.block_end_s)


def block_offsets(blocks: np.ndarray) -> np.ndarray:
    """First block of each node inside each slot, (K, M) int, by the rule above."""
    m = blocks.shape[1]
    active = blocks > 0
    began = active & ~np.pad(active, ((0, 0), (1, 0)))[:, :-1]
    run_start = np.maximum.accumulate(np.where(began, np.arange(m), -1), axis=1)
    offsets = np.zeros_like(blocks)
    for slot in range(m):
        ks = np.flatnonzero(active[:, slot])
        order = ks[np.lexsort((ks, run_start[ks, slot]))]
        n = blocks[order, slot]
        offsets[order, slot] = np.cumsum(n) - n
    return offsets


def bursts(plan: Plan, link: Link, radio: RadioProfile) -> list[Burst]:
    """All bursts of a mission, ordered by wake-up time (then node)."""
    blocks = np.asarray(plan.blocks, int)
    n_nodes, n_slots = blocks.shape
    per_slot = link.blocks_per_slot
    tau = link.slot_s / per_slot
    gain = path_gain(
        plan.trajectory_m[None, :, :],
        link.nodes_m[:, None, :],
        link.altitude_m,
        link.ref_gain,
        link.exponent,
    )
    threshold = outage_threshold(
        plan.rate_bps_hz, gain, link.tx_power_w[:, None], link.noise_w, link.snr_gap
    )
    bits = link.bandwidth_hz * tau * plan.rate_bps_hz
    first = np.arange(n_slots) * per_slot + block_offsets(blocks)  # global index of the first block

    out = []
    for k in range(n_nodes):
        active = blocks[k] > 0
        edges = np.flatnonzero(np.diff(np.r_[0, active.astype(int), 0]))
        done = 0
        for a, b in zip(edges[::2], edges[1::2], strict=True):
            n = blocks[k, a:b]
            start, stop = first[k, a:b], first[k, a:b] + n  # block-grid indices of each TX piece
            gap = start[1:] - stop[:-1]
            cut = np.flatnonzero(gap > 0)  # contiguous pieces merge into one TX segment
            tx = np.r_[stop[cut], stop[-1]] - np.r_[start[0], start[cut + 1]]
            state = np.full(2 * len(tx) - 1, IDLE)
            state[::2] = TX
            duration = np.empty(len(state))
            duration[::2], duration[1::2] = tx * tau, gap[cut] * tau
            if radio.wakeup_s > 0:
                state, duration = np.r_[WAKEUP, state], np.r_[radio.wakeup_s, duration]
            t0 = start[0] * tau
            block_index = np.concatenate(
                [np.arange(s, e) for s, e in zip(start, stop, strict=True)]
            )
            out.append(
                Burst(
                    node=k,
                    first_block=done,
                    wake_s=t0 - radio.wakeup_s,
                    end_s=stop[-1] * tau,
                    block_end_s=(block_index + 1) * tau - (t0 - radio.wakeup_s),
                    block_bits=np.repeat(bits[k, a:b], n),
                    threshold=np.repeat(threshold[k, a:b], n),
                    state=state,
                    duration_s=duration,
                )
            )
            done += int(n.sum())
    return sorted(out, key=lambda burst: (burst.wake_s, burst.node))
