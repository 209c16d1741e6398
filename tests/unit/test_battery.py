"""Battery models against their closed forms (the self-discharge-free laws first, with
self_discharge_per_month=0; self-discharge, rated-load threshold and SoC at the end)."""

import itertools
import math

import pytest

from wsnsim.energy import (
    DEFAULT_CAPACITY_J,
    KiBaM,
    KiBaMState,
    LinearBattery,
    PeukertBattery,
    make_battery,
    reported_energy_j,
)

E0 = 18720.0


# --- linear -------------------------------------------------------------------------


def test_linear_dies_at_e0_over_p():
    bat = LinearBattery(E0)
    for p in (0.0014, 0.006, 0.062, 0.1, 3.0):
        t = bat.time_to_empty_s(bat.initial(), p)
        assert t == E0 / p
        assert bat.drain(bat.initial(), p, t) == 0.0
        assert bat.is_empty(bat.drain(bat.initial(), p, t))
        assert not bat.is_empty(bat.drain(bat.initial(), p, t * (1 - 1e-6)))


def test_linear_drain_is_e0_minus_pt():
    bat = LinearBattery(E0)
    assert bat.drain(bat.initial(), 0.062, 1000.0) == pytest.approx(E0 - 62.0, abs=1e-9)
    assert bat.remaining_j(bat.drain(bat.initial(), 0.5, 100.0)) == pytest.approx(E0 - 50.0)
    assert bat.drain(bat.initial(), 1.0, 2 * E0) == 0.0  # never below empty


def test_linear_zero_power_never_dies():
    bat = LinearBattery()
    assert bat.time_to_empty_s(bat.initial(), 0.0) == math.inf
    assert bat.drain(bat.initial(), 0.0, 1e12) == bat.initial()


def test_default_capacity_is_castalia_two_aa():
    assert DEFAULT_CAPACITY_J == 18720.0
    for bat in (LinearBattery(), PeukertBattery(), KiBaM()):
        assert bat.capacity_j == 18720.0
        assert bat.remaining_j(bat.initial()) == pytest.approx(18720.0)


# --- Peukert ------------------------------------------------------------------------


def test_peukert_at_rated_power_is_linear():
    pk = PeukertBattery(E0, exponent=1.3, rated_power_w=0.05, self_discharge_per_month=0)
    lin = LinearBattery(E0)
    assert pk.time_to_empty_s(pk.initial(), 0.05) == pytest.approx(
        lin.time_to_empty_s(lin.initial(), 0.05), rel=1e-15
    )
    assert pk.drain(pk.initial(), 0.05, 1e5) == pytest.approx(lin.drain(lin.initial(), 0.05, 1e5))


def test_peukert_lifetime_closed_form():
    k, p_r = 1.25, 0.01
    pk = PeukertBattery(E0, exponent=k, rated_power_w=p_r, self_discharge_per_month=0)
    for p in (0.02, 0.1, 1.0):
        t = pk.time_to_empty_s(pk.initial(), p)
        assert t == pytest.approx((E0 / p_r) * (p_r / p) ** k, rel=1e-12)
        assert t < E0 / p  # heavier than rated: less energy delivered
        assert p * t == pytest.approx(E0 * (p_r / p) ** (k - 1), rel=1e-12)
    # below the rated power the law is not applied: exactly the capacity, not more
    assert 0.001 * pk.time_to_empty_s(pk.initial(), 0.001) == pytest.approx(E0, rel=1e-15)


def test_peukert_exponent_one_is_linear():
    pk = PeukertBattery(E0, exponent=1.0, rated_power_w=0.006, self_discharge_per_month=0)
    assert pk.time_to_empty_s(pk.initial(), 0.5) == pytest.approx(E0 / 0.5)


def test_peukert_drain_uses_effective_rate():
    pk = PeukertBattery(E0, exponent=1.2, rated_power_w=0.006, self_discharge_per_month=0)
    p, t = 0.06, 3600.0
    eff = p * 10.0**0.2
    assert pk.effective_power_w(p) == pytest.approx(eff)
    assert pk.drain(pk.initial(), p, t) == pytest.approx(E0 - eff * t)
    tte = pk.time_to_empty_s(pk.initial(), p)
    assert pk.drain(pk.initial(), p, tte) == 0.0
    assert pk.is_empty(pk.drain(pk.initial(), p, tte))


