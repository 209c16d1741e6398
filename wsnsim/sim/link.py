"""Block-level link physics: which fading blocks are in outage, what a burst delivers.

Pure, vectorised functions. A fading block carries ``B delta_t / L R_k[m]`` bits
and gets through iff its instantaneous capacity reaches the planned rate
``R_k[m]``, i.e. iff its fading power ``|rho|^2`` reaches `outage_threshold`.
"""

from __future__ import annotations

import numpy as np

__all__ = ["block_flow", "deliver", "outage_threshold"]


def outage_threshold(
    rate_bps_hz: np.ndarray,
    gain: np.ndarray,
    tx_power_w: np.ndarray,
    noise_w: float,
    snr_gap: float,
) -> np.ndarray:
    """Least |rho|^2 with log2(1 + |rho|^2 beta P / (sigma^2 Gamma)) >= R (dimensionless).

    `gain` is the large-scale beta at the UAV's position; arrays broadcast.
    """
    return np.expm1(np.log(2.0) * rate_bps_hz) * noise_w * snr_gap / (tx_power_w * gain)


def deliver(
    success: np.ndarray, block_bits: np.ndarray, buffer_bits: float, arq: bool, blocks: int
) -> tuple[float, float]:
    """What the first `blocks` blocks of a burst send from a buffer of `buffer_bits`, in order.

    Returns (bits delivered, bits taken from the buffer). A block carries min(its
    capacity, what is left). With ARQ a block in outage takes nothing from the
    buffer (the bits go again in a later block); without ARQ its bits are lost.
    """
    success, block_bits = success[:blocks], block_bits[:blocks]
    if arq:
        delivered = min(float(np.dot(block_bits, success)), buffer_bits)
        return delivered, delivered
    total = float(block_bits.sum())
    if total <= buffer_bits:  # the buffer never runs dry
        return float(np.dot(block_bits, success)), total
    sent = np.diff(np.minimum(np.cumsum(block_bits), buffer_bits), prepend=0.0)
    return float(np.dot(sent, success)), buffer_bits


def block_flow(
    success: np.ndarray, block_bits: np.ndarray, buffer_bits: float, arq: bool
) -> tuple[np.ndarray, np.ndarray]:
    """Per block, in order: bits taken from a buffer of `buffer_bits` and bits delivered.

    The rule of `deliver`, block by block: a block carries min(its capacity, what is
    left); in outage it takes nothing with ARQ, and loses what it takes without.
    """
    carried = block_bits * success if arq else block_bits
    removed = np.diff(np.minimum(np.cumsum(carried), buffer_bits), prepend=0.0)
    return removed, removed if arq else removed * success  # with ARQ the same array
