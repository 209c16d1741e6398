"""`wsnsim compare` and wsnsim.testing: runs against golden runs, table by table."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from tests.conftest import PAPER, ROOT
from wsnsim.cli import main
from wsnsim.compare import ATOL, RTOL, compare_frames, update_golden
from wsnsim.results import TABLES
from wsnsim.testing import assert_frame_matches, assert_run_matches, run_config

SMALL = [
    "planner.schemes=[straight, static]",
    "mission.duration_s=40",
    "simulation.missions=2",
    "simulation.until=null",
]
SWEEP = [
    "planner.schemes=[straight]",
    "mission.duration_s=40",
    "sweep.axes.link.outage_target=[0.1, 0.01]",
]


@pytest.fixture(scope="module")
def runs(tmp_path_factory) -> dict[str, Path]:
    """Two runs of the same small config, a golden of the first, a small sweep and its golden."""
    tmp = tmp_path_factory.mktemp("compare")
    first = run_config(PAPER, SMALL, tmp / "first")
    sweep = run_config(ROOT / "configs" / "paper_fig2b.yaml", SWEEP, tmp / "sweep")
    update_golden(first, tmp / "golden")
    update_golden(sweep, tmp / "sweep_golden")
    return {
        "first": first,
        "second": run_config(PAPER, SMALL),
        "golden": tmp / "golden",
        "sweep": sweep,
        "sweep_golden": tmp / "sweep_golden",
    }


def _copy(folder: Path, tmp_path: Path, name: str = "copy") -> Path:
    shutil.copytree(folder, tmp_path / name)
    return tmp_path / name


def _compare(capsys, *args: object) -> tuple[int, str, str]:
    code = main(["compare", *map(str, args)])
    out = capsys.readouterr()
    return code, out.out, out.err


def test_identical_runs_compare_equal(runs, capsys) -> None:
    assert_run_matches(runs["second"], runs["golden"])  # solve_s differs: ignored
    code, out, _ = _compare(capsys, runs["second"], runs["golden"])
    assert code == 0 and out.strip().splitlines()[-1].startswith("same: 10 tables")


def test_a_change_beyond_the_tolerance_names_table_column_and_row(runs, tmp_path, capsys) -> None:
    golden = _copy(runs["golden"], tmp_path)
    summary = pd.read_csv(golden / "summary.csv")
    summary.loc[summary["scheme"] == "static", "energy_max_j"] *= 1 + 10 * RTOL
    summary.to_csv(golden / "summary.csv", index=False)
    rounds = pd.read_parquet(golden / "rounds.parquet")
    rounds.loc[(rounds["round"] == 2) & (rounds["node"] == 3), "blocks_sent"] += 1
    rounds.to_parquet(golden / "rounds.parquet", index=False)
    code, out, _ = _compare(capsys, runs["first"], golden)
    assert code == 1
    assert "summary.csv:\n  column energy_max_j: 1 of 2 rows differ, worst rel 1e-05" in out
    assert "    scheme=static: run " in out
    assert "column blocks_sent: 2 of 16 rows differ" in out  # exact: any change
    assert "scheme=straight, round=2, node=3" in out and "scheme=static, round=2, node=3" in out
    assert out.splitlines()[-1].startswith("different: 2 of 10 tables")
    with pytest.raises(AssertionError, match=r"(?s)summary\.csv.*energy_max_j.*scheme=static"):
        assert_run_matches(runs["first"], golden)
    assert _compare(capsys, runs["first"], golden, "--rtol", "1e-4", "--tables", "summary")[0] == 0


def test_a_change_in_a_timing_column_does_not_fail(runs, tmp_path, capsys) -> None:
    golden = _copy(runs["golden"], tmp_path)
    plans = pd.read_csv(golden / "plan_summary.csv")
    plans["solve_s"] += 100.0
    plans["solver_s"] *= 3.0
    plans.to_csv(golden / "plan_summary.csv", index=False)
    manifest = json.loads((golden / "manifest.json").read_text())
    manifest |= {"wall_s": 1e6, "git_revision": "elsewhere", "python": "3.99"}
    (golden / "manifest.json").write_text(json.dumps(manifest))
    assert _compare(capsys, runs["first"], golden)[0] == 0


def test_a_sweep_folder_compares(runs, tmp_path, capsys) -> None:
    golden = runs["sweep_golden"]
    assert sorted(p.name for p in golden.iterdir()) == [
        "fig2b.csv",
        "fig2b.png",
        "manifest.json",
        "sweep.csv",
        "sweep.parquet",
    ]  # the tables and figures, not the cells
    code, out, _ = _compare(capsys, runs["sweep"], golden)
    assert code == 0 and "same: 2 tables" in out  # sweep.parquet, fig2b.csv
    changed = _copy(golden, tmp_path)
    table = pd.read_parquet(changed / "sweep.parquet")
    table.loc[table["cell"] == 1, "theta_j"] *= 1.001
    table.to_parquet(changed / "sweep.parquet", index=False)
    code, out, _ = _compare(capsys, runs["sweep"], changed)
    assert code == 1 and "sweep.parquet:\n  column theta_j: 1 of 2 rows differ" in out
    assert "cell=1, scheme=straight: run " in out


def test_a_golden_of_another_config_exits_2_naming_the_keys(runs, tmp_path, capsys) -> None:
    golden = _copy(runs["golden"], tmp_path)
    manifest = json.loads((golden / "manifest.json").read_text())
    manifest["config"]["mission"]["duration_s"] = 50.0
    manifest["config"]["seed"] = 7
    (golden / "manifest.json").write_text(json.dumps(manifest))
    code, out, err = _compare(capsys, runs["first"], golden)
    assert code == 2 and out == "" and len(err.strip().splitlines()) == 1
    assert "seed: run 2018, golden 7" in err
    assert "mission.duration_s: run 40.0, golden 50.0" in err
    code, out, _ = _compare(capsys, runs["first"], golden, "--allow-config-change")
    assert code == 0 and "config differs (allowed): mission.duration_s: run 40.0" in out
    code, _, err = _compare(capsys, runs["first"], runs["sweep_golden"])
    assert code == 2 and "`wsnsim run` results" in err and "`wsnsim sweep`" in err


@pytest.mark.parametrize("text", ["{not json", "[1, 2]", '{"files": []}', ""])
def test_a_corrupt_manifest_exits_2_with_one_line(runs, tmp_path, capsys, text) -> None:
    golden = _copy(runs["golden"], tmp_path)
    (golden / "manifest.json").write_text(text)
    code, out, err = _compare(capsys, runs["first"], golden)
    assert code == 2 and out == "" and len(err.strip().splitlines()) == 1
    assert err.startswith(f"wsnsim: error: GOLDEN {golden}: manifest.json ")
    with pytest.raises(AssertionError, match="not comparable: GOLDEN"):
        assert_run_matches(runs["first"], golden)


def test_a_table_missing_from_the_run_or_a_foreign_folder_exits_2(runs, tmp_path, capsys) -> None:
    golden = _copy(runs["golden"], tmp_path)
    manifest = json.loads((golden / "manifest.json").read_text())
    manifest["files"].append("replans.csv")
    (golden / "manifest.json").write_text(json.dumps(manifest))
    (golden / "replans.csv").write_text("scheme,round\n")
    code, _, err = _compare(capsys, runs["first"], golden)
    assert code == 2 and "has no replans.csv (the golden has)" in err
    (tmp_path / "mine").mkdir()
    (tmp_path / "mine" / "summary.csv").write_text("scheme\nx\n")
    code, _, err = _compare(capsys, tmp_path / "mine", runs["golden"])
    assert code == 2 and "not written by wsnsim (no manifest.json)" in err
    code, _, err = _compare(capsys, runs["first"], runs["golden"], "--tables", "trees")
    assert code == 2 and "--tables: trees: not among the tables" in err


def test_update_refreshes_only_a_wsnsim_golden_never_through_symlinks(
    runs, tmp_path, capsys
) -> None:
    golden = _copy(runs["golden"], tmp_path)
    (golden / "notes.md").write_text("mine")
    manifest = json.loads((golden / "manifest.json").read_text())
    manifest["files"].append("stale.csv")
    (golden / "manifest.json").write_text(json.dumps(manifest))
    (golden / "stale.csv").write_text("a\n1\n")
    assert _compare(capsys, "--update", runs["second"], golden)[0] == 0
    assert not (golden / "stale.csv").exists() and (golden / "notes.md").read_text() == "mine"
    assert (golden / "manifest.json").read_bytes() == (
        runs["second"] / "manifest.json"
    ).read_bytes()
    assert _compare(capsys, runs["second"], golden)[0] == 0
    foreign = tmp_path / "foreign"
    foreign.mkdir()
    (foreign / "data.csv").write_text("precious")
    code, _, err = _compare(capsys, "--update", runs["first"], foreign)
    assert code == 2 and "not written by wsnsim" in err
    assert (foreign / "data.csv").read_text() == "precious" and len(list(foreign.iterdir())) == 1
    (tmp_path / "link").symlink_to(golden)
    code, _, err = _compare(capsys, "--update", runs["first"], tmp_path / "link")
    assert code == 2 and "is a symlink" in err
    run = _copy(runs["first"], tmp_path, "run")
    (run / "summary.csv").unlink()
    (run / "summary.csv").symlink_to(foreign / "data.csv")
    code, _, err = _compare(capsys, "--update", run, tmp_path / "new")
    assert code == 2 and "summary.csv: is a symlink" in err and not (tmp_path / "new").exists()


def _perturb(value: object, fraction: float, sign: int) -> object:
    """`value` moved beyond the default tolerances (a flag flipped, a text changed)."""
    if isinstance(value, bool | np.bool_):
        return not value
    if isinstance(value, str):
        return value + "x"
    if pd.isna(value):
        return 1.0
    if isinstance(value, int | np.integer):
        return int(value) + sign
    v = float(value)
    return v + sign * (2 * (ATOL + RTOL * abs(v)) + abs(v) * fraction)


@pytest.fixture(scope="module")
def tables(runs) -> dict[str, pd.DataFrame]:
    folder = runs["first"]
    return {
        "plan_summary": pd.read_csv(folder / "plan_summary.csv"),
        "summary": pd.read_csv(folder / "summary.csv"),
        "lifetime": pd.read_csv(folder / "lifetime.csv"),
        "delay": pd.read_csv(folder / "delay.csv"),
        "rounds": pd.read_parquet(folder / "rounds.parquet"),
        "trajectory": pd.read_csv(folder / "straight" / "trajectory.csv"),
        "schedule": pd.read_parquet(folder / "static" / "schedule.parquet"),
    }


@settings(
    max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(data=st.data(), fraction=st.floats(0.0, 1.0), sign=st.sampled_from([-1, 1]))
def test_any_result_column_perturbed_beyond_the_tolerance_is_reported(
    tables, data, fraction, sign
) -> None:
    key = data.draw(st.sampled_from(sorted(tables)))
    golden = tables[key]
    column = data.draw(
        st.sampled_from(  # those of several UAVs only are absent here by design
            [c.name for c in TABLES[key].columns if c.kind != "ignored" and c.name in golden]
        )
    )
    row = data.draw(st.integers(0, len(golden) - 1))
    new = _perturb(golden[column].iloc[row], fraction, sign)
    changed = golden.copy()
    try:
        changed.loc[row, column] = new
    except TypeError:  # a text for a float column (empty texts read back as NaN)
        changed = changed.astype({column: object})
        changed.loc[row, column] = new
    result = compare_frames(changed, golden, key)
    assert not result.same
    keys = [k for k in TABLES[key].keys if k in golden]
    if column in keys:  # the row is now another row
        assert column in "\n".join(result.render()), result.render()
    else:
        assert [d.column for d in result.differences] == [column], result.render()
        assert result.differences[0].row == ", ".join(
            f"{k}={golden[k].iloc[row]}" for k in keys
        ) or result.differences[0].row.startswith("row ")
    with pytest.raises(AssertionError, match=column if column not in keys else "only in|differ"):
        assert_frame_matches(changed, golden, key)
