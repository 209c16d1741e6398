"""Sweep grids, cells, resumability and the folder rules, on tiny baseline-only sweeps."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

import wsnsim.sweep as sweep_mod
from tests.conftest import PAPER
from wsnsim.config import ConfigError, Range, apply_overrides, load_config, read_yaml, validate
from wsnsim.outputs import OutputError
from wsnsim.pipeline import make_plans
from wsnsim.report import report
from wsnsim.sweep import deterministic, expand, read_sweep, run_sweep

FAST = ["planner.schemes=[straight, static]", "mission.duration_s=40"]


def sweep_config(*overrides: str):
    """The paper config, baselines only, T = 40 s, with sweep overrides."""
    return load_config(PAPER, [*FAST, *overrides])


def tiny(n: int = 3, *extra: str):
    values = [f"{s}.0e6" for s in range(2, 2 + 2 * n, 2)]
    return sweep_config(f"sweep.axes.sensors.data_bits=[{', '.join(values)}]", *extra)


# --------------------------------------------------------------------------- config
def test_ranges_linear_and_log() -> None:
    assert Range(start=1e6, stop=4e6, num=4).values() == (1e6, 2e6, 3e6, 4e6)
    log = Range(start=1e-1, stop=1e-3, num=5, log=True).values()
    assert log[::2] == (0.1, 0.01, 0.001)  # exact decades, no 0.010000000000000002
    assert np.allclose(np.diff(np.log10(log)), -0.5)
    with pytest.raises(ValueError, match="log range"):
        Range(start=0.0, stop=1.0, num=3, log=True)


def test_axes_given_nested_or_dotted_are_the_same() -> None:
    dotted = sweep_config(
        "sweep.axes.link.outage_target={start: 0.1, stop: 0.001, num: 3, log: true}"
    )
    nested = validate(
        apply_overrides(
            read_yaml(PAPER),
            [
                (
                    "sweep",
                    {
                        "axes": {
                            "link": {
                                "outage_target": {
                                    "start": 0.1,
                                    "stop": 0.001,
                                    "num": 3,
                                    "log": True,
                                }
                            }
                        }
                    },
                )
            ],
        )
    )
    assert dotted.sweep == nested.sweep
    assert dotted.sweep.values("link.outage_target") == (0.1, 0.01, 0.001)


@pytest.mark.parametrize(
    ("override", "message"),
    [
        ("sweep.axes.mission.duration_s=[]", "non-empty list without repeats"),
        ("sweep.axes.mission.duration_s=[40, 40]", "non-empty list without repeats"),
        ("sweep.axes.mission.duration_s=40", "needs a list of values"),
        ("sweep.axes.mission.duration_s={start: 40, stop: 50}", "num"),
        ("sweep={axes: {seed: [1, 2]}, replicates: 2}", "replicates or a seed axis"),
        (
            "sweep={axes: {seed: [1, 2]}, figures: [{kind: theta, x: mission.duration_s}]}",
            "not a swept key",
        ),
        ("sweep={axes: {seed: [1, 2]}, figures: [{kind: lifetime}]}", "needs sweep.simulate"),
        ("sweep={axes: {seed: [1, 2]}, colour: red}", "sweep.colour: unknown key"),
    ],
)
def test_bad_sweeps_are_config_errors_naming_the_key(override: str, message: str) -> None:
    with pytest.raises(ConfigError, match=message):
        sweep_config(override)


def test_a_bad_cell_is_a_config_error_naming_the_cell() -> None:
    config = sweep_config("sweep.axes.mission.duration_s=[40, 20]")
    with pytest.raises(ConfigError, match=r"sweep cell mission.duration_s=20.*out of reach"):
        expand(config)
    with pytest.raises(ConfigError, match="unknown key"):
        expand(sweep_config("sweep.axes.link.outage_targt=[0.1]"))
    with pytest.raises(ConfigError, match="no sweep section"):
        expand(load_config(PAPER))


# --------------------------------------------------------------------------- grid
def test_grid_order_params_and_seeds() -> None:
    config = sweep_config(
        "sweep.axes.mission.duration_s=[40, 50]",
        "sweep.axes.link.outage_target=[0.1, 0.01, 0.001]",
        "sweep.replicates=2",
        "seed=7",
    )
    cells = expand(config)
    assert len(cells) == 2 * 3 * 2
    assert [c.index for c in cells] == list(range(12))
    first, second, last = cells[0].params, cells[1].params, cells[-1].params
    assert first == {"mission.duration_s": 40, "link.outage_target": 0.1, "replicate": 0, "seed": 7}
    assert second == {**first, "replicate": 1, "seed": 8}  # replicates vary fastest
    assert last == {
        "mission.duration_s": 50,
        "link.outage_target": 0.001,
        "replicate": 1,
        "seed": 8,
    }
    assert cells[2].params["link.outage_target"] == 0.01  # then the last axis
    assert cells[-1].config.mission.duration_s == 50 and cells[-1].config.sweep is None
    assert len({c.id for c in cells}) == 12
    assert [c.id for c in expand(config)] == [c.id for c in cells]  # ids are stable


def test_replicates_draw_new_layouts_unless_the_layout_seed_is_fixed() -> None:
    random = sweep_config("sensors={random: {count: 3}}", "sweep.replicates=2")
    a, b = (c.config.sensor_positions_m() for c in expand(random))
    assert not np.allclose(a, b)
    fixed = sweep_config("sensors={random: {count: 3, seed: 5}}", "sweep.replicates=2")
    a, b = (c.config.sensor_positions_m() for c in expand(fixed))
    assert np.array_equal(a, b)  # the same layout; the simulator's fading draws still differ


def test_list_values_become_json_columns() -> None:
    config = sweep_config("sweep.axes.sensors.data_bits=[[1.0e6, 2.0e6, 3.0e6, 4.0e6], 5.0e6]")
    a, b = expand(config)
    assert a.params["sensors.data_bits"] == "[1000000.0, 2000000.0, 3000000.0, 4000000.0]"
    assert b.params["sensors.data_bits"] == 5e6
    assert a.config.per_node("data_bits").tolist() == [1e6, 2e6, 3e6, 4e6]


# --------------------------------------------------------------------------- running
def test_table_rows_columns_and_files(tmp_path: Path) -> None:
    config = tiny(3)
    progress = []
    table = run_sweep(config, tmp_path / "s", progress=lambda *a: progress.append(a))
    cells = expand(config)
    assert len(table) == 6 and list(table["cell"]) == [0, 0, 1, 1, 2, 2]
    assert list(table["scheme"]) == ["straight", "static"] * 3
    assert list(table.columns[:5]) == ["cell", "cell_id", "sensors.data_bits", "replicate", "seed"]
    assert list(table["cell_id"].unique()) == [c.id for c in cells]
    assert table["feasible"].all()
    # the baselines' theta is linear in S
    per_bit = (table["theta_j"] / table["sensors.data_bits"]).to_numpy().reshape(3, 2)
    assert np.allclose(per_bit, per_bit[0], rtol=1e-6)
    assert progress[0] == (0, 3, None) and progress[-1] == (3, 3, 0.0)
    assert [p[0] for p in progress] == [0, 1, 2, 3]
    out = tmp_path / "s"
    pd.testing.assert_frame_equal(read_sweep(out), table)
    pd.testing.assert_frame_equal(pd.read_csv(out / "sweep.csv").drop(columns="reason"),
                                  table.drop(columns="reason"), check_dtype=False)  # fmt: skip
    root = json.loads((out / "manifest.json").read_text())
    assert root["config"] == config.model_dump(mode="json")
    assert root["cells"] == {"total": 3, "reused": 0, "computed": 3, "failed": 0}
    assert root["complete"] and root["command"] == "sweep" and root["git_revision"] is not None
    for cell in cells:
        d = out / "cells" / cell.id
        assert json.loads((d / "manifest.json").read_text())["config"] == cell.config.model_dump(
            mode="json"
        )
        assert {p.name for p in d.iterdir()} >= {
            "plan_summary.csv",
            "cell.parquet",
            "straight",
            "static",
        }
        assert (d / "straight" / "trajectory.csv").is_file()
    assert (out / "theta_data_bits.png").is_file() and (out / "theta_data_bits.csv").is_file()


def test_infeasible_cell_is_a_row_with_its_reason(tmp_path: Path) -> None:
    table = run_sweep(tiny(1, "sweep.axes.sensors.data_bits=[2.0e6, 1.0e9]"), tmp_path / "s")
    bad = table[table["sensors.data_bits"] == 1e9]
    assert len(bad) == 2 and not bad["feasible"].any()
    assert bad["reason"].str.contains("bits").all()
    assert table[table["sensors.data_bits"] == 2e6]["feasible"].all()


def test_a_cell_that_raises_is_a_row_and_is_retried(tmp_path: Path, monkeypatch) -> None:
    def broken(config, progress=None):
        if config.sensors.data_bits == 4e6:
            raise RuntimeError("solver fell over")
        return make_plans(config)

    monkeypatch.setattr(sweep_mod, "make_plans", broken)
    config, out = tiny(3), tmp_path / "s"
    table = run_sweep(config, out)
    bad = table[table["sensors.data_bits"] == 4e6]
    assert list(bad["reason"]) == ["error: RuntimeError: solver fell over"] * 2
    assert not bad["feasible"].any() and table[table["sensors.data_bits"] != 4e6]["feasible"].all()
    assert json.loads((out / "manifest.json").read_text())["cells"]["failed"] == 1
    assert len(list((out / "cells").iterdir())) == 2  # the failed cell left no folder

    monkeypatch.setattr(sweep_mod, "make_plans", make_plans)
    again = run_sweep(config, out)
    assert again["feasible"].all()
    assert json.loads((out / "manifest.json").read_text())["cells"] == {
        "total": 3, "reused": 2, "computed": 1, "failed": 0,
    }  # fmt: skip


def test_interrupted_sweep_resumes_without_recomputing(tmp_path: Path, monkeypatch) -> None:
    config = tiny(5)
    whole = run_sweep(config, tmp_path / "whole")

    calls: list[float] = []

    def interrupted(config, progress=None):
        if len(calls) == 3:
            raise KeyboardInterrupt  # the user's Ctrl-C in the middle of the 4th cell
        calls.append(config.sensors.data_bits)
        return make_plans(config)

    out = tmp_path / "s"
    monkeypatch.setattr(sweep_mod, "make_plans", interrupted)
    with pytest.raises(KeyboardInterrupt):
        run_sweep(config, out)
    finished = sorted((out / "cells").iterdir())
    assert len(finished) == 3 and not (out / "sweep.parquet").exists()
    assert not json.loads((out / "manifest.json").read_text())["complete"]
    stamps = {d.name: (d / "cell.parquet").stat().st_mtime_ns for d in finished}

    calls.clear()
    monkeypatch.setattr(
        sweep_mod, "make_plans", lambda c, progress=None: calls.append(0) or make_plans(c)
    )
    table = run_sweep(config, out)
    assert len(calls) == 2  # only the two missing cells
    assert {d.name: (d / "cell.parquet").stat().st_mtime_ns for d in finished} == stamps
    pd.testing.assert_frame_equal(deterministic(table), deterministic(whole))


def test_simulated_cells_add_the_simulation_columns(tmp_path: Path) -> None:
    config = sweep_config(
        "sweep={simulate: true, axes: {battery: {kind: [linear, kibam]}}}",
        "battery.capacity_j=5",
        "simulation={missions: null, until: first_dead}",
    )
    out = tmp_path / "s"
    table = run_sweep(config, out)
    assert list(table["battery.kind"]) == ["linear"] * 2 + ["kibam"] * 2
    assert table.columns.is_unique and {"fnd_round", "fnd_days", "energy_max_j"} <= set(table)
    assert (table["fnd_round"] >= 1).all() and (table["rounds"] == table["fnd_round"]).all()
    assert list(table["battery"]) == list(table["battery.kind"])  # the simulator's own record
    straight, static = table[table["scheme"] == "straight"], table[table["scheme"] == "static"]
    assert (straight["fnd_round"].to_numpy() > static["fnd_round"].to_numpy()).all()
    for cell_id in table["cell_id"].unique():
        assert {"rounds.parquet", "lifetime.csv", "summary.csv"} <= {
            p.name for p in (out / "cells" / cell_id).iterdir()
        }
    assert (out / "lifetime_kind.png").is_file() and (out / "theta_kind.png").is_file()


def test_folder_of_another_config_needs_force(tmp_path: Path) -> None:
    out = tmp_path / "s"
    run_sweep(tiny(2), out)
    kept = {d.name: d.stat().st_mtime_ns for d in (out / "cells").iterdir()}
    bigger = tiny(3)
    with pytest.raises(OutputError, match="different config"):
        run_sweep(bigger, out)
    (out / "stray.txt").write_text("not ours")
    table = run_sweep(bigger, out, force=True)
    assert len(table) == 6 and (out / "stray.txt").read_text() == "not ours"  # not wsnsim's
    now = {d.name: d.stat().st_mtime_ns for d in (out / "cells").iterdir()}
    assert len(now) == 3 and all(now[k] == v for k, v in kept.items())  # shared cells kept
    run_sweep(tiny(1), out, force=True)
    assert len(list((out / "cells").iterdir())) == 1  # cells of the old grid removed
    with pytest.raises(OutputError, match="not written by wsnsim"):
        run_sweep(tiny(1), tmp_path)  # a folder with other things in it


def test_report_redraws_from_tables_only(tmp_path: Path, monkeypatch) -> None:
    out = tmp_path / "s"
    run_sweep(tiny(2), out)
    for png in out.glob("*.png"):
        png.unlink()
    monkeypatch.setattr(sweep_mod, "make_plans", lambda *a, **k: pytest.fail("recomputed"))
    paths = report(out)
    assert {p.name for p in paths} == {"theta_data_bits.png", "theta_data_bits.csv"}
    assert all(p.is_file() for p in paths)
    with pytest.raises(ConfigError, match="not a wsnsim output folder"):
        report(tmp_path)


def test_workers_must_be_positive(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="workers"):
        run_sweep(tiny(1), tmp_path / "s", workers=0)


# --------------------------------------------------------------------------- compute / store
def test_computed_cell_carries_its_files_and_writes_nothing_else(
    tmp_path: Path, monkeypatch
) -> None:
    """compute_cell writes only its own scratch folder (gone afterwards); store_cell the folder."""
    import tempfile

    scratch_root = tmp_path / "scratch"
    scratch_root.mkdir()
    monkeypatch.setattr(tempfile, "tempdir", str(scratch_root))
    monkeypatch.chdir(tmp_path)
    cell = expand(tiny(1))[0]
    output = sweep_mod.compute_cell(cell)
    assert list(scratch_root.iterdir()) == []
    assert sorted(p.name for p in tmp_path.iterdir()) == ["scratch"]
    assert {"plan_summary.csv", "cell.parquet", "static/plan.npz"} <= set(output.files)
    sweep_mod.store_cell(cell, tmp_path / "c", output)
    for name, data in output.files.items():
        assert (tmp_path / "c" / name).read_bytes() == data
    assert json.loads((tmp_path / "c" / "manifest.json").read_text())["config"] == (
        cell.config.model_dump(mode="json")
    )
    pd.testing.assert_frame_equal(pd.read_parquet(tmp_path / "c" / "cell.parquet"), output.rows)


STOP_AFTER_HALF_A_RESULT = """
import os, struct
from concurrent.futures import ProcessPoolExecutor
import multiprocessing
from wsnsim.workers import stop_workers

