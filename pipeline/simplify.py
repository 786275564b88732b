"""Stage E, Simplify: RDP with ε = k·GSD, corner veto, minimum segment length, angle bounds, cap K.

Order of operations on one closed raw polyline (paper, Method E and Appendix A):

1. *corner veto* — raw samples whose turning angle, measured over ±``window`` pixels of arc, is
   a local maximum above ``corner_turn_deg`` are marked as corners and can never be removed
   (plain RDP cuts the tips off sharp concave fronts; the veto is the paper's remedy);
2. Ramer–Douglas–Peucker between consecutive anchors (corners and two far-apart points), so that
   every raw sample stays within ε of the result;
3. minimum segment length: a vertex closer than ``L_min`` to its predecessor is merged away,
   unless it is a corner;
4. angle bounds: vertices turning less than ``θ_min`` (near-collinear) and needle spikes sharper
   than ``min_interior_deg`` are removed, unless corners;
5. cap K: if more than K vertices remain, ε grows until they fit.

Bound. Every raw sample lies within ``ε + L_min`` of the result (ε being the final one, raised
by step 5 when the cap bites), and every result vertex is a raw sample. Step 2 leaves every
sample within ε of its span; step 3 merges only vertices within ``L_min`` of a kept vertex on
the new chord, which adds at most ``L_min``; step 4 removes a vertex only if every raw sample
between its neighbours stays within ``ε + L_min`` of their chord (a convexity bound carried
per segment, and the raw samples themselves where that bound is too loose), so its passes
cannot stack. The one exception is the last resort of step 5 (the corner veto alone exceeds
K), which keeps the K sharpest vertices whatever the bound. When the cap bites, the anchors
kept are the two far-apart points, the border ends, then the sharpest corners.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .band import cyclic_shift
from .rdp import rdp_closed, segment_distances

__all__ = [
    "SimplifyParams",
    "corner_indices",
    "enforce_min_segment",
    "prune_angles",
    "simplify_closed",
]


@dataclass(frozen=True)
class SimplifyParams:
    """Simplification parameters in thermal pixels / degrees."""

    eps_px: float
    min_segment_px: float
    min_turn_deg: float = 4.0
    min_interior_deg: float = 20.0
    corner_turn_deg: float = 50.0
    corner_window_px: float = 4.0
    max_vertices: int = 256


def _turn_deg(prev: np.ndarray, cur: np.ndarray, nxt: np.ndarray) -> np.ndarray:
    a = cur - prev
    b = nxt - cur
    cross = a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]
    dot = a[:, 0] * b[:, 0] + a[:, 1] * b[:, 1]
    return np.degrees(np.abs(np.arctan2(cross, dot)))


def corner_indices(points: np.ndarray, *, window: int, turn_deg: float) -> np.ndarray:
    """Corners of a closed, uniformly sampled polyline: local maxima of the turning angle.

    Parameters
    ----------
    points : ndarray, shape (N, 2)
    window : int
        Arc half-window in samples over which the turn is measured.
    turn_deg : float
        Minimum turn for a corner.

    Returns
    -------
    ndarray of intp (sorted)
    """
    n = len(points)
    if n < 2 * window + 3 or window < 1:
        return np.zeros(0, dtype=np.intp)
    turn = _turn_deg(cyclic_shift(points, window), points, cyclic_shift(points, -window))
    is_max = np.ones(n, dtype=bool)
    for s in range(1, window + 1):
        is_max &= (turn >= cyclic_shift(turn, s)) & (turn > cyclic_shift(turn, -s))
    return np.flatnonzero(is_max & (turn >= turn_deg))


def enforce_min_segment(points: np.ndarray, locked: np.ndarray, *, min_len: float) -> np.ndarray:
    """Drop unlocked vertices of a closed polyline closer than ``min_len`` to the last kept one.

    Returns a bool keep-mask over ``points``.
    """
    n = len(points)
    keep = np.ones(n, dtype=bool)
    if n <= 3 or min_len <= 0:
        return keep
    xs, ys = points[:, 0].tolist(), points[:, 1].tolist()  # plain floats: a short scalar loop
    lock = locked.tolist()
    lim2 = min_len * min_len
    lx, ly = xs[0], ys[0]
    for i in range(1, n):
        if not lock[i] and (xs[i] - lx) ** 2 + (ys[i] - ly) ** 2 < lim2:
            keep[i] = False
        else:
            lx, ly = xs[i], ys[i]
    # closing segment: the last kept vertex must not crowd the first. It goes only if the
    # vertices merged into it are within ``min_len`` of the first too: every dropped vertex
    # then lies within ``min_len`` of a kept one on the new chord (the stated bound).
    kept_idx = np.flatnonzero(keep)
    if len(kept_idx) > 3:
        i = int(kept_idx[-1])
        tail = range(i, n)
        if not lock[i] and all((xs[j] - xs[0]) ** 2 + (ys[j] - ys[0]) ** 2 < lim2 for j in tail):
            keep[i] = False
    return keep


def prune_angles(
    points: np.ndarray,
    locked: np.ndarray,
    *,
    min_turn_deg: float,
    min_interior_deg: float,
    eps: float = np.inf,
) -> np.ndarray:
    """Remove near-collinear vertices and needle spikes from a closed polyline (unless locked).

    A vertex turning less than ``min_turn_deg`` goes only if it lies within ``eps`` of the chord
    of its neighbours (so the RDP bound survives on gently curving fronts); a needle spike
    (interior angle below ``min_interior_deg``) is noise and goes if it is short (within
    ``4·eps`` of the chord). These are local rules only: removals may stack over the passes.
    :func:`simplify_closed` adds a check against the raw samples that keeps its stated bound.
    """
    pts = points
    lock = locked
    for _ in range(3):  # removing one vertex changes its neighbours' angles; a few passes suffice
        if len(pts) <= 3:
            break
        prev, nxt = cyclic_shift(pts, 1), cyclic_shift(pts, -1)
        turn = _turn_deg(prev, pts, nxt)
        dist = segment_distances(pts, prev, nxt)
        flat = (turn < min_turn_deg) & (dist <= eps)
        needle = (turn > 180.0 - min_interior_deg) & (dist <= 4.0 * eps)
        drop = (flat | needle) & ~lock
        # never drop two neighbours in one pass (their removal criteria interact)
        drop &= ~cyclic_shift(drop, 1)
        if not drop.any() or len(pts) - int(drop.sum()) < 3:
            break
        pts, lock = pts[~drop], lock[~drop]
    return pts


def _span_chord_distance(raw: np.ndarray, idx: np.ndarray, ks: np.ndarray) -> np.ndarray:
    """For the vertices ``raw[idx[ks]]`` of a closed ring, the largest distance of the raw
    samples between each one's neighbours ``idx[k-1]`` and ``idx[k+1]`` to their chord."""
    n, m = len(raw), len(idx)
    a_i, b_i = idx[(ks - 1) % m], idx[(ks + 1) % m]
    lengths = (b_i - a_i) % n + 1
    offsets = np.concatenate([[0], np.cumsum(lengths)[:-1]])
    owner = np.repeat(np.arange(len(ks)), lengths)
    j = (a_i[owner] + np.arange(int(lengths.sum())) - offsets[owner]) % n
    d = segment_distances(raw[j], raw[a_i][owner], raw[b_i][owner])
    return np.maximum.reduceat(d, offsets)


