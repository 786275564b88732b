"""The wire codec at work on a realistic fire perimeter (``emberline codec-demo``).

Generates a seeded star-shaped fire front (stdlib only), simplifies it with RDP at
eps = k * GSD, optionally raises eps until the Guidance fits a byte budget (what the leader
does every broadcast), encodes it, prints the frame in hex, decodes it back, checks the vertex
error bound, and compares the size with TWKB, Google encoded polyline, GeoJSON and a MAVLink
fence upload of the same vertices.

The reference encoders here (`twkb_linestring`, `geojson_linestring`) are also what
``bench/codec_bench.py`` measures against.

Standard library only, like the rest of ``codec``: the codec installs and runs without numpy or
OpenCV, so this example carries its own small Ramer-Douglas-Peucker (:func:`rdp`) instead of
calling ``pipeline.simplify``, which the team's perception and the leader's byte-budget fit
share.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import random
import sys
from collections.abc import Sequence

__all__ = [
    "decimal_cells",
    "demo_front",
    "geojson_linestring",
    "grid_cells",
    "polyline_payload_bytes",
    "rdp",
    "run_demo",
    "twkb_linestring",
]

ORIGIN_LAT_DEG = 41.1  # where the demo's local ENU frame sits, for the GeoJSON rendering
ORIGIN_LON_DEG = 29.0
MAVLINK_BYTES_PER_VERTEX = 50  # one MISSION_ITEM_INT fence point with its framing


# ----------------------------------------------------------------------------------------------
# a perimeter, stdlib only
# ----------------------------------------------------------------------------------------------


def _seg_dist(p: tuple[float, float], a: tuple[float, float], b: tuple[float, float]) -> float:
    ax, ay = a
    dx, dy = b[0] - ax, b[1] - ay
    length = math.hypot(dx, dy)
    if length == 0.0:
        return math.hypot(p[0] - ax, p[1] - ay)
    return abs(dx * (p[1] - ay) - dy * (p[0] - ax)) / length


def rdp(points: Sequence[tuple[float, float]], eps_m: float) -> list[tuple[float, float]]:
    """Ramer-Douglas-Peucker of an open polyline (keeps both ends), iterative."""
    n = len(points)
    if n < 3:
        return list(points)
    keep = [False] * n
    keep[0] = keep[-1] = True
    stack = [(0, n - 1)]
    while stack:
        i, j = stack.pop()
        best, at = -1.0, -1
        for m in range(i + 1, j):
            d = _seg_dist(points[m], points[i], points[j])
            if d > best:
                best, at = d, m
        if best > eps_m:
            keep[at] = True
            stack += [(i, at), (at, j)]
    return [p for p, k in zip(points, keep, strict=True) if k]


def demo_front(
    seed: int, radius_m: float, gsd_m: float, eps_m: float, centre_m: tuple[float, float]
) -> list[tuple[float, float]]:
    """A closed fire outline traced on the pixel grid, simplified at ``eps_m`` (metres).

    Harmonic roughness (amplitude ~ k^-1.3), a wind-driven elongation, pixel-scale jitter,
    rounded to pixel centres as a segmentation contour would be.
    """
    rng = random.Random(seed)
    harmonics = [
        (k, 0.35 * k**-1.3 * rng.uniform(0.3, 1.0), rng.uniform(0, 2 * math.pi))
        for k in range(2, 49)
    ]
    wind = rng.uniform(0, 2 * math.pi)
    n = max(64, int(2 * math.pi * radius_m * 1.6 / gsd_m))
    dense: list[tuple[float, float]] = []
    for i in range(n):
        t = 2 * math.pi * i / n
        r = radius_m * (1 + sum(a * math.cos(k * t + ph) for k, a, ph in harmonics))
        r *= 1 + 0.35 * math.cos(t - wind) ** 2
        x = r * math.cos(t) + rng.gauss(0, 0.35 * gsd_m)
        y = r * math.sin(t) + rng.gauss(0, 0.35 * gsd_m)
        cell = (round(x / gsd_m) * gsd_m, round(y / gsd_m) * gsd_m)
        if not dense or cell != dense[-1]:
            dense.append(cell)
    # Closed: split at the vertex farthest from the first and simplify both halves.
    far = max(range(len(dense)), key=lambda i: math.dist(dense[i], dense[0]))
    ring = [*dense, dense[0]]
    outline = rdp(ring[: far + 1], eps_m) + rdp(ring[far:], eps_m)[1:-1]
    cx, cy = centre_m
    return [(cx + x, cy + y) for x, y in outline]


# ----------------------------------------------------------------------------------------------
# reference encoders for the comparison
# ----------------------------------------------------------------------------------------------


def _varint(u: int, out: bytearray) -> None:
    while u >= 0x80:
        out.append((u & 0x7F) | 0x80)
        u >>= 7
    out.append(u)


def twkb_linestring(cells: Sequence[tuple[int, int]]) -> bytes:
    """TWKB LineString of integer points: type/precision byte, metadata byte, varint count,
    zigzag varint deltas (the first point from 0, 0)."""
    out = bytearray((0x02, 0x00))
    _varint(len(cells), out)
    px = py = 0
    for x, y in cells:
        for d in (x - px, y - py):
            _varint(d + d if d >= 0 else -d - d - 1, out)
        px, py = x, y
    return bytes(out)


def geojson_linestring(points_m: Sequence[tuple[float, float]]) -> bytes:
    """A GeoJSON LineString in WGS84 with 6 decimals (~0.1 m), compact separators."""
    m_per_deg_lat = 111_320.0
    m_per_deg_lon = m_per_deg_lat * math.cos(math.radians(ORIGIN_LAT_DEG))
    coords = [
        [round(ORIGIN_LON_DEG + x / m_per_deg_lon, 6), round(ORIGIN_LAT_DEG + y / m_per_deg_lat, 6)]
        for x, y in points_m
    ]
    return json.dumps({"type": "LineString", "coordinates": coords}, separators=(",", ":")).encode()


def grid_cells(points_m: Sequence[tuple[float, float]], gsd_m: float) -> list[tuple[int, int]]:
    """The GSD cells the codec puts the vertices in (gsd_m at its 1 mm wire resolution)."""
    g = round(gsd_m * 1000) / 1000
    return [(math.floor(x / g + 0.5), math.floor(y / g + 0.5)) for x, y in points_m]


def decimal_cells(points_m: Sequence[tuple[float, float]], gsd_m: float) -> list[tuple[int, int]]:
    """Points on the coarsest decimal grid (TWKB's and Google's kind of precision) whose error
    bound is no worse than the codec's gsd_m / 2: step 10**-p with p = ceil(-log10(gsd_m))."""
    scale = 10 ** math.ceil(-math.log10(gsd_m) - 1e-12)
    return [(math.floor(x * scale + 0.5), math.floor(y * scale + 0.5)) for x, y in points_m]


