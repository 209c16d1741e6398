"""The column reference (wsnsim.results.TABLES, docs/outputs.md) against the tables the
code writes: every column produced is documented, nothing documented is missing."""

from __future__ import annotations

from pathlib import Path

import pandas as pd
import pytest

import wsnsim.results as results
from tests.conftest import PAPER, ROOT
from wsnsim.config import load_config
from wsnsim.pipeline import make_plans
from wsnsim.results import (
    SWEEP_INCLUDES,
    TABLES,
    output_reference,
    plan_summary,
    schedule_table,
    trajectory_table,
)
from wsnsim.simulation import simulate
from wsnsim.sweep import run_sweep

QUICK = ["planner.schemes=[straight, static]", "mission.duration_s=40"]
REGENERATE = "then run `python -m wsnsim.results docs/outputs.md`"


def _mismatch(key: str, produced: list[str], documented: list[str]) -> str:
    """Exactly what to add to or remove from `TABLES[key]`, or "" when they agree."""
    missing = [c for c in produced if c not in documented]
    extra = [c for c in documented if c not in produced]
    lines = []
    if missing:
        lines.append(
            f"table {key!r} produces columns nobody documented: {missing}. In "
            f"wsnsim/results/columns.py add to TABLES[{key!r}].columns, in table order, "
            + ", ".join(
                f'Column("{c}", "<dtype>", "<unit or empty>", "<meaning>", "<rows>")'
                for c in missing
            )
        )
    if extra:
        lines.append(f"table {key!r} no longer produces {extra}: remove them from TABLES[{key!r}]")
    return "\n".join([*lines, REGENERATE]) if lines else ""


@pytest.fixture(scope="module")
def tables(tmp_path_factory) -> dict[str, pd.DataFrame]:
    config = load_config(PAPER, [*QUICK, "simulation.missions=2", "simulation.until=null"])
    plans = make_plans(config)
    sim = simulate(config, plans)
    return {
        "plan_summary": plan_summary(plans),
        "trajectory": trajectory_table(plans[0]),
        "schedule": schedule_table(plans[0]),
        "rounds": sim.rounds,
        "lifetime": sim.lifetime,
        "summary": sim.summary,
        "delay": sim.delay,
    }


@pytest.mark.parametrize("key", ["plan_summary", "trajectory", "schedule", "rounds", "lifetime", "summary", "delay"])  # fmt: skip
def test_reference_covers_exactly_the_columns_of_each_table(tables, key) -> None:
    produced = list(tables[key].columns)
    # a one-UAV run: the columns of several UAVs only are absent by design
    documented = [
        c.name for c in TABLES[key].columns if not c.applies.startswith("several UAVs only")
    ]
    assert not _mismatch(key, produced, documented), _mismatch(key, produced, documented)
    assert produced == documented, f"TABLES[{key!r}]: put the columns in table order {produced}"


PANDAS_DTYPES = {"str": ("str", "object"), "bool": ("bool",), "int": ("int64",),
                 "Int64": ("Int64",), "float": ("float64",)}  # fmt: skip


@pytest.mark.parametrize("key", ["plan_summary", "trajectory", "schedule", "rounds", "lifetime", "summary", "delay"])  # fmt: skip
def test_tables_have_the_declared_dtypes(tables, key) -> None:
    wrong = {
        c.name: (c.dtype, str(tables[key][c.name].dtype))
        for c in TABLES[key].columns
        if c.name in tables[key] and str(tables[key][c.name].dtype) not in PANDAS_DTYPES[c.dtype]
    }
    assert not wrong, f"TABLES[{key!r}]: declared and produced dtypes differ: {wrong}"


def test_every_column_has_a_comparison_kind_and_wall_times_are_ignored() -> None:
    for table in TABLES.values():
        for c in table.columns:
            assert c.kind in ("exact", "float", "ignored"), (table.key, c.name)
            assert (c.kind == "ignored") == (c.name in ("solve_s", "solver_s")), c.name
            assert c.kind != "exact" or c.dtype != "float", c.name
        included = SWEEP_INCLUDES if table.key == "sweep" else ()
        names = {*table.names(), *(c for k in included for c in TABLES[k].names())}
        assert set(table.keys) <= names, table.key


def test_reference_covers_the_sweep_table(tmp_path: Path) -> None:
    overrides = [
        *QUICK,
        "planner.schemes=[straight]",
        "simulation.missions=1",
        "simulation.until=null",
        "sweep.axes.sensors.data_bits=[1.0e6, 2.0e6]",
        "sweep.simulate=true",
    ]
    table = run_sweep(load_config(PAPER, overrides), tmp_path / "sweep")
    own = [c for c in TABLES["sweep"].names() if c != "<swept key>"]
    included = [c for k in SWEEP_INCLUDES for c in TABLES[k].names()]
    documented = list(dict.fromkeys([*own, "sensors.data_bits", *included]))
    produced = list(table.columns)
    assert not _mismatch("sweep", produced, documented), _mismatch("sweep", produced, documented)


def test_every_column_list_of_results_is_documented() -> None:
    """New tables' column lists (`*_COLUMNS` in wsnsim.results) need a Table too."""
    documented = {c for t in TABLES.values() for c in t.names()}
    lists = {
        name: value
        for name, value in vars(results).items()
        if (name.endswith("_COLUMNS") or name == "SIMULATION_PARAMETERS")
        and isinstance(value, list)
    }
    assert "ROUNDS_COLUMNS" in lists  # the scan sees the lists
    for name, columns in lists.items():
        missing = [c for c in columns if c not in documented]
        assert not missing, (
            f"wsnsim.results.{name} has columns {missing} that no Table documents: add a "
            f"Table (or its Column entries) for them to TABLES in wsnsim/results/columns.py, "
            + REGENERATE
        )


def test_docs_outputs_md_is_generated_from_the_registry() -> None:
    text = (ROOT / "docs" / "outputs.md").read_text()
    assert text == output_reference(), f"docs/outputs.md is out of date: {REGENERATE}"


def test_reference_has_unit_and_meaning_for_every_column() -> None:
    for table in TABLES.values():
        assert len(set(table.names())) == len(table.names()), table.key
        for c in table.columns:
            assert c.meaning and c.applies, (table.key, c.name)
            if c.name.endswith("_j"):
                assert c.unit == "J", (table.key, c.name)
            if c.name.endswith("_s") and c.name not in ("lnd_s", "fnd_s", "hnd_s"):
                assert c.unit == "s", (table.key, c.name)
