"""Tolerances for the statistical tests, derived from each statistic's sampling distribution.

Every test draws from fixed seeds, so it is deterministic; the tolerance says how far a correct
model may land from its expectation. ``Z`` standard errors either side leaves a correct model
outside with probability 2(1 - Phi(4)) ~ 6e-5 for a fresh seed, so a seed change does not make
the suite flaky while a wrong model (a bias of a few standard errors) still fails.
"""

from __future__ import annotations

import math

Z = 4.0


def binomial_halfwidth(n: int, p: float) -> float:
    """Z standard errors of a fraction of ``n`` Bernoulli(p) trials: Z sqrt(p (1 - p) / n)."""
    return Z * math.sqrt(p * (1.0 - p) / n)


def assert_within(observed: float, expected: float, halfwidth: float, what: str) -> None:
    assert abs(observed - expected) <= halfwidth, (
        f"{what}: observed {observed:.6g}, expected {expected:.6g} ± {halfwidth:.3g}"
    )
