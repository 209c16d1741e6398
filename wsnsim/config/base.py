"""What every config section shares: the error type, the resource limits and the frozen base
model that checks every numeric field."""

from __future__ import annotations

import os
from collections.abc import Iterable
from pathlib import Path
from typing import Annotated, Any, Literal, get_args, get_origin

from pydantic import BaseModel, ConfigDict, Discriminator, Field, model_validator
from pydantic_core import PydanticCustomError


class ConfigError(ValueError):
    """A bad config value or key; the message is one line naming the key."""


# --------------------------------------------------------------------------- limits
# Checked at validation, before anything is allocated; each error names the key and the limit.
MAX_MAGNITUDE = 1.0e15  # |value| of any float key (1e308 overflows squares and sums)
MAX_DB = 400.0  # |value| of any *_db / *_dbm key
# sensors: the arrays a design needs are bounded by memory (`design_bytes`); this bounds the
# config's per-node lists and the starts' work per node pair (nearest-neighbour tours)
MAX_NODES = 10_000
MAX_UAVS = 16  # (P2) of U UAVs has K U M columns, the joint trajectory step U M points
MAX_SLOTS = 100_000  # mission.duration_s / mission.slot_s
MAX_BLOCKS_PER_SLOT = 100_000
MAX_SLOT_BLOCKS = 10_000_000  # M L: fading draws per mission
MAX_PERIOD_SLOTS = 1.0e9  # simulation.period_s / mission.slot_s (timing resolution)
MAX_NODE_MISSIONS = 5_000_000  # K x missions: rows of the rounds table
MAX_SWEEP_CELLS = 100_000  # axes combinations x replicates
MAX_AXIS_VALUES = 10_000  # values of one sweep axis (list or Range num)
MAX_ITERATIONS = 1_000_000  # planner iteration caps
MIN_DATA_BITS = 1.0  # sensors.data_bits: a bit
MIN_TX_POWER_W = 1.0e-9  # sensors.tx_power_w: -60 dBm, below any radio's lowest output level
# packets generated in one mission by all nodes when their delays are tracked: each has an
# end and a generation time, drawn, sorted and queued (measured 43-59 B each at the peak), so
# about 0.6 GB, like the M L fading draws of MAX_SLOT_BLOCKS
MAX_MISSION_PACKETS = 10_000_000
MAX_POISSON_MEAN = 1.0e18  # packets per node and mission: numpy's Poisson sampler (9.2e18)
# an SNR (in the rate (4), from directly above) below this is refused: far under what any
# receiver decodes (GPS tracks at about -30 dB in its band); log2(1 + SNR) would lose its
# digits to rounding
MIN_SNR_DB = -100.0

# Peak memory of a whole `wsnsim plan` (the paper's three schemes designed and written):
# bytes = BASE + PER_NODE_SLOT K M + PER_NODE K + PER_SLOT M. The peak RSS (getrusage) of
# `benchmarks/bench_scale.py` at K = 10 to 2000, M = 1000 to 8000 (ten sizes, 160 to 1529
# MiB; the interpreter and libraries alone about 140 MiB) has the least-squares fit 102 MB +
# 67 B K M + 442 kB K + 7 kB M; these constants lie above it, 1.1 to 1.5 times every peak
# measured (the feasibility phase and longer Algorithm 2 runs need more than the tour).
DESIGN_BYTES_BASE = 170e6
DESIGN_BYTES_PER_NODE_SLOT = 100.0
DESIGN_BYTES_PER_NODE = 450e3
DESIGN_BYTES_PER_SLOT = 10e3


def design_bytes(nodes: int, slots: int) -> float:
    """The memory that planning `nodes` SNs over `slots` slots needs at its peak, bytes."""
    return (
        DESIGN_BYTES_BASE
        + DESIGN_BYTES_PER_NODE_SLOT * nodes * slots
        + DESIGN_BYTES_PER_NODE * nodes
        + DESIGN_BYTES_PER_SLOT * slots
    )