def _merged_offsets(v: np.ndarray, keep: np.ndarray) -> np.ndarray:
    """For each segment of the ring ``v[keep]``, the largest distance of the vertices merged
    away inside it to the segment (0 where none was): the raw samples, within ε of the old
    segments, are within ε plus this of the new one (convexity). Shape (keep.sum(),)."""
    kidx = np.flatnonzero(keep)
    extra = np.zeros(len(kidx))
    gone = np.flatnonzero(~keep)
    if len(gone) == 0:
        return extra
    owner = (np.searchsorted(kidx, gone, side="right") - 1) % len(kidx)
    d = segment_distances(v[gone], v[kidx[owner]], v[kidx[(owner + 1) % len(kidx)]])
    np.maximum.at(extra, owner, d)
    return extra


def _prune_angles_bounded(
    raw: np.ndarray,
    idx: np.ndarray,
    locked: np.ndarray,
    *,
    min_turn_deg: float,
    min_interior_deg: float,
    eps: float,
    bound: float,
    dev: np.ndarray,
) -> np.ndarray:
    """Step 4 on the ring ``raw[idx]``: :func:`prune_angles`'s rules, plus a vertex goes only if
    every raw sample between its neighbours stays within ``bound`` of their chord (so passes
    cannot stack). ``dev[s]`` bounds the raw samples' distance to segment ``s`` (vertex ``s``
    to ``s + 1``); the raw samples are measured only where that cheap bound does not suffice.
    Returns the kept indices into ``raw``."""
    dev = np.asarray(dev, dtype=np.float64)
    for _ in range(3):  # removing one vertex changes its neighbours' angles; a few passes suffice
        if len(idx) <= 3:
            break
        v = raw[idx]
        prev, nxt = cyclic_shift(v, 1), cyclic_shift(v, -1)
        turn = _turn_deg(prev, v, nxt)
        dist = segment_distances(v, prev, nxt)
        flat = (turn < min_turn_deg) & (dist <= eps)
        needle = (turn > 180.0 - min_interior_deg) & (dist <= 4.0 * eps)
        drop = (flat | needle) & ~locked
        if not drop.any():
            break
        # raw samples near the old segments are within dev of them, and the old segments
        # within dist of the chord (convexity): a cheap bound, exact where it is too loose
        new_dev = np.maximum(cyclic_shift(dev, 1), dev) + dist
        loose = np.flatnonzero(drop & (new_dev > bound))
        if len(loose):
            new_dev[loose] = _span_chord_distance(raw, idx, loose)
        drop &= new_dev <= bound
        # never drop two neighbours in one pass (each check assumed the other stays)
        drop &= ~cyclic_shift(drop, 1)
        if not drop.any() or len(idx) - int(drop.sum()) < 3:
            break
        # segment k-1 and k merge into one, whose bound is new_dev[k]
        ks = np.flatnonzero(drop)
        dev = dev.copy()
        dev[(ks - 1) % len(idx)] = new_dev[ks]
        idx, locked, dev = idx[~drop], locked[~drop], dev[~drop]
    return idx