# --- KiBaM --------------------------------------------------------------------------


def _kibam_ode(bat, state, p, t, steps=200_000, lam=0.0):
    """Reference: RK4 integration of the two-well equations (self-discharge `lam`, 1/s)."""
    c, k = bat.c, bat.k_per_s

    def f(y1, y2):
        flow = k * (y2 / (1 - c) - y1 / c)
        return -p + flow - lam * y1, -flow - lam * y2

    y1, y2 = state
    h = t / steps
    for _ in range(steps):
        a1, a2 = f(y1, y2)
        b1, b2 = f(y1 + h / 2 * a1, y2 + h / 2 * a2)
        c1, c2 = f(y1 + h / 2 * b1, y2 + h / 2 * b2)
        d1, d2 = f(y1 + h * c1, y2 + h * c2)
        y1 += h / 6 * (a1 + 2 * b1 + 2 * c1 + d1)
        y2 += h / 6 * (a2 + 2 * b2 + 2 * c2 + d2)
    return y1, y2


def test_kibam_initial_wells():
    bat = KiBaM(1000.0, c=0.625, k_per_s=4.5e-5)
    assert bat.initial() == KiBaMState(625.0, 375.0)


def test_kibam_closed_form_matches_ode():
    bat = KiBaM(1000.0, c=0.4, k_per_s=1e-3, self_discharge_per_month=0)
    s0 = KiBaMState(200.0, 500.0)
    got = bat.drain(s0, 0.2, 1000.0)
    want = _kibam_ode(bat, s0, 0.2, 1000.0, steps=20_000)
    assert got.available_j == pytest.approx(want[0], rel=1e-9)
    assert got.bound_j == pytest.approx(want[1], rel=1e-9)


def test_kibam_conserves_charge():
    bat = KiBaM(self_discharge_per_month=0)
    s = bat.initial()
    for p, t in ((0.062, 3600.0), (0.0014, 86400.0), (0.5, 1000.0), (0.0, 5000.0)):
        new = bat.drain(s, p, t)
        assert bat.remaining_j(new) == pytest.approx(bat.remaining_j(s) - p * t, abs=1e-9)
        s = new


def test_kibam_drain_to_time_to_empty_leaves_available_empty():
    bat = KiBaM()
    for p in (0.006, 0.062, 1.0, 20.0):
        t = bat.time_to_empty_s(bat.initial(), p)
        dead = bat.drain(bat.initial(), p, t)
        assert dead.available_j == pytest.approx(0.0, abs=1e-9)
        assert bat.is_empty(dead)
        assert dead.bound_j > 0.0  # stranded charge
        assert not bat.is_empty(bat.drain(bat.initial(), p, t * (1 - 1e-6)))
        # a longer load stops at the moment of death
        assert bat.drain(bat.initial(), p, 2 * t) == pytest.approx(dead, abs=1e-9)


def test_kibam_rate_capacity_effect():
    bat = KiBaM()
    delivered = [p * bat.time_to_empty_s(bat.initial(), p) for p in (0.01, 0.1, 1.0, 10.0)]
    assert all(a > b for a, b in itertools.pairwise(delivered))
    assert delivered[0] < E0
    # a heavy load gets little more than the available well
    assert delivered[-1] == pytest.approx(0.625 * E0, rel=0.05)


@pytest.mark.parametrize("c", [1.0, 1.0 - 1e-9])
def test_kibam_c_one_is_linear(c):
    bat, lin = KiBaM(E0, c=c, k_per_s=4.5e-5, self_discharge_per_month=0), LinearBattery(E0)
    for p in (0.006, 0.5, 5.0):
        assert bat.time_to_empty_s(bat.initial(), p) == pytest.approx(
            lin.time_to_empty_s(lin.initial(), p), rel=1e-6
        )
        s = bat.drain(bat.initial(), p, 1000.0)
        assert bat.remaining_j(s) == pytest.approx(lin.drain(lin.initial(), p, 1000.0))


