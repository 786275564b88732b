"""Stage A, Sense: thermal counts → 8-bit temperature proxy; RGB → luminance.

The proxy is a linear radiometric scaling of the raw counts between two percentiles of the frame,
clipped outside them, so that a few dead or hot pixels (sensor spikes) cannot stretch the scale.
Percentiles come from a strided subsample of the frame: the histogram of ~1/16 of the pixels is
indistinguishable from the full one at these tails, at a sixteenth of the cost.
"""

from __future__ import annotations

import cv2
import numpy as np

__all__ = ["counts_range", "luminance", "scale_counts"]


def counts_range(
    thermal_counts: np.ndarray, *, low_pct: float, high_pct: float, subsample: int = 4
) -> tuple[int, int]:
    """Counts at the ``low_pct`` and ``high_pct`` percentiles of a thermal frame.

    Parameters
    ----------
    thermal_counts : ndarray of uint16 or uint8, shape (H, W)
        Raw radiometric counts.
    low_pct, high_pct : float
        Percentiles in [0, 100], ``low_pct < high_pct``.
    subsample : int
        Pixel stride of the subsample the histogram is built from.

    Returns
    -------
    (lo, hi) : tuple of int
        Counts with ``lo < hi`` (``hi = lo + 1`` for a flat frame).
    """
    sample = np.ascontiguousarray(thermal_counts[::subsample, ::subsample]).ravel()
    n = sample.size
    k_lo = min(n - 1, max(0, int(low_pct / 100.0 * (n - 1))))
    k_hi = min(n - 1, max(0, int(np.ceil(high_pct / 100.0 * (n - 1)))))
    # two order statistics by partial sort: O(n), no histogram of 65536 bins
    part = np.partition(sample, (k_lo, k_hi))
    lo, hi = int(part[k_lo]), int(part[k_hi])
    hi = max(hi, lo + 1)
    return lo, hi


def scale_counts(thermal_counts: np.ndarray, *, lo: int, hi: int) -> np.ndarray:
    """Linear radiometric scaling with tail clipping: counts in [lo, hi] → proxy 0..255.

    Parameters
    ----------
    thermal_counts : ndarray of uint16 or uint8, shape (H, W)
    lo, hi : int
        Clipping range in counts (``lo < hi``), e.g. from :func:`counts_range`.

    Returns
    -------
    proxy : ndarray of uint8, shape (H, W)
        ``round(255·(c − lo)/(hi − lo))`` clipped to 0..255 (monotone in temperature).
    """
    if hi <= lo:
        raise ValueError(f"scale_counts: need lo < hi, got lo={lo}, hi={hi}")
    # saturating subtract then saturating scale: two passes, no float frame allocated
    shifted = cv2.subtract(thermal_counts, np.array([lo], dtype=np.float64))
    return cv2.convertScaleAbs(shifted, alpha=255.0 / (hi - lo))


def luminance(rgb: np.ndarray) -> np.ndarray:
    """Rec. 601 luma of a BGR uint8 image (OpenCV order); a 2-D input is returned as is.

    Parameters
    ----------
    rgb : ndarray of uint8, shape (H, W, 3) BGR or (H, W)

    Returns
    -------
    ndarray of uint8, shape (H, W)
    """
    if rgb.ndim == 2:
        return rgb
    return cv2.cvtColor(rgb, cv2.COLOR_BGR2GRAY)
