"""UAV propulsion power models (Zeng et al.) and mission energy."""

import math

import numpy as np
import pytest
from scipy.optimize import minimize_scalar

from tests.conftest import zeng_rotary_w
from wsnsim.config import load_config
from wsnsim.energy import FixedWing, RotaryWing, mission_energy_j, slot_speeds_mps, uav_energy_j


def test_rotary_hover_components():
    uav = RotaryWing()
    assert uav.blade_power_w == pytest.approx(79.86, abs=0.01)
    assert uav.induced_power_w == pytest.approx(88.63, abs=0.01)
    assert uav.hover_power_w == pytest.approx(168.5, abs=0.1)
    assert uav.power_w(0.0) == pytest.approx(uav.blade_power_w + uav.induced_power_w)


@pytest.mark.parametrize("v", [0.0, 1.0, 5.0, 10.2, 18.3, 30.0, 50.0])
def test_rotary_matches_paper_formula(v):
    assert RotaryWing().power_w(v) == pytest.approx(zeng_rotary_w(v), rel=1e-9)


def test_rotary_minimum_power_speed():
    uav = RotaryWing()
    v = np.linspace(0.0, 60.0, 60001)
    p = uav.power_w(v)
    v_min = v[np.argmin(p)]
    assert 10.0 < v_min < 10.5
    assert p.min() == pytest.approx(126.0, abs=0.1)
    assert p.min() < uav.power_w(0.0)
    # above the minimum the parasite V^3 term dominates
    assert uav.power_w(30.0) > uav.power_w(0.0)
    assert np.all(np.diff(p[v > 11.0]) > 0)


def test_power_is_vectorised():
    uav = RotaryWing()
    v = np.array([[0.0, 10.0], [20.0, 40.0]])
    p = uav.power_w(v)
    assert p.shape == (2, 2)
    for idx in np.ndindex(v.shape):
        assert p[idx] == pytest.approx(uav.power_w(float(v[idx])))
    assert uav.power_w([0.0, 10.0]).shape == (2,)


def test_negative_speed_rejected():
    with pytest.raises(ValueError):
        RotaryWing().power_w(-1.0)
    with pytest.raises(ValueError):
        FixedWing().power_w([1.0, -1.0])


def test_fixed_wing():
    fw = FixedWing()
    v = np.array([10.0, 30.0, 50.0])
    assert fw.power_w(v) == pytest.approx(9.26e-4 * v**3 + 2250 / v)
    assert fw.power_w(0.0) == math.inf
    # least power where 3 c1 V^2 = c2 / V^2
    v_star = (2250 / (3 * 9.26e-4)) ** 0.25
    assert fw.power_w(v_star) < fw.power_w(0.9 * v_star)
    assert fw.power_w(v_star) < fw.power_w(1.1 * v_star)


def test_zeng_2019_figures_recomputed():
    """Zeng, Xu, Zhang (2019): hover 168.48 W, least power and its speed, P(V_max)."""
    uav = RotaryWing()
    assert zeng_rotary_w(0.0) == pytest.approx(168.48, abs=0.005)
    assert uav.power_w(0.0) == pytest.approx(zeng_rotary_w(0.0), rel=1e-12)
    best = minimize_scalar(
        zeng_rotary_w, bounds=(0.0, 50.0), method="bounded", options={"xatol": 1e-8}
    )
    assert 10.0 < best.x < 10.5  # the paper's maximum-endurance speed, about 10.2 m/s
    v = np.linspace(0.0, 50.0, 500001)
    p = uav.power_w(v)
    assert p.min() == pytest.approx(best.fun, abs=1e-6)
    assert v[np.argmin(p)] == pytest.approx(best.x, abs=2e-3)
    # at V_max = 50 m/s of the paper scenario (the 1284 W)
    assert uav.power_w(50.0) == pytest.approx(zeng_rotary_w(50.0), rel=1e-12)
    assert uav.power_w(50.0) == pytest.approx(1284.0, abs=1.0)


