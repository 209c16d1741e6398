"""The Plan: pure data joining the planner and the simulator.

A Plan is what the UAV is told to do for one scheme: where to be in each slot,
which SN to wake for how many fading blocks, and at which rate it transmits.
It also records how it was made (theta, convergence history, solve time) and
the config it was made for. It is frozen (arrays read-only) and saves to one
`.npz` file losslessly.

Several UAVs (U > 1) add four arrays with a UAV axis, (U, M, 2) and (K, U, M), and the
one-UAV fields become what every node sees: `trajectory_m` UAV 0's path, `x` and
`blocks` each node's share and blocks of each slot summed over the UAVs (what it
spends), `rate_bps_hz` its rate to the UAV it sends most blocks to (`serving_uav`). So
the one-UAV code (energies, tables, the schedule figure) reads a plan of several UAVs
unchanged, and a one-UAV plan is exactly the one-UAV fields: its file and tables are
those of a release without several UAVs, which also loads. The UAV-axis views
(`trajectories_m`, `x_by_uav`, ...) are the same for every U. Why not a serving UAV
per slot and node instead: a node may split a slot between two UAVs.
"""

from __future__ import annotations

import json
import math
import zipfile
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any, get_args

import numpy as np

from wsnsim import plan_npz
from wsnsim.config import Config, ConfigError, Scheme, validate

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
# the arrays of several UAVs: saved (and required on loading) only when not empty
_UAV_ARRAYS = ("uav_trajectory_m", "uav_x", "uav_blocks", "uav_rate_bps_hz")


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
    # several UAVs (module docstring); empty for one UAV
    uav_trajectory_m: np.ndarray = field(default_factory=lambda: np.zeros(0))  # (U, M, 2) q_u[m]
    uav_x: np.ndarray = field(default_factory=lambda: np.zeros(0))  # (K, U, M) x_{k,u}[m]
    uav_blocks: np.ndarray = field(default_factory=lambda: np.zeros(0, int))  # (K, U, M) int
    uav_rate_bps_hz: np.ndarray = field(default_factory=lambda: np.zeros(0))  # (K, U, M) R_{k,u}

    def __post_init__(self) -> None:
        for name in (*_ARRAYS, *_UAV_ARRAYS):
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
    def n_uavs(self) -> int:
        """U."""
        return len(self.uav_trajectory_m) or 1

    @property
    def trajectories_m(self) -> np.ndarray:
        """Each UAV's ground position q_u[m], (U, M, 2), m."""
        return self.uav_trajectory_m if self.uav_trajectory_m.size else self.trajectory_m[None]

    @property
    def x_by_uav(self) -> np.ndarray:
        """Relaxed schedule x_{k,u}[m], (K, U, M)."""
        return self.uav_x if self.uav_x.size else self.x[:, None]

    @property
    def blocks_by_uav(self) -> np.ndarray:
        """Whole fading blocks N_{k,u}[m], (K, U, M) int."""
        return self.uav_blocks if self.uav_blocks.size else self.blocks[:, None]

    @property
    def rates_by_uav(self) -> np.ndarray:
        """Designed rates R_{k,u}[m], (K, U, M), bps/Hz."""
        return self.uav_rate_bps_hz if self.uav_rate_bps_hz.size else self.rate_bps_hz[:, None]

    @property
    def serving_uav(self) -> np.ndarray:
        """The UAV each node sends most blocks to in each slot, (K, M) int, -1 where it has
        none."""
        blocks = self.blocks_by_uav
        return np.where(blocks.sum(axis=1) > 0, np.argmax(blocks, axis=1), -1)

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
        if self.n_uavs > 1:
            sent = (self.uav_blocks * self.uav_rate_bps_hz).sum(axis=(1, 2))
            return sent * b * m.slot_s / m.blocks_per_slot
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
            if f.name in (*_ARRAYS, *_UAV_ARRAYS)
            else _same(getattr(self, f.name), getattr(other, f.name))
            for f in fields(self)
        )

    __hash__ = None  # type: ignore[assignment]


def _same(a: object, b: object) -> bool:
    return (a != a and b != b) or a == b  # NaN-aware equality of scalars