def simplify_closed(
    points: np.ndarray, params: SimplifyParams, *, on_border: np.ndarray | None = None
) -> np.ndarray:
    """All of stage E on one closed polyline sampled about 1 px apart.

    Parameters
    ----------
    points : ndarray, shape (N, 2)
        Raw closed polyline (thermal pixels), not repeating its first vertex.
    params : SimplifyParams
    on_border : ndarray of bool, shape (N,), optional
        Samples running along the image border. The two ends of each such run (where the
        perimeter meets the border) are kept like corners: dropping one would cut across the
        fire, however sharp the angle there.

    Returns
    -------
    ndarray of float64, shape (K, 2), 3 <= K <= max_vertices (inputs shorter than 3 are
    returned as they are)
    """
    pts = np.asarray(points, dtype=np.float64)
    n = len(pts)
    if n <= 3:
        return pts.copy()
    seg = np.hypot(*np.diff(pts, axis=0).T)
    spacing = float(np.sort(seg)[len(seg) // 2]) if len(seg) else 1.0
    window = max(1, round(params.corner_window_px / max(spacing, 1e-6)))
    corners = corner_indices(pts, window=window, turn_deg=params.corner_turn_deg)
    border_ends = np.zeros(0, dtype=np.intp)
    if on_border is not None and np.any(on_border) and not np.all(on_border):
        b = np.asarray(on_border, dtype=bool)
        ends = np.flatnonzero(b != cyclic_shift(b, 1))  # first sample of each run change
        run_ends = np.unique(np.concatenate([ends, (ends - 1) % n]))
        border_ends = run_ends[b[run_ends]]
        corners = np.unique(np.concatenate([corners, border_ends]))
    far = int(np.argmax(np.hypot(*(pts - pts[0]).T)))
    # corners from the most significant down (border ends first, then by turn), so that the
    # cap drops the weakest wherever they sit on the ring
    if len(corners) > max(0, params.max_vertices // 2 - 2):
        c = corners
        strength = _turn_deg(pts[(c - window) % n], pts[c], pts[(c + window) % n])
        strength[np.isin(c, border_ends)] = np.inf
        corners = corners[np.argsort(-strength, kind="stable")]
    eps = params.eps_px
    for _ in range(12):
        anchors = np.unique(np.concatenate([[0, far], corners])).astype(np.intp)
        is_corner = np.zeros(n, dtype=bool)
        is_corner[corners] = True
        idx = rdp_closed(pts, eps, anchors)
        locked = is_corner[idx]
        keep = enforce_min_segment(pts[idx], locked, min_len=params.min_segment_px)
        dev = eps + _merged_offsets(pts[idx], keep)
        idx, locked = idx[keep], locked[keep]
        idx = _prune_angles_bounded(
            pts,
            idx,
            locked,
            min_turn_deg=params.min_turn_deg,
            min_interior_deg=params.min_interior_deg,
            eps=eps,
            bound=eps + params.min_segment_px,
            dev=dev,
        )
        v = pts[idx]
        if len(v) <= params.max_vertices:
            return v
        eps *= 1.5
        corners = corners[: max(0, params.max_vertices // 2 - 2)]
    # the veto itself exceeds the cap: keep the K largest-turn vertices
    turn = _turn_deg(cyclic_shift(v, 1), v, cyclic_shift(v, -1))
    sel = np.sort(np.argsort(-turn)[: params.max_vertices])
    return v[sel]