def test_kibam_k_zero_strands_bound_charge():
    bat = KiBaM(E0, c=0.5, k_per_s=0.0, self_discharge_per_month=0)
    assert bat.time_to_empty_s(bat.initial(), 1.0) == pytest.approx(0.5 * E0)
    assert bat.drain(bat.initial(), 0.0, 1e9) == bat.initial()


def test_kibam_rest_recovers_available_charge():
    bat = KiBaM(self_discharge_per_month=0)
    p = 2.0
    dead = bat.drain(bat.initial(), p, bat.time_to_empty_s(bat.initial(), p))
    rested = bat.drain(dead, 0.0, 3600.0)
    assert rested.available_j > 100.0
    assert bat.remaining_j(rested) == pytest.approx(bat.remaining_j(dead))
    assert not bat.is_empty(rested)
    assert bat.time_to_empty_s(rested, p) > 0.0
    # after a long rest the wells level out: h1 == h2
    level = bat.drain(dead, 0.0, 1e7)
    assert level.available_j / bat.c == pytest.approx(level.bound_j / (1 - bat.c))
    # an empty battery under load stays empty
    assert bat.drain(dead, p, 10.0) == dead
    assert bat.time_to_empty_s(dead, p) == 0.0
    assert bat.time_to_empty_s(dead, 0.0) == math.inf


def _deliver_pulsed(bat, p_on, on_s, off_s):
    """Energy delivered by an on/off square wave until the battery dies."""
    s, delivered = bat.initial(), 0.0
    while True:
        t = bat.time_to_empty_s(s, p_on)
        if t <= on_s:
            return delivered + p_on * t
        s = bat.drain(s, p_on, on_s)
        delivered += p_on * on_s
        s = bat.drain(s, 0.0, off_s)


def test_kibam_recovery_effect_same_peak_power():
    # Rests between pulses let bound charge flow back: a pulsed load gets more
    # energy out than the same load applied continuously.
    bat = KiBaM(self_discharge_per_month=0)
    p = 4.0
    continuous = p * bat.time_to_empty_s(bat.initial(), p)
    pulsed = _deliver_pulsed(bat, p, on_s=60.0, off_s=60.0)
    assert pulsed > 1.05 * continuous
    linear = LinearBattery()
    assert _deliver_pulsed(linear, p, 60.0, 60.0) == pytest.approx(E0)


def test_kibam_no_gain_from_pulsing_at_same_mean_power():
    # KiBaM is linear in the load: a square wave of mean P delivers no more than a
    # constant P (the recovery of the rests is spent by the doubled peaks).
    bat = KiBaM(self_discharge_per_month=0)
    p_mean = 0.5
    continuous = p_mean * bat.time_to_empty_s(bat.initial(), p_mean)
    slow = _deliver_pulsed(bat, 2 * p_mean, on_s=3600.0, off_s=3600.0)
    fast = _deliver_pulsed(bat, 2 * p_mean, on_s=1.0, off_s=1.0)
    assert slow < continuous
    assert fast == pytest.approx(continuous, rel=1e-4)


# --- factory and validation ---------------------------------------------------------


def test_make_battery():
    assert make_battery("linear") == LinearBattery()
    assert make_battery("Peukert", exponent=1.1) == PeukertBattery(exponent=1.1)
    assert make_battery("kibam", capacity_j=100.0, c=0.5) == KiBaM(100.0, c=0.5)
    with pytest.raises(ValueError, match="unknown battery kind"):
        make_battery("lead-acid")
    assert make_battery("linear", chemistry="nimh") == LinearBattery(self_discharge_per_month=0.3)
    assert make_battery("kibam", chemistry="nimh", self_discharge_per_month=0.1) == KiBaM(
        self_discharge_per_month=0.1
    )
    assert make_battery("kibam", chemistry=None) == KiBaM()  # the model's own default
    with pytest.raises(ValueError, match="unknown chemistry"):
        make_battery("linear", chemistry="plutonium")


