"""Death at the same instant as another event: end of a burst / the UAV's sleep
command, a beacon, a mission start; and capacities at whole multiples of a node's
per-mission energy, whose lifetime in missions is known in closed form."""

from __future__ import annotations

import math

import numpy as np
import pytest

from tests.conftest import PAPER_DEFAULTS
from wsnsim.config import load_config
from wsnsim.planning import plan_scheme
from wsnsim.scenario import build
from wsnsim.simulation import simulate

PAPER = PAPER_DEFAULTS  # the paper scenario with the simulator's defaults (paper radio)
PERIOD_S = 3600.0


@pytest.fixture(scope="module")
def plans():
    sc = build(load_config(PAPER))
    return {s: plan_scheme(sc, s) for s in ("optimized", "straight", "static")}


def _tx_s(plan) -> np.ndarray:
    """Each node's transmit time per mission, by hand: whole blocks x block length, s."""
    m = plan.config.mission
    return plan.blocks.sum(axis=1) * m.slot_s / m.blocks_per_slot


def _death_rounds(rounds) -> np.ndarray:
    """Per node, the first round at whose end it is dead (0: alive throughout)."""
    alive = rounds.pivot(index="round", columns="node", values="alive").to_numpy()
    dead = ~alive
    return np.where(dead.any(axis=0), dead.argmax(axis=0) + 1, 0)


def _missions_held(capacity_j: float, per_mission_j: np.ndarray) -> np.ndarray:
    """Round in which each node empties: ceil(C / E_k), a whole multiple being that round."""
    ratio = capacity_j / per_mission_j
    near = np.round(ratio)
    return np.where(np.isclose(ratio, near, rtol=1e-12, atol=0), near, np.ceil(ratio)).astype(int)


@pytest.mark.parametrize("capacity_j", [0.664, 0.357])
def test_capacities_near_a_mission_energy_do_not_crash(plans, capacity_j):
    config = load_config(
        PAPER,
        [
            f"battery.capacity_j={capacity_j}",
            "simulation.missions=5",
            "simulation.transmit=schedule",
        ],
    )
    result = simulate(config, list(plans.values()))
    for scheme, plan in plans.items():
        energy = plan.config.sensors.tx_power_w * _tx_s(plan)
        held = _missions_held(capacity_j, energy)
        life = result.lifetime.set_index("scheme").loc[scheme]
        assert life["fnd_round"] == held.min()
        assert list(_death_rounds(result.rounds[result.rounds["scheme"] == scheme])) == [
            h if h <= 5 else 0 for h in held
        ]


def _sweep_point(plan, capacity_j, per_mission_j, arq, where, radio=()):
    """Fly `plan` for 8 missions on `capacity_j` batteries; check every node's death round
    against ceil(C / E_k) (the closed form) and return the result."""
    config = load_config(
        PAPER,
        [
            *radio,
            f"battery.capacity_j={float(capacity_j)!r}",
            "simulation.missions=8",
            f"simulation.arq={str(arq).lower()}",
            "simulation.transmit=schedule",
        ],
    )
    result = simulate(config, [plan])
    held = _missions_held(capacity_j, per_mission_j)
    assert result.lifetime["fnd_round"].iloc[0] == held.min(), where
    assert list(_death_rounds(result.rounds)) == [h if h <= 8 else 0 for h in held]
    return result


@pytest.mark.parametrize("arq", [True, False])
@pytest.mark.parametrize("scheme", ["optimized", "straight", "static"])
def test_capacity_sweep_at_whole_multiples_of_tx_energy(plans, scheme, arq):
    """Paper profile: only TX draws, so node k dies at the end of its last burst of mission
    ceil(C / E_k), the very instant of the UAV's sleep command."""
    plan = plans[scheme]
    energy = 0.1 * _tx_s(plan)  # P_k = 0.1 W radiated, the paper profile's only draw
    for n in range(1, 7):
        for k in range(4):
            result = _sweep_point(plan, n * energy[k], energy, arq, (n, k))
            # node k sent every block of its last mission before dying
            r = result.rounds[(result.rounds["node"] == k) & (result.rounds["round"] == n)]
            assert int(r["blocks_sent"].iloc[0]) == int(plan.blocks[k].sum())


