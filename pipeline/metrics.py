"""Quality metrics of a perimeter against the truth (paper, Evaluation Design → Metrics).

All functions take masks or polylines in one camera's pixels. Boundary metrics use the inner
boundary pixels of each mask (pixels of the mask with a 4-neighbour outside it).
"""

from __future__ import annotations

from collections.abc import Sequence

import cv2
import numpy as np

__all__ = [
    "boundary_f1",
    "boundary_pixels",
    "boundary_scores",
    "fill_polygons",
    "fill_polylines",
    "hausdorff95_px",
    "iou",
    "jitter_gsd",
    "jitter_subpixel_gsd",
    "polyline_signed_distance_px",
    "signed_distance_px",
    "signed_offsets_px",
    "vertex_count",
]


def fill_polygons(polygons: Sequence[np.ndarray], shape: tuple[int, int]) -> np.ndarray:
    """Pixels whose centre lies inside the polygons (even–odd over all of them): exact.

    The convention every mask of the project follows: pixel (row r, column c) has its centre at
    ``(x, y) = (c, r)`` and belongs to a region exactly when that centre is inside or on its
    boundary (a perimeter clipped to the outermost pixel centres keeps the border pixels). A
    scanline fill: every polygon edge crossing the row ``y = r`` toggles the pixels to the right
    of the crossing, and the parity of the toggles is the inside test; each polygon is first
    grown by 1e-6 px so that centres lying exactly on it count as inside. (OpenCV's
    ``fillPoly`` also sets the pixels its edges only touch, a mask about half a pixel larger
    all round.)

    Parameters
    ----------
    polygons : sequence of ndarray (N, 2)
        Closed polygons (the last vertex joins the first), (x, y) pixels; fewer than 3 vertices
        enclose nothing.
    shape : (H, W)

    Returns
    -------
    ndarray of bool, shape (H, W)
    """
    h, w = int(shape[0]), int(shape[1])
    rows_all, cols_all = [], []
    for poly in polygons:
        p = np.asarray(poly, dtype=np.float64).reshape(-1, 2)
        if len(p) < 3:
            continue
        p = _grown(p, 1e-6)
        x0, y0 = p[:, 0], p[:, 1]
        x1, y1 = np.roll(x0, -1), np.roll(y0, -1)
        ylo, yhi = np.minimum(y0, y1), np.maximum(y0, y1)
        # an edge crosses the rows r with ylo <= r < yhi (half-open: a vertex counts once)
        r0 = np.clip(np.ceil(ylo), 0, h).astype(np.int64)
        r1 = np.clip(np.ceil(yhi), 0, h).astype(np.int64)
        k = np.maximum(r1 - r0, 0)
        if not k.any():
            continue
        edge = np.repeat(np.arange(len(p)), k)
        first = np.repeat(np.cumsum(k) - k, k)
        r = r0[edge] + (np.arange(int(k.sum())) - first)
        dy = y1[edge] - y0[edge]
        x = x0[edge] + (r - y0[edge]) * (x1[edge] - x0[edge]) / dy
        rows_all.append(r)
        # the crossing toggles the pixels whose centre lies strictly to its right
        cols_all.append(np.clip(np.floor(x) + 1, 0, w).astype(np.int64))
    if not rows_all:
        return np.zeros((h, w), dtype=bool)
    flat = np.concatenate(rows_all) * (w + 1) + np.concatenate(cols_all)
    toggles = np.bincount(flat, minlength=h * (w + 1)).reshape(h, w + 1)
    return (np.cumsum(toggles[:, :w], axis=1) & 1).astype(bool)


def _grown(p: np.ndarray, eps_px: float) -> np.ndarray:
    """The polygon with every vertex moved ``eps_px`` outwards along both adjacent edge normals."""
    e = np.roll(p, -1, axis=0) - p
    length = np.maximum(np.hypot(e[:, 0], e[:, 1]), 1e-300)
    normal = np.stack([e[:, 1], -e[:, 0]], axis=1) / length[:, None]
    area2 = float(np.sum(p[:, 0] * np.roll(p[:, 1], -1) - np.roll(p[:, 0], -1) * p[:, 1]))
    if area2 < 0:
        normal = -normal
    return p + eps_px * (normal + np.roll(normal, 1, axis=0))


def fill_polylines(
    polylines_px: Sequence[np.ndarray], closed: Sequence[bool], shape: tuple[int, int]
) -> np.ndarray:
    """Filled perimeter: pixels whose centre lies inside the closed polylines (even–odd over all).

    Parameters
    ----------
    polylines_px : sequence of ndarray (N, 2)
        Vertices in pixels (x right, y down, centres at integers).
    closed : sequence of bool
        Open polylines enclose nothing and are skipped.
    shape : (H, W)

    Returns
    -------
    ndarray of bool, shape (H, W) (see :func:`fill_polygons`)
    """
    return fill_polygons(
        [p for p, c in zip(polylines_px, closed, strict=True) if c and len(p) >= 3], shape[:2]
    )


