"""The perceive run: frames from a source (a frame directory or a ROS 2 bag) through the
pipeline into ``perimeters.json`` and the world perimeters; one implementation for both.

A source is an iterator of :class:`SourceFrame` (images already decoded, pose as a dict);
:func:`perceive_frames` runs the pipeline on each and writes OUT (formats in
:mod:`pipeline.cli`). When the source or a frame fails part-way, what was perceived before the
fault is still written (``perimeters.json`` then carries ``"incomplete": <the error>``) and a
:class:`PerceiveError` carries the error's message and the summary of what was written; on
Ctrl-C (or SIGTERM, which ``emberline perceive`` raises as a ``KeyboardInterrupt`` naming it)
the same is written before the interrupt goes on.
"""

from __future__ import annotations

import json
import math
import os
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass

import numpy as np

from .calibration import Calibration

__all__ = ["PerceiveError", "SourceFrame", "perceive_frames"]


@dataclass(frozen=True)
class SourceFrame:
    """One synchronised frame pair from a source."""

    t_s: float
    #: how error messages refer to the frame ("frames.json: frame 3 (t_s=0.33)", "/t at t=…")
    name: str
    thermal: np.ndarray
    rgb: np.ndarray
    pose: dict[str, float] | None = None


class PerceiveError(ValueError):
    """A run stopped at a fault; ``summary`` says what was written before it."""

    def __init__(self, message: str, summary: dict) -> None:
        super().__init__(message)
        self.summary = summary


def _intrinsics(cal: Calibration, pose: dict[str, float], shape: tuple[int, int], gsd_m: float):
    from .camera import CameraIntrinsics

    h, w = shape
    if cal.thermal_intrinsics is not None:
        i = cal.thermal_intrinsics
        return CameraIntrinsics(int(i["width_px"]), int(i["height_px"]), float(i["hfov_rad"]))
    # no lens given: the one consistent with the recorded GSD at this altitude (nadir)
    hfov = 2.0 * math.atan(gsd_m * w / (2.0 * pose["alt_m"]))
    return CameraIntrinsics(w, h, hfov)


def _frame_gsd_m(cal: Calibration, frame: SourceFrame) -> float:
    """The calibration's GSD, or the one the lens gives at the frame's altitude (nadir)."""
    from .camera import CameraIntrinsics, gsd_m
    from .perimeter import PipelineInputError

    if cal.gsd_m is not None:
        return cal.gsd_m
    if frame.pose is None or cal.thermal_intrinsics is None:
        raise PipelineInputError(
            f"{frame.name}: the calibration has no gsd_m and the frame no pose to derive it from"
        )
    i = cal.thermal_intrinsics
    lens = CameraIntrinsics(int(i["width_px"]), int(i["height_px"]), float(i["hfov_rad"]))
    return gsd_m(lens, frame.pose["alt_m"])


def perceive_frames(
    frames: Iterator[SourceFrame],
    cal: Calibration,
    out: str,
    *,
    mode: str = "fusion",
    on_frame: Callable[[int, float], None] | None = None,
) -> dict:
    """Run the pipeline over ``frames`` and write OUT; returns the run's summary.

    ``on_frame(count, t_s)`` is called after each frame (a progress line).

    The summary: ``frames``, ``with_fire``, ``median_ms`` (pipeline), ``frame_ms`` (per frame,
    reading and decoding from the source plus the pipeline, wall ms), ``written``.

    Raises
    ------
    PerceiveError
        The source or a frame failed (the message names the frame, topic or time); OUT holds
        every frame perceived before it.
    """
    from .bag import BagError
    from .camera import CameraError, CameraPose
    from .core import Pipeline
    from .frames import FrameDirError
    from .perimeter import PipelineInputError

    origin = None
    if cal.origin is not None:
        from .geodesy import GeoOrigin

        origin = GeoOrigin(cal.origin["lat_deg"], cal.origin["lon_deg"], cal.origin["alt_m"])
    pipe = Pipeline(mode=mode)
    records, features, times, frame_ms = [], [], [], []
    fault = None
    try:
        t_read = time.perf_counter()
        for frame in frames:
            gsd = _frame_gsd_m(cal, frame)
            shape_t = frame.thermal.shape[:2]
            intr = pose = None
            if frame.pose is not None:
                intr = _intrinsics(cal, frame.pose, shape_t, gsd)
                if (intr.height_px, intr.width_px) != shape_t:
                    raise PipelineInputError(
                        f"{frame.name}: thermal size {shape_t[1]}x{shape_t[0]} differs from "
                        f"thermal_intrinsics {intr.width_px}x{intr.height_px}"
                    )
                pose = CameraPose(**frame.pose)
            try:
                per = pipe.process(
                    frame.thermal,
                    frame.rgb,
                    gsd_m=gsd,
                    thermal_to_rgb=cal.thermal_to_rgb,
                    t_s=frame.t_s,
                    counts_to_kelvin=cal.counts_to_kelvin,
                    thermal_intrinsics=intr,
                    pose=pose,
                )
            except PipelineInputError as exc:
                raise PipelineInputError(f"{frame.name}: {exc}") from exc
            ms = float(per.stage_ms.get("total", 0.0))
            times.append(ms)
            records.append(_record(frame.t_s, per, ms))
            if per.polylines_m is not None:
                features.append(_feature(frame.t_s, per, origin))
            now = time.perf_counter()
            frame_ms.append((now - t_read) * 1e3)
            t_read = now
            if on_frame is not None:
                on_frame(len(records), frame.t_s)
    except (FrameDirError, BagError, PipelineInputError, CameraError) as exc:
        fault = exc  # a named input error: what came before it is still written
    except KeyboardInterrupt as exc:  # Ctrl-C, or SIGTERM as the CLI turns it into one
        _write(out, mode, records, features, origin, str(exc) or "interrupted (Ctrl-C)")
        raise
    written = _write(out, mode, records, features, origin, None if fault is None else str(fault))
    summary = {
        "frames": len(records),
        "with_fire": sum(1 for r in records if r["polylines"]),
        "median_ms": float(np.median(times)) if times else 0.0,
        "frame_ms": frame_ms,
        "written": ", ".join(written),
    }
    if fault is not None:
        raise PerceiveError(str(fault), summary) from fault
    return summary


