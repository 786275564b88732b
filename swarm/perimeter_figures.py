"""Perimeter figures of the mission report: followers' received perimeter against the sim's
truth inside the source frame's footprint (IoU), the perimeter's length, and how much the
received picture shakes from one sample to the next (boundary jitter)."""

from __future__ import annotations

import numpy as np

__all__ = ["boundary_jitter_m", "iou_in_footprint", "perimeter_iou", "perimeter_length_m"]


def _fill(polys_px, shape) -> np.ndarray:
    from pipeline.metrics import fill_polygons

    return fill_polygons(polys_px, shape)


def iou_in_footprint(world, polylines, closed, footprint, t_s, cell_m=0.5) -> float | None:
    fp = np.asarray(footprint, dtype=np.float64).reshape(-1, 2)
    if len(fp) < 3:
        return None
    x0, y0 = fp.min(axis=0)
    x1, y1 = fp.max(axis=0)
    truth = world.truth_mask_world(t_s, (x0, y0, x1, y1), cell_m)

    def to_px(p):
        p = np.asarray(p, dtype=np.float64).reshape(-1, 2)
        return np.column_stack([(p[:, 0] - x0) / cell_m - 0.5, (y1 - p[:, 1]) / cell_m - 0.5])

    foot = _fill([to_px(fp)], truth.shape)
    polys = [to_px(p) for p, c in zip(polylines, closed, strict=False) if c and len(p) >= 3]
    pred = _fill(polys, truth.shape)
    t = truth & foot
    p = pred & foot
    union = int((t | p).sum())
    if union == 0:
        return 1.0
    return float((t & p).sum()) / union


def perimeter_iou(tracks, world, leader_sent) -> tuple[float | None, int]:
    if world is None:
        return None, 0
    vals = []
    for _i, tr in tracks.items():
        for r in tr["records"]:
            per = r.get("perimeter")
            if not per or r.get("role") == "leader":
                continue
            src = per.get("src") or {}
            sent = leader_sent.get((src.get("sender"), src.get("term"), src.get("seq")))
            if sent is None or not sent.get("footprint_m"):
                continue
            frame_t = (sent.get("src") or {}).get("frame_t_s", sent.get("t_s"))
            iou = iou_in_footprint(
                world, per["polylines_m"], per["closed"], sent["footprint_m"], frame_t
            )
            if iou is not None:
                vals.append(iou)
    return (float(np.mean(vals)) if vals else None), len(vals)


def perimeter_length_m(world, t_s) -> float:
    total = 0.0
    for p in world.truth_polygons_m(t_s):
        q = np.vstack([p, p[:1]])
        total += float(np.hypot(*np.diff(q, axis=0).T).sum())
    return total


def boundary_jitter_m(tracks) -> float | None:
    """Mean distance (m) between consecutive received perimeters' vertices and the previous
    perimeter's vertices (nearest vertex), over followers: how much the picture shakes."""
    vals = []
    for tr in tracks.values():
        prev = None
        for r in tr["records"]:
            per = r.get("perimeter")
            if not per or r.get("role") == "leader":
                continue
            pts = np.vstack(
                [np.asarray(p).reshape(-1, 2) for p in per["polylines_m"]] or [np.zeros((0, 2))]
            )
            if prev is not None and len(pts) and len(prev):
                d = np.hypot(pts[:, None, 0] - prev[None, :, 0], pts[:, None, 1] - prev[None, :, 1])
                vals.append(float(np.median(d.min(axis=1))))
            prev = pts
    return float(np.mean(vals)) if vals else None
