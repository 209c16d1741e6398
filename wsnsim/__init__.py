"""wsnsim: plan and simulate UAV data collection from battery-powered sensor nodes.

The stages of one study, importable from here::

    import wsnsim

    config = wsnsim.load_config("configs/paper.yaml", ["mission.duration_s=50"])
    plans = wsnsim.make_plans(config)          # one frozen Plan per scheme
    result = wsnsim.run(config, plans)         # open loop, or closed for `adaptive`
    result.lifetime                            # tidy pandas tables

Names are imported on first use, so `import wsnsim` costs no numpy, cvxpy or SimPy.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

__version__ = "0.1.0"

# public name -> the module that owns it
_API = {
    "load_config": "wsnsim.config",
    "Config": "wsnsim.config",
    "ConfigError": "wsnsim.config",
    "make_plans": "wsnsim.pipeline",
    "load_plans": "wsnsim.pipeline",
    "write_plans": "wsnsim.pipeline",
    "run": "wsnsim.pipeline",
    "Plan": "wsnsim.plan",
    "load_plan": "wsnsim.plan",
    "save_plan": "wsnsim.plan",
    "simulate": "wsnsim.simulation",
    "write_simulation": "wsnsim.sim",
    "run_sweep": "wsnsim.sweep",
    "read_sweep": "wsnsim.sweep",
}

__all__ = [  # the keys of _API, spelled out for linters and type checkers
    "Config",
    "ConfigError",
    "Plan",
    "__version__",
    "load_config",
    "load_plan",
    "load_plans",
    "make_plans",
    "read_sweep",
    "run",
    "run_sweep",
    "save_plan",
    "simulate",
    "write_plans",
    "write_simulation",
]

if TYPE_CHECKING:
    from wsnsim.config import Config, ConfigError, load_config
    from wsnsim.pipeline import load_plans, make_plans, run, write_plans
    from wsnsim.plan import Plan, load_plan, save_plan
    from wsnsim.sim import write_simulation
    from wsnsim.simulation import simulate
    from wsnsim.sweep import read_sweep, run_sweep


def __getattr__(name: str) -> Any:
    if name not in _API:
        raise AttributeError(f"module 'wsnsim' has no attribute {name!r}")
    value = getattr(importlib.import_module(_API[name]), name)
    globals()[name] = value  # later look-ups skip this function
    return value


def __dir__() -> list[str]:
    return sorted(__all__)
