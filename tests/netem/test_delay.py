"""Delay and jitter: the moments of each distribution, the correlation, and the constant that
standardises netem's pareto-normal blend."""

from __future__ import annotations

import itertools
import math
from statistics import NormalDist

import pytest

from netem import DelaySpec
from netem.models import PARETONORMAL_STD, DelaySampler, standard_jitter_quantile
from tests.netem._stats import Z, assert_within

N = 20_000
DELAY_S = 0.100
JITTER_S = 0.005  # 20 jitters from zero: clamping at 0 never happens


def _samples(dist: str, corr: float = 0.0, seed: int = 4) -> list[float]:
    sampler = DelaySampler(DelaySpec(DELAY_S, JITTER_S, dist, corr), seed)
    return [sampler.sample_s() for _ in range(N)]


def _mean_var(xs: list[float]) -> tuple[float, float]:
    mean = sum(xs) / len(xs)
    return mean, sum((x - mean) ** 2 for x in xs) / (len(xs) - 1)


def _lag1_corr(xs: list[float]) -> float:
    mean, var = _mean_var(xs)
    cov = sum((a - mean) * (b - mean) for a, b in itertools.pairwise(xs)) / (len(xs) - 1)
    return cov / var


def test_no_jitter_is_a_constant_delay():
    sampler = DelaySampler(DelaySpec(0.02), seed=1)
    assert {sampler.sample_s() for _ in range(100)} == {0.02}


def test_uniform_jitter_has_half_width_jitter():
    xs = _samples("uniform")
    mean, var = _mean_var(xs)
    a = JITTER_S
    assert min(xs) >= DELAY_S - a and max(xs) <= DELAY_S + a
    # uniform on [-a, a]: variance a^2/3; Var(s^2) ~ (mu4 - sigma^4)/n with mu4 = a^4/5
    assert_within(mean, DELAY_S, Z * a / math.sqrt(3 * N), "uniform mean")
    var_se = math.sqrt((a**4 / 5 - a**4 / 9) / N)
    assert_within(var, a**2 / 3, Z * var_se, "uniform variance")


def test_normal_jitter_is_the_standard_deviation():
    mean, var = _mean_var(_samples("normal"))
    s = JITTER_S
    assert_within(mean, DELAY_S, Z * s / math.sqrt(N), "normal mean")
    # normal: Var(s^2) = 2 sigma^4 / (n - 1)
    assert_within(var, s**2, Z * s**2 * math.sqrt(2 / (N - 1)), "normal variance")


@pytest.mark.parametrize("dist", ["pareto", "paretonormal"])
def test_pareto_jitters_have_mean_delay_and_a_right_skew(dist):
    xs = _samples(dist)
    mean, _ = _mean_var(xs)
    # unit-variance X: the mean has standard error jitter / sqrt(n) (the CLT needs only a finite
    # variance; Pareto(3) has no 4th moment, so its variance is not tested by an interval)
    assert_within(mean, DELAY_S, Z * JITTER_S / math.sqrt(N), f"{dist} mean")
    median = sorted(xs)[N // 2]
    assert median < mean  # right-skewed: most packets early, a long late tail
    assert max(xs) - DELAY_S > 3 * (DELAY_S - min(xs))


def test_pareto_lower_bound_is_that_of_the_standardised_pareto():
    # X = (P - 1.5) / (sqrt(3)/2) with P >= 1, so X >= -1/sqrt(3)
    lowest = min(_samples("pareto"))
    assert lowest >= DELAY_S - JITTER_S / math.sqrt(3) - 1e-12


def test_correlated_normal_jitter_keeps_its_marginal_and_has_the_lag1_correlation():
    rho = 0.6
    xs = _samples("normal", corr=rho)
    mean, var = _mean_var(xs)
    s = JITTER_S
    # AR(1): Var(mean) = sigma^2 (1 + rho) / ((1 - rho) n); Var(s^2) ~ 2 sigma^4 (1 + rho^2) /
    # ((1 - rho^2) n); Bartlett: Var(r_1) ~ (1 - rho^2) / n
    mean_se = s * math.sqrt((1 + rho) / ((1 - rho) * N))
    var_se = s**2 * math.sqrt(2 * (1 + rho**2) / ((1 - rho**2) * N))
    assert_within(mean, DELAY_S, Z * mean_se, "correlated mean")
    assert_within(var, s**2, Z * var_se, "correlated variance (marginal kept)")
    assert_within(_lag1_corr(xs), rho, Z * math.sqrt((1 - rho**2) / N), "lag-1 correlation")


def test_uncorrelated_jitter_has_no_lag1_correlation():
    assert_within(_lag1_corr(_samples("normal")), 0.0, Z / math.sqrt(N), "lag-1 correlation")


def test_correlated_uniform_stays_inside_its_support():
    xs = _samples("uniform", corr=0.9)
    assert min(xs) >= DELAY_S - JITTER_S and max(xs) <= DELAY_S + JITTER_S


def test_large_jitter_is_clamped_at_zero_delay():
    sampler = DelaySampler(DelaySpec(0.001, 0.010, "normal"), seed=3)
    xs = [sampler.sample_s() for _ in range(2000)]
    assert min(xs) == 0.0
    assert all(x >= 0.0 for x in xs)


def test_pareto_normal_standardising_constant():
    # Var(0.25 Z + 0.75 g(Z)) with g the standardised Pareto(3) quantile of Phi(Z); by Stein's
    # lemma E[Z g(Z)] = E[g'(Z)] = int (1/3)(1 - Phi)^(-4/3) phi^2 dz / (sqrt(3)/2)
    nd = NormalDist()
    h = 1e-3
    integral = 0.0
    for i in range(-12_000, 12_000):
        z = (i + 0.5) * h
        upper_tail = 0.5 * math.erfc(z / math.sqrt(2))  # 1 - Phi(z) without cancellation
        integral += upper_tail ** (-4 / 3) * nd.pdf(z) ** 2 * h / 3
    cov = integral / (math.sqrt(3) / 2)
    std = math.sqrt(1 / 16 + 9 / 16 + 2 * (1 / 4) * (3 / 4) * cov)
    assert std == pytest.approx(PARETONORMAL_STD, rel=1e-6)


@pytest.mark.parametrize("dist", ["uniform", "normal", "pareto", "paretonormal"])
def test_jitter_quantile_is_increasing(dist):
    us = [i / 1000 for i in range(1, 1000)]
    xs = [standard_jitter_quantile(dist, u) for u in us]
    assert all(b > a for a, b in itertools.pairwise(xs))
