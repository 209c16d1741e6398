"""`repr(Plan)` is one short line with scheme, feasibility, theta and sizes."""

from __future__ import annotations

import numpy as np

from tests.conftest import paper_config
from wsnsim.plan import Plan


def _plan(feasible: bool, k: int = 4, m: int = 200) -> Plan:
    return Plan(
        scheme="optimized" if feasible else "static",
        config=paper_config(),
        feasible=feasible,
        reason="" if feasible else "data target unreachable",
        trajectory_m=np.zeros((m, 2)),
        x=np.full((k, m), 0.25),
        blocks=np.full((k, m), 25),
        rate_bps_hz=np.ones((k, m)),
        theta_j=0.17806252 if feasible else np.nan,
        theta_block_j=0.1785 if feasible else np.nan,
        lower_bound_j=0.1780625,
        outer_iterations=6 if feasible else 0,
    )


def test_repr_is_one_short_line_with_the_essentials() -> None:
    text = repr(_plan(True))
    assert "\n" not in text and len(text) < 200
    for part in ("'optimized'", "feasible", "theta=0.178063 J", "0.1785", "6 outer it"):
        assert part in text
    assert "K=4 nodes" in text and "M=200 slots of 0.5 s" in text and "L=100" in text


def test_repr_of_an_infeasible_plan_gives_its_reason() -> None:
    text = repr(_plan(False, k=7, m=80))
    assert text.startswith("Plan('static', infeasible: 'data target unreachable'")
    assert "K=7 nodes" in text and "M=80 slots" in text
