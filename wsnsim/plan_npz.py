"""How a Plan's schedule arrays are laid out in its `.npz` file.

The schedule x_k[m] and the blocks N_k[m] are zero outside a few (node, slot) pairs, so a
plan file stores only their support (flat indices into the (K, M) arrays, where either is not
+0) and the values there, and the designed rate R_k[m] there too. Everywhere else the rate
is the rate (4) on the plan's trajectory, recomputed when the file is read: a planner's
rates are exactly that (`Scenario.rates`), so its plans read back bit for bit, and no block
is ever sent at a rate off the support. Plan files of the earlier layout (the three arrays
dense) are read too.
"""

from __future__ import annotations

from collections.abc import Callable, Collection, Mapping

import numpy as np

__all__ = ["DENSE", "SPARSE", "decode", "encode", "is_sparse"]

DENSE = ("x", "blocks", "rate_bps_hz")  # the arrays the layout stores sparsely
SPARSE = ("shape", "support", "x_support", "blocks_support", "rate_support")


def is_sparse(members: Collection[str]) -> bool:
    """Whether a plan file's member names (without `.npy`) are of the sparse layout."""
    return "support" in members


def encode(x: np.ndarray, blocks: np.ndarray, rate: np.ndarray) -> dict[str, np.ndarray]:
    """The members storing `x`, `blocks` and `rate` (one shape) on their support."""
    support = np.flatnonzero((x != 0) | np.signbit(x) | (blocks != 0))  # -0.0 kept as is
    return {
        "shape": np.array(x.shape, np.int64),
        "support": support,
        "x_support": x.ravel()[support],
        "blocks_support": blocks.ravel()[support],
        "rate_support": rate.ravel()[support],
    }


def decode(
    members: Mapping[str, np.ndarray],
    rates: Callable[[tuple[int, ...]], np.ndarray | None],
    max_bytes: int,
) -> dict[str, np.ndarray]:
    """`x`, `blocks` and `rate_bps_hz` from the members `encode` wrote; `rates(shape)` gives
    the rate (4) on the trajectory (None where it cannot). Raises ValueError naming what is
    wrong with a member, before allocating more than `max_bytes` for the three arrays."""
    shape, support = members["shape"], members["support"]
    if shape.dtype.kind not in "iu" or shape.ndim != 1 or (shape < 0).any():
        raise ValueError("shape is not a list of sizes")
    dims = tuple(int(n) for n in shape)
    size = int(np.prod(shape, dtype=object))
    if 3 * 8 * size > max_bytes:
        raise ValueError(f"shape {dims} expands to {3 * 8 * size:.3g} bytes")
    if support.dtype.kind not in "iu" or support.ndim != 1:
        raise ValueError("support is not a list of indices")
    steps = np.diff(support.astype(np.int64))
    if len(support) and (support[0] < 0 or support[-1] >= size or (steps <= 0).any()):
        raise ValueError(f"support is not increasing indices below {size}")
    for name in ("x_support", "blocks_support", "rate_support"):
        if members[name].shape != support.shape:
            raise ValueError(f"{name} has {members[name].shape} values for {len(support)} indices")
    rate = rates(dims)
    if rate is None or rate.shape != dims:
        raise ValueError("its rates cannot be recomputed: trajectory or shape not its config's")
    x = np.zeros(size, members["x_support"].dtype)
    blocks = np.zeros(size, members["blocks_support"].dtype)
    rate = rate.astype(members["rate_support"].dtype).ravel()  # a copy
    x[support], blocks[support] = members["x_support"], members["blocks_support"]
    rate[support] = members["rate_support"]
    return {"x": x.reshape(dims), "blocks": blocks.reshape(dims), "rate_bps_hz": rate.reshape(dims)}
