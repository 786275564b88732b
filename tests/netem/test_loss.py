"""Loss models: realized loss, Gilbert–Elliott steady state and burst lengths, against their
sampling distributions (tolerances from ``_stats``)."""

from __future__ import annotations

import math

import pytest

import netem
from netem import BernoulliLoss, GilbertElliottLoss
from netem.models import LossProcess
from tests.netem._stats import Z, assert_within, binomial_halfwidth


def _drops(model, n: int, seed: int) -> list[bool]:
    process = LossProcess(model, seed)
    return [process.drop() for _ in range(n)]


def _runs(flags: list[bool]) -> list[int]:
    """Lengths of the maximal runs of True."""
    runs, current = [], 0
    for flag in flags:
        if flag:
            current += 1
        elif current:
            runs.append(current)
            current = 0
    if current:
        runs.append(current)
    return runs


def _ge_mean_halfwidth(model: GilbertElliottLoss, n: int) -> float:
    """Z standard errors of the realized loss of ``n`` packets of a Gilbert–Elliott chain.

    With ``f(s)`` the drop probability in state s and ``lam = 1 - p - r`` the chain's second
    eigenvalue, Cov(f(S_0), f(S_k)) = (1-h - (1-k))^2 pi_B pi_G lam^k, so the asymptotic variance
    of the mean of the drop indicators is [L (1 - L) + 2 (1-h - (1-k))^2 pi_B pi_G lam / (1 - lam)]
    / n (a Bernoulli term plus the chain's autocovariance).
    """
    loss = model.steady_state_loss
    pi_b = model.bad_fraction
    lam = 1.0 - model.p - model.r
    spread = model.loss_bad - model.loss_good
    var = loss * (1.0 - loss) + 2.0 * spread**2 * pi_b * (1.0 - pi_b) * lam / (1.0 - lam)
    return Z * math.sqrt(var / n)


@pytest.mark.parametrize("p", [0.0, 0.05, 0.2, 0.5])
def test_bernoulli_realized_loss_is_inside_its_binomial_interval(p):
    n = 50_000
    realized = sum(_drops(BernoulliLoss(p), n, seed=11)) / n
    assert_within(realized, p, binomial_halfwidth(n, p), f"Bernoulli loss p={p}")


def test_bernoulli_bursts_are_geometric_with_mean_one_over_one_minus_p():
    p, n = 0.2, 100_000
    runs = _runs(_drops(BernoulliLoss(p), n, seed=3))
    # run length ~ Geometric(1 - p) on {1, 2, ...}: mean 1/(1-p), variance p/(1-p)^2
    sd = math.sqrt(p) / (1.0 - p)
    mean = sum(runs) / len(runs)
    assert_within(mean, BernoulliLoss(p).mean_burst_len, Z * sd / math.sqrt(len(runs)), "burst")


def test_ge_steady_state_formula_matches_the_stationary_distribution():
    model = GilbertElliottLoss(p=0.07, r=0.4, loss_bad=0.8, loss_good=0.02)
    # power-iterate the 2-state transition matrix from Good: converges to pi
    pi_g, pi_b = 1.0, 0.0
    for _ in range(500):
        pi_g, pi_b = pi_g * (1 - model.p) + pi_b * model.r, pi_g * model.p + pi_b * (1 - model.r)
    assert model.bad_fraction == pytest.approx(pi_b, rel=1e-12)
    assert model.steady_state_loss == pytest.approx(pi_g * 0.02 + pi_b * 0.8, rel=1e-12)


@pytest.mark.parametrize(
    "model",
    [
        GilbertElliottLoss.from_loss_burst(0.2, 3.0),
        GilbertElliottLoss.from_loss_burst(0.05, 5.0),
        GilbertElliottLoss(p=0.05, r=0.3, loss_bad=0.9, loss_good=0.01),
    ],
    ids=["loss20-burst3", "loss5-burst5", "netem-4-params"],
)
def test_ge_realized_loss_matches_the_steady_state(model):
    n = 200_000
    realized = sum(_drops(model, n, seed=5)) / n
    halfwidth = _ge_mean_halfwidth(model, n)
    assert_within(realized, model.steady_state_loss, halfwidth, "GE realized loss")


