"""Hypothesis properties shared by every battery model."""

import math

from hypothesis import assume, given, settings
from hypothesis import strategies as st

from wsnsim.energy import MONTH_S, KiBaM, LinearBattery, PeukertBattery

capacities = st.floats(1.0, 1e5)
powers = st.floats(1e-4, 10.0)
durations = st.floats(0.0, 1e6)

self_discharge = st.one_of(st.just(0.0), st.floats(1e-4, 0.5))
socs = st.one_of(st.just(1.0), st.floats(0.05, 1.0))

models = st.one_of(
    st.builds(LinearBattery, capacities, initial_soc=socs, self_discharge_per_month=self_discharge),
    st.builds(
        PeukertBattery,
        capacities,
        st.floats(1.0, 1.5),
        st.floats(1e-3, 1.0),
        initial_soc=socs,
        self_discharge_per_month=self_discharge,
    ),
    st.builds(
        KiBaM,
        capacities,
        st.floats(0.05, 1.0),
        st.floats(0.0, 1e-2),
        initial_soc=socs,
        self_discharge_per_month=self_discharge,
    ),
)

# A load history (watts, seconds), rests included, to reach realistic states.
histories = st.lists(st.tuples(st.one_of(st.just(0.0), powers), durations), min_size=0, max_size=4)


@st.composite
def model_and_state(draw):
    model = draw(models)
    state = model.initial()
    for p, t in draw(histories):
        state = model.drain(state, p, t)
    return model, state


def _close(a, b, scale):
    tol = 1e-9 * scale
    if isinstance(a, tuple):
        return all(math.isclose(x, y, rel_tol=1e-9, abs_tol=tol) for x, y in zip(a, b, strict=True))
    return math.isclose(a, b, rel_tol=1e-9, abs_tol=tol)


@settings(max_examples=300, deadline=None)
@given(model_and_state(), st.one_of(st.just(0.0), powers), durations, durations)
def test_drain_composes(ms, p, a, b):
    model, s = ms
    two_steps = model.drain(model.drain(s, p, a), p, b)
    one_step = model.drain(s, p, a + b)
    assert _close(two_steps, one_step, model.capacity_j)


@settings(max_examples=300, deadline=None)
@given(model_and_state(), st.one_of(st.just(0.0), powers), durations)
def test_remaining_never_increases(ms, p, t):
    model, s = ms
    before = model.remaining_j(s)
    after = model.remaining_j(model.drain(s, p, t))
    assert after <= before + 1e-12 * model.capacity_j
    assert after >= 0.0


@settings(max_examples=300, deadline=None)
@given(model_and_state(), powers)
def test_time_to_empty_consistent_with_drain(ms, p):
    model, s = ms
    t = model.time_to_empty_s(s, p)
    assert 0.0 <= t < math.inf
    assert model.is_empty(model.drain(s, p, t))
    assert model.is_empty(model.drain(s, p, 2.0 * t))


@settings(max_examples=300, deadline=None)
@given(model_and_state(), powers)
def test_not_empty_slightly_before_time_to_empty(ms, p):
    model, s = ms
    assume(not model.is_empty(s))
    t = model.time_to_empty_s(s, p)
    # 0.1 % before the end the remaining available charge is far above float
    # rounding, and exactly the rest of the lifetime is left
    before = model.drain(s, p, t * (1.0 - 1e-3))
    left = model.time_to_empty_s(before, p)
    assert left > 0.0
    assert math.isclose(left, t * 1e-3, rel_tol=0.05)


@settings(max_examples=200, deadline=None)
@given(model_and_state(), durations)
def test_rest_only_self_discharges(ms, t):
    model, s = ms
    assert model.time_to_empty_s(s, 0.0) == math.inf
    keep = (1.0 - model.self_discharge_per_month) ** (t / MONTH_S)
    assert math.isclose(
        model.remaining_j(model.drain(s, 0.0, t)),
        model.remaining_j(s) * keep,
        rel_tol=1e-12,
        abs_tol=1e-12 * model.capacity_j,
    )
