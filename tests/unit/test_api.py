"""The top-level API: each stage importable from `wsnsim`, loaded only on first use."""

from __future__ import annotations

import subprocess
import sys

import wsnsim


def test_every_public_name_resolves_to_its_owner() -> None:
    for name in wsnsim.__all__:
        assert getattr(wsnsim, name) is not None
    assert wsnsim.simulate.__module__ == "wsnsim.simulation"
    assert wsnsim.run.__module__ == "wsnsim.pipeline"
    assert sorted(dir(wsnsim)) == sorted(wsnsim.__all__)


def test_an_unknown_name_is_an_attribute_error() -> None:
    try:
        wsnsim.no_such_thing  # noqa: B018
    except AttributeError as err:
        assert "no_such_thing" in str(err)
    else:
        raise AssertionError("no AttributeError")


def test_import_wsnsim_loads_no_numerics() -> None:
    code = (
        "import sys, wsnsim; "
        "print(sorted(m for m in ('numpy', 'pandas', 'cvxpy', 'simpy') if m in sys.modules))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"


def test_the_stages_run_from_the_top_level(tmp_path) -> None:
    from tests.conftest import PAPER

    config = wsnsim.load_config(
        PAPER, ["planner.schemes=[straight]", "simulation.missions=2", "simulation.until=null"]
    )
    plans = wsnsim.make_plans(config)
    result, loops = wsnsim.run(config, plans)
    assert loops == {} and result.lifetime["scheme"].tolist() == ["straight"]
    assert len(result.rounds) == 2 * config.sensors.count
