"""Compare a run with a golden run, table by table: `wsnsim compare` and `wsnsim.testing`.

Each column is compared as its declaration says (`wsnsim.results.TABLES`): `exact`
columns (text, flags, counts, rounds, ids) must be equal, `float` columns equal within
`|run - golden| <= atol + rtol |golden|`, `ignored` ones (wall times) are skipped. Rows are
matched by the table's key columns (scheme, round, node, ...) when both tables have them
and they name each row once, else by position. Two folders compare only when wsnsim wrote
both (a readable manifest.json), for the same command and config (unless allowed) and the
run holds every table the golden lists.
"""

from __future__ import annotations

import math
import os
import shutil
import tempfile
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path, PurePosixPath
from typing import Any

import numpy as np
import pandas as pd

from wsnsim.config import ConfigError
from wsnsim.outputs import MANIFEST, output_lock, owned_files, read_manifest
from wsnsim.results import TABLES, Table

__all__ = [
    "ATOL",
    "RTOL",
    "Comparison",
    "Difference",
    "TableComparison",
    "compare_folders",
    "compare_frames",
    "config_changes",
    "listed_files",
    "listed_tables",
    "read_run",
    "update_golden",
]

RTOL = 1e-6  # solvers and platforms agree far better on the paper's designs (1e-9 and below)
ATOL = 1e-9  # for values that should be zero (schedule shares, gaps to the bound)
SHOWN_ROWS = 5  # differing rows printed per column, worst first
KEPT_ROWS = 100  # differing rows kept per column (all are counted)
TABLE_SUFFIXES = (".csv", ".parquet")
SWEEP_FILES = (".csv", ".parquet", ".png")  # what a sweep writes at its top (no file list)
_INFERRED_KEYS = ("cell", "scheme", "round", "node", "slot")


@dataclass(frozen=True)
class Difference:
    """One value (or one structural fact) that differs between run and golden."""

    column: str
    row: str  # e.g. "scheme=optimized, node=2"; "" for a whole-table difference
    run: object
    golden: object
    rel: float  # relative difference |run - golden| / |golden|; inf for text or structure

    def line(self) -> str:
        where = f"{self.row}: " if self.row else ""
        rel = "" if math.isinf(self.rel) else f" (rel {self.rel:.3g})"
        return f"{where}run {_show(self.run)}, golden {_show(self.golden)}{rel}"


@dataclass
class TableComparison:
    """The differences of one table, worst first within each column."""

    name: str  # file, e.g. "optimized/trajectory.csv"
    rows: int
    problems: list[str] = field(default_factory=list)  # structure: rows, columns missing
    differences: list[Difference] = field(default_factory=list)  # the worst KEPT_ROWS a column
    counts: dict[str, int] = field(default_factory=dict)  # rows that differ, per column

    @property
    def same(self) -> bool:
        return not self.problems and not self.differences

    def render(self, shown: int = SHOWN_ROWS) -> list[str]:
        """Lines describing what differs ([] when nothing does)."""
        if self.same:
            return []
        lines = [f"{self.name}:"] + [f"  {p}" for p in self.problems]
        by_column: dict[str, list[Difference]] = {}
        for d in self.differences:
            by_column.setdefault(d.column, []).append(d)
        for column, diffs in sorted(by_column.items(), key=lambda kv: -kv[1][0].rel):
            worst = "" if math.isinf(diffs[0].rel) else f", worst rel {diffs[0].rel:.3g}"
            n = self.counts.get(column, len(diffs))
            lines.append(f"  column {column}: {n} of {self.rows} rows differ{worst}")
            lines += [f"    {d.line()}" for d in diffs[:shown]]
            if n > shown:
                lines.append(f"    ... and {n - shown} more")
        return lines