@pytest.mark.parametrize(
    "build",
    [
        lambda: LinearBattery(0.0),
        lambda: PeukertBattery(exponent=0.9),
        lambda: PeukertBattery(rated_power_w=0.0),
        lambda: KiBaM(c=0.0),
        lambda: KiBaM(c=1.5),
        lambda: KiBaM(k_per_s=-1.0),
        lambda: LinearBattery(initial_soc=0.0),
        lambda: KiBaM(initial_soc=1.5),
        lambda: PeukertBattery(self_discharge_per_month=1.0),
        lambda: LinearBattery(self_discharge_per_month=-0.1),
    ],
)
def test_invalid_parameters(build):
    with pytest.raises(ValueError):
        build()


def test_negative_load_rejected():
    for bat in (LinearBattery(), PeukertBattery(), KiBaM()):
        with pytest.raises(ValueError):
            bat.drain(bat.initial(), -1.0, 1.0)
        with pytest.raises(ValueError):
            bat.drain(bat.initial(), 1.0, -1.0)
        with pytest.raises(ValueError):
            bat.time_to_empty_s(bat.initial(), -1.0)


def test_models_are_frozen():
    bat = KiBaM()
    with pytest.raises(AttributeError):
        bat.c = 0.5  # type: ignore[misc]


# --- self-discharge -----------------------------------------------------------------
# Defined as a fixed fraction f of the held charge per month (MONTH_S = 365.25/12 days):
# an idle battery holds Q0 (1 - f) ** (t / month), exponentially.

MONTH = 365.25 / 12 * 86400.0
IDLE_BATTERIES = [
    LinearBattery(E0, self_discharge_per_month=0.02),
    PeukertBattery(E0, exponent=1.3, self_discharge_per_month=0.05),
    KiBaM(E0, self_discharge_per_month=0.30),
    KiBaM(E0, c=1.0, self_discharge_per_month=0.0025),
]


@pytest.mark.parametrize("bat", IDLE_BATTERIES, ids=repr)
def test_idle_battery_follows_monthly_fraction(bat):
    f = bat.self_discharge_per_month
    for months in (0.5, 1.0, 12.0, 60.0):
        s = bat.drain(bat.initial(), 0.0, months * MONTH)
        assert bat.remaining_j(s) == pytest.approx(E0 * (1.0 - f) ** months, rel=1e-12)
    # a whole month loses exactly f of the charge held
    s = bat.drain(bat.initial(), 0.0, MONTH)
    assert bat.remaining_j(s) == pytest.approx((1 - f) * E0, rel=1e-12)
    assert bat.time_to_empty_s(bat.initial(), 0.0) == math.inf


def test_idle_kibam_at_rest_keeps_its_wells_level():
    bat = KiBaM(1000.0, c=0.4, self_discharge_per_month=0.3)
    s = bat.drain(bat.initial(), 0.0, 3 * MONTH)
    assert s.available_j / 0.4 == pytest.approx(s.bound_j / 0.6, rel=1e-12)


def _tank_ode_lifetime(e0, rate_w, lam):
    """Reference: integrate dQ/dt = -lam Q - r with scipy until Q = 0."""
    from scipy.integrate import solve_ivp

    def empty(t, y):
        return y[0]

    empty.terminal = True
    sol = solve_ivp(
        lambda t, y: [-lam * y[0] - rate_w],
        (0.0, 10 * e0 / rate_w),
        [e0],
        events=empty,
        rtol=1e-11,
        atol=1e-9,
    )
    return float(sol.t_events[0][0])


@pytest.mark.parametrize("p", [1e-4, 1e-3, 0.05])
def test_linear_with_self_discharge_matches_ode(p):
    bat = LinearBattery(E0, self_discharge_per_month=0.3)
    lam = -math.log(0.7) / MONTH
    t = bat.time_to_empty_s(bat.initial(), p)
    assert t == pytest.approx(_tank_ode_lifetime(E0, p, lam), rel=1e-7)
    assert t < E0 / p  # self-discharge shortens the life
    assert bat.drain(bat.initial(), p, t) == 0.0