def memory_bytes() -> float:
    """The memory this process may use at most, bytes: the machine's physical memory, or its
    cgroup's limit if lower (a container). Not the memory free now: that moves with other
    processes, and a config valid on a machine must stay valid there."""
    have = float(os.sysconf("SC_PHYS_PAGES") * os.sysconf("SC_PAGE_SIZE"))
    for limit in ("/sys/fs/cgroup/memory.max", "/sys/fs/cgroup/memory/memory.limit_in_bytes"):
        try:
            have = min(have, float(Path(limit).read_text().split()[0]))
        except (OSError, ValueError, IndexError):
            pass  # no such controller, or "max": no limit
    return have


def _numeric(annotation: Any) -> bool:
    """Whether a field annotation takes numbers (float or int, possibly in a tuple or union)."""
    if annotation is bool:
        return False
    if annotation in (float, int):
        return True
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return False
    if get_origin(annotation) is Literal:
        return False
    return any(_numeric(a) for a in get_args(annotation) if a is not Ellipsis and a is not Any)


def _has_bool(value: Any) -> bool:
    if isinstance(value, bool):
        return True
    return isinstance(value, list | tuple) and any(_has_bool(v) for v in value)


def _floats(value: Any) -> Iterable[float]:
    if isinstance(value, float):
        yield value
    elif isinstance(value, tuple):
        for v in value:
            yield from _floats(v)


class _Frozen(BaseModel):
    """Base of every config section: frozen, unknown keys rejected, and for every numeric
    field (also those added later): no NaN or infinity, no booleans, magnitude bounded,
    and no YAML `!!set` anywhere (a set has no order, and its order would follow hashing)."""

    # defer_build: a section's validator is built when first used (most are only ever
    # validated inside Config), not at import: a config error answers faster
    model_config = ConfigDict(frozen=True, extra="forbid", allow_inf_nan=False, defer_build=True)

    @model_validator(mode="before")
    @classmethod
    def _no_booleans(cls, data: Any) -> Any:
        if isinstance(data, dict):
            for name, field in cls.model_fields.items():
                value = data.get(name)
                if isinstance(value, set | frozenset):
                    raise PydanticCustomError(
                        "set_value",
                        "must be a list, not a set: a set has no order (got !!set {got})",
                        {"key": name, "got": "{" + ", ".join(sorted(map(str, value)))[:40] + "}"},
                    )
                if name in data and _numeric(field.annotation) and _has_bool(data[name]):
                    raise PydanticCustomError(
                        "bool_number",
                        "must be a number, not a boolean (got {got})",
                        {"key": name, "got": repr(data[name])[:40]},
                    )
        return data

    @model_validator(mode="after")
    def _bounded(self) -> Any:
        for name in type(self).model_fields:
            limit = MAX_DB if name.endswith(("_db", "_dbm")) else MAX_MAGNITUDE
            for x in _floats(getattr(self, name)):
                if abs(x) > limit:
                    raise PydanticCustomError(
                        "too_large",
                        "must be at most {limit} in magnitude (got {got})",
                        {"key": name, "limit": f"{limit:g}", "got": f"{x:g}"},
                    )
        return self


Point = tuple[float, float]
PerNode = float | tuple[float, ...]
NonNegative = Annotated[float, Field(ge=0, allow_inf_nan=False)]
Positive = Annotated[float, Field(gt=0, allow_inf_nan=False)]


def _tag(key: str, choices: tuple[str, ...]) -> Any:
    """Discriminator on `key`, which defaults to the first choice when left out."""

    def tag(v: Any) -> str:
        return v.get(key, choices[0]) if isinstance(v, dict) else getattr(v, key, choices[0])

    return Discriminator(
        tag,
        custom_error_type="invalid_tag",
        custom_error_message=f"{key} must be one of {', '.join(choices)}",
    )