@dataclass
class Comparison:
    """A run against a golden run: every compared table, the config keys that differ."""

    run: Path
    golden: Path
    rtol: float
    atol: float
    tables: list[TableComparison] = field(default_factory=list)
    config_changes: list[str] = field(default_factory=list)  # allowed ones
    notes: list[str] = field(default_factory=list)

    @property
    def same(self) -> bool:
        return all(t.same for t in self.tables)

    def verdict(self) -> str:
        tol = f"rtol {self.rtol:g}, atol {self.atol:g}"
        if self.same:
            return f"same: {len(self.tables)} tables of {self.run} match {self.golden} ({tol})"
        bad = [t.name for t in self.tables if not t.same]
        return (
            f"different: {len(bad)} of {len(self.tables)} tables of {self.run} differ from "
            f"{self.golden} ({tol}): {', '.join(bad)}"
        )

    def render(self) -> str:
        lines = [f"config differs (allowed): {c}" for c in self.config_changes] + self.notes
        for t in self.tables:
            lines += t.render()
        return "\n".join([*lines, self.verdict()])


def _show(value: object) -> str:
    if isinstance(value, float | np.floating):
        return f"{float(value):.10g}"
    return repr(value) if isinstance(value, str) else str(value)


# --------------------------------------------------------------------------- tables
def _kinds(table: Table | None, columns: Iterable[str], frame: pd.DataFrame) -> dict[str, str]:
    """Each column's kind: from `table`, else from any table declaring that name (the sweep
    table and figure data repeat other tables' columns), else float for a float column."""
    declared = {c.name: c.kind for t in TABLES.values() for c in t.columns}
    if table is not None:
        declared |= {c.name: c.kind for c in table.columns}
    return {
        c: str(declared.get(c) or ("float" if pd.api.types.is_float_dtype(frame[c]) else "exact"))
        for c in columns
    }


def _numeric(s: pd.Series) -> np.ndarray | None:
    """`s` as float64 (missing: NaN), or None when it is not numeric (text, mixed)."""
    if pd.api.types.is_bool_dtype(s) or not pd.api.types.is_numeric_dtype(s):
        return None
    return s.to_numpy(dtype=float, na_value=np.nan)


def _column(
    run: pd.Series, golden: pd.Series, kind: str, rtol: float, atol: float
) -> tuple[np.ndarray, np.ndarray]:
    """(mask of rows that differ, relative differences) of two aligned columns."""
    a, b = _numeric(run), _numeric(golden)
    if a is None or b is None:  # text, flags: equal values, and missing where missing
        ra, gb = run.isna().to_numpy(), golden.isna().to_numpy()
        text = run.to_numpy(dtype=object) != golden.to_numpy(dtype=object)
        bad = (ra != gb) | (~ra & ~gb & text)
        return bad, np.where(bad, np.inf, 0.0)
    both_nan = np.isnan(a) & np.isnan(b)
    with np.errstate(all="ignore"):
        diff = np.abs(a - b)
        rel = np.where(diff == 0, 0.0, diff / np.abs(b))
        if kind == "float":
            bad = ~(np.isclose(a, b, rtol=rtol, atol=atol) | both_nan)
        else:
            bad = ~((a == b) | both_nan)
    rel = np.where(bad & np.isnan(rel), np.inf, rel)
    return bad, np.nan_to_num(rel, nan=0.0, posinf=np.inf)


def _align(
    run: pd.DataFrame, golden: pd.DataFrame, keys: Sequence[str], result: TableComparison
) -> tuple[pd.DataFrame, pd.DataFrame, Callable[[int], str]]:
    """The rows both tables have, in the golden's order, and a function naming row i."""
    keys = [k for k in keys if k in run and k in golden]
    if not keys or run.duplicated(keys).any() or golden.duplicated(keys).any():
        if len(run) != len(golden):
            result.problems.append(f"{len(run)} rows, golden {len(golden)}")
        n = min(len(run), len(golden))
        run, golden = run.iloc[:n].reset_index(drop=True), golden.iloc[:n].reset_index(drop=True)
        return run, golden, _namer(golden, keys, positional=True)
    r_ix = pd.MultiIndex.from_frame(run[keys].astype(str))
    g_ix = pd.MultiIndex.from_frame(golden[keys].astype(str))
    for rows, where in ((g_ix.difference(r_ix, sort=False), "golden"),
                        (r_ix.difference(g_ix, sort=False), "run")):  # fmt: skip
        if len(rows):
            shown = "; ".join(_name(keys, t) for t in rows[:SHOWN_ROWS])
            more = f" and {len(rows) - SHOWN_ROWS} more" if len(rows) > SHOWN_ROWS else ""
            other = "run" if where == "golden" else "golden"
            result.problems.append(
                f"{len(rows)} rows only in the {where} (not in the {other}): {shown}{more}"
            )
    common = g_ix[g_ix.isin(r_ix)]
    pos_r = pd.Series(np.arange(len(run)), index=r_ix).loc[common].to_numpy()
    pos_g = pd.Series(np.arange(len(golden)), index=g_ix).loc[common].to_numpy()
    run, golden = run.iloc[pos_r].reset_index(drop=True), golden.iloc[pos_g].reset_index(drop=True)
    return run, golden, _namer(golden, keys)


