"""Columns that several tables share, declared once (`wsnsim.results.columns`)."""

from __future__ import annotations

from wsnsim.results.schema import Column

_SCHEME = Column(
    "scheme", "str", "", "`optimized` (Algorithm 2), `straight` or `static` (baselines)"
)
_FEASIBLE = Column(
    "feasible", "bool", "", "whether the planner found a plan meeting every node's data target"
)
_REASON = Column(
    "reason",
    "str",
    "",
    "why the scheme is infeasible or failed; empty when feasible",
    "infeasible rows",
)
_NODE = Column(
    "node",
    "int",
    "",
    "sensor node, numbered from 0 in the order of `sensors.positions_m` (node k is the paper's SN k+1)",
)