def _flat_radio(p_w: float) -> list[str]:
    """A radio drawing p_w in every state but TX (which draws the radiated P_k = 0.1 W)."""
    return [
        "radio.profile=custom",
        "radio.pa_efficiency=1",
        "radio.tx_circuit_power_w=0",
        *(f"radio.{k}={p_w}" for k in ("idle_power_w", "sleep_power_w", "wakeup_power_w")),
        "radio.wakeup_receiver_power_w=0",
        "radio.wakeup_s=0.01",
    ]


@pytest.mark.parametrize("arq", [True, False])
@pytest.mark.parametrize("scheme", ["optimized", "static"])
def test_capacity_sweep_with_sleep_power_dies_at_mission_starts(plans, scheme, arq):
    """With every non-TX state at p, a mission costs p P + (P_k - p) t_tx: a whole multiple
    n of it empties the node at n P, the instant mission n + 1 starts. The death belongs to
    round n and the node takes no part in round n + 1."""
    plan, p = plans[scheme], 0.002
    per_mission = p * PERIOD_S + (0.1 - p) * _tx_s(plan)
    for n in range(1, 7):
        for k in range(4):
            result = _sweep_point(
                plan, n * per_mission[k], per_mission, arq, (n, k), _flat_radio(p)
            )
            if k == per_mission.argmax():  # node k goes first, as mission n + 1 starts
                assert result.lifetime["fnd_s"].iloc[0] == pytest.approx(n * PERIOD_S, rel=1e-12)
            later = result.rounds[(result.rounds["node"] == k) & (result.rounds["round"] == n + 1)]
            if len(later):
                assert later["bits_generated"].iloc[0] == 0
                assert later["energy_j"].iloc[0] == 0


def test_death_at_a_beacon(plans):
    """Sleep-only draw until its first beacon, with exactly that much charge: the node whose
    beacon comes last dies as it comes (after all others, who spend 0.1 W from their own
    earlier beacons) and sends nothing."""
    from wsnsim.sim.bursts import bursts
    from wsnsim.simulation import build_world

    plan, p = plans["static"], 0.002
    config0 = load_config(PAPER, [*_flat_radio(p), "simulation.transmit=schedule"])
    firsts = {}
    world = build_world(config0)
    for b in bursts(plan, world.link, world.radio):
        firsts.setdefault(b.node, b)
    last = max(firsts.values(), key=lambda b: b.wake_s)
    t_beacon = 0.01 + last.wake_s  # lead (the wake-up time) + the beacon's offset
    config = load_config(
        PAPER,
        [
            *_flat_radio(p),
            f"battery.capacity_j={float(p * t_beacon)!r}",
            "simulation.missions=2",
            "simulation.transmit=schedule",
        ],
    )
    result = simulate(config, [plan])
    r = result.rounds[result.rounds["node"] == last.node]
    assert r["blocks_sent"].sum() == 0 and r["bits_delivered"].sum() == 0
    assert result.lifetime["lnd_s"].iloc[0] == pytest.approx(t_beacon, rel=1e-9)
    assert result.lifetime["lnd_round"].iloc[0] == 1


@pytest.mark.parametrize("transmit", ["schedule", "backlog"])
def test_simultaneous_deaths_are_counted_once(plans, transmit):
    """Every node empties at the same mission start: until first_dead stops there, and
    each death is counted once (all_dead needs all four)."""
    plan, p = plans["static"], 0.002
    per_mission = p * PERIOD_S + (0.1 - p) * _tx_s(plan)
    capacity = 2 * per_mission.max()
    config = load_config(
        PAPER,
        [
            *_flat_radio(p),
            f"battery.capacity_j={float(capacity)!r}",
            "simulation.missions=null",
            "simulation.until=all_dead",
            f"simulation.transmit={transmit}",
        ],
    )
    result = simulate(config, [plan])
    life = result.lifetime.iloc[0]
    assert not math.isnan(life["lnd_s"])
    assert not result.rounds[result.rounds["round"] == result.rounds["round"].max()]["alive"].any()