def _record(t_s: float, per, ms: float) -> dict:
    return {
        "t_s": t_s,
        "polylines": [
            {"points": np.round(p, 3).tolist(), "closed": bool(c)}
            for p, c in zip(per.polylines_px, per.closed, strict=True)
        ],
        "confidence": round(per.confidence, 4),
        "ms": round(ms, 3),
    }


def _feature(t_s: float, per, origin) -> dict:
    return {
        "type": "Feature",
        "geometry": _world_geometry(per.polylines_m, per.closed, origin),
        "properties": {"t_s": t_s, "confidence": round(per.confidence, 4)},
    }


def _write(out, mode, records, features, origin, incomplete: str | None) -> list[str]:
    os.makedirs(out, exist_ok=True)
    extra = {} if incomplete is None else {"incomplete": incomplete}
    written = [os.path.join(out, "perimeters.json")]
    with open(written[0], "w", encoding="utf-8") as fh:
        json.dump({"mode": mode, "frames": records, **extra}, fh)
    if features and origin is not None:
        written.append(os.path.join(out, "perimeters.geojson"))
        with open(written[1], "w", encoding="utf-8") as fh:
            json.dump({"type": "FeatureCollection", "features": features, **extra}, fh)
    elif features:
        # no WGS84 origin: local metres, in a file that does not claim to be GeoJSON
        written.append(os.path.join(out, "perimeters_enu.json"))
        with open(written[1], "w", encoding="utf-8") as fh:
            json.dump(
                {
                    "coordinates": "local ENU metres (x east, y north); no WGS84 origin given",
                    "mode": mode,
                    "frames": features,
                    **extra,
                },
                fh,
            )
    return written


def _world_geometry(polylines_m, closed, origin) -> dict:
    """GeoJSON-shaped geometry of one frame's world perimeters.

    With ``origin`` the coordinates are WGS84 ``[lon_deg, lat_deg]`` (8 decimals, ~1 mm) and
    polygon rings run counter-clockwise (RFC 7946 right-hand rule); without it they are local
    ENU ``[x_m, y_m]`` (3 decimals). Closed polylines become polygons (rings closed, at least
    four positions), open ones line strings.
    """
    from .geodesy import enu_to_wgs84

    polygons, lines = [], []
    for p, is_closed in zip(polylines_m, closed, strict=True):
        pts = np.asarray(p, dtype=np.float64)[:, :2]
        if is_closed and len(pts) >= 2 and np.array_equal(pts[0], pts[-1]):
            pts = pts[:-1]
        if is_closed:
            if len(pts) < 3:
                continue
            x, y = pts[:, 0], pts[:, 1]
            if float(np.dot(x, np.roll(y, -1)) - np.dot(np.roll(x, -1), y)) < 0:
                pts = pts[::-1]  # clockwise in ENU is clockwise in lon/lat too
            pts = np.vstack([pts, pts[:1]])
        elif len(pts) < 2:
            continue
        if origin is not None:
            coords = np.round(enu_to_wgs84(origin, pts)[:, :2], 8).tolist()
        else:
            coords = np.round(pts, 3).tolist()
        if is_closed:
            coords[-1] = coords[0]  # exactly closed after rounding
            polygons.append([coords])
        else:
            lines.append(coords)
    if not lines:
        return {"type": "MultiPolygon", "coordinates": polygons}
    return {
        "type": "GeometryCollection",
        "geometries": [
            {"type": "MultiPolygon", "coordinates": polygons},
            {"type": "MultiLineString", "coordinates": lines},
        ],
    }
