"""``emberline perceive DIR [--mode NAME] --out OUT``: perimeters of a recorded frame directory.

DIR holds ``frames.json`` and its images (format in :mod:`pipeline.frames`). OUT receives
``perimeters.json`` (thermal-pixel polylines of every frame) and, when the frames carry camera
poses, the world perimeters: ``perimeters.geojson`` (RFC 7946: WGS84 longitude, latitude) when
``frames.json`` has an ``origin``, else ``perimeters_enu.json`` (local ENU metres, x east,
y north; not GeoJSON, since GeoJSON coordinates are WGS84 by definition).

Registration is cheap (no numpy/OpenCV import); the handler imports the pipeline.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys

__all__ = ["register"]

_COMMAND = "perceive"


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``perceive`` subcommand to the ``emberline`` parser."""
    from .config import MODES

    p = subparsers.add_parser(
        _COMMAND,
        help="run the perception pipeline over a recorded frame directory",
        description=(
            "Read DIR/frames.json and its thermal/RGB images, run the perception pipeline on "
            "every frame and write OUT/perimeters.json (thermal-pixel polylines). When the "
            "frames carry camera poses, the world perimeters are written too: "
            "OUT/perimeters.geojson (WGS84 lon/lat, RFC 7946) if frames.json has an "
            '"origin": {"lat_deg", "lon_deg", "alt_m"} (the local ENU frame\'s origin, written '
            "by `emberline sim frames`), otherwise OUT/perimeters_enu.json (local ENU metres, "
            "x east, y north). "
            "frames.json: {gsd_m, thermal_to_rgb (3x3), counts_to_kelvin?, "
            "thermal_intrinsics?, origin?, frames: [{t_s, thermal, rgb, pose?: {x_m, y_m, "
            "alt_m, yaw_rad, pitch_rad}}]}; image paths are relative to DIR and must stay "
            "inside it."
        ),
    )
    p.add_argument("dir", metavar="DIR", help="frame directory holding frames.json and images")
    p.add_argument(
        "--mode",
        default="fusion",
        choices=MODES,
        help="pipeline variant: the fusion method, an ablation or a baseline (default: fusion)",
    )
    p.add_argument("--out", required=True, metavar="OUT", help="output directory (created)")
    p.set_defaults(func=_handler)


def _error(message: str) -> int:
    print(
        f"emberline {_COMMAND}: error: {message} (see emberline {_COMMAND} --help)",
        file=sys.stderr,
    )
    return 2


def _handler(args: argparse.Namespace) -> int:
    from .config import ConfigError
    from .frames import FrameDirError
    from .perimeter import PipelineInputError

    try:
        summary = perceive_dir(args.dir, args.out, mode=args.mode)
    except (FrameDirError, PipelineInputError, ConfigError) as exc:
        return _error(str(exc))
    except OSError as exc:
        return _error(f"cannot write output: {exc}")
    print(
        f"{summary['frames']} frames, {summary['with_fire']} with fire, "
        f"median {summary['median_ms']:.1f} ms/frame -> {summary['written']}"
    )
    return 0


def _intrinsics(fd, pose: dict[str, float], shape: tuple[int, int]):
    from .camera import CameraIntrinsics

    h, w = shape
    if fd.thermal_intrinsics is not None:
        i = fd.thermal_intrinsics
        return CameraIntrinsics(int(i["width_px"]), int(i["height_px"]), float(i["hfov_rad"]))
    # no lens given: the one consistent with the recorded GSD at this altitude (nadir)
    hfov = 2.0 * math.atan(fd.gsd_m * w / (2.0 * pose["alt_m"]))
    return CameraIntrinsics(w, h, hfov)


