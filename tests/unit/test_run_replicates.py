"""`wsnsim run --replicates N` and `--format`: replicate seeds, intervals, figure formats."""

from __future__ import annotations

import json
import xml.etree.ElementTree as ET

import numpy as np
import pandas as pd
import pytest
from scipy import stats

from tests.conftest import PAPER
from wsnsim import replicates, sweep
from wsnsim.cli import main
from wsnsim.grid import WALL_TIME_COLUMNS, deterministic

SMALL = [
    "--set",
    "sensors={random: {count: 4, side_m: 1200}, data_bits: 10.0e6, tx_power_w: 0.1}",
    "--set",
    "planner.schemes=[straight, static]",
    "--set",
    "simulation.missions=3",
    "--set",
    "simulation.until=null",
    "--set",
    "simulation.delay=false",
]


def _run(out, *extra: str, quiet: bool = True) -> int:
    return main(["run", str(PAPER), "--out", str(out), *["-q"] * quiet, *SMALL, *extra])


@pytest.fixture(scope="module")
def replicated(tmp_path_factory):
    out = tmp_path_factory.mktemp("rep") / "run"
    assert _run(out, "--replicates", "3") == 0
    return out


def test_intervals_are_student_t_over_the_replicates(replicated) -> None:
    rows = pd.read_csv(replicated / "replicates.csv")
    assert list(rows.columns[:3]) == ["replicate", "seed", "scheme"]
    assert rows.groupby("scheme")["seed"].apply(list).to_dict() == {
        "static": [2018, 2019, 2020],
        "straight": [2018, 2019, 2020],
    }
    table = pd.read_csv(replicated / "statistics.csv").set_index("scheme")
    for scheme, group in rows.groupby("scheme"):
        for metric in ("theta_j", "energy_max_j", "outage_rate", "delivery_ratio"):
            x = group[metric].to_numpy()
            low, high = stats.t.interval(0.95, len(x) - 1, loc=x.mean(), scale=stats.sem(x))
            got = table.loc[scheme, [f"{metric}_{s}" for s in ("mean", "ci_low", "ci_high")]]
            np.testing.assert_allclose(got.to_numpy(float), [x.mean(), low, high], rtol=1e-12)
        assert table.loc[scheme, "n"] == 3 and table.loc[scheme, "n_feasible"] == 3
    assert rows.groupby("scheme")["theta_j"].nunique().min() == 3  # other layouts each time
    assert replicates.STATISTICS_TABLE == sweep.STATISTICS_TABLE  # one name, as a sweep's


def test_a_replicate_is_the_run_with_its_seed(replicated, tmp_path) -> None:
    assert _run(tmp_path / "one", "--seed", "2019") == 0
    for name in ("plan_summary.csv", "summary.csv", "lifetime.csv", "straight/trajectory.csv"):
        got = deterministic(pd.read_csv(replicated / "replicate_1" / name))
        pd.testing.assert_frame_equal(got, deterministic(pd.read_csv(tmp_path / "one" / name)))
    files = json.loads((replicated / "manifest.json").read_text())["files"]
    assert {"replicates.csv", "statistics.csv", "replicate_2/alive.png"} <= set(files)


def test_same_seed_same_tables(replicated, tmp_path, capsys) -> None:
    assert _run(tmp_path / "again", "--replicates", "3", quiet=False) == 0
    printed = capsys.readouterr().out.splitlines()
    header = printed[printed.index(next(p for p in printed if p.startswith("per replicate"))) + 1]
    assert header.split()[:3] == ["replicate", "seed", "scheme"]
    for name in ("replicates.csv", "statistics.csv"):
        again = pd.read_csv(tmp_path / "again" / name)
        first = pd.read_csv(replicated / name)
        wall = [c for c in first if c.startswith(tuple(WALL_TIME_COLUMNS))]
        pd.testing.assert_frame_equal(again.drop(columns=wall), first.drop(columns=wall))


@pytest.mark.parametrize("n", ["0", "-2", "two"])
def test_bad_replicates_exit_2_with_one_line(n, tmp_path, capsys) -> None:
    assert _run(tmp_path / "out", "--replicates", n) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--replicates" in err
    assert not (tmp_path / "out").exists()


def test_format_png_and_svg_writes_both(tmp_path) -> None:
    out = tmp_path / "run"
    assert _run(out, "--format", "png,svg") == 0
    files = set(json.loads((out / "manifest.json").read_text())["files"])
    for stem in ("trajectories", "alive", "energy_by_state", "straight/schedule"):
        assert {f"{stem}.png", f"{stem}.svg"} <= files
        assert ET.parse(out / f"{stem}.svg").getroot().tag.endswith("svg")
    assert (out / "alive.png").read_bytes().startswith(b"\x89PNG")
    assert main(["report", str(out), "--format", "pdf", "-q"]) == 0
    files = set(json.loads((out / "manifest.json").read_text())["files"])
    assert "alive.pdf" in files and (out / "alive.pdf").read_bytes().startswith(b"%PDF")
    assert not any(p.name.endswith(".tmp") for p in out.rglob("*"))


def test_bad_format_exits_2_naming_the_allowed(tmp_path, capsys) -> None:
    assert _run(tmp_path / "out", "--format", "png,jpg") == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "'jpg'" in err and "png, pdf, svg" in err


def test_report_redraws_every_replicate(replicated) -> None:
    assert main(["report", str(replicated), "--format", "svg", "-q"]) == 0
    files = set(json.loads((replicated / "manifest.json").read_text())["files"])
    for r in range(3):
        assert {f"replicate_{r}/alive.svg", f"replicate_{r}/straight/schedule.svg"} <= files