pool = ProcessPoolExecutor(1, mp_context=multiprocessing.get_context("spawn"))
assert pool.submit(pow, 2, 3).result() == 8
# what a worker killed while sending its result leaves: a header for 1000 bytes, then 10
os.write(pool._result_queue._writer.fileno(), struct.pack("!i", 1000) + b"x" * 10)
stop_workers(pool)
pool.shutdown(wait=True, cancel_futures=True)
print("stopped")
"""


def test_a_worker_killed_mid_result_does_not_hang_the_sweep() -> None:
    # in a child process: on a regression the hang is a timeout here, not a stuck pytest
    import subprocess
    import sys

    done = subprocess.run(
        [sys.executable, "-c", STOP_AFTER_HALF_A_RESULT],
        capture_output=True, text=True, timeout=60,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == "stopped"


def test_replicates_write_statistics_over_their_feasible_replicates(tmp_path: Path) -> None:
    config = load_config(
        PAPER,
        [
            "planner.schemes=[straight]",
            "sensors.positions_m=null",
            "sensors.random={count: 4, side_m: 1600}",
            "sweep.replicates=3",
            "sweep.axes={mission.duration_s: [45, 100]}",
        ],
    )
    table = run_sweep(config, tmp_path / "s")
    stats = pd.read_csv(tmp_path / "s" / "statistics.csv")
    assert list(stats["mission.duration_s"]) == [45, 100] and list(stats["n"]) == [3, 3]
    for row in stats.itertuples():
        cells = table[table["mission.duration_s"] == row[1]]
        ok = cells[cells["feasible"].astype(bool)]["theta_j"].astype(float)
        assert row.n_feasible == len(ok)
        if len(ok):  # recomputed here with pandas: mean and t interval over the feasible ones
            assert row.theta_j_mean == pytest.approx(ok.mean())
            half = 4.302652729911275 * ok.std() / 3**0.5 if len(ok) == 3 else None
            if half is not None:
                assert row.theta_j_ci_high == pytest.approx(ok.mean() + half)
    assert "solve_s_mean" not in stats and "seed_mean" not in stats
    assert "statistics.csv" in json.loads((tmp_path / "s" / "manifest.json").read_text())["files"]


def test_a_schedule_figure_redraws_from_a_cell_the_previous_release_wrote(tmp_path) -> None:
    """Its cells, resumed, hold schedule.csv with every (slot, node) pair, not the parquet."""
    from wsnsim.plan import load_plan

    config = load_config(
        PAPER.parent / "paper_fig1.yaml", ["sweep.axes={mission.duration_s: [50]}"]
    )
    out = tmp_path / "fig1"
    run_sweep(config, out)
    drawn = pd.read_csv(out / "fig1b.csv")
    (scheme,) = out.glob("cells/*/optimized")
    plan = load_plan(scheme / "plan.npz")
    k, m = plan.x.shape
    every = pd.DataFrame({"slot": np.tile(np.arange(m), k), "node": np.repeat(np.arange(k), m),
                          "x": plan.x.ravel(), "blocks": plan.blocks.ravel(),
                          "rate_bps_hz": plan.rate_bps_hz.ravel()})  # fmt: skip
    every.sort_values(["slot", "node"]).to_csv(scheme / "schedule.csv", index=False)
    (scheme / "schedule.parquet").unlink()
    (out / "fig1b.csv").unlink()
    report(out)
    assert 0 < len(drawn) < k * m
    pd.testing.assert_frame_equal(pd.read_csv(out / "fig1b.csv"), drawn)
