"""Several UAVs through the config, the Plan, the simulator and the tables."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import wsnsim
import wsnsim.results
from wsnsim.config import ConfigError
from wsnsim.energy.propulsion import uav_energy_j
from wsnsim.plan import load_plan, save_plan
from wsnsim.sim.bursts import colour_slot

PAPER = Path(__file__).parents[2] / "configs" / "paper.yaml"
TWO = [
    "uav.count=2",
    "uav.start_m=[[-800, 100], [-800, -100]]",
    "uav.end_m=[[800, 100], [800, -100]]",
    "mission.duration_s=40",
]


def _load(*sets: str) -> wsnsim.Config:
    return wsnsim.load_config(PAPER, list(sets))


def test_wrong_length_names_the_key_and_the_count() -> None:
    with pytest.raises(ConfigError, match=r"uav\.start_m has 3 values for 2 UAVs"):
        _load("uav.count=2", "uav.start_m=[[-800, 0], [-800, 50], [-800, 100]]")
    with pytest.raises(ConfigError, match=r"uav\.battery_j has 1 values for 2 UAVs"):
        _load(*TWO, "uav.battery_j=[1e5]")


@pytest.mark.parametrize(
    ("extra", "key"),
    [
        ("uav.max_accel_mps2=5", "uav.max_accel_mps2"),
        ("planner.uav_energy_budget_j=1e5", "planner.uav_energy_budget_j"),
        ("planner.objective=lifetime", "planner.objective"),
        ("planner.schemes=[optimized, adaptive]", "planner.schemes"),
    ],
)
def test_options_of_one_uav_refused_for_several(extra: str, key: str) -> None:
    with pytest.raises(ConfigError, match=key.replace(".", r"\.")):
        _load(*TWO, extra)


def test_one_point_for_all_spreads_the_starts_across_the_flight() -> None:
    c = _load("uav.count=3", "uav.min_separation_m=20")
    assert c.uav.starts_m() == ((-800.0, -20.0), (-800.0, 0.0), (-800.0, 20.0))
    assert c.uav.ends_m() == ((800.0, -20.0), (800.0, 0.0), (800.0, 20.0))
    with pytest.raises(ConfigError, match=r"uav\.start_m: UAVs 0 and 1 are 0 m apart"):
        _load(*TWO, "uav.start_m=[[-800, 0], [-800, 0]]")


def test_one_uav_config_means_what_it_meant() -> None:
    c = _load()
    assert c.uav.count == 1 and c.uav.starts_m() == ((-800.0, 0.0),)
    assert _load("uav.battery_j=[1e6]").uav.batteries_j() == (1e6,)


def test_colouring_keeps_every_node_and_uav_in_one_link_at_a_time() -> None:
    rng = np.random.default_rng(1)
    for _ in range(20):
        blocks = rng.integers(0, 4, size=(5, 3))
        per_slot = int(max(blocks.sum(axis=0).max(), blocks.sum(axis=1).max()))
        lanes = colour_slot(blocks, per_slot)
        assert np.array_equal(lanes.sum(axis=2), blocks)  # every block placed
        assert lanes.sum(axis=1).max() <= 1  # a node: one UAV per position
        assert lanes.sum(axis=0).max() <= 1  # a UAV: one node per position


def _continuous_separation(q: np.ndarray, steps: int = 50) -> float:
    """The least distance between two UAVs on a fine linear interpolation between slots, m."""
    t = np.linspace(0, 1, steps)[None, :, None]
    fine = (q[:, :-1, None] * (1 - t) + q[:, 1:, None] * t).reshape(len(q), -1, 2)
    return min(
        float(np.linalg.norm(fine[u] - fine[v], axis=1).min())
        for u in range(len(q))
        for v in range(u)
    )


def test_two_uavs_on_the_paper_layout_through_the_config(tmp_path: Path) -> None:
    """T = 40 s, two UAVs, not told the partition: theta within 1 % of the lower bound, the
    simulated energies those designed with the paper radio, the separation kept in continuous
    time, and the plan file loads back equal."""
    config = _load(
        *TWO, "uav.min_separation_m=50", "planner.schemes=[optimized, straight]",
        "simulation.missions=2", "simulation.until=null", "simulation.delay=false",
        "simulation.transmit=schedule",
    )  # fmt: skip
    plans = wsnsim.make_plans(config)
    opt = plans[0]
    assert opt.feasible and opt.n_uavs == 2
    assert opt.theta_j <= 1.01 * opt.lower_bound_j
    assert _continuous_separation(opt.trajectories_m) >= 50 * (1 - 1e-6)
    assert opt.blocks_by_uav.sum(axis=0).max() <= 100 and opt.blocks.max() <= 100
    result, _ = wsnsim.run(config, plans)
    rounds = result.rounds
    for plan in plans:
        r = rounds[(rounds["scheme"] == plan.scheme) & (rounds["round"] == 1)]
        assert np.allclose(r["energy_tx_j"].to_numpy(), plan.node_energy_j(), rtol=1e-12)
    assert np.allclose(
        result.summary["energy_max_j"].to_numpy(float), [p.theta_block_j for p in plans]
    )
    path = save_plan(opt, tmp_path / "plan.npz")
    assert load_plan(path) == opt
    table = wsnsim.results.trajectory_table(opt)
    assert list(table["uav"].unique()) == [0, 1] and len(table) == 2 * opt.slots
    uavs = result.uavs  # per UAV: its own propulsion (Zeng et al. 2019), summed in summary
    assert uavs is not None and list(uavs["uav"]) == [0, 1, 0, 1]
    for plan in plans:
        mine = uavs[uavs["scheme"] == plan.scheme]
        expected = [uav_energy_j(config, q) for q in plan.trajectories_m]
        assert np.allclose(mine["propulsion_j"], expected, rtol=1e-12)
        total = result.summary.set_index("scheme").loc[plan.scheme, "uav_energy_j"]
        assert np.isclose(mine["propulsion_j"].sum(), total, rtol=1e-12)
    assert (uavs["depleted_missions"] == 0).all() and uavs["battery_j"].isna().all()


def test_one_uav_plan_has_no_uav_column() -> None:
    config = _load("planner.schemes=[straight]", "simulation.missions=1", "simulation.until=null")
    plan = wsnsim.make_plans(config)[0]
    assert plan.n_uavs == 1 and plan.uav_x.size == 0
    assert "uav" not in wsnsim.results.trajectory_table(plan)
    assert "uav" not in wsnsim.results.schedule_table(plan)
    assert wsnsim.run(config, [plan])[0].uavs is None  # no uavs.csv with one UAV


def test_multi_uav_sweep_reduced(tmp_path: Path) -> None:
    """configs/multi_uav.yaml on 8 nodes, U = 1, 2, two missions: theta does not rise with U,
    and its three figures are drawn."""
    from wsnsim.sweep import read_sweep
    from wsnsim.testing import run_config

    config = Path(__file__).parents[2] / "configs" / "multi_uav.yaml"
    sets = ["sensors.random.count=8", "sweep.axes.uav.count=[1, 2]", "simulation.until=null",
            "simulation.missions=2"]  # fmt: skip
    out = run_config(config, sets, tmp_path / "sweep")
    table = read_sweep(out)
    opt = table[table["scheme"] == "optimized"].sort_values("uav.count")
    assert opt["feasible"].all()
    assert opt["theta_j"].iloc[1] <= opt["theta_j"].iloc[0] * (1 + 1e-9)
    for name in ("theta_uavs", "uav_energy_uavs", "lifetime_uavs"):
        assert (out / f"{name}.png").is_file()
