"""How a Plan's schedule arrays are laid out in its `.npz` file.

The schedule x_k[m] and the blocks N_k[m] are zero outside a few (node, slot) pairs, so a
plan file stores only their support (flat indices into the (K, M) arrays, where either is not
+0) and the values there. The designed rate R_k[m] is the rate (4) on the plan's trajectory: it is stored on the
support, and elsewhere only where it differs from the rate recomputed from the trajectory
(bit for bit), so a plan reads back exactly. Plan files of the earlier layout (the three
arrays dense) are read too.
"""

from __future__ import annotations

from collections.abc import Callable, Collection, Mapping

import numpy as np

__all__ = ["DENSE", "SPARSE", "decode", "encode", "is_sparse"]

DENSE = ("x", "blocks", "rate_bps_hz")  # the arrays the layout stores sparsely
SPARSE = ("shape", "support", "x_support", "blocks_support", "rate_index", "rate_values")


def is_sparse(members: Collection[str]) -> bool:
    """Whether a plan file's member names (without `.npy`) are of the sparse layout."""
    return "support" in members


def encode(
    x: np.ndarray, blocks: np.ndarray, rate: np.ndarray, expected_rate: np.ndarray | None
) -> dict[str, np.ndarray]:
    """The members storing `x`, `blocks` and `rate` (one shape); `expected_rate` (that shape,
    or None): the rates a reader recomputes, those equal to it off the support not stored."""
    support = np.flatnonzero((x != 0) | np.signbit(x) | (blocks != 0))  # -0.0 kept as is
    if expected_rate is None or expected_rate.shape != rate.shape:
        differ = np.ones(rate.size, bool)
    else:  # bit for bit: NaN != NaN is stored too
        differ = rate.ravel().view(np.uint64) != expected_rate.ravel().view(np.uint64)
    differ[support] = True
    rate_index = np.flatnonzero(differ)
    return {
        "shape": np.array(x.shape, np.int64),
        "support": support,
        "x_support": x.ravel()[support],
        "blocks_support": blocks.ravel()[support],
        "rate_index": rate_index,
        "rate_values": rate.ravel()[rate_index],
    }


def decode(
    members: Mapping[str, np.ndarray],
    expected_rate: Callable[[tuple[int, ...]], np.ndarray | None],
    max_bytes: int,
) -> dict[str, np.ndarray]:
    """`x`, `blocks` and `rate_bps_hz` from the members `encode` wrote; `expected_rate(shape)`
    gives the recomputed rates (None where they cannot be). Raises ValueError naming what is
    wrong with a member, before allocating more than `max_bytes` for the three arrays."""
    shape = members["shape"]
    if shape.dtype.kind not in "iu" or shape.ndim != 1 or (shape < 0).any():
        raise ValueError("shape is not a list of sizes")
    dims = tuple(int(n) for n in shape)
    size = int(np.prod(shape, dtype=object))
    if 3 * 8 * size > max_bytes:
        raise ValueError(f"shape {dims} expands to {3 * 8 * size:.3g} bytes")
    support, index = members["support"], members["rate_index"]
    for name, ix, values in (
        ("support", support, ("x_support", "blocks_support")),
        ("rate_index", index, ("rate_values",)),
    ):
        if ix.dtype.kind not in "iu" or ix.ndim != 1:
            raise ValueError(f"{name} is not a list of indices")
        if len(ix) and (ix[0] < 0 or ix[-1] >= size or (np.diff(ix.astype(np.int64)) <= 0).any()):
            raise ValueError(f"{name} is not increasing indices below {size}")
        for v in values:
            if members[v].shape != ix.shape:
                raise ValueError(f"{v} has {members[v].shape} values for {len(ix)} indices")
    x = np.zeros(size, members["x_support"].dtype)
    blocks = np.zeros(size, members["blocks_support"].dtype)
    x[support], blocks[support] = members["x_support"], members["blocks_support"]
    if len(index) == size:
        rate = np.empty(size, members["rate_values"].dtype)
    else:
        expected = expected_rate(dims)
        if expected is None or expected.shape != dims:
            raise ValueError("rate_index leaves out rates that cannot be recomputed")
        rate = expected.astype(members["rate_values"].dtype).ravel()
    rate[index] = members["rate_values"]
    return {"x": x.reshape(dims), "blocks": blocks.reshape(dims), "rate_bps_hz": rate.reshape(dims)}
