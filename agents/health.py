"""The health score an agent advertises in its beacon (0..1) and leadership uses to rank.

The score is a weighted geometric-style blend: a single failing factor (empty battery, lost
GNSS) must pull the score down hard, which a plain mean would not do. Each factor is in 0..1.
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["HealthWeights", "battery_after", "health_score"]


@dataclass(frozen=True)
class HealthWeights:
    """Exponents of each factor (0 disables a factor)."""

    battery: float = 1.0
    gnss: float = 1.0
    link: float = 0.5
    perception: float = 0.5


#: GNSS status (codec.GnssStatus value) -> factor.
GNSS_FACTOR = {0: 1.0, 1: 0.6, 2: 0.25}


def health_score(
    battery_frac: float,
    gnss_status: int,
    link_quality: float,
    perception_confidence: float,
    weights: HealthWeights = HealthWeights(),
) -> float:
    """Combine the factors into one score in [0, 1].

    Parameters
    ----------
    battery_frac : float
        Remaining battery, 0..1. Below 15 % the factor falls to zero linearly, so an agent
        about to land never wins an election.
    gnss_status : int
        0 nominal, 1 degraded, 2 lost.
    link_quality : float
        Fraction of expected peer beacons actually received recently, 0..1.
    perception_confidence : float
        The pipeline's confidence for the leader (1.0 for an agent without a camera duty).
    """
    b = min(1.0, max(0.0, (battery_frac - 0.15) / 0.35))  # full credit above 50 %
    g = GNSS_FACTOR.get(int(gnss_status), 0.25)
    link = min(1.0, max(0.05, link_quality))
    # Perception counts, but never alone decides a handover: smoke lowers every camera's
    # confidence alike, and a leader swap would not help.
    p = min(1.0, max(0.3, perception_confidence))
    score = b**weights.battery * g**weights.gnss * link**weights.link * p**weights.perception
    return float(min(1.0, max(0.0, score)))


def battery_after(
    battery0_frac: float, elapsed_s: float, endurance_s: float, leader: bool = False
) -> float:
    """A linear battery model: full endurance ``endurance_s``; the camera duty costs 10 % more."""
    rate = (1.10 if leader else 1.0) / max(endurance_s, 1e-6)
    return max(0.0, battery0_frac - rate * max(0.0, elapsed_s))
