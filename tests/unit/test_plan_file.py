"""A plan file is bounded by what it expands to, before anything is read."""

from __future__ import annotations

import json
import tracemalloc
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from wsnsim.config import ConfigError, load_config
from wsnsim.pipeline import make_plans
from wsnsim.plan import load_plan, save_plan

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def straight_plan_file(tmp_path_factory: pytest.TempPathFactory) -> Path:
    config = load_config(ROOT / "configs" / "paper.yaml", ["planner.schemes=[straight]"])
    path = tmp_path_factory.mktemp("plan") / "plan.npz"
    save_plan(make_plans(config)[0], path)
    return path


def _with_history(src: Path, dst: Path, entries: int) -> Path:
    """`src` with eta_history and eta_outer of `entries` zeros, compressed (a small file)."""
    with np.load(src) as z:
        arrays = {k: z[k] for k in z.files}
    arrays["eta_history"] = np.zeros(entries)
    arrays["eta_outer"] = np.zeros(entries, dtype=np.int64)
    meta = json.loads(str(arrays.pop("meta")))
    with dst.open("wb") as fh:
        np.savez_compressed(fh, meta=np.array(json.dumps(meta)), **arrays)
    return dst


def test_a_saved_plan_loads_back(straight_plan_file: Path) -> None:
    assert load_plan(straight_plan_file).scheme == "straight"


def test_a_history_that_expands_beyond_its_bound_is_refused_unread(
    straight_plan_file: Path, tmp_path: Path
) -> None:
    path = _with_history(straight_plan_file, tmp_path / "big.npz", 2_000_000)  # 16 MB each
    assert path.stat().st_size < 200_000
    tracemalloc.start()
    try:
        with pytest.raises(ConfigError, match=r"eta_\w+\.npy expands to 1\.6e\+07 bytes"):
            load_plan(path)
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert peak < 4 << 20  # the 16 MB arrays were never allocated


def test_a_long_but_plausible_history_still_loads(straight_plan_file: Path, tmp_path: Path) -> None:
    path = _with_history(straight_plan_file, tmp_path / "long.npz", 100_000)
    assert len(load_plan(path).eta_history) == 100_000


# written by wsnsim 0.1.0 (`save_plan` of the paper's optimised plan): every array dense
RELEASE_PLAN = ROOT / "tests" / "unit" / "data" / "plan_release_0.1.0.npz"
_SCHEDULE = ("x", "blocks", "rate_bps_hz")


def _same_arrays(a: object, b: object, names: tuple[str, ...]) -> None:
    for name in names:
        got, want = getattr(a, name), getattr(b, name)
        assert got.dtype == want.dtype and got.shape == want.shape, name
        assert np.array_equal(got.view(np.uint8), want.view(np.uint8)), name  # bit for bit


def test_a_plan_written_by_the_release_loads_unchanged(tmp_path: Path) -> None:
    plan = load_plan(RELEASE_PLAN)
    with np.load(RELEASE_PLAN) as raw:
        for name in (*_SCHEDULE, "trajectory_m", "theta_history_j"):
            assert np.array_equal(getattr(plan, name), raw[name]), name
    assert plan.scheme == "optimized" and plan.feasible
    again = load_plan(save_plan(plan, tmp_path / "plan.npz"))
    assert again == plan
    _same_arrays(again, plan, (*_SCHEDULE, "trajectory_m"))
    assert (tmp_path / "plan.npz").stat().st_size < RELEASE_PLAN.stat().st_size / 2


def test_every_scheme_reads_back_exactly_and_stores_its_schedule_on_its_support(
    tmp_path: Path,
) -> None:
    config = load_config(ROOT / "configs" / "paper.yaml", ["planner.schemes=[optimized, static]"])
    for plan in make_plans(config):
        path = save_plan(plan, tmp_path / f"{plan.scheme}.npz")
        again = load_plan(path)
        assert again == plan
        _same_arrays(again, plan, (*_SCHEDULE, "trajectory_m", "eta_history"))
        with np.load(path) as z:
            support = np.flatnonzero((plan.x != 0) | (plan.blocks != 0))
            assert np.array_equal(z["support"], support)
            assert len(z["rate_support"]) == len(support)  # the rest is recomputed exactly


def test_rates_are_kept_where_scheduled_and_are_the_rate_4_elsewhere(
    straight_plan_file: Path, tmp_path: Path
) -> None:
    plan = load_plan(straight_plan_file)
    (k, m), (j, n) = np.argwhere(plan.blocks > 0)[0], np.argwhere(plan.x == 0)[0]
    rate = plan.rate_bps_hz.copy()
    rate[k, m] *= 1 + 1e-9  # scheduled: kept as given
    rate[j, n] *= 1 + 1e-9  # never sent at: read back as the rate (4) on the trajectory
    again = load_plan(save_plan(replace(plan, rate_bps_hz=rate), tmp_path / "odd.npz"))
    assert again.rate_bps_hz[k, m] == rate[k, m] != plan.rate_bps_hz[k, m]
    assert again.rate_bps_hz[j, n] == plan.rate_bps_hz[j, n]
    _same_arrays(again, plan, ("x", "blocks"))


def _edited(src: Path, dst: Path, **members: np.ndarray) -> Path:
    with np.load(src) as z:
        arrays = {k: z[k] for k in z.files} | members
    with dst.open("wb") as fh:
        np.savez(fh, **arrays)
    return dst


@pytest.mark.parametrize(
    ("members", "message"),
    [
        ({"shape": np.array([10**6, 10**6])}, r"schedule's shape is not \(4, 200\), its config's"),
        ({"support": np.array([0, 10**9])}, "support is not increasing indices below 800"),
        ({"support": np.array([5, 3])}, "support is not increasing indices"),
        ({"x_support": np.zeros(1)}, r"x_support has \(1,\) values for"),
        ({"rate_support": np.zeros(1)}, r"rate_support has \(1,\) values for"),
        ({"support": np.array([1.5])}, "support is not a list of indices"),
        ({"shape": np.array([4.0, 200.0])}, "shape is not a list of sizes"),
        ({"trajectory_m": np.zeros((200, 2), np.int64)}, "rates cannot be recomputed"),
        ({"support": np.zeros(0, np.int64)}, "values for 0 indices"),
    ],
)
def test_a_broken_sparse_schedule_is_refused_naming_its_member(
    straight_plan_file: Path, tmp_path: Path, members: dict, message: str
) -> None:
    path = _edited(straight_plan_file, tmp_path / "bad.npz", **members)
    with pytest.raises(ConfigError, match=message):
        load_plan(path)