def iou(pred_mask: np.ndarray, truth_mask: np.ndarray) -> float:
    """Intersection over union of two bool masks (1.0 when both are empty)."""
    p = np.asarray(pred_mask, dtype=bool)
    t = np.asarray(truth_mask, dtype=bool)
    union = np.count_nonzero(p | t)
    if union == 0:
        return 1.0
    return np.count_nonzero(p & t) / union


def boundary_pixels(mask: np.ndarray) -> np.ndarray:
    """Inner boundary of a bool mask: (N, 2) float64 (x, y) of mask pixels touching the outside.

    Pixels on the image border are boundary only where the mask is cut by nothing else: the
    border itself is not a perimeter, so they are excluded.
    """
    m = np.asarray(mask, dtype=np.uint8)
    eroded = cv2.erode(m, np.ones((3, 3), np.uint8), borderType=cv2.BORDER_REPLICATE)
    edge = (m > 0) & (eroded == 0)
    ys, xs = np.nonzero(edge)
    return np.stack([xs, ys], axis=1).astype(np.float64)


def _distance_to(mask: np.ndarray) -> np.ndarray:
    """Euclidean distance of every pixel to the nearest boundary pixel of ``mask``."""
    b = np.full(mask.shape, 255, np.uint8)
    pts = boundary_pixels(mask).astype(np.intp)
    if len(pts) == 0:
        return np.full(mask.shape, np.inf, np.float32)
    b[pts[:, 1], pts[:, 0]] = 0
    return cv2.distanceTransform(b, cv2.DIST_L2, cv2.DIST_MASK_PRECISE)


def boundary_f1(pred: np.ndarray, truth: np.ndarray, tol_px: float) -> float:
    """Boundary F1 score: precision/recall of boundary pixels matched within ``tol_px``.

    Parameters
    ----------
    pred, truth : ndarray of bool, shape (H, W)
    tol_px : float

    Returns
    -------
    float in [0, 1] (1.0 when both boundaries are empty, 0.0 when exactly one is)
    """
    pb = boundary_pixels(pred).astype(np.intp)
    tb = boundary_pixels(truth).astype(np.intp)
    if len(pb) == 0 and len(tb) == 0:
        return 1.0
    if len(pb) == 0 or len(tb) == 0:
        return 0.0
    d_to_truth = _distance_to(truth)
    d_to_pred = _distance_to(pred)
    precision = float(np.mean(d_to_truth[pb[:, 1], pb[:, 0]] <= tol_px))
    recall = float(np.mean(d_to_pred[tb[:, 1], tb[:, 0]] <= tol_px))
    if precision + recall == 0:
        return 0.0
    return 2 * precision * recall / (precision + recall)


def boundary_scores(pred: np.ndarray, truth: np.ndarray, tol_px: float) -> tuple[float, float]:
    """``(boundary_f1(pred, truth, tol_px), hausdorff95_px(pred, truth))`` in one pass.

    Each mask's distance transform is computed once for both figures.
    """
    pb = boundary_pixels(pred).astype(np.intp)
    tb = boundary_pixels(truth).astype(np.intp)
    if len(pb) == 0 and len(tb) == 0:
        return 1.0, 0.0
    if len(pb) == 0 or len(tb) == 0:
        return 0.0, float("inf")
    d1 = _distance_to(truth)[pb[:, 1], pb[:, 0]]
    d2 = _distance_to(pred)[tb[:, 1], tb[:, 0]]
    precision = float(np.mean(d1 <= tol_px))
    recall = float(np.mean(d2 <= tol_px))
    f1 = 0.0 if precision + recall == 0 else 2 * precision * recall / (precision + recall)
    return f1, float(np.percentile(np.concatenate([d1, d2]), 95))


def hausdorff95_px(pred: np.ndarray, truth: np.ndarray) -> float:
    """95th-percentile symmetric Hausdorff distance between the two boundaries, in pixels.

    ``inf`` when exactly one boundary is empty, 0 when both are.
    """
    pb = boundary_pixels(pred).astype(np.intp)
    tb = boundary_pixels(truth).astype(np.intp)
    if len(pb) == 0 and len(tb) == 0:
        return 0.0
    if len(pb) == 0 or len(tb) == 0:
        return float("inf")
    d1 = _distance_to(truth)[pb[:, 1], pb[:, 0]]
    d2 = _distance_to(pred)[tb[:, 1], tb[:, 0]]
    return float(np.percentile(np.concatenate([d1, d2]), 95))


def signed_offsets_px(pred: np.ndarray, truth: np.ndarray) -> np.ndarray:
    """Signed offset of the predicted boundary at each truth boundary pixel, in pixels.

    The magnitude is the distance to the nearest predicted boundary pixel; the sign is + where
    the truth boundary pixel lies inside the prediction (the prediction reaches beyond the truth
    there) and − where it lies outside. Shape (N_truth_boundary,) float32.
    """
    tb = boundary_pixels(truth).astype(np.intp)
    if len(tb) == 0:
        return np.zeros(0, np.float32)
    d = _distance_to(pred)[tb[:, 1], tb[:, 0]]
    inside = np.asarray(pred, bool)[tb[:, 1], tb[:, 0]]
    return np.where(inside, d, -d).astype(np.float32)