def _namer(golden: pd.DataFrame, keys: list[str], positional: bool = False) -> Callable[[int], str]:
    """Row i's name: its key columns (`scheme=optimized, round=3, node=1`), with its position
    when rows are matched by position."""
    values = [golden[k].to_numpy() for k in keys]

    def name(i: int) -> str:
        text = _name(keys, [v[i] for v in values])
        return f"row {i}, {text}" if positional and text else f"row {i}" if positional else text

    return name


def _name(keys: Sequence[str], values: Iterable[object]) -> str:
    text = lambda v: _show(v) if isinstance(v, float | np.floating) else str(v)  # noqa: E731
    return ", ".join(f"{k}={text(v)}" for k, v in zip(keys, values, strict=True))


def compare_frames(
    run: pd.DataFrame,
    golden: pd.DataFrame,
    table: str | Table | None = None,
    rtol: float = RTOL,
    atol: float = ATOL,
    name: str = "",
    keys: Sequence[str] | None = None,
    subset: bool = False,
) -> TableComparison:
    """Compare a table with its golden copy, column by column as `table` declares them.

    `table`: a key of `TABLES` (or a Table) giving each column's kind and the key columns
    rows are matched by (`keys` overrides them); unknown columns are compared as floats when
    float, else exactly. Only the golden's columns are compared; with `subset` (a golden that
    keeps a selection of columns) columns only the run has are not a difference.
    """
    t = TABLES.get(table) if isinstance(table, str) else table
    result = TableComparison(name or (t.key if t else "table"), len(golden))
    keys = list(keys if keys is not None else t.keys if t else _inferred_keys(golden))
    kinds = _kinds(t, golden.columns, golden)
    missing = [c for c in golden.columns if c not in run and kinds[c] != "ignored"]
    extra = [c for c in run.columns if c not in golden and not subset]
    if missing:
        result.problems.append(f"columns missing from the run: {missing}")
    if extra:
        result.problems.append(f"columns the golden does not have: {extra}")
    run, golden, rows = _align(run, golden, keys, result)
    for c, kind in kinds.items():
        if kind == "ignored" or c not in run:
            continue
        bad, rel = _column(run[c], golden[c], kind, rtol, atol)
        where = np.flatnonzero(bad)
        if len(where):
            result.counts[c] = len(where)
            worst = where[np.argsort(-rel[where], kind="stable")[:KEPT_ROWS]]
            result.differences += [
                Difference(c, rows(int(i)), run[c].iloc[i], golden[c].iloc[i], float(rel[i]))
                for i in worst
            ]
    return result


def _inferred_keys(frame: pd.DataFrame) -> list[str]:
    return [k for k in _INFERRED_KEYS if k in frame]


def _table_of(path: str) -> Table | None:
    """The declared table a file holds (`optimized/trajectory.csv`: trajectory), if any."""
    return TABLES.get(PurePosixPath(path).stem)


# --------------------------------------------------------------------------- folders
def read_run(folder: Path, what: str = "RUN") -> dict[str, Any]:
    """The manifest of a folder wsnsim wrote (ConfigError, one line, for anything else)."""
    folder = Path(folder)
    if not folder.is_dir():
        raise ConfigError(f"{what} {folder}: no such folder")
    if not (folder / MANIFEST).is_file():
        raise ConfigError(f"{what} {folder}: not written by wsnsim (no {MANIFEST})")
    record = read_manifest(folder)
    if record is None:
        raise ConfigError(f"{what} {folder}: {MANIFEST} does not parse as a JSON object")
    if not isinstance(record.get("command"), str) or not isinstance(record.get("config"), dict):
        raise ConfigError(f"{what} {folder}: {MANIFEST} has no command and config of wsnsim")
    return record


