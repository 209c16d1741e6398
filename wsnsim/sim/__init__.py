"""Discrete-event simulation (SimPy) of UAV data collection executing a Plan in a World."""

from wsnsim.sim.engine import (
    Controller,
    NetworkReport,
    SimulationResult,
    simulate,
    write_simulation,
)
from wsnsim.sim.world import World

__all__ = [
    "Controller",
    "NetworkReport",
    "SimulationResult",
    "World",
    "simulate",
    "write_simulation",
]