def signed_distance_px(mask: np.ndarray) -> np.ndarray:
    """Signed distance to the mask's edge, pixels: positive outside, negative inside (float32)."""
    m = np.asarray(mask, dtype=np.uint8)
    outside = cv2.distanceTransform((m == 0).astype(np.uint8), cv2.DIST_L2, cv2.DIST_MASK_PRECISE)
    inside = cv2.distanceTransform(m, cv2.DIST_L2, cv2.DIST_MASK_PRECISE)
    # half a pixel each side puts the zero level on the pixel edge between the two sets
    return np.where(m > 0, 0.5 - inside, outside - 0.5).astype(np.float32)


def jitter_gsd(pred_masks: Sequence[np.ndarray], truth_masks: Sequence[np.ndarray]) -> float:
    """Boundary jitter: temporal standard deviation of the signed boundary offset, in GSD.

    At fixed sample points (the truth boundary pixels of the middle frame) the signed offset of
    the predicted boundary relative to the true one is ``sd_truth − sd_pred`` (signed distance
    functions, + where the prediction lies outside the truth); a front that really moves moves
    both terms alike, so what remains is the perception's own wobble. The jitter is the mean
    over the sample points of that offset's standard deviation over the sequence. One thermal
    pixel is one GSD.

    Parameters
    ----------
    pred_masks, truth_masks : sequences of bool (H, W), same length

    Returns
    -------
    float (0 for fewer than two frames or no boundary)
    """
    if len(pred_masks) != len(truth_masks):
        raise ValueError("jitter_gsd: pred_masks and truth_masks differ in length")
    if len(pred_masks) < 2:
        return 0.0
    pts = boundary_pixels(truth_masks[len(truth_masks) // 2]).astype(np.intp)
    if len(pts) == 0:
        return 0.0
    rows, cols = pts[:, 1], pts[:, 0]
    offsets = np.stack(
        [
            signed_distance_px(t)[rows, cols] - signed_distance_px(p)[rows, cols]
            for p, t in zip(pred_masks, truth_masks, strict=True)
        ]
    )
    return float(np.mean(np.std(offsets, axis=0)))


def polyline_signed_distance_px(
    polylines_px: Sequence[np.ndarray], closed: Sequence[bool], points: np.ndarray
) -> np.ndarray:
    """Exact signed distance from points to the filled closed polylines (+ outside), pixels.

    Sub-pixel: no rasterization, so a boundary that moves by a tenth of a pixel moves the
    distance by a tenth of a pixel. ``inf`` for every point when there is no closed polyline.
    """
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    polys = [
        np.asarray(p, np.float32).reshape(-1, 1, 2)
        for p, c in zip(polylines_px, closed, strict=True)
        if c and len(p) >= 3
    ]
    if not polys:
        return np.full(len(pts), np.inf)
    inside = np.full(len(pts), -np.inf)
    for poly in polys:
        d = [cv2.pointPolygonTest(poly, (float(x), float(y)), True) for x, y in pts]
        inside = np.maximum(inside, d)  # + inside the nearest polygon, − outside all
    return -inside


def jitter_subpixel_gsd(
    pred_polylines: Sequence[Sequence[np.ndarray]],
    truth_signed_distance: Sequence[np.ndarray],
    points: np.ndarray,
) -> float:
    """Boundary jitter from exact geometry: std over time of the signed offset, in GSD.

    Like :func:`jitter_gsd` but free of the ±0.3 px rasterization noise of two masks: at the
    sample ``points`` (near the true boundary), the offset per frame is ``sd_truth − sd_pred``
    with ``sd_pred`` the exact distance to the predicted polygons and ``sd_truth`` a sub-pixel
    signed distance image of the truth (+ outside; e.g. from a level set).

    Parameters
    ----------
    pred_polylines : per frame, a sequence of closed polylines (N, 2) in pixels
    truth_signed_distance : per frame, float (H, W), pixels
    points : ndarray (N, 2), (x, y) pixels

    Returns
    -------
    float (mean over points of the temporal standard deviation; inf if a frame has no polygon)
    """
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    if len(pred_polylines) < 2 or len(pts) == 0:
        return 0.0
    cols = np.clip(np.round(pts[:, 0]).astype(np.intp), 0, None)
    rows = np.clip(np.round(pts[:, 1]).astype(np.intp), 0, None)
    offsets = []
    for polys, sd in zip(pred_polylines, truth_signed_distance, strict=True):
        d_pred = polyline_signed_distance_px(polys, [True] * len(polys), pts)
        offsets.append(sd[rows, cols].astype(np.float64) - d_pred)
    stack = np.stack(offsets)
    if not np.isfinite(stack).all():
        return float("inf")
    return float(np.mean(np.std(stack, axis=0)))


def vertex_count(polylines_px: Sequence[np.ndarray]) -> int:
    """Total vertices over a set of polylines."""
    return int(sum(len(p) for p in polylines_px))
