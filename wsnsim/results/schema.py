"""What a column and a table are, and how a declared table turns records into a DataFrame."""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from typing import Literal

import pandas as pd

__all__ = ["ALL", "SIMULATED", "Column", "Dtype", "Kind", "Table", "frame", "timing"]

Dtype = Literal["str", "bool", "int", "Int64", "float"]
Kind = Literal["exact", "float", "ignored"]
DTYPES: tuple[Dtype, ...] = ("str", "bool", "int", "Int64", "float")
KINDS: tuple[Kind, ...] = ("exact", "float", "ignored")

ALL = "every scheme"
SIMULATED = "every feasible scheme (simulated runs)"


@dataclass(frozen=True)
class Column:
    """One column: name, dtype, unit ("" when it has none), meaning, the rows it applies to,
    and how `wsnsim compare` treats it.

    dtype: `str`, `bool`, `int` (int64; float with NaN where a row has no value), `Int64`
    (nullable integer: empty where it does not apply) or `float`. kind: `exact` (text,
    flags, counts, ids, rounds must be equal), `float` (equal within a tolerance) or
    `ignored` (wall times: they differ from run to run); by default `float` for a float
    column and `exact` otherwise.
    """

    name: str
    dtype: Dtype
    unit: str
    meaning: str
    applies: str = ALL
    kind: Kind | None = None  # None: `float` for a float column, else `exact`

    def __post_init__(self) -> None:
        if self.kind is None:
            object.__setattr__(self, "kind", "float" if self.dtype == "float" else "exact")
        if self.dtype not in DTYPES or self.kind not in KINDS:
            raise ValueError(f"column {self.name!r}: dtype {self.dtype!r}, kind {self.kind!r}")


def timing(name: str, meaning: str) -> Column:
    """A wall-time column, s: ignored by comparisons."""
    return Column(name, "float", "s", meaning, kind="ignored")


@dataclass(frozen=True)
class Table:
    """One output table: where it is written, what a row is, its columns in order, and the
    columns that name a row (`keys`: scheme, round, node, ...)."""

    key: str
    files: str
    written_by: str
    row: str
    columns: tuple[Column, ...]
    note: str = ""
    keys: tuple[str, ...] = ("scheme",)

    def names(self) -> list[str]:
        return [c.name for c in self.columns]

    def column(self, name: str) -> Column | None:
        return next((c for c in self.columns if c.name == name), None)


def frame(
    table: Table, data: Mapping[str, object] | Iterable[Mapping[str, object]]
) -> pd.DataFrame:
    """`table` from columns (name -> array or scalar) or rows (name -> value each).

    Columns in declared order (a missing one is all NaN). Int64 columns are cast always;
    int and bool columns when the table has rows and the column no missing value (a column
    only feasible rows fill stays float, NaN elsewhere). Raises ValueError for a name
    `table` does not declare.
    """
    names = table.names()
    if isinstance(data, Mapping):
        given: set[str] = set(data)
        df = pd.DataFrame(data, columns=names)
    else:
        rows = list(data)
        given = {k for r in rows for k in r}
        df = pd.DataFrame(rows, columns=names)
    extra = sorted(given - set(names))
    if extra:
        raise ValueError(f"table {table.key!r}: undeclared columns {extra}")
    for c in table.columns:
        if c.dtype == "Int64":
            df[c.name] = df[c.name].astype("Int64")
        elif c.dtype in ("int", "bool") and len(df) and not df[c.name].isna().any():
            df[c.name] = df[c.name].astype("int64" if c.dtype == "int" else bool)
    return df
