"""Regression tests of your scenarios in pytest: run a config, compare it with a golden run.

    from wsnsim.testing import assert_run_matches, run_config

    def test_my_scenario():
        assert_run_matches(run_config("configs/mine.yaml"), "tests/golden/mine")

Write or refresh the golden deliberately: `wsnsim compare --update RUN tests/golden/mine`.
The comparison is `wsnsim compare`'s (`wsnsim.compare`): the same rules and tolerances.
"""

from __future__ import annotations

import tempfile
from collections.abc import Sequence
from pathlib import Path

import pandas as pd

from wsnsim.compare import ATOL, RTOL, compare_folders, compare_frames
from wsnsim.config import Config, ConfigError, load_config
from wsnsim.outputs import staged_output
from wsnsim.pipeline import make_plans, write_plans
from wsnsim.results import Table

__all__ = ["assert_frame_matches", "assert_run_matches", "run_config"]


def run_config(
    path: str | Path, overrides: Sequence[str] = (), out: str | Path | None = None
) -> Path:
    """Run a config as `wsnsim run` does (plan, simulate, tables, figures, manifest), or its
    sweep as `wsnsim sweep` does when it has a sweep section, in this process.

    `overrides`: `--set` items, e.g. `["simulation.missions=3"]`. `out`: the output folder
    (default: a new temporary one). Returns the folder.
    """
    config = load_config(path, overrides)
    folder = Path(out) if out is not None else Path(tempfile.mkdtemp(prefix="wsnsim-")) / "run"
    if config.sweep is not None:
        from wsnsim.sweep import run_sweep

        run_sweep(config, folder)
        return folder
    with staged_output(folder, config, "run") as tmp:
        _plan_and_simulate(config, tmp)
    return folder


def _plan_and_simulate(config: Config, out: Path) -> None:
    from wsnsim.adaptive import save_flown_plans
    from wsnsim.pipeline import run
    from wsnsim.sim import write_simulation

    plans = make_plans(config)
    write_plans(plans, out)
    result, loops = run(config, plans)  # the closed loop for `adaptive`, as `wsnsim run`
    save_flown_plans(loops, out)
    write_simulation(result, out)


def assert_run_matches(
    run_dir: str | Path,
    golden_dir: str | Path,
    rtol: float = RTOL,
    atol: float = ATOL,
    tables: Sequence[str] | None = None,
    allow_config_change: bool = False,
) -> None:
    """AssertionError, saying which tables, columns and rows differ, unless every table of
    `golden_dir` matches `run_dir` (the rules of `wsnsim compare`)."""
    try:
        result = compare_folders(
            Path(run_dir), Path(golden_dir), rtol, atol, tables, allow_config_change
        )
    except ConfigError as err:
        raise AssertionError(f"not comparable: {err}") from None
    if not result.same:
        raise AssertionError("\n" + result.render())


def assert_frame_matches(
    run: pd.DataFrame,
    golden: pd.DataFrame,
    table: str | Table | None = None,
    rtol: float = RTOL,
    atol: float = ATOL,
    keys: Sequence[str] | None = None,
    subset: bool = False,
) -> None:
    """AssertionError unless table `run` matches `golden` (see `wsnsim.compare.compare_frames`;
    `subset`: the golden keeps a selection of the columns)."""
    result = compare_frames(run, golden, table, rtol, atol, keys=keys, subset=subset)
    if not result.same:
        raise AssertionError("\n" + "\n".join(result.render()))