def polyline_payload_bytes(codec, msg) -> int:
    """Bytes the polylines add to a Guidance: the count byte and the bit stream."""
    empty = codec.encoded_size(dataclasses.replace(msg, polylines=()))
    return codec.encoded_size(msg) - empty + 1


# ----------------------------------------------------------------------------------------------
# the command
# ----------------------------------------------------------------------------------------------


class DemoError(Exception):
    """Bad demo parameters, reported in one line."""


def _guidance(codec, points, gsd_m: float, eps_m: float):
    x0, y0 = points[0]
    return codec.Guidance(
        sender=0,
        seq=1,
        ts_ms=600_000,
        term=1,
        gsd_m=gsd_m,
        eps_m=eps_m,
        pose=codec.Pose(x0 + 8.0, y0 - 5.0, 90.0, 1.2),
        v_mps=12.0,
        polylines=(codec.Polyline(tuple(points), True),),
    )


def run_demo(args: argparse.Namespace, out=sys.stdout) -> int:
    import codec

    if not 0.001 <= args.gsd_m <= 65.0:
        raise DemoError(f"--gsd-m {args.gsd_m} is outside [0.001, 65] m")
    if not 0.5 <= args.eps_gsd <= 50:
        raise DemoError(f"--eps-gsd {args.eps_gsd} is outside [0.5, 50]")
    if not 1.0 <= args.radius_m <= 5000.0:
        raise DemoError(f"--radius-m {args.radius_m} is outside [1, 5000] m")
    if args.budget_bytes is not None and args.budget_bytes < codec.encoded_size(
        _guidance(codec, [(0.0, 0.0)], args.gsd_m, 0.0)
    ):
        raise DemoError(f"--budget-bytes {args.budget_bytes} is below an empty Guidance")
    key = args.key.encode() if args.key else None
    centre = (1200.0, -650.0)

    eps_gsd = args.eps_gsd
    points = demo_front(args.seed, args.radius_m, args.gsd_m, eps_gsd * args.gsd_m, centre)
    msg = _guidance(codec, points, args.gsd_m, eps_gsd * args.gsd_m)
    raised = 0
    if args.budget_bytes is not None:
        # The leader's loop: raise eps until the frame fits; encoded_size builds no bytes.
        while codec.encoded_size(msg, key=key) > args.budget_bytes:
            eps_gsd += 0.5
            raised += 1
            points = demo_front(args.seed, args.radius_m, args.gsd_m, eps_gsd * args.gsd_m, centre)
            msg = _guidance(codec, points, args.gsd_m, eps_gsd * args.gsd_m)

    frame = codec.encode(msg, key=key)
    back = codec.decode(frame, key=key)
    err = max(
        max(abs(a - c), abs(b - d))
        for (a, b), (c, d) in zip(points, back.polylines[0].points, strict=True)
    )
    k = len(points)
    print(
        f"fire front: seed {args.seed}, radius {args.radius_m:g} m, GSD {args.gsd_m:g} m, "
        f"RDP eps = {eps_gsd:g} GSD -> K = {k} vertices"
        + (f" (eps raised {raised} times to fit {args.budget_bytes} B)" if raised else ""),
        file=out,
    )
    signed = f", signed with key id {frame[-9]}" if key else ""
    print(f"\nGuidance frame: {len(frame)} bytes{signed}", file=out)
    for i in range(0, len(frame), 32):
        print(f"  {i:04x}  {frame[i : i + 32].hex(' ')}", file=out)
    print(
        f"\ndecoded: sender {back.sender}, seq {back.seq}, ts {back.ts_ms} ms, term {back.term}, "
        f"gsd {back.gsd_m:g} m, eps {back.eps_m:g} m, v {back.v_mps:g} m/s, "
        f"{len(back.polylines[0].points)} vertices, closed={back.polylines[0].closed}",
        file=out,
    )
    print(
        f"largest vertex error {err * 1000:.1f} mm per axis (bound gsd/2 = "
        f"{back.gsd_m / 2 * 1000:.1f} mm): {'ok' if err <= back.gsd_m / 2 + 1e-9 else 'VIOLATED'}",
        file=out,
    )

    cells = grid_cells(points, args.gsd_m)
    rows = [
        ("emberline Guidance frame", len(frame)),
        ("emberline polyline payload", polyline_payload_bytes(codec, msg)),
        ("TWKB (same cells)", len(twkb_linestring(cells))),
        (
            "TWKB (decimal precision, same bound)",
            len(twkb_linestring(decimal_cells(points, args.gsd_m))),
        ),
    ]
    try:
        import polyline as gpolyline

        text = gpolyline.encode([(y * 1e-5, x * 1e-5) for x, y in cells], 5)
        rows.append(("Google polyline (same cells)", len(text)))
    except ImportError:
        rows.append(("Google polyline (package missing)", 0))
    rows += [
        ("GeoJSON (WGS84, 6 decimals)", len(geojson_linestring(points))),
        ("MAVLink fence upload", MAVLINK_BYTES_PER_VERTEX * k),
    ]
    print(f"\n{'format':<38}{'bytes':>8}{'bits/vertex':>13}", file=out)
    for name, size in rows:
        if size:
            print(f"{name:<38}{size:>8}{8 * size / k:>13.1f}", file=out)
    return 0