def listed_files(folder: Path, record: Mapping[str, Any]) -> list[str]:
    """The files a wsnsim folder holds: its manifest's list, or a sweep's top-level files."""
    files = owned_files(folder)
    if files is not None:
        return files
    if record.get("command") == "sweep" and "files" not in record:
        return sorted(
            p.name
            for p in Path(folder).iterdir()
            if p.suffix in SWEEP_FILES and p.is_file() and not p.is_symlink()
        )
    raise ConfigError(f"{folder}: {MANIFEST} does not list the files of the folder")


def listed_tables(folder: Path, record: Mapping[str, Any]) -> list[str]:
    """The tables (CSV, Parquet) among a folder's files; sweep.csv only without sweep.parquet
    (it is its copy)."""
    tables = [f for f in listed_files(folder, record) if PurePosixPath(f).suffix in TABLE_SUFFIXES]
    if "sweep.parquet" in tables:
        tables = [f for f in tables if f != "sweep.csv"]
    return tables


def config_changes(run: Any, golden: Any, prefix: str = "") -> list[str]:
    """Dotted config keys whose values differ, each with both values."""
    if isinstance(run, dict) and isinstance(golden, dict):
        out = []
        for key in [*golden, *(k for k in run if k not in golden)]:
            path = f"{prefix}.{key}" if prefix else str(key)
            if key not in run or key not in golden:
                where = "the golden" if key in golden else "the run"
                out.append(f"{path}: only in {where}")
            else:
                out += config_changes(run[key], golden[key], path)
        return out
    return [] if run == golden else [f"{prefix}: run {_short(run)}, golden {_short(golden)}"]


def _short(value: object, width: int = 60) -> str:
    text = repr(value)
    return text if len(text) <= width else text[: width - 3] + "..."


def _read_table(path: Path) -> pd.DataFrame:
    try:
        return pd.read_parquet(path) if path.suffix == ".parquet" else pd.read_csv(path)
    except (OSError, ValueError, pd.errors.ParserError, UnicodeDecodeError) as err:
        first = (str(err).splitlines() or [type(err).__name__])[0][:120]
        raise ConfigError(f"{path}: cannot read the table ({first})") from None


def _chosen(common: list[str], tables: Sequence[str] | None) -> list[str]:
    """The tables `--tables` names (a file, its name without suffix or a table key)."""
    if not tables:
        return common
    names = lambda f: {f, PurePosixPath(f).name, PurePosixPath(f).stem}  # noqa: E731
    unknown = [t for t in tables if not any(t in names(f) for f in common)]
    if unknown:
        raise ConfigError(
            f"--tables: {', '.join(unknown)}: not among the tables both folders hold "
            f"({', '.join(common)})"
        )
    return [f for f in common if names(f) & set(tables)]


def compare_folders(
    run: Path,
    golden: Path,
    rtol: float = RTOL,
    atol: float = ATOL,
    tables: Sequence[str] | None = None,
    allow_config_change: bool = False,
) -> Comparison:
    """Compare every table both folders list. Raises ConfigError (one line) when they do not
    compare: a folder wsnsim did not write, another command, another config (unless
    `allow_config_change`), a table of the golden missing from the run, a table unreadable."""
    run, golden = Path(run), Path(golden)
    if not (rtol >= 0 and atol >= 0):
        raise ConfigError(f"--rtol, --atol: must be >= 0 (got {rtol}, {atol})")
    mine, theirs = read_run(run, "RUN"), read_run(golden, "GOLDEN")
    if mine["command"] != theirs["command"]:
        raise ConfigError(
            f"RUN {run} holds `wsnsim {mine['command']}` results, GOLDEN {golden} "
            f"`wsnsim {theirs['command']}` ones: they do not compare"
        )
    changes = config_changes(mine["config"], theirs["config"])
    if changes and not allow_config_change:
        raise ConfigError(
            f"RUN {run} and GOLDEN {golden} were made with different configs: "
            + "; ".join(changes)
            + " (--allow-config-change compares them anyway)"
        )
    ours, golden_tables = listed_tables(run, mine), listed_tables(golden, theirs)
    missing = [f for f in golden_tables if f not in ours]
    if missing:
        raise ConfigError(f"RUN {run}: has no {', '.join(missing)} (the golden has)")
    result = Comparison(run, golden, rtol, atol, config_changes=changes)
    new = [f for f in ours if f not in golden_tables]
    if new:
        result.notes.append(f"not in the golden, not compared: {', '.join(new)}")
    for f in _chosen(golden_tables, tables):
        a, b = _read_table(run / f), _read_table(golden / f)
        result.tables.append(compare_frames(a, b, _table_of(f), rtol, atol, name=f))
    return result


