"""The same sweep serially, on 2 local worker processes and on Dask gives identical tables."""

from __future__ import annotations

from pathlib import Path

import pandas as pd
import pytest

from tests.conftest import PAPER
from wsnsim.config import load_config
from wsnsim.sweep import deterministic, run_sweep

# 2 x 2 cells of the two LP baselines on a 40 s mission, planned and simulated for
# 3 missions: well under a second each
TINY = [
    "planner.schemes=[straight, static]",
    "mission.duration_s=40",
    "simulation.missions=3",
    "sweep.simulate=true",
    "sweep.axes.sensors.data_bits=[2.0e6, 4.0e6]",
    "sweep.axes.link.outage_target=[0.1, 0.001]",
]


@pytest.fixture(scope="module")
def config():
    return load_config(PAPER, TINY)


@pytest.fixture(scope="module")
def serial(config, tmp_path_factory) -> pd.DataFrame:
    return deterministic(run_sweep(config, tmp_path_factory.mktemp("serial") / "s"))


@pytest.fixture(scope="module")
def cluster():
    from dask.distributed import LocalCluster

    with LocalCluster(
        n_workers=2,
        threads_per_worker=1,
        processes=True,
        host="127.0.0.1",
        dashboard_address="127.0.0.1:0",
    ) as cluster:
        yield cluster


def same(table: pd.DataFrame, serial: pd.DataFrame) -> None:
    assert len(serial) == 8 and serial["feasible"].all() and (serial["rounds"] == 3).all()
    pd.testing.assert_frame_equal(deterministic(table), serial, check_exact=True)


def test_two_local_workers(config, serial, tmp_path) -> None:
    same(run_sweep(config, tmp_path / "s", workers=2), serial)


def test_dask_local_cluster_of_two_workers(config, serial, tmp_path) -> None:
    same(run_sweep(config, tmp_path / "s", workers=2, dask=True), serial)


def test_running_dask_cluster(config, serial, cluster, tmp_path) -> None:
    assert cluster.scheduler_address.startswith("tcp://127.0.0.1:")
    table = run_sweep(config, tmp_path / "s", scheduler=cluster.scheduler_address)
    same(table, serial)
    assert len(list((tmp_path / "s" / "cells").iterdir())) == 4


def test_dask_workers_elsewhere_write_nothing(
    config, serial, cluster, tmp_path, monkeypatch
) -> None:
    """Workers in another working directory (no shared folder): the client writes the cells."""
    import os

    from dask.distributed import Client

    client_dir, worker_dir = tmp_path / "client", tmp_path / "worker"
    client_dir.mkdir()
    worker_dir.mkdir()
    with Client(cluster.scheduler_address) as client:
        previous = client.run(os.getcwd)
        client.run(os.chdir, str(worker_dir))
        try:
            monkeypatch.chdir(client_dir)
            table = run_sweep(config, Path("s"), scheduler=cluster.scheduler_address)
            assert set(client.run(os.getcwd).values()) == {str(worker_dir)}
        finally:
            for address, cwd in previous.items():
                client.run(os.chdir, cwd, workers=[address])
    same(table, serial)
    assert len(list((client_dir / "s" / "cells").glob("[!.]*/cell.parquet"))) == 4
    assert list(worker_dir.iterdir()) == []


def test_cell_figures_in_the_chosen_formats_on_workers(tmp_path) -> None:
    """Worker processes draw a cell's own figures in the command's formats (they have not
    chosen any themselves); without cell_figures a simulated cell draws none."""
    from wsnsim.formats import figure_formats

    two = [*TINY[:4], "sweep.axes.sensors.data_bits=[2.0e6, 4.0e6]"]
    drawn, bare = load_config(PAPER, [*two, "sweep.cell_figures=true"]), load_config(PAPER, two)
    with figure_formats("png,svg"):
        run_sweep(drawn, tmp_path / "drawn", workers=2)
        run_sweep(bare, tmp_path / "bare", workers=2)
    for cell in (tmp_path / "drawn" / "cells").glob("[!.]*"):
        assert {p.name for p in cell.glob("alive.*")} == {"alive.png", "alive.svg"}
        assert (cell / "straight" / "schedule.svg").is_file()
    for cell in (tmp_path / "bare" / "cells").glob("[!.]*"):
        assert not list(cell.rglob("*.png")) and not list(cell.rglob("*.svg"))
