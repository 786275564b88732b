"""Codec benchmark: bytes per perimeter against TWKB, Google polyline, GeoJSON and MAVLink, and
encode/decode time against the `polyline` package, on reproducible synthetic fire fronts.

The fronts are noisy star-shaped fires (multi-scale harmonic roughness), traced on the pixel
grid at 1 GSD spacing as a segmentation contour would be, then simplified with our own
Ramer-Douglas-Peucker at eps = 2-4 GSD. Every format codes the same integer GSD cells, so the
comparison isolates the coding:

* ``emberline``: our Guidance frame (31 fixed bytes incl. CRC) and its polyline payload
  (count byte + bit stream);
* ``twkb``: a small TWKB LineString encoder (`codec.demo.twkb_linestring`: type and
  metadata bytes, varint point count, zigzag varint deltas), fed the same cells; and
  ``twkbD``, the same encoder at the coarsest *decimal* precision (TWKB's own kind) whose
  error bound is no worse than ours, 10^-p <= GSD;
* ``polyline``: Google's encoded polyline via the `polyline` package, the cells passed as
  multiples of 1e-5 at precision 5, so it rounds to exactly the same integers;
* ``geojson``: a LineString in WGS84 degrees with 6 decimals (~0.1 m, RFC 7946's advice);
* ``mavlink``: a fence upload at 50 bytes per vertex.

Run: ``python -m bench.codec_bench [--json] [--quick] [--seed N]``. Prints figures, asserts
nothing.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import statistics
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
import polyline as gpolyline

import codec
import codec.reference as codec_reference
from bench._cli import description
from codec.demo import (
    MAVLINK_BYTES_PER_VERTEX,
    decimal_cells,
    geojson_linestring,
    grid_cells,
    polyline_payload_bytes,
    twkb_linestring,
)
from pipeline.rdp import rdp_ring

TIMING_K = (16, 64, 256)


# ----------------------------------------------------------------------------------------------
# fronts
# ----------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Front:
    name: str
    gsd_m: float
    eps_m: float
    points_m: np.ndarray  # (K, 2) float64, world ENU metres, simplified, not repeated at the end
    centre_m: tuple[float, float]


def star_front(
    rng: np.random.Generator, radius_m: float, gsd_m: float, roughness: float
) -> np.ndarray:
    """A closed fire outline traced at ~1 GSD spacing on the pixel grid, (N, 2) metres.

    The radius carries harmonics 2..64 with amplitude falling as k^-1.3 (a fractal-ish
    front), a wind-driven elongation, and pixel-scale jitter.
    """
    n = max(64, int(2 * math.pi * radius_m * 1.6 / gsd_m))
    theta = np.linspace(0.0, 2 * math.pi, n, endpoint=False)
    r = np.ones(n)
    for k in range(2, 65):
        amp = roughness * k**-1.3 * rng.uniform(0.3, 1.0)
        r += amp * np.cos(k * theta + rng.uniform(0, 2 * math.pi))
    r *= radius_m
    r *= 1.0 + 0.35 * np.cos(theta - rng.uniform(0, 2 * math.pi)) ** 2  # elongation
    xy = np.stack([r * np.cos(theta), r * np.sin(theta)], axis=1)
    xy += rng.normal(0.0, 0.35 * gsd_m, xy.shape)
    cells = np.round(xy / gsd_m)  # a contour lives on pixel centres
    keep = np.any(np.diff(cells, axis=0, append=cells[:1]) != 0, axis=1)
    return cells[keep] * gsd_m


def make_fronts(seed: int) -> list[Front]:
    """A reproducible set of fronts, K from ~16 to ~500 after RDP at eps = 2-4 GSD."""
    rng = np.random.default_rng(seed)
    fronts = []
    # (radius m, gsd m, roughness): small spot fires to a large front seen from higher up.
    shapes = [
        (6.0, 0.10, 0.10),
        (12.0, 0.15, 0.15),
        (25.0, 0.15, 0.20),
        (40.0, 0.15, 0.30),
        (60.0, 0.20, 0.35),
        (120.0, 0.30, 0.40),
        (250.0, 0.30, 0.45),
        (400.0, 0.50, 0.50),
        (700.0, 0.25, 0.50),
    ]
    for radius_m, gsd_m, roughness in shapes:
        dense = star_front(rng, radius_m, gsd_m, roughness)
        centre = (float(rng.uniform(-3000, 3000)), float(rng.uniform(-3000, 3000)))
        for eps_gsd in (2.0, 3.0, 4.0):
            pts = rdp_ring(dense, eps_gsd * gsd_m) + np.array(centre)
            name = f"r{radius_m:g}m-gsd{gsd_m:g}-eps{eps_gsd:g}"
            fronts.append(Front(name, gsd_m, eps_gsd * gsd_m, pts, centre))
    return fronts


def front_with_k(seed: int, k: int, gsd_m: float = 0.15) -> Front:
    """A front with exactly ``k`` vertices (eps found by bisection), for the timing runs."""
    rng = np.random.default_rng(seed + k)
    radius_m = 0.55 * k * gsd_m * 3.0  # about right at eps = 3 GSD for this roughness
    dense = star_front(rng, radius_m, gsd_m, 0.35)
    lo, hi = 0.2 * gsd_m, 40.0 * gsd_m
    best = rdp_ring(dense, 3 * gsd_m)
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        pts = rdp_ring(dense, mid)
        if abs(len(pts) - k) < abs(len(best) - k):
            best = pts
        if len(pts) == k:
            break
        if len(pts) > k:
            lo = mid
        else:
            hi = mid
    if len(best) > k:  # drop the surplus evenly rather than report another K
        best = best[np.linspace(0, len(best) - 1, k).round().astype(int)]
    centre = (1500.0, -800.0)
    return Front(f"K{k}", gsd_m, mid, best + np.array(centre), centre)


# ----------------------------------------------------------------------------------------------
# encoders
# ----------------------------------------------------------------------------------------------


def guidance_for(front: Front) -> codec.Guidance:
    pts = tuple(map(tuple, front.points_m.tolist()))
    # The leader flies near the front: put it just outside the first vertex.
    px, py = front.points_m[0]
    return codec.Guidance(
        sender=0,
        seq=1,
        ts_ms=123456,
        term=1,
        gsd_m=front.gsd_m,
        eps_m=front.eps_m,
        pose=codec.Pose(float(px) + 8.0, float(py) - 5.0, 90.0, 1.0),
        v_mps=12.0,
        polylines=(codec.Polyline(pts, True),),
    )


def cells(front: Front) -> list[tuple[int, int]]:
    return grid_cells(front.points_m.tolist(), front.gsd_m)


def google_points(cell_list: Sequence[tuple[int, int]]) -> list[tuple[float, float]]:
    """Cells as 'degrees' of 1e-5, so that precision 5 rounds back to the very same integers."""
    return [(y * 1e-5, x * 1e-5) for x, y in cell_list]


def sizes(front: Front) -> dict[str, float]:
    msg = guidance_for(front)
    frame = codec.encode(msg)
    k = len(front.points_m)
    pts = front.points_m.tolist()
    c = cells(front)
    ours = polyline_payload_bytes(codec, msg)
    twkb = len(twkb_linestring(c))
    twkb_dec = len(twkb_linestring(decimal_cells(pts, front.gsd_m)))
    google = len(gpolyline.encode(google_points(c), 5))
    geo = len(geojson_linestring(pts))
    return {
        "K": k,
        "gsd_m": front.gsd_m,
        "eps_gsd": round(front.eps_m / front.gsd_m, 2),
        "frame_bytes": len(frame),
        "payload_bytes": ours,
        "twkb_bytes": twkb,
        "twkb_decimal_bytes": twkb_dec,
        "google_bytes": google,
        "geojson_bytes": geo,
        "mavlink_bytes": MAVLINK_BYTES_PER_VERTEX * k,
        "bits_per_vertex": 8 * ours / k,
        "twkb_bits_per_vertex": 8 * twkb / k,
        "google_bits_per_vertex": 8 * google / k,
        "payload_vs_twkb": ours / twkb,
        "payload_vs_twkb_decimal": ours / twkb_dec,
    }


# ----------------------------------------------------------------------------------------------
# timing
# ----------------------------------------------------------------------------------------------


def _per_call_us(fn: Callable[[], object], loops: int) -> float:
    """CPU time per call: on a shared machine, wall time mostly measures the neighbours."""
    t0 = time.process_time_ns()
    for _ in range(loops):
        fn()
    return (time.process_time_ns() - t0) / loops / 1000


def _stats(samples: list[float]) -> dict[str, float]:
    ordered = sorted(samples)
    p95 = ordered[min(len(ordered) - 1, math.ceil(0.95 * len(ordered)) - 1)]
    return {"median_us": statistics.median(ordered), "p95_us": p95}


def timings(front: Front, samples: int, loops: int) -> dict[str, object]:
    msg = guidance_for(front)
    frame = codec.encode(msg)
    gpts = google_points(cells(front))
    gtext = gpolyline.encode(gpts, 5)
    cases: dict[str, Callable[[], object]] = {
        "encode": lambda: codec.encode(msg),
        "decode": lambda: codec.decode(frame),
        "construct_encode": lambda: codec_reference.encode(msg),
        "construct_decode": lambda: codec_reference.decode(frame),
        "encoded_size": lambda: codec.encoded_size(msg),
        "polyline_encode": lambda: gpolyline.encode(gpts, 5),
        "polyline_decode": lambda: gpolyline.decode(gtext, 5),
    }
    out: dict[str, list[float]] = {name: [] for name in cases}
    out["encode+decode"] = []
    out["polyline_encode+decode"] = []
    out["construct_encode+decode"] = []
    for fn in cases.values():
        fn()  # warm up
    for _ in range(samples):  # interleaved, so both sides see the same machine load
        got = {name: _per_call_us(fn, loops) for name, fn in cases.items()}
        for name, value in got.items():
            out[name].append(value)
        out["encode+decode"].append(got["encode"] + got["decode"])
        out["polyline_encode+decode"].append(got["polyline_encode"] + got["polyline_decode"])
        out["construct_encode+decode"].append(got["construct_encode"] + got["construct_decode"])
    result: dict[str, object] = {name: _stats(v) for name, v in out.items()}
    ratios = [
        a / b for a, b in zip(out["encode+decode"], out["polyline_encode+decode"], strict=True)
    ]
    result["ratio_vs_polyline_median"] = statistics.median(ratios)
    result["construct_ratio_vs_polyline_median"] = statistics.median(
        a / b
        for a, b in zip(out["construct_encode+decode"], out["polyline_encode+decode"], strict=True)
    )
    result["K"] = len(front.points_m)
    return result


def budget_capacity(seed: int, budget_bytes: int = 250) -> dict[str, object]:
    """Largest K of one front that fits ``budget_bytes`` (what the leader's eps loop finds)."""
    big = front_with_k(seed, 400)
    msg = guidance_for(big)
    lo, hi = 1, len(big.points_m)
    while lo < hi:
        mid = (lo + hi + 1) // 2
        front = codec.Polyline(msg.polylines[0].points[:mid], True)
        if codec.encoded_size(dataclasses.replace(msg, polylines=(front,))) <= budget_bytes:
            lo = mid
        else:
            hi = mid - 1
    return {"budget_bytes": budget_bytes, "max_K_one_front": lo, "gsd_m": big.gsd_m}


# ----------------------------------------------------------------------------------------------
# report
# ----------------------------------------------------------------------------------------------


def run(seed: int, quick: bool) -> dict[str, object]:
    fronts = make_fronts(seed)
    size_rows = [{"front": f.name, **sizes(f)} for f in fronts]
    total = {
        key: sum(r[key] for r in size_rows)
        for key in ("payload_bytes", "twkb_bytes", "twkb_decimal_bytes", "google_bytes", "K")
    }
    samples, loops = (7, 20) if quick else (31, 60)
    timing_rows = {}
    for k in TIMING_K:
        timing_rows[str(k)] = timings(front_with_k(seed, k), samples, max(5, loops * 64 // k))
    return {
        "seed": seed,
        "sizes": size_rows,
        "bits_per_vertex_total": 8 * total["payload_bytes"] / total["K"],
        "payload_vs_twkb_total": total["payload_bytes"] / total["twkb_bytes"],
        "payload_vs_twkb_worst": max(r["payload_vs_twkb"] for r in size_rows),
        "payload_vs_twkb_decimal_total": total["payload_bytes"] / total["twkb_decimal_bytes"],
        "payload_vs_twkb_decimal_worst": max(r["payload_vs_twkb_decimal"] for r in size_rows),
        "payload_vs_google_total": total["payload_bytes"] / total["google_bytes"],
        "timing": timing_rows,
        "budget": budget_capacity(seed),
        "samples": samples,
    }


#: The codec issue's goals: the worst payload / TWKB-decimal ratio, and our encode + decode
#: time over the polyline package's at K = 64 and K = 256; each figure must not exceed its
#: bound.
GOAL_TWKB_DECIMAL_WORST = 0.75
GOAL_RATIO_VS_POLYLINE = {"64": 0.5, "256": 0.5}


def format_table(rows: Sequence[Sequence[str]], gap: int = 2) -> list[str]:
    """Rows of cells as aligned lines: the first column left, the others right-aligned.

    Every column is as wide as its widest cell and columns are ``gap`` spaces apart, so a
    wide figure (``918.8 / 1470.0``) never runs into its neighbour.
    """
    widths = [max(len(row[i]) for row in rows) for i in range(len(rows[0]))]
    lines = []
    for row in rows:
        cells = [row[0].ljust(widths[0])]
        cells += [cell.rjust(w) for cell, w in zip(row[1:], widths[1:], strict=True)]
        lines.append((" " * gap).join(cells).rstrip())
    return lines


def goal_mark(value: float, bound: float) -> str:
    """``goal <= bound: met`` or ``... NOT met``, judged on the unrounded value."""
    return f"goal <= {bound:g}: {'met' if value <= bound else 'NOT met'}"


def print_report(result: dict[str, object]) -> None:
    print(f"codec bench (seed {result['seed']}): bytes per perimeter")
    names = "front K eps frame ours twkb twkbD google geojson mavlink b/v /twkb /twkbD"
    rows = [names.split()]
    for r in result["sizes"]:
        rows.append(
            [
                r["front"],
                str(r["K"]),
                f"{r['eps_gsd']:g}",
                str(r["frame_bytes"]),
                str(r["payload_bytes"]),
                str(r["twkb_bytes"]),
                str(r["twkb_decimal_bytes"]),
                str(r["google_bytes"]),
                str(r["geojson_bytes"]),
                str(r["mavlink_bytes"]),
                f"{r['bits_per_vertex']:.1f}",
                f"{r['payload_vs_twkb']:.3f}",
                f"{r['payload_vs_twkb_decimal']:.3f}",
            ]
        )
    for line in format_table(rows):
        print(line)
    print(
        "ours = polyline payload (count byte + bit stream); frame = whole Guidance incl. CRC;\n"
        "twkb = TWKB on the same GSD cells; twkbD = TWKB at the coarsest decimal precision with\n"
        "the same error bound (10^-p <= GSD); google = encoded polyline on the same cells."
    )
    worst_dec = result["payload_vs_twkb_decimal_worst"]
    print(
        f"payload / TWKB on the same cells: {result['payload_vs_twkb_total']:.3f} overall, "
        f"worst front {result['payload_vs_twkb_worst']:.3f}\n"
        f"payload / TWKB at decimal precision: {result['payload_vs_twkb_decimal_total']:.3f} "
        f"overall, worst front {worst_dec:.3f} "
        f"({goal_mark(worst_dec, GOAL_TWKB_DECIMAL_WORST)})\n"
        f"payload / Google polyline: {result['payload_vs_google_total']:.3f} overall; "
        f"{result['bits_per_vertex_total']:.1f} bits/vertex overall"
    )
    print(f"\ntiming, CPU µs per call, median / p95 of {result['samples']} interleaved samples")
    rows = [
        [
            "K",
            "encode",
            "decode",
            "enc+dec",
            "encoded_size",
            "polyline e+d",
            "ratio",
            "construct e+d",
            "ratio",
        ]
    ]
    for k, t in result["timing"].items():

        def mp(name: str, t=t) -> str:
            return f"{t[name]['median_us']:.1f} / {t[name]['p95_us']:.1f}"

        rows.append(
            [
                k,
                mp("encode"),
                mp("decode"),
                mp("encode+decode"),
                mp("encoded_size"),
                mp("polyline_encode+decode"),
                f"{t['ratio_vs_polyline_median']:.2f}",
                mp("construct_encode+decode"),
                f"{t['construct_ratio_vs_polyline_median']:.2f}",
            ]
        )
    for line in format_table(rows):
        print(line)
    print(
        "ratio = median over samples of our (encode + decode of a whole Guidance frame) / the\n"
        "polyline package's (encode + decode of the same points), in the same run; enc+dec is\n"
        "codec.encode/decode (fast path), construct e+d is codec.reference (construct only)"
    )
    for k, bound in GOAL_RATIO_VS_POLYLINE.items():
        t = result["timing"].get(k)
        if t is not None:
            ratio = t["ratio_vs_polyline_median"]
            print(
                f"ratio at K = {k}: {ratio:.2f} ({goal_mark(ratio, bound)}); "
                f"construct path {t['construct_ratio_vs_polyline_median']:.2f}"
            )
    b = result["budget"]
    print(
        f"\none front in a {b['budget_bytes']}-byte Guidance at GSD {b['gsd_m']} m: "
        f"up to K = {b['max_K_one_front']} vertices"
    )


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="python -m bench.codec_bench", description=description(__doc__)
    )
    parser.add_argument(
        "--json", action="store_true", help="print one JSON document instead of tables"
    )
    parser.add_argument(
        "--quick", action="store_true", help="fewer timing samples (for a smoke run)"
    )
    parser.add_argument(
        "--seed", type=int, default=7, help="seed of the synthetic fronts (default 7)"
    )
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    args, _ = build_parser().parse_known_args(list(argv) if argv is not None else None)
    result = run(args.seed, args.quick)
    if args.json:
        print(json.dumps(result, indent=2))
    else:
        print_report(result)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