def save_plan(plan: Plan, path: str | Path) -> Path:
    """Write `plan` to `path` (.npz): scalars and config as JSON, the schedule arrays on their
    support (`wsnsim.plan_npz`), the others as is."""
    path = Path(path)
    meta = {
        f.name: getattr(plan, f.name)
        for f in fields(plan)
        if f.name not in (*_ARRAYS, *_UAV_ARRAYS, "config")
    }
    meta["config"] = plan.config.model_dump(mode="json")
    members: dict[str, Any] = {name: getattr(plan, name) for name in _ARRAYS}
    if plan.n_uavs > 1:  # dense: the one-UAV views' rates are not those of one trajectory
        members |= {name: getattr(plan, name) for name in _UAV_ARRAYS}
    else:
        x, blocks, rate = (members.pop(name) for name in plan_npz.DENSE)
        members |= plan_npz.encode(x, blocks, rate)
    with path.open("wb") as fh:
        np.savez(fh, meta=np.array(json.dumps(meta, allow_nan=True)), **members)
    return path


def _rates(config: Config, trajectory_m: np.ndarray, shape: tuple[int, ...]) -> np.ndarray | None:
    """The rates (4) of `config`'s nodes on `trajectory_m`, bps/Hz, (K, M); None when the
    trajectory or the schedule's `shape` are not those of `config`."""
    k, m = config.sensors.count, config.mission.slots
    if trajectory_m.shape != (m, 2) or trajectory_m.dtype.kind != "f" or shape != (k, m):
        return None
    from wsnsim.scenario import build

    return build(config).rates(trajectory_m)


# Refused before anything is read. A schedule array of 1,000 nodes and 4,000 slots is 32 MB;
# a history holds one float per iteration, and a million iterations is days of solving.
# (The sparse layout's members are small; its schedule expands to the config's K x M.)
_MAX_PLAN_BYTES = 512 << 20  # all members of a plan file together, expanded
_MAX_HISTORY_BYTES = 8 << 20  # each of theta_history_j, eta_history, eta_outer
_HISTORIES = ("theta_history_j", "eta_history", "eta_outer")
_META_FIELDS = {f.name for f in fields(Plan)} - {*_ARRAYS, *_UAV_ARRAYS, "config"}


def _refuse(path: Path, why: str) -> ConfigError:
    return ConfigError(f"{path}: not a usable wsnsim plan ({why})")


def _members(names: set[str]) -> set[str]:
    """The members a plan file of the layout that `names` are of must hold exactly."""
    dense = {"meta", *_ARRAYS}
    if set(_UAV_ARRAYS) <= names:  # several UAVs: dense, with the UAV-axis arrays
        return dense | set(_UAV_ARRAYS)
    if not plan_npz.is_sparse(names):
        return dense  # written by an earlier release
    return (dense - set(plan_npz.DENSE)) | set(plan_npz.SPARSE)


def _check_members(path: Path) -> None:
    """The .npz holds exactly the expected .npy members, each with a header that matches
    its real size (a hand-made header may claim terabytes), before anything is read."""
    try:
        with zipfile.ZipFile(path) as zf:
            infos = {i.filename: i for i in zf.infolist()}
            want = {f"{n}.npy" for n in _members({i.removesuffix(".npy") for i in infos})}
            if set(infos) != want:
                odd = sorted(set(infos) ^ want)[0]
                raise _refuse(path, f"unexpected or missing member {odd[:40]!r}")
            total = sum(i.file_size for i in infos.values())
            if total > _MAX_PLAN_BYTES:
                raise _refuse(path, f"its arrays expand to {total:.3g} bytes")
            for name, info in infos.items():
                if name.removesuffix(".npy") in _HISTORIES and info.file_size > _MAX_HISTORY_BYTES:
                    raise _refuse(path, f"{name} expands to {info.file_size:.3g} bytes")
                with zf.open(info) as fh:
                    version = np.lib.format.read_magic(fh)
                    read = (
                        np.lib.format.read_array_header_1_0
                        if version == (1, 0)
                        else np.lib.format.read_array_header_2_0
                    )
                    shape, _, dtype = read(fh, max_header_size=10_000)
                    header = fh.tell()
                if dtype.hasobject:
                    raise _refuse(path, f"{name} holds Python objects")
                claimed = math.prod(shape) * dtype.itemsize
                if claimed != info.file_size - header:
                    raise _refuse(
                        path,
                        f"{name} claims {claimed:.3g} bytes but holds {info.file_size - header}",
                    )
    except (zipfile.BadZipFile, OSError, ValueError, EOFError) as err:
        if isinstance(err, ConfigError):
            raise
        raise _refuse(path, f"{type(err).__name__}: {str(err)[:80]}") from None