# --------------------------------------------------------------------------- golden update
def _no_symlink(root: Path, rel: str) -> Path:
    """`root/rel`, refused (ConfigError) when it or a folder on the way is a symlink."""
    path = root
    for part in PurePosixPath(rel).parts:
        path = path / part
        if path.is_symlink():
            raise ConfigError(f"{path}: is a symlink; wsnsim never copies through one")
    return path


def _copy(src: Path, dst: Path) -> None:
    """Copy the regular file `src` (never through a symlink) to `dst`."""
    dst.parent.mkdir(parents=True, exist_ok=True)
    fd = os.open(src, os.O_RDONLY | os.O_NOFOLLOW)
    with os.fdopen(fd, "rb") as f, open(dst, "xb") as g:
        shutil.copyfileobj(f, g)


def _golden_files(golden: Path, command: str) -> list[str]:
    """The files of an existing golden that an update may replace ([] for a new one)."""
    if golden.is_symlink():
        raise ConfigError(f"GOLDEN {golden}: is a symlink; give the folder itself")
    if not golden.exists() or (golden.is_dir() and not any(golden.iterdir())):
        return []
    record = read_run(golden, "GOLDEN")  # refuses a folder wsnsim did not write
    if record["command"] != command:
        raise ConfigError(
            f"GOLDEN {golden}: holds `wsnsim {record['command']}` results, not `wsnsim "
            f"{command}` ones; choose another folder"
        )
    return listed_files(golden, record)


def update_golden(run: Path, golden: Path) -> list[str]:
    """Write (or refresh) `golden` from `run`: the files run's manifest lists (a sweep: its
    top-level tables and figures, not its cells), then the manifest itself. Only the files
    the old golden lists are replaced or deleted; a folder wsnsim did not write, another
    command's, and symlinks are refused (ConfigError). Returns the files copied."""
    run, golden = Path(run), Path(golden)
    record = read_run(run, "RUN")
    listed = record.get("files")
    for f in listed if isinstance(listed, list) else []:  # a listed link: refused, not skipped
        if isinstance(f, str):
            _no_symlink(run, f)
    files = listed_files(run, record)
    where, src = golden.resolve(), run.resolve()
    if where == src or src in where.parents or where in src.parents:
        raise ConfigError(f"GOLDEN {golden}: is (or overlaps) RUN {run}; give another folder")
    sources = [_no_symlink(run, f) for f in files]
    golden.parent.mkdir(parents=True, exist_ok=True)
    with output_lock(golden):
        old = _golden_files(golden, record["command"])
        tmp = Path(tempfile.mkdtemp(prefix=f".{golden.name}.golden-", dir=golden.parent))
        try:
            for f, path in zip(files, sources, strict=True):
                _copy(path, tmp / f)
            _copy(_no_symlink(run, MANIFEST), tmp / MANIFEST)
            _install(tmp, golden, old, files)
        finally:
            shutil.rmtree(tmp, ignore_errors=True)
    return files


def _install(tmp: Path, golden: Path, old: list[str], new: list[str]) -> None:
    """Move the copied files in; delete the old golden's files the new one lacks; the
    manifest last, so an interrupted update leaves the old manifest (and compares different)."""
    if not golden.exists() or not any(golden.iterdir()):
        golden.mkdir(exist_ok=True)
    for f in new:
        _no_symlink(golden, str(PurePosixPath(f).parent))
        (golden / f).parent.mkdir(parents=True, exist_ok=True)
        os.replace(tmp / f, golden / f)
    for f in set(old) - set(new):
        path = _no_symlink(golden, f)
        path.unlink(missing_ok=True)
        for parent in path.parents:
            if parent == golden or any(parent.iterdir()):
                break
            parent.rmdir()
    os.replace(tmp / MANIFEST, golden / MANIFEST)
