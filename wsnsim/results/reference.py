"""docs/outputs.md, generated from the declaration: `python -m wsnsim.results docs/outputs.md`."""

from __future__ import annotations

from pathlib import Path

from wsnsim.results.columns import TABLES

__all__ = ["output_reference", "write_output_reference"]

_PREAMBLE = """\
# Output reference

Every column of every table wsnsim writes: its meaning, unit and the rows it applies
to. Generated from `wsnsim.results.TABLES` (`python -m wsnsim.results docs/outputs.md`);
a test keeps both in step with the tables the code produces.

Nodes are numbered from 0 everywhere (tables and figures): the same index as in
`sensors.positions_m`, per-node config lists and the `Plan`'s arrays, so a table's
`node` can index them directly. The paper's SN k is node k - 1. Slots and sweep
cells also count from 0; rounds (missions) count from 1, so round r is the state after
r missions. Units are SI (J, s, m, bit) unless a column says otherwise; an empty unit
means a count, a ratio, a flag or text. Empty cells (`<NA>`, NaN) mean "does not apply
or was not reached".
"""


def output_reference() -> str:
    """docs/outputs.md: one section per table with a column table (Markdown)."""
    parts = [_PREAMBLE]
    for t in TABLES.values():
        parts.append(f"\n## {t.files}\n\nWritten by {t.written_by}; one row {t.row}.\n")
        if t.note:
            parts.append(f"\n{t.note}\n")
        parts.append("\n| column | unit | meaning | applies to |\n|---|---|---|---|\n")
        for c in t.columns:
            parts.append(f"| `{c.name}` | {c.unit or '–'} | {c.meaning} | {c.applies} |\n")
    return "".join(parts)


def write_output_reference(path: str | Path) -> Path:
    """Write `output_reference()` to `path`."""
    path = Path(path)
    path.write_text(output_reference())
    return path
