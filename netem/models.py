"""Seeded, stateful samplers of the impairment models (one instance per link and model).

Each takes its own ``random.Random`` stream so that the models of one link are independent of
each other and a link's draws depend only on its seed and on the order of offered packets.
"""

from __future__ import annotations

import math
import random
from statistics import NormalDist

from netem.params import BernoulliLoss, DelaySpec, GilbertElliottLoss, ReorderSpec

__all__ = [
    "PARETONORMAL_STD",
    "PARETO_SHAPE",
    "DelaySampler",
    "LossProcess",
    "ReorderGate",
    "flip_random_bit",
    "standard_jitter_quantile",
]

#: Shape of netem's Pareto jitter table (finite variance, infinite 4th moment).
PARETO_SHAPE = 3.0
#: Std of Pareto(shape 3, x_m = 1): sqrt(a x_m^2 / ((a - 1)^2 (a - 2))) = sqrt(3) / 2.
_PARETO_MEAN = PARETO_SHAPE / (PARETO_SHAPE - 1.0)
_PARETO_STD = math.sqrt(3.0) / 2.0
#: Std of 0.25 N(U) + 0.75 P(U) (both standardised, same quantile U). Var = 1/16 + 9/16 +
#: 2 (1/4)(3/4) E[Z g(Z)], and by Stein's lemma E[Z g(Z)] = E[g'(Z)] = 0.678352789549...
#: (numerical integral; the test suite recomputes it).
PARETONORMAL_STD = 0.9377538568735093
_STD_NORMAL = NormalDist()
_U_EPS = 1e-12  # keep quantile arguments inside (0, 1)


def standard_jitter_quantile(dist: str, u: float) -> float:
    """Quantile function of the mean-0 jitter variable ``X`` of ``DelaySpec`` at ``u`` in (0, 1).

    ``uniform`` maps to [-1, 1]; the others have unit variance.
    """
    u = min(max(u, _U_EPS), 1.0 - _U_EPS)
    if dist == "uniform":
        return 2.0 * u - 1.0
    if dist == "normal":
        return _STD_NORMAL.inv_cdf(u)
    pareto = ((1.0 - u) ** (-1.0 / PARETO_SHAPE) - _PARETO_MEAN) / _PARETO_STD
    if dist == "pareto":
        return pareto
    if dist == "paretonormal":
        return (0.25 * _STD_NORMAL.inv_cdf(u) + 0.75 * pareto) / PARETONORMAL_STD
    raise ValueError(f"unknown jitter distribution {dist!r}")


class LossProcess:
    """Draws drop decisions from a Bernoulli or Gilbert–Elliott loss model (netem's order)."""

    def __init__(self, model: BernoulliLoss | GilbertElliottLoss | None, seed: int) -> None:
        self._model = model
        self._rng = random.Random(seed)
        self.in_bad_state = False

    def drop(self) -> bool:
        """Decide the next packet: True when it is lost."""
        model = self._model
        if model is None:
            return False
        rnd = self._rng.random
        if isinstance(model, BernoulliLoss):
            return model.p > 0.0 and rnd() < model.p
        # transition first, then decide in the new state: sch_netem.c loss_gilb_ell()
        if self.in_bad_state:
            if rnd() < model.r:
                self.in_bad_state = False
        elif rnd() < model.p:
            self.in_bad_state = True
        loss = model.loss_bad if self.in_bad_state else model.loss_good
        return loss > 0.0 and rnd() < loss


class DelaySampler:
    """Draws per-copy delays ``max(0, delay + jitter X)``, correlated by a Gaussian-copula AR(1)."""

    def __init__(self, spec: DelaySpec, seed: int) -> None:
        self._spec = spec
        self._rng = random.Random(seed)
        self._rho = spec.corr
        self._innovation_scale = math.sqrt(1.0 - spec.corr * spec.corr)
        self._z = self._rng.gauss(0.0, 1.0)  # stationary start

    def sample_s(self) -> float:
        """The next delay in seconds (>= 0)."""
        spec = self._spec
        if spec.jitter_s == 0.0:
            return spec.delay_s
        if self._rho:
            self._z = self._rho * self._z + self._innovation_scale * self._rng.gauss(0.0, 1.0)
        else:
            self._z = self._rng.gauss(0.0, 1.0)
        if spec.dist == "normal":
            x = self._z
        else:
            x = standard_jitter_quantile(spec.dist, _STD_NORMAL.cdf(self._z))
        return max(0.0, spec.delay_s + spec.jitter_s * x)


class ReorderGate:
    """netem's ``reorder P gap N`` decision: True when a packet skips the delay."""

    def __init__(self, spec: ReorderSpec | None, seed: int) -> None:
        self._spec = spec
        self._rng = random.Random(seed)
        self._counter = 0  # packets delayed since the last immediate one

    def send_now(self) -> bool:
        """Decide the next packet (sch_netem.c: counter < gap - 1 or rnd >= P → delayed)."""
        spec = self._spec
        if spec is None:
            return False
        if self._counter < spec.gap - 1 or self._rng.random() >= spec.p:
            self._counter += 1
            return False
        self._counter = 0
        return True


def flip_random_bit(payload: bytes, rng: random.Random) -> bytes:
    """``payload`` with one uniformly chosen bit inverted (empty payloads are returned as is)."""
    if not payload:
        return payload
    bit = rng.randrange(len(payload) * 8)
    data = bytearray(payload)
    data[bit >> 3] ^= 1 << (bit & 7)
    return bytes(data)