def test_kibam_with_self_discharge_matches_ode():
    bat = KiBaM(1000.0, c=0.4, k_per_s=1e-3, self_discharge_per_month=0.3)
    lam = -math.log(0.7) / MONTH
    s0 = KiBaMState(200.0, 500.0)
    for p, t in ((0.2, 1000.0), (0.0, 5e5)):
        got = bat.drain(s0, p, t)
        want = _kibam_ode(bat, s0, p, t, steps=20_000, lam=lam)
        assert got.available_j == pytest.approx(want[0], rel=1e-8)
        assert got.bound_j == pytest.approx(want[1], rel=1e-8)


# --- Peukert where the law holds --------------------------------------------------------


@pytest.mark.parametrize("sd", [0.0, 0.0025])
def test_peukert_dies_at_the_textbook_time(sd):
    # A 2.6 Ah cell rated over H = 20 h at 3.0 V, k = 1.15, discharged at a constant
    # 0.5 A (above the rated 0.13 A): Peukert's t = H (C / (I H)) ** k, in hours.
    volts, c_ah, h, k, amps = 3.0, 2.6, 20.0, 1.15, 0.5
    textbook_h = h * (c_ah / (amps * h)) ** k
    bat = PeukertBattery(
        capacity_j=c_ah * 3600.0 * volts,
        exponent=k,
        rated_power_w=volts * c_ah / h,
        self_discharge_per_month=sd,
    )
    t_h = bat.time_to_empty_s(bat.initial(), volts * amps) / 3600.0
    # self-discharge over those hours costs at most ~lam t / 2 of the life
    assert t_h == pytest.approx(textbook_h, rel=1e-12 if sd == 0 else 1e-5)
    assert t_h <= textbook_h


def test_peukert_below_rated_load_is_linear():
    pk = PeukertBattery(E0, exponent=1.2, rated_power_w=0.006, self_discharge_per_month=0)
    sleep = 12e-6  # 500 times below the rated power
    assert pk.effective_power_w(sleep) == sleep
    assert pk.drain(pk.initial(), sleep, 1e6) == pytest.approx(E0 - sleep * 1e6, rel=1e-15)
    assert pk.effective_power_w(0.06) == pytest.approx(0.06 * 10**0.2)


# --- initial state of charge and the node's own estimate -------------------------------


def test_initial_soc():
    assert LinearBattery(100.0, initial_soc=0.5).initial() == 50.0
    assert PeukertBattery(100.0, initial_soc=0.25).initial() == 25.0
    assert KiBaM(100.0, c=0.6, initial_soc=0.5).initial() == pytest.approx(KiBaMState(30.0, 20.0))


def test_reported_energy():
    lin = LinearBattery(1000.0, self_discharge_per_month=0)
    assert reported_energy_j(lin, 456.78) == pytest.approx(450.0)  # whole percent, rounded down
    assert reported_energy_j(lin, 456.78, resolution=0.0) == pytest.approx(456.78)
    assert reported_energy_j(lin, 0.0) == 0.0
    assert reported_energy_j(lin, lin.initial()) == pytest.approx(1000.0)
    # KiBaM reports its available well's height: less than it holds right after a burst,
    # all of it once the wells have levelled out
    bat = KiBaM(1000.0, c=0.5, k_per_s=1e-3, self_discharge_per_month=0)
    after = bat.drain(bat.initial(), 1.0, 200.0)
    assert reported_energy_j(bat, after, 0.0) < bat.remaining_j(after)
    rested = bat.drain(after, 0.0, 1e5)
    assert reported_energy_j(bat, rested, 0.0) == pytest.approx(bat.remaining_j(rested))
    assert reported_energy_j(bat, after) == pytest.approx(
        math.floor(after.available_j / 0.5 / 10) * 10
    )
    with pytest.raises(ValueError):
        reported_energy_j(lin, 1.0, resolution=1.0)
