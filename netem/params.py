"""Frozen parameter sets of the link impairment models, and the link specification they form.

These are plain values (no random state): a :class:`LinkSpec` describes one kind of link and is
shared by every link built from it; each :class:`netem.Link` draws its own seeded randomness.

Probabilities are fractions in [0, 1] (the spec text also accepts percentages, ``10%``); times are
seconds (``_s``); rates are bits per second (``_bps``), as ``tc`` counts them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

__all__ = [
    "DELAY_DISTRIBUTIONS",
    "BernoulliLoss",
    "DelaySpec",
    "GilbertElliottLoss",
    "LinkSpec",
    "ReorderSpec",
]

#: Jitter distributions, as ``tc qdisc ... netem delay D J distribution NAME`` names them.
DELAY_DISTRIBUTIONS: tuple[str, ...] = ("uniform", "normal", "pareto", "paretonormal")


def _check_prob(name: str, value: float) -> None:
    if not (isinstance(value, int | float) and 0.0 <= value <= 1.0):
        raise ValueError(f"{name} must be a probability in [0, 1], got {value!r}")


@dataclass(frozen=True)
class BernoulliLoss:
    """Independent loss: each packet is dropped with probability ``p``.

    Its loss bursts (runs of consecutive drops) are geometric with mean ``1 / (1 - p)``.
    """

    p: float

    def __post_init__(self) -> None:
        _check_prob("loss", self.p)

    @property
    def steady_state_loss(self) -> float:
        """Long-run fraction of packets dropped (= ``p``)."""
        return self.p

    @property
    def mean_burst_len(self) -> float:
        """Mean length of a run of consecutive drops, ``1 / (1 - p)`` (inf when ``p`` = 1)."""
        return math.inf if self.p >= 1.0 else 1.0 / (1.0 - self.p)


@dataclass(frozen=True)
class GilbertElliottLoss:
    """Two-state Markov loss, with the meaning of Linux netem's ``loss gemodel p r 1-h 1-k``.

    States Good (G) and Bad (B). Per packet, the chain first moves (G→B with probability ``p``,
    B→G with probability ``r``), then the packet is dropped with probability ``loss_bad`` (netem's
    ``1-h``) in B or ``loss_good`` (netem's ``1-k``) in G. The chain starts in G, as netem's does.

    Steady state. The stationary distribution solves ``pi_B = pi_G p + pi_B (1 - r)`` with
    ``pi_G + pi_B = 1``, so ``pi_B = p / (p + r)`` and ``pi_G = r / (p + r)``; the long-run loss is
    ``pi_G (1-k) + pi_B (1-h) = (r (1-k) + p (1-h)) / (p + r)``. (With ``p = r = 0`` the chain
    never leaves G and the loss is ``1-k``.)

    Bursts. The chain stays in B for a geometric number of packets with mean ``1 / r``. In the
    simple Gilbert model (``1-h = 1``, ``1-k = 0``, what :meth:`from_loss_burst` builds) every
    packet in B is lost and none in G, so the mean loss burst is exactly ``1 / r`` and the loss is
    ``p / (p + r)``.

    Attributes
    ----------
    p : float
        P(G→B) per packet.
    r : float
        P(B→G) per packet.
    loss_bad : float
        Drop probability in B (netem's ``1-h``), default 1.
    loss_good : float
        Drop probability in G (netem's ``1-k``), default 0.
    """

    p: float
    r: float
    loss_bad: float = 1.0
    loss_good: float = 0.0

    def __post_init__(self) -> None:
        _check_prob("p", self.p)
        _check_prob("r", self.r)
        _check_prob("1-h", self.loss_bad)
        _check_prob("1-k", self.loss_good)

    @classmethod
    def from_loss_burst(cls, loss: float, burst: float) -> GilbertElliottLoss:
        """The simple Gilbert model with a given mean loss and mean loss-burst length.

        Inverts ``burst = 1 / r`` and ``loss = p / (p + r)``: ``r = 1 / burst`` and
        ``p = loss r / (1 - loss)``.

        Parameters
        ----------
        loss : float
            Long-run drop fraction in [0, 1).
        burst : float
            Mean number of consecutive drops, >= 1.

        Raises
        ------
        ValueError
            When ``burst`` < 1, ``loss`` is outside [0, 1), or the pair needs ``p`` > 1 (a short
            burst cannot carry a heavy loss: ``loss <= burst / (burst + 1)``).
        """
        if not (isinstance(burst, int | float) and burst >= 1.0 and math.isfinite(burst)):
            raise ValueError(f"burst must be a mean burst length >= 1, got {burst!r}")
        if not (isinstance(loss, int | float) and 0.0 <= loss < 1.0):
            raise ValueError(f"loss must be in [0, 1) for a Gilbert-Elliott model, got {loss!r}")
        r = 1.0 / burst
        p = loss * r / (1.0 - loss)
        if p > 1.0:
            raise ValueError(
                f"loss={loss!r} with burst={burst!r} needs P(good->bad) = {p:.3g} > 1; "
                f"with this burst the loss can be at most {burst / (burst + 1.0):.3g}"
            )
        return cls(p=p, r=r)

    @property
    def bad_fraction(self) -> float:
        """Stationary probability of the Bad state, ``p / (p + r)``."""
        total = self.p + self.r
        return 0.0 if total == 0.0 else self.p / total

    @property
    def steady_state_loss(self) -> float:
        """Long-run drop fraction ``pi_G (1-k) + pi_B (1-h)`` (derivation in the class doc)."""
        pi_b = self.bad_fraction
        return (1.0 - pi_b) * self.loss_good + pi_b * self.loss_bad

    @property
    def mean_bad_run(self) -> float:
        """Mean stay in the Bad state, ``1 / r`` packets (the mean burst when 1-h=1, 1-k=0)."""
        return math.inf if self.r == 0.0 else 1.0 / self.r


@dataclass(frozen=True)
class DelaySpec:
    """Propagation delay with jitter, as ``netem delay DELAY JITTER CORR distribution DIST``.

    Each copy's delay is ``max(0, delay_s + jitter_s * X)``, where ``X`` has mean 0 and is:

    * ``uniform``: uniform on [-1, 1] (``jitter_s`` is the half-width, netem's default; the std
      is ``jitter_s / sqrt(3)``);
    * ``normal``: standard normal (``jitter_s`` is the std);
    * ``pareto``: Pareto with shape 3, standardised to unit variance (right-skewed);
    * ``paretonormal``: netem's blend, a quarter normal and three quarters Pareto at the same
      quantile, rescaled to unit variance.

    Correlation: successive draws come from one Gaussian AR(1) process ``z_n = c z_{n-1} +
    sqrt(1 - c^2) e_n`` mapped through the target quantile function (a Gaussian copula), so the
    marginal distribution is exact whatever ``corr`` is (netem's own mixing is known to shrink the
    variance). For ``normal``, ``corr`` is the lag-1 correlation of the jitter itself.
    Clamping at zero biases the mean up when ``jitter_s`` is comparable to ``delay_s``.
    """

    delay_s: float = 0.0
    jitter_s: float = 0.0
    dist: str = "uniform"
    corr: float = 0.0

    def __post_init__(self) -> None:
        for name, value in (("delay", self.delay_s), ("jitter", self.jitter_s)):
            if not (math.isfinite(value) and value >= 0.0):
                raise ValueError(f"{name} must be a finite time >= 0, got {value!r}")
        if self.dist not in DELAY_DISTRIBUTIONS:
            raise ValueError(f"dist must be one of {', '.join(DELAY_DISTRIBUTIONS)}: {self.dist!r}")
        if not (0.0 <= self.corr < 1.0):
            raise ValueError(f"corr must be in [0, 1), got {self.corr!r}")

    @property
    def is_zero(self) -> bool:
        """True when no delay is ever added."""
        return self.delay_s == 0.0 and self.jitter_s == 0.0


@dataclass(frozen=True)
class ReorderSpec:
    """netem's ``reorder P gap N``: some packets skip the delay and overtake those in flight.

    After a packet is sent at once, the next ``gap - 1`` packets are delayed normally; from then
    on each packet is sent at once with probability ``p``. The long-run fraction sent at once is
    ``p / (1 + (gap - 1) p)`` (a renewal cycle is ``gap - 1`` delayed packets plus a geometric
    number of trials with mean ``1 / p``). Needs a delay to have any effect.
    """

    p: float
    gap: int = 1

    def __post_init__(self) -> None:
        _check_prob("reorder", self.p)
        if not (isinstance(self.gap, int) and self.gap >= 1):
            raise ValueError(f"gap must be an integer >= 1, got {self.gap!r}")

    @property
    def immediate_fraction(self) -> float:
        """Long-run fraction of packets sent without delay, ``p / (1 + (gap - 1) p)``."""
        return self.p / (1.0 + (self.gap - 1) * self.p)


def _fmt(value: float) -> str:
    return repr(float(value)) if value != int(value) else str(int(value))


@dataclass(frozen=True)
class LinkSpec:
    """Everything that impairs one directed link. The default is a perfect link.

    Order of effects on an offered packet: loss (on the original) → duplication (one extra copy of
    a surviving packet) → per copy: corruption (one random bit flipped, as netem does), the queue
    limit, the rate limiter (a FIFO serialiser at ``rate_bps``), then delay/jitter or reordering.
    Copies are delivered in order of their due time, so jitter larger than the packet spacing
    reorders them by overtaking (as netem's time-sorted queue does).

    Attributes
    ----------
    loss : BernoulliLoss | GilbertElliottLoss | None
    delay : DelaySpec
    reorder : ReorderSpec | None
    dup : float
        Probability that a surviving packet is delivered twice.
    corrupt : float
        Probability that a copy has one random bit flipped.
    rate_bps : float | None
        Serialisation rate in bits per second (None: unlimited).
    limit_pkts : int
        At most this many copies in the link (queued or in flight); more are tail-dropped (and
        counted as dropped). netem's default is 1000.
    """

    loss: BernoulliLoss | GilbertElliottLoss | None = None
    delay: DelaySpec = field(default_factory=DelaySpec)
    reorder: ReorderSpec | None = None
    dup: float = 0.0
    corrupt: float = 0.0
    rate_bps: float | None = None
    limit_pkts: int = 1000

    def __post_init__(self) -> None:
        _check_prob("dup", self.dup)
        _check_prob("corrupt", self.corrupt)
        if self.rate_bps is not None and not (math.isfinite(self.rate_bps) and self.rate_bps > 0):
            raise ValueError(f"rate must be a positive finite bit rate, got {self.rate_bps!r}")
        if not (isinstance(self.limit_pkts, int) and self.limit_pkts >= 1):
            raise ValueError(f"limit must be an integer >= 1, got {self.limit_pkts!r}")

    @property
    def is_perfect(self) -> bool:
        """True when the link delivers every packet intact, at once, in order."""
        no_loss = self.loss is None or self.loss.steady_state_loss == 0.0
        return (
            no_loss
            and self.delay.is_zero
            and self.dup == 0.0
            and self.corrupt == 0.0
            and self.rate_bps is None
        )

    @property
    def expected_loss(self) -> float:
        """Long-run fraction of offered packets the loss model drops (queue drops excluded)."""
        return 0.0 if self.loss is None else self.loss.steady_state_loss

    def to_text(self) -> str:
        """The canonical spec text; ``netem.parse_spec(spec.to_text()) == spec``."""
        groups: list[str] = []
        if isinstance(self.loss, BernoulliLoss):
            groups.append(f"loss={_fmt(self.loss.p)}")
        elif isinstance(self.loss, GilbertElliottLoss):
            ge = self.loss
            groups.append(
                f"ge:p={_fmt(ge.p)},r={_fmt(ge.r)},1-h={_fmt(ge.loss_bad)},1-k={_fmt(ge.loss_good)}"
            )
        if not self.delay.is_zero:
            d = self.delay
            text = f"delay={_fmt(d.delay_s)}s"
            if d.jitter_s:
                text += f",jitter={_fmt(d.jitter_s)}s,dist={d.dist},corr={_fmt(d.corr)}"
            groups.append(text)
        if self.reorder is not None:
            groups.append(f"reorder={_fmt(self.reorder.p)},gap={self.reorder.gap}")
        if self.dup:
            groups.append(f"dup={_fmt(self.dup)}")
        if self.corrupt:
            groups.append(f"corrupt={_fmt(self.corrupt)}")
        if self.rate_bps is not None:
            groups.append(f"rate={_fmt(self.rate_bps)}bit")
        if self.limit_pkts != 1000:
            groups.append(f"limit={self.limit_pkts}")
        return ";".join(groups) if groups else "none"

    def __str__(self) -> str:
        return self.to_text()
