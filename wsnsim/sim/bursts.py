"""A Plan laid out in time: the fading blocks of each slot, grouped into bursts.

Inside slot m the nodes with blocks take consecutive blocks from the slot's
start, the node whose burst began earlier first (ties by node index): a node
ending its burst hands over to the one starting, so handovers leave no gaps.
A *burst* is a maximal run of consecutive slots in which a node has blocks; the
node is woken ``wakeup_s`` before its first block, stays awake (IDLE between
its own blocks) and sleeps after its last. Times are seconds from the start of
the mission's slot 0; built once per plan, reused by every mission. Several UAVs each
have their own channel and block grid; a node's radio serves one link at a time, so
its blocks of a slot to two UAVs take distinct positions (`colour_slot`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from wsnsim.channel import path_gain
from wsnsim.plan import Plan
from wsnsim.sim.link import outage_threshold
from wsnsim.sim.radio_states import IDLE, TX, WAKEUP, RadioProfile
from wsnsim.sim.world import Link

__all__ = ["Burst", "block_offsets", "bursts", "colour_slot"]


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
    uav: int = 0  # the UAV that wakes the node (its first block's)
    sleep_uav: int = 0  # the UAV that puts it to sleep (its last block's)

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


def colour_slot(blocks: np.ndarray, per_slot: int) -> np.ndarray:
    """Block positions of one slot served by several UAVs, (K, U, L) bool: True where node k
    sends to UAV u in position l; no node and no UAV in two links at once.

    A node's blocks to UAV u are the edges (k, u) of a bipartite multigraph of degree at
    most L (`blocks` (K, U) int: no UAV hears, no node sends, more than L blocks a slot),
    and positions are colours: König's edge colouring, each edge the first colour free at
    both ends, else an alternating path of two colours flipped to free one.
    """
    k_n, u_n = blocks.shape
    at_node = np.full((k_n, per_slot), -1)  # the UAV node k sends to in each position
    at_uav = np.full((u_n, per_slot), -1)  # the node UAV u hears in each position
    for k, u in zip(*np.nonzero(blocks), strict=True):
        for _ in range(blocks[k, u]):
            a = int(np.argmax(at_node[k] < 0))  # free at k
            b = int(np.argmax(at_uav[u] < 0))  # free at u
            if at_uav[u, a] >= 0 and at_node[k, b] < 0:
                a = b
            elif at_uav[u, a] >= 0:  # flip the a/b path from u: then a is free at u too
                path, vertex, on_uav, c = [], u, True, a
                while (nxt := (at_uav[vertex, c] if on_uav else at_node[vertex, c])) >= 0:
                    path.append((nxt, vertex, c) if on_uav else (vertex, nxt, c))
                    vertex, on_uav, c = nxt, not on_uav, b if c == a else a
                for kk, uu, cc in path:
                    at_node[kk, cc] = at_uav[uu, cc] = -1
                for kk, uu, cc in path:
                    at_node[kk, a + b - cc], at_uav[uu, a + b - cc] = uu, kk
            at_node[k, a], at_uav[u, a] = u, k
    return at_node[:, None, :] == np.arange(u_n)[None, :, None]


def _positions(blocks: np.ndarray, per_slot: int) -> tuple[list[np.ndarray], list[np.ndarray]]:
    """Every block of a mission: (global position m L + l, UAV) per node, (K lists of (n,)
    arrays). In a slot where each node sends to one UAV, each UAV's nodes follow the
    single-UAV rule (`block_offsets`); where a node sends to several, `colour_slot`."""
    k_n, u_n, _ = blocks.shape
    offsets = np.stack([block_offsets(blocks[:, u]) for u in range(u_n)], axis=1)
    split = ((blocks > 0).sum(axis=1) > 1).any(axis=0)  # (M,) slots with a node on two UAVs
    coloured = {int(m): colour_slot(blocks[:, :, m], per_slot) for m in np.flatnonzero(split)}
    out_pos, out_uav = [], []
    lanes = np.arange(per_slot)
    for k in range(k_n):
        pos, uav = [], []
        for m in map(int, np.flatnonzero(blocks[k].sum(axis=0))):
            if m in coloured:
                by, lane = np.nonzero(coloured[m][k])
                order = np.argsort(lane, kind="stable")
                pos.append(m * per_slot + lanes[lane[order]])
                uav.append(by[order])
                continue
            u = int(np.argmax(blocks[k, :, m]))
            first = m * per_slot + offsets[k, u, m]
            pos.append(np.arange(first, first + blocks[k, u, m]))
            uav.append(np.full(blocks[k, u, m], u))
        out_pos.append(np.concatenate(pos) if pos else np.zeros(0, int))
        out_uav.append(np.concatenate(uav) if uav else np.zeros(0, int))
    return out_pos, out_uav


def bursts(plan: Plan, link: Link, radio: RadioProfile) -> list[Burst]:
    """All bursts of a mission, ordered by wake-up time (then node); with several UAVs a
    burst may hold blocks to several, and the UAV of its first block wakes it."""
    blocks = np.asarray(plan.blocks_by_uav, int)  # (K, U, M)
    n_nodes = blocks.shape[0]
    per_slot = link.blocks_per_slot
    tau = link.slot_s / per_slot
    gain = path_gain(
        plan.trajectories_m[None],
        link.nodes_m[:, None, None, :],
        link.altitude_m,
        link.ref_gain,
        link.exponent,
    )  # (K, U, M)
    rates = plan.rates_by_uav
    threshold = outage_threshold(
        rates, gain, link.tx_power_w[:, None, None], link.noise_w, link.snr_gap
    )
    bits = link.bandwidth_hz * tau * rates
    positions, owners = _positions(blocks, per_slot)

    out = []
    for k in range(n_nodes):
        pos, owner = positions[k], owners[k]
        slot = pos // per_slot
        # a burst: a maximal run of consecutive slots in which the node has blocks
        breaks = np.flatnonzero(np.diff(slot) > 1) + 1
        done = 0
        for index in np.split(np.arange(len(pos)), breaks) if len(pos) else []:
            block_index, u, m = pos[index], owner[index], slot[index]
            cut = np.flatnonzero(np.diff(block_index) > 1)  # contiguous blocks: one TX segment
            tx = (
                np.r_[block_index[cut] + 1, block_index[-1] + 1]
                - np.r_[block_index[0], block_index[cut + 1]]
            )
            gap = block_index[cut + 1] - block_index[cut] - 1
            state = np.full(2 * len(tx) - 1, IDLE)
            state[::2] = TX
            duration = np.empty(len(state))
            duration[::2], duration[1::2] = tx * tau, gap * tau
            if radio.wakeup_s > 0:
                state, duration = np.r_[WAKEUP, state], np.r_[radio.wakeup_s, duration]
            t0 = block_index[0] * tau
            out.append(
                Burst(
                    node=k,
                    first_block=done,
                    wake_s=t0 - radio.wakeup_s,
                    end_s=(block_index[-1] + 1) * tau,
                    block_end_s=(block_index + 1) * tau - (t0 - radio.wakeup_s),
                    block_bits=bits[k, u, m],
                    threshold=threshold[k, u, m],
                    state=state,
                    duration_s=duration,
                    uav=int(u[0]),
                    sleep_uav=int(u[-1]),
                )
            )
            done += len(index)
    return sorted(out, key=lambda burst: (burst.wake_s, burst.node))
