"""Block-level link physics and the traffic source against hand-worked cases."""

import math

import numpy as np
import pytest

from wsnsim.channel import capacity_bps_hz
from wsnsim.sim.arrivals import TrafficSource
from wsnsim.sim.link import deliver, outage_threshold


def test_threshold_is_where_capacity_reaches_the_rate():
    rate, gain, p, noise, gap = (
        np.array([0.5, 3.0, 9.0]),
        np.array([1e-9, 1e-10, 3e-8]),
        0.1,
        1e-14,
        5.0,
    )
    g = outage_threshold(rate, gain, p, noise, gap)
    np.testing.assert_allclose(capacity_bps_hz(g * gain, p, noise, gap), rate, rtol=1e-12)


def _cumulative(ok, bits, buffer, arq):
    return [deliver(ok, bits, buffer, arq, j) for j in range(1, len(ok) + 1)]


def test_deliver_with_arq_keeps_outage_bits():
    ok = np.array([True, False, True, True])
    got = _cumulative(ok, np.full(4, 10.0), 25.0, arq=True)
    assert got == [(10, 10), (10, 10), (20, 20), (25, 25)]


def test_deliver_without_arq_loses_outage_bits():
    ok = np.array([True, False, True, True])
    got = _cumulative(ok, np.full(4, 10.0), 25.0, arq=False)
    assert got == [(10, 10), (10, 20), (15, 25), (15, 25)]  # 10 lost in outage
    assert deliver(ok, np.full(4, 10.0), 100.0, False, 4) == (30, 40)


def test_fixed_traffic_fills_up_to_the_buffer():
    src = TrafficSource(np.array([10.0, 10.0]), None, 15.0)
    a = src.arrive(np.random.default_rng(0), np.array([0.0, 8.0]))
    np.testing.assert_array_equal(a.admitted, [10, 7])
    np.testing.assert_array_equal(a.dropped, [0, 3])


def test_poisson_traffic_drops_whole_packets():
    src = TrafficSource(np.array([4.0, 4.0]), 1000.0, 10.0)
    a = src.arrive(np.random.default_rng(0), np.array([0.0, 3.0]))
    np.testing.assert_array_equal(a.admitted, [8, 4])  # 2 and 1 packets fit
    assert a.generated == pytest.approx(a.admitted + a.dropped)
    assert math.isclose(a.generated[0] / 4.0, round(a.generated[0] / 4.0))