def perceive_dir(root: str, out: str, *, mode: str = "fusion") -> dict:
    """Run the pipeline over a frame directory and write the results (see module docstring).

    Raises
    ------
    FrameDirError, PipelineInputError
        Malformed directory or an unusable frame (the message names the frame).
    """
    import numpy as np

    from .camera import CameraPose
    from .core import Pipeline
    from .frames import FrameDirError, load_frame_dir, read_frame
    from .geodesy import GeoOrigin
    from .perimeter import PipelineInputError

    fd = load_frame_dir(root)
    origin = None
    if fd.origin is not None:
        origin = GeoOrigin(fd.origin["lat_deg"], fd.origin["lon_deg"], fd.origin["alt_m"])
    pipe = Pipeline(mode=mode)
    records, features, times = [], [], []
    shape_t = shape_rgb = None
    for entry in fd.frames:
        thermal, rgb = read_frame(entry, expect_thermal=shape_t, expect_rgb=shape_rgb)
        shape_t, shape_rgb = thermal.shape[:2], rgb.shape[:2]
        intr = pose = None
        if entry.pose is not None:
            intr = _intrinsics(fd, entry.pose, shape_t)
            if (intr.height_px, intr.width_px) != shape_t:
                raise FrameDirError(
                    f"{entry.name}: thermal size {shape_t[1]}x{shape_t[0]} differs from "
                    f"thermal_intrinsics {intr.width_px}x{intr.height_px}"
                )
            pose = CameraPose(**entry.pose)
        try:
            per = pipe.process(
                thermal,
                rgb,
                gsd_m=fd.gsd_m,
                thermal_to_rgb=fd.thermal_to_rgb,
                t_s=entry.t_s,
                counts_to_kelvin=fd.counts_to_kelvin,
                thermal_intrinsics=intr,
                pose=pose,
            )
        except PipelineInputError as exc:
            raise PipelineInputError(f"{entry.name}: {exc}") from exc
        ms = float(per.stage_ms.get("total", 0.0))
        times.append(ms)
        records.append(
            {
                "t_s": entry.t_s,
                "polylines": [
                    {"points": np.round(p, 3).tolist(), "closed": bool(c)}
                    for p, c in zip(per.polylines_px, per.closed, strict=True)
                ],
                "confidence": round(per.confidence, 4),
                "ms": round(ms, 3),
            }
        )
        if per.polylines_m is not None:
            features.append(
                {
                    "type": "Feature",
                    "geometry": _world_geometry(per.polylines_m, per.closed, origin),
                    "properties": {"t_s": entry.t_s, "confidence": round(per.confidence, 4)},
                }
            )
    os.makedirs(out, exist_ok=True)
    written = [os.path.join(out, "perimeters.json")]
    with open(written[0], "w", encoding="utf-8") as fh:
        json.dump({"mode": mode, "frames": records}, fh)
    if features and origin is not None:
        written.append(os.path.join(out, "perimeters.geojson"))
        with open(written[1], "w", encoding="utf-8") as fh:
            json.dump({"type": "FeatureCollection", "features": features}, fh)
    elif features:
        # no WGS84 origin: local metres, in a file that does not claim to be GeoJSON
        written.append(os.path.join(out, "perimeters_enu.json"))
        with open(written[1], "w", encoding="utf-8") as fh:
            json.dump(
                {
                    "coordinates": "local ENU metres (x east, y north); no WGS84 origin given",
                    "mode": mode,
                    "frames": features,
                },
                fh,
            )
    return {
        "frames": len(records),
        "with_fire": sum(1 for r in records if r["polylines"]),
        "median_ms": float(np.median(times)) if times else 0.0,
        "written": ", ".join(written),
    }


def _world_geometry(polylines_m, closed, origin) -> dict:
    """GeoJSON-shaped geometry of one frame's world perimeters.

    With ``origin`` the coordinates are WGS84 ``[lon_deg, lat_deg]`` (8 decimals, ~1 mm) and
    polygon rings run counter-clockwise (RFC 7946 right-hand rule); without it they are local
    ENU ``[x_m, y_m]`` (3 decimals). Closed polylines become polygons (rings closed, at least
    four positions), open ones line strings.
    """
    import numpy as np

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