def _check_values(
    path: Path,
    meta: dict,
    arrays: dict[str, np.ndarray],
    config: Config,
    expected_rates: np.ndarray | None = None,
) -> None:
    """Shapes, types and ranges a plan made by wsnsim always has, and rates that match the
    plan's own scenario (a plan for another layout with the same node count does not);
    `expected_rates`: those rates (4) on its trajectory if already computed."""
    k, m = config.sensors.count, config.mission.slots
    blocks_per_slot = config.mission.blocks_per_slot
    shapes = {
        "trajectory_m": (m, 2),
        "x": (k, m),
        "blocks": (k, m),
        "rate_bps_hz": (k, m),
    }
    for name, shape in shapes.items():
        if arrays[name].shape != shape:
            raise _refuse(path, f"{name} has shape {arrays[name].shape}, its config needs {shape}")
    for name in _ARRAYS:
        a = arrays[name]
        if a.dtype.kind not in "fiu" or (name not in shapes and a.ndim != 1):
            raise _refuse(path, f"{name} is not a numeric array of the expected rank")
        if name != "eta_history" and not np.isfinite(a).all():
            raise _refuse(path, f"{name} holds NaN or infinite values")
    blocks = arrays["blocks"]
    if (
        blocks.dtype.kind not in "iu"
        or blocks.min(initial=0) < 0
        or blocks.max(initial=0) > blocks_per_slot
    ):
        raise _refuse(path, f"blocks must be whole numbers in [0, {blocks_per_slot}]")
    u_n = config.uav.count  # the one-UAV fields of several UAVs hold U slots' worth
    if (blocks.sum(axis=0) > u_n * blocks_per_slot).any():
        raise _refuse(path, f"blocks of one slot add up to more than {u_n * blocks_per_slot}")
    x = arrays["x"]
    if (
        x.min(initial=0) < -1e-6
        or x.max(initial=0) > 1 + 1e-6
        or (x.sum(axis=0) > u_n + 1e-6).any()
    ):
        raise _refuse(path, "x must be shares of each slot in [0, 1]")
    if arrays["rate_bps_hz"].min(initial=0) < 0:
        raise _refuse(path, "rate_bps_hz holds negative rates")
    if len(arrays["eta_outer"]) != len(arrays["eta_history"]):
        raise _refuse(path, "eta_outer and eta_history differ in length")
    for key in ("theta_j", "theta_block_j", "lower_bound_j", "solve_s", "solver_s"):
        v = meta[key]
        number = isinstance(v, int | float) and not isinstance(v, bool)
        if not (
            number and ((math.isfinite(v) and v >= 0) or (math.isnan(v) and not meta["feasible"]))
        ):
            raise _refuse(path, f"{key} must be a non-negative number (got {str(v)[:20]})")
    if meta["feasible"]:
        energy = config.per_node("tx_power_w") * blocks.sum(axis=1) * config.mission.slot_s
        if not math.isclose(meta["theta_block_j"], energy.max() / blocks_per_slot, rel_tol=1e-9):
            raise _refuse(path, "theta_block_j does not match its block schedule")
    if u_n > 1:
        return  # the rates are checked on the UAV axis (`_check_uavs`)
    if expected_rates is None:
        from wsnsim.scenario import build

        expected_rates = build(config).rates(arrays["trajectory_m"])
    if not np.allclose(arrays["rate_bps_hz"], expected_rates, rtol=1e-6, atol=1e-9):
        raise _refuse(path, "its rates do not match its own layout and trajectory")


