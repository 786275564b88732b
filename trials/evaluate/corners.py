"""Corner preservation of a simplified perimeter, its message size, and the knee of a trade-off.

* ``true_corners_px``: the truth boundary's corners, where its heading turns by more than
  ``min_turn_deg`` over ``span_px`` of arc on either side (image border left out);
* ``corner_hausdorff_px``: the Hausdorff distance from those corners to the simplified
  polylines (the largest distance of any true corner to the nearest polyline segment);
* ``guidance_bytes``: the size of the Guidance frame that would carry the polylines;
* ``knee_index``: the knee of a trade-off curve (Kneedle: the point farthest from the chord
  between its first and last points once both axes are normalised to [0, 1]).
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["corner_hausdorff_px", "guidance_bytes", "knee_index", "true_corners_px"]


def true_corners_px(mask: np.ndarray, *, span_px: int = 6, min_turn_deg: float = 35.0):
    """(K, 2) corner points (x, y) of the outer boundaries of ``mask``."""
    import cv2

    contours, _ = cv2.findContours(mask.astype(np.uint8), cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
    h, w = mask.shape
    out = []
    for c in contours:
        p = c.reshape(-1, 2).astype(float)
        n = len(p)
        if n < 4 * span_px:
            continue
        a = p - np.roll(p, span_px, axis=0)
        b = np.roll(p, -span_px, axis=0) - p
        turn = np.abs(
            (np.arctan2(b[:, 1], b[:, 0]) - np.arctan2(a[:, 1], a[:, 0]) + math.pi) % (2 * math.pi)
            - math.pi
        )
        inner = (p[:, 0] > 2) & (p[:, 0] < w - 3) & (p[:, 1] > 2) & (p[:, 1] < h - 3)
        # an interior corner on a border-touching contour is still a corner; only the border
        # stretches themselves are left out
        cand = np.flatnonzero((turn > math.radians(min_turn_deg)) & inner)
        # one corner per run of turning samples (a run may wrap round the contour's start):
        # the sharpest
        runs = [r for r in np.split(cand, np.flatnonzero(np.diff(cand) > 1) + 1) if len(r)]
        if len(runs) > 1 and runs[0][0] == 0 and runs[-1][-1] == n - 1:
            runs[0] = np.concatenate([runs.pop(), runs[0]])
        for run in runs:
            out.append(p[run[np.argmax(turn[run])]])
    return np.array(out).reshape(-1, 2)


def _point_segments_distance(pts: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    ab = b - a
    ap = pts[:, None, :] - a[None, :, :]
    t = np.clip((ap * ab).sum(axis=2) / np.maximum((ab * ab).sum(axis=1), 1e-12), 0.0, 1.0)
    d = ap - t[:, :, None] * ab[None, :, :]
    return np.hypot(d[..., 0], d[..., 1]).min(axis=1)


def corner_hausdorff_px(corners: np.ndarray, polylines_px, closed) -> float | None:
    """Largest distance (px) of a true corner to the polylines; None without corners or lines."""
    segs_a, segs_b = [], []
    for p, c in zip(polylines_px, closed, strict=False):
        q = np.asarray(p, dtype=float).reshape(-1, 2)
        if len(q) < 2:
            continue
        if c and len(q) >= 3:
            q = np.vstack([q, q[:1]])
        segs_a.append(q[:-1])
        segs_b.append(q[1:])
    if not len(corners) or not segs_a:
        return None
    return float(_point_segments_distance(corners, np.vstack(segs_a), np.vstack(segs_b)).max())


def guidance_bytes(perimeter, pose) -> int:
    """Bytes of the unsigned Guidance frame carrying ``perimeter`` (one message, no budget)."""
    import codec

    polys = tuple(
        codec.Polyline(tuple(map(tuple, np.round(p, 3).tolist())), bool(c))
        for p, c in zip(perimeter.polylines_m or (), perimeter.closed, strict=False)
        if len(p) >= 1
    )
    msg = codec.Guidance(
        sender=0,
        seq=0,
        ts_ms=0,
        term=0,
        gsd_m=max(0.001, round(float(perimeter.gsd_m), 3)),
        eps_m=0.0,
        pose=codec.Pose(pose.x_m, pose.y_m, pose.alt_m, pose.yaw_rad),
        v_mps=0.0,
        polylines=polys[:255],
    )
    return len(codec.encode(msg))


def knee_index(x, y) -> int | None:
    """Index of the knee of the curve (x_i, y_i) in the order given (for the RDP sweep: k
    increasing, x the corner distance, y the bytes): the point farthest from the straight line
    between the first and the last finite point, both axes scaled to [0, 1]."""
    xs = np.asarray(x, dtype=float)
    ys = np.asarray(y, dtype=float)
    ok = np.isfinite(xs) & np.isfinite(ys)
    if ok.sum() < 3:
        return None
    idx = np.flatnonzero(ok)
    xs, ys = xs[ok], ys[ok]
    span_x, span_y = np.ptp(xs), np.ptp(ys)
    if span_x == 0 or span_y == 0:
        return None
    u = (xs - xs.min()) / span_x
    v = (ys - ys.min()) / span_y
    p0, p1 = np.array([u[0], v[0]]), np.array([u[-1], v[-1]])
    d = p1 - p0
    dist = np.abs(d[0] * (v - p0[1]) - d[1] * (u - p0[0])) / max(float(np.hypot(*d)), 1e-12)
    return int(idx[int(np.argmax(dist))])
