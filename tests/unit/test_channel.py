"""Channel: path loss (1), rate (4), fading laws against closed forms."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import integrate, special

from wsnsim.channel import (
    NakagamiFading,
    NoFading,
    RayleighFading,
    RicianFading,
    capacity_bps_hz,
    db_to_linear,
    dbm_to_w,
    path_gain,
    rate_bps_hz,
)

LAWS = [RicianFading(10.0), RicianFading(0.0), RayleighFading(), NakagamiFading(2.5)]


def marcum_q1(a: float, b: float) -> float:
    """Q1(a, b) by direct integration of its definition."""
    f = lambda x: x * np.exp(-((x - a) ** 2) / 2) * special.i0e(a * x)  # noqa: E731
    return integrate.quad(f, b, np.inf)[0]


def test_db_conversions() -> None:
    assert db_to_linear(-60.0) == pytest.approx(1e-6)
    assert dbm_to_w(-110.0) == pytest.approx(1e-14)
    assert db_to_linear(7.0) == pytest.approx(5.011872336)


def test_path_gain_closed_form() -> None:
    g = path_gain(np.array([300.0, 400.0]), np.array([0.0, 0.0]), 100.0, 1e-6, 2.0)
    assert g == pytest.approx(1e-6 / (100.0**2 + 500.0**2))
    g3 = path_gain(np.zeros(2), np.zeros(2), 100.0, 1e-6, 3.0)
    assert g3 == pytest.approx(1e-6 / 100.0**3)


def test_rate_is_outage_quantile_capacity() -> None:
    law = RicianFading(10.0)
    q = float(law.ppf(1e-2))
    r = rate_bps_hz(
        np.zeros(2),
        np.zeros(2),
        tx_power_w=0.1,
        altitude_m=100.0,
        ref_gain=1e-6,
        exponent=2.0,
        noise_w=1e-14,
        snr_gap=db_to_linear(7.0),
        outage_quantile=q,
    )
    snr = q * 0.1 * 1e-6 / (1e-14 * db_to_linear(7.0) * 1e4)
    assert r == pytest.approx(np.log2(1 + snr))
    # the paper's lower bound at d = H: P S / (B R) = 0.1781 J
    assert 0.1 * 10e6 / (1e6 * r) == pytest.approx(0.17806, abs=1e-5)
    assert capacity_bps_hz(np.array(1.0), 1.0, 1.0, 1.0) == pytest.approx(1.0)


@pytest.mark.parametrize("k", [0.5, 3.0, 10.0])
def test_rician_cdf_is_marcum_q(k: float) -> None:
    law = RicianFading(k)
    for z in (0.05, 0.3, 1.0, 2.0):
        expected = 1 - marcum_q1(np.sqrt(2 * k), np.sqrt(2 * (k + 1) * z))
        assert law.cdf(z) == pytest.approx(expected, rel=1e-6, abs=1e-12)


@pytest.mark.parametrize("law", LAWS, ids=repr)
def test_ppf_inverts_cdf(law) -> None:
    p = np.array([1e-4, 1e-3, 1e-2, 0.1, 0.5, 0.9])
    assert law.cdf(law.ppf(p)) == pytest.approx(p, rel=1e-8)


@pytest.mark.parametrize("law", LAWS, ids=repr)
def test_unit_mean_and_sampler_matches_cdf(law) -> None:
    rng = np.random.default_rng(7)
    g = law.sample(rng, 400_000)
    assert g.mean() == pytest.approx(1.0, abs=6e-3)
    for p in (0.01, 0.1, 0.5):
        frac = np.mean(g < law.ppf(p))
        assert frac == pytest.approx(p, abs=4 * np.sqrt(p * (1 - p) / g.size))


def test_rayleigh_closed_form_and_nakagami_one() -> None:
    z = np.array([0.01, 0.5, 2.0])
    assert RayleighFading().cdf(z) == pytest.approx(1 - np.exp(-z))
    assert NakagamiFading(1.0).cdf(z) == pytest.approx(1 - np.exp(-z))
    assert RicianFading(0.0).ppf(0.3) == pytest.approx(-np.log(0.7))


def test_no_fading_is_deterministic() -> None:
    law = NoFading()
    assert np.all(law.sample(np.random.default_rng(0), 5) == 1.0)
    assert law.ppf(1e-3) == 1.0
    assert law.cdf(0.999) == 0.0 and law.cdf(1.0) == 1.0


def test_samplers_use_the_given_generator() -> None:
    law = RicianFading(10.0)
    a = law.sample(np.random.default_rng(1), 10)
    b = law.sample(np.random.default_rng(1), 10)
    c = law.sample(np.random.default_rng(2), 10)
    assert np.array_equal(a, b) and not np.array_equal(a, c)


@pytest.mark.parametrize("k", [0.5, 3.0, 30.0])
def test_rician_ppf_inverts_marcum_q(k: float) -> None:
    """F^{-1}(p) against a root of the integrated Marcum Q (an independent path)."""
    from scipy.optimize import brentq

    law = RicianFading(k)
    for p in (1e-3, 1e-2, 0.2):

        def cdf(z: float, p: float = p) -> float:
            return 1 - marcum_q1(np.sqrt(2 * k), np.sqrt(2 * (k + 1) * z)) - p

        expected = brentq(cdf, 1e-9, 5.0, xtol=1e-14, rtol=1e-12)
        assert law.ppf(p) == pytest.approx(expected, rel=1e-7)


def test_nakagami_integer_m_is_erlang() -> None:
    """Gamma(m, 1/m) with integer m: cdf 1 - exp(-mz) sum_{n<m} (mz)^n / n!."""
    from math import factorial

    from scipy.optimize import brentq

    m = 3
    law = NakagamiFading(float(m))

    def erlang(z: float) -> float:
        x = m * z
        return 1 - np.exp(-x) * sum(x**n / factorial(n) for n in range(m))

    for z in (0.05, 0.4, 1.0, 3.0):
        assert law.cdf(z) == pytest.approx(erlang(z), rel=1e-12)
    for p in (1e-4, 1e-2, 0.5):
        expected = brentq(lambda z: erlang(z) - p, 1e-9, 10.0, xtol=1e-15)  # noqa: B023
        assert law.ppf(p) == pytest.approx(expected, rel=1e-9)


def test_cdf_is_zero_below_zero() -> None:
    for law in LAWS:
        assert law.cdf(-1.0) == 0.0 and law.cdf(0.0) == 0.0


def test_channel_does_not_import_scipy_stats() -> None:
    """The simulator's channel costs scipy.special only (scipy.stats takes ~0.4 s to import)."""
    import subprocess
    import sys

    code = "import sys, wsnsim.channel; print('scipy.stats' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


@pytest.mark.parametrize("size", [1, 357, (3, 4)])
def test_rician_draw_is_los_plus_complex_gaussian_scatter(size) -> None:
    # the definition, drawn the plain way: real part, then imaginary part, of
    # sqrt(K/(K+1)) + CN(0, 1/(K+1)); the sampler must give these very numbers
    k = 10.0
    rng = np.random.default_rng(5)
    re = rng.standard_normal(size) * np.sqrt(0.5 / (k + 1)) + np.sqrt(k / (k + 1))
    im = rng.standard_normal(size) * np.sqrt(0.5 / (k + 1))
    got = RicianFading(k).sample(np.random.default_rng(5), size)
    assert got.shape == np.shape(re)
    np.testing.assert_array_equal(got, re * re + im * im)
