"""A plan file is bounded by what it expands to, before anything is read."""

from __future__ import annotations

import json
import tracemalloc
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