@pytest.mark.parametrize(("loss", "burst"), [(0.2, 3.0), (0.1, 2.0), (0.2, 1.0)])
def test_ge_mean_burst_length_is_the_configured_one(loss, burst):
    model = GilbertElliottLoss.from_loss_burst(loss, burst)
    runs = _runs(_drops(model, 200_000, seed=9))
    # in the simple Gilbert model a burst is a stay in Bad: Geometric(r), variance (1 - r) / r^2
    r = model.r
    sd = math.sqrt(1.0 - r) / r
    mean = sum(runs) / len(runs)
    assert_within(mean, burst, Z * sd / math.sqrt(len(runs)), "GE mean burst")


def test_ge_burst_length_distribution_is_geometric():
    model = GilbertElliottLoss.from_loss_burst(0.2, 3.0)
    runs = _runs(_drops(model, 200_000, seed=13))
    share_of_ones = sum(1 for k in runs if k == 1) / len(runs)
    assert_within(share_of_ones, model.r, binomial_halfwidth(len(runs), model.r), "P(burst=1)")


def test_ge_loss_is_bursty_compared_with_bernoulli_at_the_same_rate():
    n = 100_000
    ge_runs = _runs(_drops(GilbertElliottLoss.from_loss_burst(0.2, 3.0), n, seed=1))
    bern_runs = _runs(_drops(BernoulliLoss(0.2), n, seed=1))
    assert sum(ge_runs) / len(ge_runs) > 2 * sum(bern_runs) / len(bern_runs)


def test_ge_parameters_keep_netem_meaning():
    # 1-h = 0: the bad state loses nothing; 1-k = 1: the good state loses everything
    never_bad = GilbertElliottLoss(p=0.0, r=1.0, loss_bad=1.0, loss_good=0.0)
    assert not any(_drops(never_bad, 1000, seed=2))
    always_good_lossy = GilbertElliottLoss(p=0.0, r=0.0, loss_bad=0.0, loss_good=1.0)
    assert all(_drops(always_good_lossy, 1000, seed=2))
    assert always_good_lossy.steady_state_loss == 1.0
    absorbing_bad = GilbertElliottLoss(p=1.0, r=0.0, loss_bad=1.0, loss_good=0.0)
    assert all(_drops(absorbing_bad, 100, seed=2))  # moves to Bad before the first decision


def test_from_loss_burst_rejects_impossible_pairs():
    with pytest.raises(ValueError, match="at most"):
        GilbertElliottLoss.from_loss_burst(0.6, 1.0)
    with pytest.raises(ValueError, match="burst"):
        GilbertElliottLoss.from_loss_burst(0.1, 0.5)
    with pytest.raises(ValueError, match="loss"):
        GilbertElliottLoss.from_loss_burst(1.0, 3.0)


@pytest.mark.parametrize("text", ["loss=0.2", "ge:loss=0.2,burst=3"])
def test_link_accounting_realized_loss_of_a_long_run_is_inside_the_interval(text):
    spec = netem.parse_spec(text)
    link = netem.Link(spec, netem.link_seed(7, 0, 1))
    n = 50_000
    for i in range(n):
        link.offer(b"x" * 20, i * 0.01)
    delivered = link.poll(math.inf)
    assert len(delivered) == link.stats.delivered == n - link.stats.dropped
    realized = link.stats.dropped / link.stats.offered
    if isinstance(spec.loss, BernoulliLoss):
        halfwidth = binomial_halfwidth(n, spec.expected_loss)
    else:
        halfwidth = _ge_mean_halfwidth(spec.loss, n)
    assert_within(realized, spec.expected_loss, halfwidth, f"{text} through a Link")
