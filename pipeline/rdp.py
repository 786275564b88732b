"""Ramer–Douglas–Peucker: the one implementation the project uses (perception's stage E, the
leader's byte-budget fit, the codec benchmark).

Distances are to the *segment*, not the infinite line, so every input vertex lies within ε of
the result even when the input backtracks. Open polylines keep both ends; closed outlines
(:func:`rdp_ring`) are anchored at the first vertex and the one farthest from it.
"""

from __future__ import annotations

import itertools

import cv2
import numpy as np

__all__ = ["rdp", "rdp_closed", "rdp_indices", "rdp_ring", "segment_distances"]


def segment_distances(pts: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distance of each point to the segment [a, b] paired with it (all (N, 2))."""
    d = b - a
    rel = pts - a
    len2 = np.einsum("ij,ij->i", d, d)
    t = np.clip(np.einsum("ij,ij->i", rel, d) / np.maximum(len2, 1e-300), 0.0, 1.0)
    t[len2 == 0] = 0.0
    diff = rel - t[:, None] * d
    return np.sqrt(np.einsum("ij,ij->i", diff, diff))


def rdp_indices(points: np.ndarray, eps: float, *, keep: np.ndarray | None = None) -> np.ndarray:
    """Ramer–Douglas–Peucker on an open polyline; indices of the kept vertices (sorted).

    The first and last vertices (and any marked in ``keep``) are always kept; every input
    vertex lies within ``eps`` of the simplified polyline (distances are to the *segment*, not
    the infinite line, so even a backtracking input honours the bound). All spans of one
    recursion level are split at once, vectorized: O(N log K) work in O(log K) numpy passes.

    Parameters
    ----------
    points : ndarray, shape (N, 2)
    eps : float
        Tolerance in the units of ``points``.
    keep : ndarray of bool, shape (N,), optional
        Vertices that must survive (the corner veto).

    Returns
    -------
    ndarray of intp, shape (K,)
    """
    pts = np.asarray(points, dtype=np.float64)
    n = len(pts)
    if n <= 2:
        return np.arange(n, dtype=np.intp)
    kept = np.zeros(n, dtype=bool) if keep is None else np.asarray(keep, dtype=bool).copy()
    kept[0] = kept[-1] = True
    index = np.arange(n)
    while True:
        k_idx = np.flatnonzero(kept)
        seg = np.clip(np.searchsorted(k_idx, index, side="right") - 1, 0, len(k_idx) - 2)
        dist = segment_distances(pts, pts[k_idx[seg]], pts[k_idx[seg + 1]])
        dist[k_idx] = 0.0
        seg_max = np.maximum.reduceat(dist, k_idx[:-1])
        split = seg_max > eps
        if not split.any():
            return k_idx.astype(np.intp)
        # farthest point of each span that must split: the first point attaining its maximum
        hit = split[seg] & (dist == seg_max[seg])
        first = np.flatnonzero(hit)
        _, pos = np.unique(seg[first], return_index=True)
        kept[first[pos]] = True


def rdp(points: np.ndarray, eps: float) -> np.ndarray:
    """RDP-simplified copy of an open polyline (see :func:`rdp_indices`)."""
    pts = np.asarray(points, dtype=np.float64)
    return pts[rdp_indices(pts, eps)]


def rdp_ring(points: np.ndarray, eps: float) -> np.ndarray:
    """RDP-simplified copy of a closed outline (no repeated end point).

    Anchored at the first vertex and the vertex farthest from it, so both halves keep their
    shape; every input vertex stays within ``eps`` of the result (see :func:`rdp_indices`).
    At least three vertices are kept when the input has them, so a polygon stays a polygon.
    """
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    n = len(pts)
    if n <= 3:
        return pts.copy()
    far = int(np.argmax(np.hypot(*(pts - pts[0]).T)))
    if far == 0:
        return pts[:1].copy()
    idx = rdp_closed(pts, eps, np.array([0, far]))
    if len(idx) < 3:
        chord = segment_distances(
            pts, np.repeat(pts[:1], n, 0), np.repeat(pts[far : far + 1], n, 0)
        )
        idx = np.unique([0, far, int(np.argmax(chord))])
    return pts[idx]


def rdp_closed(points: np.ndarray, eps: float, anchors: np.ndarray) -> np.ndarray:
    """Closed-polyline RDP with the sorted anchor indices (at least two) always kept.

    ``cv2.approxPolyDP`` (the same split rule, in C++, but measuring distance to the infinite
    line) proposes the vertices; :func:`rdp_indices` then starts from them and adds whatever
    the segment-distance bound still needs, usually nothing, so the ε guarantee holds.
    """
    n = len(points)
    ext = np.concatenate([points, points[:1]])  # walk the ring once, back to the first vertex
    keep = np.zeros(n + 1, dtype=bool)
    keep[anchors] = True
    bounds = np.concatenate([anchors, [n]])
    ext32 = ext.astype(np.float32)
    for a, b in itertools.pairwise(bounds):
        if b - a < 2:
            continue
        approx = cv2.approxPolyDP(ext32[a : b + 1].reshape(-1, 1, 2), eps, False).reshape(-1, 2)
        keep[_match_indices(ext32[a : b + 1], approx) + a] = True
    idx = rdp_indices(ext, eps, keep=keep)
    return np.unique(idx % n)


def _match_indices(span: np.ndarray, approx: np.ndarray) -> np.ndarray:
    # the approximation keeps input points, in order: first exact match, made non-decreasing
    eq = (span[None, :, 0] == approx[:, None, 0]) & (span[None, :, 1] == approx[:, None, 1])
    return np.maximum.accumulate(np.argmax(eq, axis=1)).astype(np.intp)