def _check_uavs(path: Path, arrays: dict[str, np.ndarray], config: Config) -> None:
    """The arrays of several UAVs: shapes, ranges, one UAV's blocks of a slot within L,
    and rates that match the layout and trajectories."""
    k, u, m = config.sensors.count, config.uav.count, config.mission.slots
    shapes = {"uav_trajectory_m": (u, m, 2), "uav_x": (k, u, m), "uav_blocks": (k, u, m),
              "uav_rate_bps_hz": (k, u, m)}  # fmt: skip
    for name, shape in shapes.items():
        a = arrays[name]
        if a.shape != shape or a.dtype.kind not in "fiu" or not np.isfinite(a).all():
            raise _refuse(path, f"{name} is not a finite numeric array of shape {shape}")
    blocks, per_slot = arrays["uav_blocks"], config.mission.blocks_per_slot
    if blocks.dtype.kind not in "iu" or blocks.min(initial=0) < 0:
        raise _refuse(path, "uav_blocks must be whole numbers >= 0")
    if (blocks.sum(axis=0) > per_slot).any() or (blocks.sum(axis=1) > per_slot).any():
        raise _refuse(
            path, f"a UAV's or a node's blocks of one slot add up to more than {per_slot}"
        )
    from wsnsim.scenario import build

    scenario = build(config)
    expected = np.stack([scenario.rates(q) for q in arrays["uav_trajectory_m"]], axis=1)
    if not np.allclose(arrays["uav_rate_bps_hz"], expected, rtol=1e-6, atol=1e-9):
        raise _refuse(path, "its rates do not match its own layout and trajectories")


def _dense(
    path: Path, arrays: dict[str, np.ndarray], config: Config
) -> tuple[dict[str, np.ndarray], np.ndarray | None]:
    """The Plan's arrays from the members of a sparse plan file, of the shape its config
    gives (whose size the config bounds by the machine's memory), and the rates (4) on its
    trajectory recomputed for them (for `_check_values`, which compares against them)."""
    trajectory, k, m = arrays["trajectory_m"], config.sensors.count, config.mission.slots
    if arrays["shape"].tolist() != [k, m]:
        raise _refuse(path, f"its schedule's shape is not ({k}, {m}), its config's")
    rates = _rates(config, trajectory, (k, m))  # the shape is the config's (checked above)
    try:
        schedule = plan_npz.decode(arrays, lambda shape: rates, 3 * 8 * k * m)
    except ValueError as err:
        raise _refuse(path, str(err)) from None
    return {n: arrays[n] for n in _ARRAYS if n not in plan_npz.DENSE} | schedule, rates


def load_plan(path: str | Path) -> Plan:
    """Read a Plan written by `save_plan`; refuse (ConfigError, naming the file and the reason)
    a file that is truncated, random, hand-edited into values wsnsim never writes, or whose
    headers claim more data than it holds. Nothing is allocated before the headers are checked."""
    path = Path(path)
    if not path.is_file():
        raise ConfigError(f"{path}: no such plan file")
    _check_members(path)
    try:
        with np.load(path, allow_pickle=False) as data:
            meta = json.loads(str(data["meta"]))
            arrays = {name: data[name] for name in data.files if name != "meta"}
            several = {name: arrays.pop(name) for name in _UAV_ARRAYS if name in arrays}
    except (OSError, ValueError, EOFError, zipfile.BadZipFile, RecursionError) as err:
        raise _refuse(path, f"{type(err).__name__}: {str(err)[:80]}") from None
    if not isinstance(meta, dict) or set(meta) != {*_META_FIELDS, "config"}:
        raise _refuse(path, "its metadata lacks or adds fields")
    if not isinstance(meta["config"], dict):
        raise _refuse(path, "its config is not a mapping")
    try:
        config = validate(meta["config"])
    except ConfigError as err:
        raise _refuse(path, f"its config: {err}") from None
    types = {"scheme": str, "reason": str, "feasible": bool, "converged": bool}
    for key, kind in types.items():
        if not isinstance(meta[key], kind):
            raise _refuse(path, f"{key} is not a {kind.__name__}")
    if not isinstance(meta["outer_iterations"], int) or meta["outer_iterations"] < 0:
        raise _refuse(path, "outer_iterations is not a non-negative integer")
    if meta["scheme"] not in get_args(Scheme):
        raise _refuse(path, f"unknown scheme {meta['scheme'][:30]!r}")
    expected_rates = None
    if plan_npz.is_sparse(arrays):
        arrays, expected_rates = _dense(path, arrays, config)
    _check_values(path, meta, arrays, config, expected_rates)
    if several:
        _check_uavs(path, several, config)
    elif config.uav.count > 1:
        raise _refuse(path, f"it plans one UAV, its config {config.uav.count}")
    meta["config"] = config
    return Plan(**meta, **arrays, **several)
