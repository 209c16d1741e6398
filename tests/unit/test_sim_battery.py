"""Batteries under piecewise-constant loads: the fast paths against segment-by-segment drains."""

import dataclasses
import math

import numpy as np
import pytest

from tests.conftest import PAPER_DEFAULTS
from wsnsim.energy import BatteryModel, KiBaM, LinearBattery, PeukertBattery
from wsnsim.energy.battery import EMPTY_FRACTION
from wsnsim.energy.load import Load

BATTERIES = [
    LinearBattery(3.0),
    PeukertBattery(3.0),
    KiBaM(5.0),
    KiBaM(1332.0),
    KiBaM(5.0, c=1.0),
    # strong self-discharge (lambda ~ 5e-6 /s), so that its terms show at the tolerance
    LinearBattery(3.0, self_discharge_per_month=0.999999),
    PeukertBattery(3.0, self_discharge_per_month=0.999999),
    KiBaM(5.0, self_discharge_per_month=0.999999),
    KiBaM(5.0, k_per_s=0.0, self_discharge_per_month=0.999999),
    KiBaM(5.0, c=1.0, self_discharge_per_month=0.999999),
]


def _sequential(battery, state, power, duration, until=math.inf):
    t = 0.0
    for p, d in zip(power, duration, strict=True):
        run = min(d, until - t)
        if run <= 0:
            break
        if p > 0 and (tte := battery.time_to_empty_s(state, p)) < run:
            return battery.drain(state, p, tte), t + tte
        state, t = battery.drain(state, p, run), t + run
    if battery.remaining_j(state) <= EMPTY_FRACTION * battery.capacity_j:
        return state, t  # empty but for rounding: emptied as the load (or `until`) ends
    return state, math.inf


@pytest.mark.parametrize("battery", BATTERIES, ids=repr)
def test_fast_drain_equals_sequential(battery):
    rng = np.random.default_rng(7)
    deaths = 0
    for _ in range(150):
        n = int(rng.integers(1, 40))
        power, duration = rng.choice([0.0, 0.005, 0.06, 0.32], n), rng.uniform(0, 4, n)
        full = battery.time_to_empty_s(battery.initial(), 0.3)
        state = battery.drain(battery.initial(), 0.3, rng.uniform(0.95, 1.01) * full)
        load = battery.load(power, duration)
        for until in (math.inf, rng.uniform(0, duration.sum())):
            got, t_got = battery.drain_load(state, load, until)
            want, t_want = _sequential(battery, state, power, duration, until)
            np.testing.assert_allclose(np.array(got), np.array(want), rtol=1e-9, atol=1e-12)
            assert t_got == pytest.approx(t_want, rel=1e-9) or t_got == t_want == math.inf
            deaths += t_want < math.inf
    assert deaths > 10


def test_plain_load_drains_segment_by_segment():
    bat = KiBaM(5.0)
    load = bat.load(np.array([0.3, 0.0]), np.array([2.0, 1e9]))  # k' tau too large: no sums
    assert load.decay is None and bat.drain_load(bat.initial(), load)[1] == math.inf


def test_empties_within_horizon_only():
    bat = LinearBattery(10.0)
    assert bat.empties_within(10.0, 2.0, 6.0) == 5.0
    assert bat.empties_within(10.0, 2.0, 4.0) == math.inf
    assert bat.empties_within(10.0, 0.0, 1e12) == math.inf
    kibam = KiBaM(10.0)
    assert kibam.empties_within(kibam.initial(), 1.0, 1.0) == math.inf
    assert kibam.empties_within(kibam.initial(), 1.0, 1e4) == kibam.time_to_empty_s(
        kibam.initial(), 1.0
    )


def test_load_start_times():
    load = Load(np.ones(3), np.array([1.0, 2.0, 3.0]), np.array([1.0, 3.0, 6.0]))
    np.testing.assert_array_equal(load.start_s, [0, 1, 3])


# --- per-node batteries and initial state of charge ----------------------------------

