"""The Plan: pure data joining the planner and the simulator.

A Plan is what the UAV is told to do for one scheme: where to be in each slot,
which SN to wake for how many fading blocks, and at which rate it transmits.
It also records how it was made (theta, convergence history, solve time) and
the config it was made for. It is frozen (arrays read-only) and saves to one
`.npz` file losslessly.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field, fields
from pathlib import Path

import numpy as np

from wsnsim.config import Config

__all__ = ["Plan", "load_plan", "save_plan"]

_ARRAYS = (
    "trajectory_m",
    "x",
    "blocks",
    "rate_bps_hz",
    "theta_history_j",
    "eta_history",
    "eta_outer",
)


@dataclass(frozen=True, eq=False)
class Plan:
    """One scheme's trajectory and wake-up schedule (K nodes, M slots, L blocks per slot)."""

    scheme: str
    config: Config
    feasible: bool
    reason: str  # why infeasible, or "" when feasible
    trajectory_m: np.ndarray  # (M, 2) UAV ground position q[m], m
    x: np.ndarray  # (K, M) relaxed schedule, share of slot m given to SN k
    blocks: np.ndarray  # (K, M) int, whole fading blocks N_k[m]
    rate_bps_hz: np.ndarray  # (K, M) designed rate R_k[m], bps/Hz
    theta_j: float  # relaxed min-max energy, J
    theta_block_j: float  # min-max energy of the block schedule, J
    lower_bound_j: float  # max_k P_k S_k / (B R_k(d=H)), J
    converged: bool = True
    outer_iterations: int = 0
    theta_history_j: np.ndarray = field(default_factory=lambda: np.zeros(0))  # per outer iteration
    eta_history: np.ndarray = field(default_factory=lambda: np.zeros(0))  # per inner iteration
    eta_outer: np.ndarray = field(default_factory=lambda: np.zeros(0, int))  # its outer index
    solve_s: float = 0.0  # wall time of the whole design, s
    solver_s: float = 0.0  # wall time inside the numerical solvers, s

    def __post_init__(self) -> None:
        for name in _ARRAYS:
            a = np.array(getattr(self, name))
            a.setflags(write=False)
            object.__setattr__(self, name, a)

    @property
    def n_nodes(self) -> int:
        return self.x.shape[0]

    @property
    def slots(self) -> int:
        return self.x.shape[1]

    @property
    def time_s(self) -> np.ndarray:
        """Start time of each slot, (M,), s."""
        return np.arange(self.slots) * self.config.mission.slot_s

    def node_energy_j(self) -> np.ndarray:
        """Radiated energy per SN of the block schedule, sum_m N_k[m] P_k delta_t / L, (K,), J."""
        m = self.config.mission
        power = self.config.per_node("tx_power_w")
        return power * self.blocks.sum(axis=1) * m.slot_s / m.blocks_per_slot

    def node_bits(self) -> np.ndarray:
        """Bits each SN sends in the block schedule if no block is in outage, (K,)."""
        m, b = self.config.mission, self.config.link.bandwidth_hz
        return (self.blocks * self.rate_bps_hz).sum(axis=1) * b * m.slot_s / m.blocks_per_slot

    def __repr__(self) -> str:
        """One line: scheme, feasibility, theta and sizes, not the arrays (print them by name)."""
        m = self.config.mission
        head = f"Plan({self.scheme!r}, "
        if self.feasible:
            body = (
                f"feasible, theta={self.theta_j:.6g} J (blocks {self.theta_block_j:.6g} J, "
                f"bound {self.lower_bound_j:.6g} J)"
            )
            if self.outer_iterations:
                body += f", {self.outer_iterations} outer it"
            if not self.converged:
                body += ", not converged"
        else:
            body = f"infeasible: {self.reason!r}"
        sizes = (
            f"K={self.n_nodes} nodes, M={self.slots} slots of {m.slot_s:g} s, L={m.blocks_per_slot}"
        )
        return f"{head}{body}, {sizes})"

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Plan):
            return NotImplemented
        return all(
            np.array_equal(getattr(self, f.name), getattr(other, f.name), equal_nan=True)
            if f.name in _ARRAYS
            else _same(getattr(self, f.name), getattr(other, f.name))
            for f in fields(self)
        )

    __hash__ = None  # type: ignore[assignment]


def _same(a: object, b: object) -> bool:
    return (a != a and b != b) or a == b  # NaN-aware equality of scalars


def save_plan(plan: Plan, path: str | Path) -> Path:
    """Write `plan` to `path` (.npz): arrays as is, scalars and config as JSON."""
    path = Path(path)
    meta = {
        f.name: getattr(plan, f.name) for f in fields(plan) if f.name not in (*_ARRAYS, "config")
    }
    meta["config"] = plan.config.model_dump(mode="json")
    arrays = {name: getattr(plan, name) for name in _ARRAYS}
    with path.open("wb") as fh:
        np.savez(fh, meta=np.array(json.dumps(meta, allow_nan=True)), **arrays)
    return path


def load_plan(path: str | Path) -> Plan:
    """Read a Plan written by `save_plan`."""
    with np.load(Path(path), allow_pickle=False) as data:
        meta = json.loads(str(data["meta"]))
        arrays = {name: data[name] for name in _ARRAYS}
    meta["config"] = Config.model_validate(meta["config"])
    return Plan(**meta, **arrays)
