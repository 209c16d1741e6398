"""The file formats figures are written in: PNG unless chosen otherwise (`--format png,svg`).

    with figure_formats(["png", "svg"]):
        wsnsim.run(...)  # every figure drawn here: its .png and its .svg

Light to import (no matplotlib): the command line sets the formats before anything draws.
The choice holds in this thread and process only (a `ContextVar`), never globally.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from contextvars import ContextVar
from pathlib import Path

__all__ = ["FIGURE_FORMATS", "chosen_formats", "figure_formats", "figure_paths", "parse_formats"]

FIGURE_FORMATS = ("png", "pdf", "svg")
_chosen: ContextVar[tuple[str, ...]] = ContextVar("wsnsim_figure_formats", default=("png",))


def parse_formats(formats: str | Sequence[str]) -> tuple[str, ...]:
    """`"png,svg"` (or a sequence) as formats, in order, each once; ValueError (one line,
    naming the allowed formats) for an unknown or no format."""
    names = formats.split(",") if isinstance(formats, str) else list(formats)
    chosen = tuple(dict.fromkeys(n.strip().lower() for n in names if n.strip()))
    allowed = ", ".join(FIGURE_FORMATS)
    bad = [n for n in chosen if n not in FIGURE_FORMATS]
    if bad or not chosen:
        what = f"{bad[0]!r} is not a figure format" if bad else "no figure format given"
        raise ValueError(f"{what}; allowed: {allowed} (several comma separated, e.g. png,svg)")
    return chosen


@contextmanager
def figure_formats(formats: str | Sequence[str]) -> Iterator[tuple[str, ...]]:
    """Within the block every figure is written in each of `formats` (see `parse_formats`)."""
    token = _chosen.set(parse_formats(formats))
    try:
        yield _chosen.get()
    finally:
        _chosen.reset(token)


def chosen_formats() -> tuple[str, ...]:
    """The figure formats in force: ("png",) unless `figure_formats` chose others."""
    return _chosen.get()


def figure_paths(path: str | Path) -> list[Path]:
    """The files a figure meant for `path` is written to: its suffix replaced by each
    chosen format's (`trajectories.png` -> `trajectories.png`, `trajectories.svg`)."""
    path = Path(path)
    return [path.with_suffix(f".{fmt}") for fmt in chosen_formats()]