PAPER = str(PAPER_DEFAULTS)  # the paper scenario, simulator sections at their defaults


def test_per_node_capacity_and_soc_reach_the_nodes():
    from wsnsim.config import load_config
    from wsnsim.planning import plan_scheme
    from wsnsim.scenario import build
    from wsnsim.simulation import simulate

    caps, socs = [5.0, 10.0, 20.0, 40.0], [1.0, 0.5, 0.25, 1.0]
    config = load_config(
        PAPER,
        [f"battery.capacity_j={caps}", f"battery.initial_soc={socs}", "simulation.missions=1"],
    )
    plan = plan_scheme(build(config), "straight")
    rounds = simulate(config, [plan]).rounds.sort_values("node")
    # paper radio, ideal linear tank: what is left is the initial charge less the TX energy
    want = np.array(caps) * np.array(socs) - rounds["energy_j"].to_numpy()
    np.testing.assert_allclose(rounds["battery_j"], want, rtol=1e-12)
    assert set(rounds["battery_capacity_j"]) == {"5,10,20,40"}
    # what each node reports: its state of charge in whole percent, rounded down
    soc = rounds["battery_j"].to_numpy() / np.array(caps)
    np.testing.assert_allclose(
        rounds["battery_reported_j"], np.floor(soc * 100 + 1e-9) / 100 * np.array(caps)
    )


@pytest.mark.parametrize(
    ("override", "message"),
    [
        ("battery.capacity_j=[1, 2, 3]", "battery.capacity_j has 3 values for 4 nodes"),
        ("battery.initial_soc=[1, 0.5]", "battery.initial_soc has 2 values for 4 nodes"),
        ("battery.initial_soc=[1, 0.5, 0, 1]", "battery.initial_soc"),
        ("battery.capacity_j=[]", "battery.capacity_j"),
        ("battery.self_discharge_per_month=1.0", "battery.self_discharge_per_month"),
        ("battery.chemistry=plutonium", "battery.chemistry"),
    ],
)
def test_per_node_battery_keys_are_checked(override, message):
    from wsnsim.config import ConfigError, load_config

    with pytest.raises(ConfigError, match=message.replace("[", r"\[")):
        load_config(PAPER, [override])


def test_node_batteries_resolve_chemistry_and_share_equal_models():
    from wsnsim.config import load_config
    from wsnsim.simulation import node_batteries

    section = load_config(PAPER, ["battery.kind=kibam", "battery.capacity_j=[1, 2, 1, 1]"]).battery
    models = node_batteries(section, 4)
    assert [m.capacity_j for m in models] == [1, 2, 1, 1]
    assert models[0] is models[2] and models[0] is not models[1]
    assert models[0].self_discharge_per_month == 0.02  # li_ion, KiBaM's default chemistry
    nimh = load_config(PAPER, ["battery.chemistry=nimh"]).battery
    assert node_batteries(nimh, 1)[0] == LinearBattery(self_discharge_per_month=0.3)
    own = load_config(PAPER, ["battery.chemistry=nimh", "battery.self_discharge_per_month=0.1"])
    assert node_batteries(own.battery, 1)[0].self_discharge_per_month == 0.1