def test_mass_from_weight():
    assert RotaryWing().mass_kg == pytest.approx(20.0 / 9.80665)
    assert RotaryWing(weight_n=30.0).mass_kg == pytest.approx(30.0 / 9.80665)


def test_slot_speeds_end_with_a_hover_slot():
    q = np.array([[0, 0], [3, 4], [3, 4], [3, 10]], dtype=float)
    assert slot_speeds_mps(q, 0.5) == pytest.approx([10.0, 0.0, 12.0, 0.0])
    assert slot_speeds_mps(np.zeros((1, 2)), 0.5) == pytest.approx([0.0])


def test_mission_energy_hover():
    uav = RotaryWing()
    q = np.tile([[100.0, -50.0]], (11, 1))
    # all 11 slots, the last one included, hovering: no kinetic energy
    assert mission_energy_j(uav, q, 0.5) == pytest.approx(11 * 0.5 * 168.48, abs=0.1)


def test_mission_energy_constant_speed():
    uav = RotaryWing()
    m, slot, speed = 201, 0.5, 20.0
    heading = np.array([0.6, 0.8])
    q = np.array([-800.0, 0.0]) + np.arange(m)[:, None] * speed * slot * heading
    kinetic = 0.5 * (20.0 / 9.80665) * speed**2  # one start from rest, braking not recovered
    want = (m - 1) * slot * zeng_rotary_w(speed) + slot * zeng_rotary_w(0.0) + kinetic
    assert mission_energy_j(uav, q, slot) == pytest.approx(want, rel=1e-12)


def test_mission_energy_piecewise():
    # 2 slots at 10 m/s east, 1 hover slot, 1 slot at 30 m/s north, the last slot hovering
    uav = RotaryWing()
    q = np.array([[0, 0], [10, 0], [20, 0], [20, 0], [20, 30]], dtype=float)
    mass = 20.0 / 9.80665
    power = 2 * zeng_rotary_w(10.0) + 2 * zeng_rotary_w(0.0) + zeng_rotary_w(30.0)
    kinetic = 0.5 * mass * (10.0**2 + 30.0**2)  # from rest to 10 m/s, from rest to 30 m/s
    assert mission_energy_j(uav, q, 1.0) == pytest.approx(power + kinetic, rel=1e-12)
    fw = FixedWing(mass_kg=10.0)  # ends at rest: a fixed wing cannot
    assert mission_energy_j(fw, q[:3], 1.0) == math.inf


def test_kinetic_energy_counts_speed_gains_only():
    uav = RotaryWing(weight_n=9.80665)  # 1 kg
    speeds = np.array([5.0, 15.0, 10.0, 20.0])
    q = np.vstack([[0.0, 0.0], np.column_stack([np.cumsum(speeds), np.zeros(4)])])
    gains = 0.5 * (25.0 + (225.0 - 25.0) + 0.0 + (400.0 - 100.0))
    # W enters P too: subtract the model's own power, check the kinetic part by hand
    assert mission_energy_j(uav, q, 1.0) - np.sum(uav.power_w([*speeds, 0.0])) == pytest.approx(
        gains
    )


def test_uav_energy_uses_the_config_section():
    c = load_config("configs/paper.yaml", ["uav.propulsion.weight_n=25"])
    q = np.column_stack([np.linspace(-800, 800, c.mission.slots), np.zeros(c.mission.slots)])
    want = mission_energy_j(RotaryWing(weight_n=25.0), q, c.mission.slot_s)
    assert uav_energy_j(c, q) == pytest.approx(want)


def test_mission_energy_edge_cases():
    uav = RotaryWing()
    assert mission_energy_j(uav, np.zeros((1, 2)), 0.5) == pytest.approx(0.5 * 168.48, abs=0.01)
    assert mission_energy_j(uav, np.zeros((0, 2)), 0.5) == 0.0
    with pytest.raises(ValueError):
        mission_energy_j(uav, np.zeros((5, 3)), 0.5)
    with pytest.raises(ValueError):
        mission_energy_j(uav, np.zeros((5, 2)), 0.0)
