"""The spec grammar: what parses to what, round trips, and errors that name the bad part."""

from __future__ import annotations

import pytest

import netem
from netem import BernoulliLoss, DelaySpec, GilbertElliottLoss, LinkSpec, ReorderSpec


def test_empty_and_none_are_a_perfect_link():
    assert netem.parse_spec("") == LinkSpec()
    assert netem.parse_spec("  none ") == LinkSpec()
    assert LinkSpec().is_perfect


def test_bernoulli_loss_accepts_a_fraction_or_a_percentage():
    assert netem.parse_spec("loss=0.1").loss == BernoulliLoss(0.1)
    assert netem.parse_spec("loss=10%").loss == BernoulliLoss(0.1)


def test_ge_from_loss_and_burst_is_the_simple_gilbert_model():
    loss = netem.parse_spec("ge:loss=0.1,burst=3").loss
    assert isinstance(loss, GilbertElliottLoss)
    assert loss.r == pytest.approx(1 / 3)
    assert loss.p == pytest.approx(0.1 * (1 / 3) / 0.9)
    assert (loss.loss_bad, loss.loss_good) == (1.0, 0.0)
    assert loss.steady_state_loss == pytest.approx(0.1)
    assert loss.mean_bad_run == pytest.approx(3.0)


def test_ge_with_netem_parameters():
    loss = netem.parse_spec("ge:p=5%,r=30%,1-h=90%,1-k=1%").loss
    assert loss == GilbertElliottLoss(p=0.05, r=0.3, loss_bad=0.9, loss_good=0.01)


def test_delay_units_and_distribution():
    spec = netem.parse_spec("delay=20ms,jitter=500us,dist=normal,corr=25%")
    assert spec.delay == DelaySpec(delay_s=0.02, jitter_s=0.0005, dist="normal", corr=0.25)
    assert netem.parse_spec("delay=1.5s").delay.delay_s == 1.5
    assert netem.parse_spec("delay=1ms,jitter=1ms,dist=pareto-normal").delay.dist == "paretonormal"


def test_rate_units_follow_tc():
    assert netem.parse_spec("rate=250kbit").rate_bps == 250_000
    assert netem.parse_spec("rate=1mbit").rate_bps == 1_000_000
    assert netem.parse_spec("rate=30kbps").rate_bps == 240_000  # tc: bps are bytes per second


def test_the_combined_example_of_the_issue():
    spec = netem.parse_spec(
        "ge:loss=0.2,burst=3;delay=5ms,jitter=2ms,dist=normal;dup=0.01;corrupt=0.001;rate=250kbit"
    )
    assert spec.loss.steady_state_loss == pytest.approx(0.2)
    assert spec.delay == DelaySpec(0.005, 0.002, "normal", 0.0)
    assert (spec.dup, spec.corrupt, spec.rate_bps) == (0.01, 0.001, 250_000)


def test_reorder_with_gap():
    spec = netem.parse_spec("delay=10ms;reorder=25%,gap=5")
    assert spec.reorder == ReorderSpec(p=0.25, gap=5)
    assert netem.parse_spec("delay=10ms,reorder=0.1").reorder.gap == 1


@pytest.mark.parametrize(
    "text",
    [
        "loss=0.1",
        "ge:loss=0.2,burst=3",
        "ge:p=0.05,r=0.3,1-h=0.9,1-k=0.01",
        "delay=5ms,jitter=2ms,dist=normal,corr=0.3;dup=0.01;corrupt=0.001;rate=250kbit",
        "delay=10ms;reorder=0.25,gap=5;limit=20",
        "none",
    ],
)
def test_canonical_text_round_trips(text):
    spec = netem.parse_spec(text)
    assert netem.parse_spec(spec.to_text()) == spec
    assert str(spec) == spec.to_text()


@pytest.mark.parametrize(
    ("text", "named"),
    [
        ("loss=2", "loss='2'"),
        ("loss=abc", "loss='abc'"),
        ("los=0.1", "'los'"),
        ("delay=20", "delay='20'"),
        ("jitter=5xs", "jitter='5xs'"),
        ("rate=10", "rate='10'"),
        ("rate=0kbit", "rate='0kbit'"),
        ("loss=0.1;loss=0.2", "'loss': given twice"),
        ("burst=3", "burst=3: only in a 'ge:' group"),
        ("ge:loss=0.1", "ge:"),
        ("ge:p=0.1", "r="),
        ("ge:loss=0.1,burst=3,p=0.1", "not a mix"),
        ("ge:loss=0.7,burst=1", "ge:loss=0.7,burst=1"),
        ("ge:loss=0.1,burst=0.5", "burst"),
        ("foo:loss=0.1", "'foo'"),
        ("reorder=0.1", "reorder=0.1: needs delay"),
        ("delay=1ms,gap=3", "gap=3"),
        ("corr=0.5", "jitter"),
        ("delay=1ms,jitter=1ms,corr=1", "corr='1'"),
        ("delay=1ms,jitter=1ms,dist=cauchy", "dist='cauchy'"),
        ("limit=0", "limit='0'"),
        ("loss=0.1,,dup=0.1", "expected key=value"),
        ("loss=0.1;;dup=0.1", "empty group"),
        ("loss", "'loss': expected key=value"),
    ],
)
def test_a_bad_spec_raises_spec_error_naming_the_bad_part(text, named):
    with pytest.raises(netem.SpecError) as info:
        netem.parse_spec(text)
    assert named in str(info.value)


def test_spec_error_is_a_value_error_and_non_strings_are_rejected():
    assert issubclass(netem.SpecError, ValueError)
    with pytest.raises(netem.SpecError, match="string"):
        netem.parse_spec(0.1)


def test_specs_are_frozen():
    spec = netem.parse_spec("loss=0.1")
    with pytest.raises(AttributeError):
        spec.dup = 0.5


def test_link_accepts_a_spec_string_or_none():
    assert netem.Link("loss=0.1", 1).spec == netem.parse_spec("loss=0.1")
    assert netem.Link(None, 1).spec.is_perfect