@pytest.mark.parametrize("sleep_w", [0.0, 20e-6])
def test_idle_node_follows_the_self_discharge_closed_form_over_years(sleep_w):
    """A node with no blocks only sleeps: its battery over 5 years of monthly rounds is
    dQ/dt = -lambda Q - P solved by hand, Q(t) = (Q0 + P/lambda) e^(-lambda t) - P/lambda,
    lambda = -ln(1 - f) / month (P = 0: Q0 (1 - f) ** months)."""
    from wsnsim.config import load_config
    from wsnsim.planning import plan_scheme
    from wsnsim.scenario import build
    from wsnsim.simulation import simulate

    month, f, q0 = 365.25 / 12 * 86400.0, 0.02, 9000.0
    config = load_config(
        PAPER,
        [
            "radio.profile=custom",
            f"radio.sleep_power_w={sleep_w}",
            f"battery.capacity_j={q0}",
            "battery.self_discharge_per_month=0.02",
            f"simulation.period_s={month}",
            "simulation.missions=60",
        ],
    )
    plan = plan_scheme(build(config), "static")
    blocks = np.array(plan.blocks)
    blocks[3] = 0  # node 3 is never scheduled: it sleeps for the whole run
    plan = dataclasses.replace(plan, blocks=blocks)
    rounds = simulate(config, [plan]).rounds
    idle = rounds[rounds["node"] == 3].sort_values("round")
    t = idle["round"].to_numpy() * month  # each round ends a month later
    lam = -math.log(1 - f) / month
    if sleep_w:
        want = (q0 + sleep_w / lam) * np.exp(-lam * t) - sleep_w / lam
    else:
        want = q0 * (1 - f) ** idle["round"].to_numpy()
    np.testing.assert_allclose(idle["battery_j"], want, rtol=1e-9)
    assert idle["alive"].all() and (idle["energy_tx_j"] == 0).all()


# --- a battery model the simulator has never seen --------------------------------------


@dataclasses.dataclass(frozen=True, slots=True)
class ConstantEfficiency(BatteryModel[float]):
    """Test-only: an energy tank that loses 1 / efficiency J for every J the load draws.
    Only the constant-load laws: the drain of a load is the protocol's segment rule."""

    capacity_j: float
    efficiency: float

    def initial(self) -> float:
        return self.capacity_j

    def drain(self, state: float, power_w: float, duration_s: float) -> float:
        if duration_s >= self.time_to_empty_s(state, power_w):
            return 0.0
        return state - power_w * duration_s / self.efficiency

    def time_to_empty_s(self, state: float, power_w: float) -> float:
        return math.inf if power_w == 0.0 else max(state, 0.0) * self.efficiency / power_w

    def remaining_j(self, state: float) -> float:
        return state

    def is_empty(self, state: float) -> bool:
        return state <= 0.0


def test_a_new_battery_model_runs_through_the_simulator():
    """Paper radio (only the radiated P_k draws), every planned block sent: a mission
    costs node k P_k N_k delta_t / L / efficiency of its battery, by hand. With 2.5
    missions' worth, two missions leave half a mission's worth and the third empties it."""
    from wsnsim.config import load_config
    from wsnsim.planning import plan_scheme
    from wsnsim.scenario import build
    from wsnsim.sim import simulate
    from wsnsim.simulation import build_world, plan_params

    config = load_config(PAPER, ["simulation.transmit=schedule", "simulation.missions=5"])
    plan = plan_scheme(build(config), "straight")
    eta, tau = 0.8, config.mission.slot_s / config.mission.blocks_per_slot
    per_mission = config.per_node("tx_power_w") * plan.blocks.sum(axis=1) * tau / eta
    world = build_world(config)
    world = dataclasses.replace(
        world, batteries=tuple(ConstantEfficiency(2.5 * e, eta) for e in per_mission)
    )
    result = simulate(world, [plan], plan_params=plan_params([plan]))
    rounds = result.rounds.sort_values(["round", "node"])
    battery = rounds.pivot(index="round", columns="node", values="battery_j")
    np.testing.assert_allclose(battery.loc[1], 1.5 * per_mission, rtol=1e-9)
    np.testing.assert_allclose(battery.loc[2], 0.5 * per_mission, rtol=1e-9)
    alive = rounds.pivot(index="round", columns="node", values="alive")
    assert alive.loc[2].all() and not alive.loc[3].any()
    assert result.lifetime["fnd_round"].iloc[0] == 3 == result.lifetime["lnd_round"].iloc[0]
    # what it drew in its last mission is the half mission's charge it had, times eta
    drawn = rounds[rounds["round"] == 3]["energy_j"].to_numpy()
    np.testing.assert_allclose(drawn, 0.5 * per_mission * eta, rtol=1e-6)
