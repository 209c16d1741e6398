"""The sweep section: a grid of config overrides, and the figures drawn from it."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, Literal

from pydantic import Field, PositiveInt, field_validator, model_validator

from wsnsim.config.base import MAX_AXIS_VALUES, MAX_SWEEP_CELLS, _Frozen
from wsnsim.config.sections import Scheme


class Range(_Frozen):
    """`num` values from `start` to `stop`, both included; geometrically spaced when `log`."""

    start: float = Field(description="first value")
    stop: float = Field(description="last value")
    num: PositiveInt = Field(le=MAX_AXIS_VALUES, description="number of values")
    log: bool = Field(default=False, description="geometric spacing (then start, stop > 0)")

    @model_validator(mode="after")
    def _log_positive(self) -> Range:
        if self.log and not (self.start > 0 and self.stop > 0):
            raise ValueError("a log range needs start > 0 and stop > 0")
        return self

    def values(self) -> tuple[float, ...]:
        """The values, rounded to 12 significant digits (a log range hits 0.01, not 0.0100...02)."""
        import numpy as np

        space = np.geomspace if self.log else np.linspace
        return tuple(float(f"{v:.12g}") for v in space(self.start, self.stop, self.num))


class SweepFigure(_Frozen):
    """A figure that `wsnsim.report` draws from a sweep's tables."""

    kind: Literal["theta", "lifetime", "uav_energy", "trajectories", "schedule", "front"] = Field(
        description="theta, lifetime or the UAVs' propulsion energy against a swept key; the "
        "plans' trajectories or schedule; front: theta against uav_energy_j, one line per "
        "value of the other axes"
    )
    x: str | None = Field(
        default=None, description="theta, lifetime, front: the swept key (default: the only axis)"
    )
    scheme: Scheme = Field(default="optimized", description="trajectories, schedule: whose plans")
    where: dict[str, Any] = Field(
        default={}, description="swept key -> value: the cells drawn (schedule: exactly one)"
    )
    name: str | None = Field(
        default=None, description="file stem in the sweep folder (default <kind>_<x>)"
    )
    title: str | None = Field(default=None, description="theta, lifetime, trajectories: the title")


def _flat_axes(axes: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    """Nested sections to dotted keys, so `--set sweep.axes.link.outage_target=[...]` works."""
    out: dict[str, Any] = {}
    for key, value in axes.items():
        if isinstance(value, Mapping) and not {"start", "num"} & value.keys():
            out.update(_flat_axes(value, f"{prefix}{key}."))
        else:
            out[f"{prefix}{key}"] = value
    return out


class Sweep(_Frozen):
    """A grid of config overrides: every combination of the axes, each run `replicates` times.

    Replicate r of a cell runs with the scenario seed `seed + r`, from which the
    random layout and the fading draws are spawned.
    """

    axes: dict[str, Range | tuple[Any, ...]] = Field(
        default={},
        description="dotted config key -> a list of values or a range {start, stop, num, log}; "
        "the last key varies fastest",
    )
    replicates: PositiveInt = Field(
        default=1,
        le=MAX_SWEEP_CELLS,
        description="runs of each cell, with seeds seed, seed + 1, ...",
    )
    simulate: bool = Field(
        default=False, description="plan only (false) or plan and simulate each cell"
    )
    cell_figures: bool = Field(
        default=False,
        description=(
            "also draw each cell's own figures: the plan's (about 0.6 s a cell) and, with "
            "simulate, the simulation's (about 0.5 s); `wsnsim report` draws them later"
        ),
    )
    figures: tuple[SweepFigure, ...] | None = Field(
        default=None, description="the figures drawn; null: theta (and lifetime) against each axis"
    )

    @field_validator("axes", mode="before")
    @classmethod
    def _flatten(cls, v: Any) -> Any:
        if not isinstance(v, Mapping):
            return v
        flat = _flat_axes(v)
        for key, values in flat.items():
            if not isinstance(values, list | tuple | Mapping):
                raise ValueError(f"{key} needs a list of values or {{start, stop, num, log}}")
        return flat

    @model_validator(mode="after")
    def _check(self) -> Sweep:
        cells = self.replicates
        for key, axis in self.axes.items():
            n = axis.num if isinstance(axis, Range) else len(axis)
            if n > MAX_AXIS_VALUES:
                raise ValueError(f"sweep.axes.{key} has {n} values; at most {MAX_AXIS_VALUES}")
            cells *= n
        if cells > MAX_SWEEP_CELLS:
            raise ValueError(
                f"sweep: {cells} cells (axes combinations x replicates); at most {MAX_SWEEP_CELLS}"
            )
        for key in self.axes:
            values = self.values(key)
            if key.split(".")[0] == "sweep":
                raise ValueError("sweep.axes cannot sweep the sweep section")
            if not values or len({repr(v) for v in values}) != len(values):
                raise ValueError(f"sweep.axes.{key} must be a non-empty list without repeats")
        if self.replicates > 1 and "seed" in self.axes:
            raise ValueError("sweep: give replicates or a seed axis, not both")
        self._check_figures()
        return self

    def _check_figures(self) -> None:
        for fig in self.figures or ():
            for key in (fig.x, *fig.where):
                if key is not None and key not in self.axes:
                    raise ValueError(f"sweep.figures: {key} is not a swept key")
            if (
                fig.kind in ("theta", "lifetime", "uav_energy")
                and fig.x is None
                and len(self.axes) != 1
            ):
                raise ValueError(f"sweep.figures: a {fig.kind} figure needs x (a swept key)")
            if fig.kind == "lifetime" and not self.simulate:
                raise ValueError("sweep.figures: a lifetime figure needs sweep.simulate: true")

    def values(self, key: str) -> tuple[Any, ...]:
        """The values of one axis."""
        axis = self.axes[key]
        return axis.values() if isinstance(axis, Range) else axis
