"""Codec payload study: how many bits the polyline residuals could save against TWKB, with the
current format, with encoder-only choices a current decoder accepts and with format changes,
on the codec benchmark's fronts.

Issue 13 asks for a payload of at most 0.75x TWKB at decimal precision ("twkbD") on every
front, and for a context model or a range coder only if it gets there at the codec's speed.
This script measures, without touching ``codec``:

* ``current``: the version 2 bit stream, modelled here from ``codec/SPEC.md`` and checked
  against the real encoder (``codec.encoded_size``) on every front;
* encoder-only: the Rice parameter searched over 0..15 (the decoder reads any k, vector
  ``accept-noncanonical-rice-k``), and a closed ring started at another vertex, so that a
  costly step becomes the implied closing edge (same polygon and orientation): the cheapest
  start (K trials), the start one pass finds cheapest with k fixed (`one_pass_start`), or the
  vertex after the longest step;
* format changes: a 2-bit predictor choice per polyline (the step predicted by 0, 1/2, 3/4 or
  all of the previous one); a "turning" predictor, 3/4 of the previous step turned by 2π/K
  (a star-shaped ring turns by 2π in K steps; one bit for the orientation); k as 3 bits, or
  predicted from the header's eps_m / gsd_m (1 bit when right); the count and the start offsets
  as Exp-Golomb codes; adaptive Rice parameters (a JPEG-LS style running mean per axis, no k in
  the header), the same with a joint context (the y code's state picked by how large the x code
  of the same step was); an adaptive binary arithmetic coder of the residuals (pure Python),
  with flat or trained initial probabilities; and "v3", the Rice changes that pay combined,
  with each one taken back in turn. Rows marked * tune the start offsets' code to the
  benchmark's leader, which always flies 8 m east and 5 m south of the first vertex.

Parameters (predictor sets, the running means' start and halving, the coder's adaptation rate,
contexts and initial probabilities) are chosen on the tuning seeds (0-4, fewest total bits)
and reported on held-out seeds (5-14). The coders implemented here (adaptive Rice, arithmetic)
really encode and decode, and the study checks each round trip; their encode + decode time at
K = 64 is printed beside the ``polyline`` package's and ``codec.encode`` + ``codec.decode``,
interleaved in the same run. The fronts come from ``bench.codec_bench``.

Run: ``python -m bench.codec_payload_study [--quick] [--json] [--combinations]``. Prints
figures, asserts nothing.
"""

from __future__ import annotations

import argparse
import json
import math
import statistics
import sys
import time
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from functools import lru_cache
from itertools import pairwise, product

import numpy as np
import polyline as gpolyline

import codec
import codec.bits as codec_bits
from bench._cli import description
from bench.codec_bench import (
    GOAL_RATIO_VS_POLYLINE,
    GOAL_TWKB_DECIMAL_WORST,
    cells,
    format_table,
    front_with_k,
    goal_mark,
    google_points,
    guidance_for,
    make_fronts,
)
from codec.demo import decimal_cells, polyline_payload_bytes, twkb_linestring
from codec.grid import anchor_cell

TUNE_SEEDS = tuple(range(0, 5))
HELD_OUT_SEEDS = tuple(range(5, 15))
QUICK_TUNE_SEEDS = (0,)
QUICK_HELD_OUT_SEEDS = (7,)
#: vertices of the timing front (the speed goal's K)
TIMING_K = 64

HEADER_BITS = 11  # closed + count_m1
ESCAPE_ONES = 16
RICE_K_MAX = 15

# ----------------------------------------------------------------------------------------------
# the fronts, as the codec sees them
# ----------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Case:
    """One benchmark front on the codec's grid, with the real encoder's payload size."""

    seed: int
    name: str
    closed: bool
    xs: tuple[int, ...]
    ys: tuple[int, ...]
    anchor_x: int
    anchor_y: int
    payload_bytes: int  # codec.encoded_size: count byte + bit stream
    twkb_decimal_bytes: int
    gsd_mm: int
    eps_mm: int

    @property
    def label(self) -> str:
        return f"s{self.seed}:{self.name}"


def cases_for(seed: int) -> list[Case]:
    out = []
    for front in make_fronts(seed):
        msg = guidance_for(front)
        gsd_m = round(msg.gsd_m * 1000) / 1000
        xy = cells(front)
        out.append(
            Case(
                seed=seed,
                name=front.name,
                closed=msg.polylines[0].closed,
                xs=tuple(x for x, _ in xy),
                ys=tuple(y for _, y in xy),
                anchor_x=anchor_cell(round(msg.pose.x_m * 100) / 100, gsd_m),
                anchor_y=anchor_cell(round(msg.pose.y_m * 100) / 100, gsd_m),
                payload_bytes=polyline_payload_bytes(codec, msg),
                twkb_decimal_bytes=len(
                    twkb_linestring(decimal_cells(front.points_m.tolist(), front.gsd_m))
                ),
                gsd_mm=round(msg.gsd_m * 1000),
                eps_mm=round(msg.eps_m * 1000),
            )
        )
    return out


# ----------------------------------------------------------------------------------------------
# shared pieces of the bit stream
# ----------------------------------------------------------------------------------------------


def zigzag(d: int) -> int:
    return d + d if d >= 0 else -d - d - 1


def unzigzag(z: int) -> int:
    return (z >> 1) ^ -(z & 1)


def varlen_bits(z: int) -> int:
    return 4 + (z + 1).bit_length()


def start_bits(case: Case) -> int:
    """closed, count and the two start offsets, as version 2 codes them."""
    sx = zigzag(case.xs[0] - case.anchor_x)
    sy = zigzag(case.ys[0] - case.anchor_y)
    return HEADER_BITS + varlen_bits(sx) + varlen_bits(sy)


def residuals(values: Sequence[int], quarters: int) -> list[int]:
    """r_1 = d_1, r_i = d_i - floor(quarters * d_{i-1} / 4): 3 is the current predictor, 0
    plain deltas, 4 second differences."""
    steps = [b - a for a, b in pairwise(values)]
    return steps[:1] + [d - ((quarters * p) >> 2) for p, d in pairwise(steps)]


def cells_from(residual_list: Iterable[int], start: int, quarters: int) -> list[int]:
    out = [start]
    step = 0
    cell = start
    for r in residual_list:
        step = r + ((quarters * step) >> 2)
        cell += step
        out.append(cell)
    return out


def rice_bits(z: int, k: int) -> int:
    q = z >> k
    return q + 1 + k if q < ESCAPE_ONES else ESCAPE_ONES + varlen_bits(z)


# ----------------------------------------------------------------------------------------------
# a) the current format, from the spec
# ----------------------------------------------------------------------------------------------


def spec_rice_k(zs: list[int]) -> int:
    """SPEC.md's choice: the cheapest of M - 2..M, M from the mean without the largest code."""
    n = len(zs)
    m = ((sum(zs) - max(zs)) // (n - 1) if n > 1 else zs[0]).bit_length()
    ks = range(min(max(0, m - 2), RICE_K_MAX), min(m, RICE_K_MAX) + 1)
    return min(ks, key=lambda k: (sum(rice_bits(z, k) for z in zs), k))


def current_bits(case: Case, _params: object = None) -> int:
    bits = start_bits(case)
    if len(case.xs) == 1:
        return bits
    for values in (case.xs, case.ys):
        zs = [zigzag(r) for r in residuals(values, 3)]
        k = spec_rice_k(zs)
        bits += 4 + sum(rice_bits(z, k) for z in zs)
    return bits


# ----------------------------------------------------------------------------------------------
# b), c) static Rice codes: k searched, predictor choice, rotation, shorter k fields (numpy)
# ----------------------------------------------------------------------------------------------


def exp_golomb_bits(z: int, order: int) -> int:
    """Bits of the order-``order`` Exp-Golomb code of z >= 0."""
    return 2 * ((z >> order) + 1).bit_length() - 1 + order


def eps_k_base(case: Case) -> int:
    """The Rice parameter a decoder could expect from the header's eps_m / gsd_m (integers)."""
    return min(RICE_K_MAX, (case.eps_mm // case.gsd_mm).bit_length() + 2)


def k_field_costs(case: Case, k_field: str) -> list[float]:
    """Bits of each k = 0..15 in the polyline header, inf where the field cannot say it.

    "4 bits" (today), "3 bits" (k 0..7), or "eps/gsd": 0 = the base k from eps / gsd, 10 =
    base + 1, 110 = base - 1, 111 and 4 bits = any k.
    """
    if k_field == "4 bits":
        return [4.0] * (RICE_K_MAX + 1)
    if k_field == "3 bits":
        return [3.0 if k < 8 else math.inf for k in range(RICE_K_MAX + 1)]
    base = eps_k_base(case)
    short = {base: 1.0, base + 1: 2.0, base - 1: 3.0}
    return [short.get(k, 7.0) for k in range(RICE_K_MAX + 1)]


@dataclass(frozen=True)
class StaticRice:
    """A per-polyline Rice code: the predictors to choose among (an int q: q/4 of the previous
    step; "turn": 3/4 of it turned by 2π/K either way, 1 bit; a choice among several costs 2
    more bits), the k field, the count as 10 bits or Exp-Golomb of ``count_order``, the start
    offsets as varlen or Exp-Golomb of ``start_order``, and where a closed ring starts: at its
    first vertex ("no"), wherever is cheapest ("all", K trials), where `one_pass_start` puts it
    ("one pass"), or after its longest step ("longest")."""

    predictors: tuple[int | str, ...] = (3,)
    k_field: str = "4 bits"
    count_order: int | None = None
    start_order: int | None = None
    rotate: str = "no"


#: "turn" in fixed point: the previous step times 3/4 and turned by 2π/K, in 1/2^14
TURN_BITS = 14


def turn_factors(k_count: int) -> tuple[int, int]:
    """(cos, sin) of 2π/K times 3/4, in 1/2^14 (a v3 spec would tabulate them per K)."""
    angle = 2 * math.pi / k_count
    scale = 0.75 * (1 << TURN_BITS)
    return round(scale * math.cos(angle)), round(scale * math.sin(angle))


def _rice_costs(z: np.ndarray, field: list[float]) -> np.ndarray:
    """Fewest bits of each row's k field + Rice codes over k (z: R x (K - 1) codes)."""
    escape = ESCAPE_ONES + 4 + np.frexp((z + 1).astype(np.float64))[1]
    best = np.full(len(z), math.inf)
    for k, field_bits in enumerate(field):
        if field_bits < math.inf:
            q = z >> k
            cost = np.where(q < ESCAPE_ONES, q + 1 + k, escape).sum(axis=1) + field_bits
            best = np.minimum(best, cost)
    return best


def _zig(r: np.ndarray) -> np.ndarray:
    return np.where(r >= 0, 2 * r, -2 * r - 1)


def _predicted_costs(
    rows_x: np.ndarray,
    rows_y: np.ndarray,
    predictor: int | str,
    field: list[float],
    orientation: int | None = None,
) -> np.ndarray:
    dx, dy = np.diff(rows_x, axis=1), np.diff(rows_y, axis=1)
    if predictor != "turn":
        rx, ry = dx.copy(), dy.copy()
        rx[:, 1:] -= (predictor * dx[:, :-1]) >> 2
        ry[:, 1:] -= (predictor * dy[:, :-1]) >> 2
        return _rice_costs(_zig(rx), field) + _rice_costs(_zig(ry), field)
    c, s = turn_factors(rows_x.shape[1])
    half = 1 << (TURN_BITS - 1)
    best = np.full(len(rows_x), math.inf)
    for sn in (s, -s) if orientation is None else (s * orientation,):  # one header bit
        rx, ry = dx.copy(), dy.copy()
        rx[:, 1:] -= (c * dx[:, :-1] - sn * dy[:, :-1] + half) >> TURN_BITS
        ry[:, 1:] -= (sn * dx[:, :-1] + c * dy[:, :-1] + half) >> TURN_BITS
        best = np.minimum(best, _rice_costs(_zig(rx), field) + _rice_costs(_zig(ry), field) + 1)
    return best


def rice_costs(zs: Sequence[int], k: int) -> list[int]:
    """`rice_bits` of every z at one k."""
    if max(zs) >> k < ESCAPE_ONES:
        return [(z >> k) + 1 + k for z in zs]
    return [rice_bits(z, k) for z in zs]


def rice_total(zs: Sequence[int], k: int) -> int:
    """Sum of `rice_bits` over zs at one k."""
    if max(zs) >> k < ESCAPE_ONES:
        return len(zs) * (k + 1) + sum(z >> k for z in zs)
    return sum(rice_bits(z, k) for z in zs)


def _cyclic_codes(
    xs: Sequence[int], ys: Sequence[int], predictor: int | str, orientation: int
) -> tuple[list[int], list[int], list[int], list[int]]:
    """(dx, dy, codes x, codes y) of every step of a closed ring (step j: vertex j to j + 1),
    each residual predicted from the step before it, around the ring."""
    dx = [b - a for a, b in pairwise((*xs, xs[0]))]
    dy = [b - a for a, b in pairwise((*ys, ys[0]))]
    bx, by = dx[-1:] + dx[:-1], dy[-1:] + dy[:-1]
    if predictor == "turn":
        c, s = turn_factors(len(xs))
        s *= orientation
        half = 1 << (TURN_BITS - 1)
        px = [(c * x - s * y + half) >> TURN_BITS for x, y in zip(bx, by, strict=True)]
        py = [(s * x + c * y + half) >> TURN_BITS for x, y in zip(bx, by, strict=True)]
    else:
        px = [(predictor * x) >> 2 for x in bx]
        py = [(predictor * y) >> 2 for y in by]
    cyc_x = [zigzag(d - p) for d, p in zip(dx, px, strict=True)]
    cyc_y = [zigzag(d - p) for d, p in zip(dy, py, strict=True)]
    return dx, dy, cyc_x, cyc_y


def one_pass_start(
    xs: Sequence[int],
    ys: Sequence[int],
    anchor: tuple[int, int],
    choose_k: Callable[[list[int]], int],
    codes: tuple[list[int], list[int], list[int], list[int]],
) -> int:
    """The first vertex that makes a closed ring cheapest, in one pass, with each axis' k
    fixed at the best k of the whole cycle: starting at s leaves out the closing step s - 1's
    code and codes step s whole instead of its residual."""
    dx, dy, cyc_x, cyc_y = codes
    cost = [0] * len(xs)
    for steps, cyc, origin, values in ((dx, cyc_x, anchor[0], xs), (dy, cyc_y, anchor[1], ys)):
        k = choose_k(cyc)
        raw = rice_costs([zigzag(d) for d in steps], k)
        coded = rice_costs(cyc, k)
        cost = [
            c + r - a - b + 5 + (zigzag(v - origin) + 1).bit_length()
            for c, r, a, b, v in zip(cost, raw, coded, coded[-1:] + coded[:-1], values, strict=True)
        ]
    return min(range(len(xs)), key=cost.__getitem__)


def choose_ring_start(
    xs: Sequence[int],
    ys: Sequence[int],
    anchor: tuple[int, int],
    predictors: Sequence[int | str],
    choose_k: Callable[[list[int]], int],
) -> tuple[int, int | str, int]:
    """(first vertex, predictor, orientation) for a closed ring: the predictor and orientation
    whose codes around the whole ring are cheapest, then `one_pass_start` with them."""
    options = []
    for predictor in predictors:
        for orientation in (1, -1) if predictor == "turn" else (1,):
            codes = _cyclic_codes(xs, ys, predictor, orientation)
            total = sum(rice_total(c, choose_k(c)) for c in codes[2:])
            options.append((total, len(options), predictor, orientation, codes))
    _, _, predictor, orientation, codes = min(options, key=lambda o: o[:2])
    first = one_pass_start(xs, ys, anchor, choose_k, codes)
    return first, predictor, orientation


def _full_search_k(field: list[float]) -> Callable[[list[int]], int]:
    return lambda zs: min(range(len(field)), key=lambda k: field[k] + rice_total(zs, k))


@lru_cache(maxsize=8192)
def _body_bits(
    case: Case, predictors: tuple[int | str, ...], k_field: str, rotate: str
) -> tuple[list[int], list[float]]:
    """(first vertex, k fields + codes) of each start the encoder may choose."""
    k_count = len(case.xs)
    xs = np.array(case.xs, dtype=np.int64)
    ys = np.array(case.ys, dtype=np.int64)
    firsts = [0]
    if case.closed and k_count > 2 and rotate == "all":
        firsts = list(range(k_count))
    elif case.closed and k_count > 2 and rotate == "longest":
        steps = np.abs(np.diff(xs, append=xs[:1])) + np.abs(np.diff(ys, append=ys[:1]))
        firsts = [(int(np.argmax(steps)) + 1) % k_count]  # that step closes the ring
    elif case.closed and k_count > 2 and rotate == "one pass":
        choose = _full_search_k(k_field_costs(case, k_field))
        first, predictor, orientation = choose_ring_start(
            case.xs, case.ys, (case.anchor_x, case.anchor_y), predictors, choose
        )
        rows_x, rows_y = xs[None, first:], ys[None, first:]
        rows_x = np.concatenate([rows_x, xs[None, :first]], axis=1)
        rows_y = np.concatenate([rows_y, ys[None, :first]], axis=1)
        field = k_field_costs(case, k_field)
        body = _predicted_costs(rows_x, rows_y, predictor, field, orientation)
        return [first], (body + (2 if len(predictors) > 1 else 0)).tolist()
    index = (np.array(firsts)[:, None] + np.arange(k_count)[None, :]) % k_count
    rows_x, rows_y = xs[index], ys[index]
    field = k_field_costs(case, k_field)
    body = np.full(len(firsts), math.inf)
    for predictor in predictors:
        body = np.minimum(body, _predicted_costs(rows_x, rows_y, predictor, field))
    return firsts, (body + (2 if len(predictors) > 1 else 0)).tolist()


def static_rice_bits(case: Case, code: StaticRice) -> int:
    k_count = len(case.xs)
    count = 10 if code.count_order is None else exp_golomb_bits(k_count - 1, code.count_order)
    header = 1 + count

    def start(first: int) -> int:
        sx = zigzag(case.xs[first] - case.anchor_x)
        sy = zigzag(case.ys[first] - case.anchor_y)
        if code.start_order is None:
            return varlen_bits(sx) + varlen_bits(sy)
        return exp_golomb_bits(sx, code.start_order) + exp_golomb_bits(sy, code.start_order)

    if k_count == 1:
        return header + start(0)
    firsts, body = _body_bits(case, code.predictors, code.k_field, code.rotate)
    return header + int(min(start(s) + b for s, b in zip(firsts, body, strict=True)))


# ----------------------------------------------------------------------------------------------
# c) adaptive Rice: JPEG-LS style running mean per axis (an implemented coder)
# ----------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class AdaptiveRice:
    """k = the smallest k with count << k >= total; both start at (start_total, 1) and are
    halved when count reaches ``halve_at``. With ``joint``, the y code has two states, picked
    by whether the x code of the same step was above x's running mean."""

    start_total: int = 4
    halve_at: int = 16
    joint: bool = False


def _rice_k(total: int, count: int) -> int:
    k = 0
    while (count << k) < total and k < RICE_K_MAX:
        k += 1
    return k


def _rice_string(z: int, k: int) -> str:
    q = z >> k
    if q >= ESCAPE_ONES:
        z1 = format(z + 1, "b")
        return "1" * ESCAPE_ONES + format(len(z1), "05b") + z1[1:]
    return "1" * q + "0" + (format(z & ((1 << k) - 1), f"0{k}b") if k else "")


def adaptive_rice_encode(xs: Sequence[int], ys: Sequence[int], model: AdaptiveRice) -> str:
    """The residual codes of one polyline as a '0'/'1' string."""
    zx = [zigzag(r) for r in residuals(xs, 3)]
    zy = [zigzag(r) for r in residuals(ys, 3)]
    state = [[model.start_total, 1] for _ in range(3)]  # x, y, y after a large x
    out = []
    for a, b in zip(zx, zy, strict=True):
        sx = state[0]
        large = a * sx[1] > sx[0]
        for z, s in ((a, sx), (b, state[2 if model.joint and large else 1])):
            out.append(_rice_string(z, _rice_k(s[0], s[1])))
            _update(s, z, model.halve_at)
    return "".join(out)


def _read_rice(bits: str, pos: int, k: int) -> tuple[int, int]:
    """One Rice code (with its escape) at ``pos``: (z, position after it)."""
    end = bits.find("0", pos, pos + ESCAPE_ONES)
    if end < 0:
        pos += ESCAPE_ONES
        b = int(bits[pos : pos + 5], 2)
        return int("1" + bits[pos + 5 : pos + 4 + b], 2) - 1, pos + 4 + b
    z = ((end - pos) << k) | (int(bits[end + 1 : end + 1 + k], 2) if k else 0)
    return z, end + 1 + k


def _update(s: list[int], z: int, halve_at: int) -> None:
    s[0] += z
    s[1] += 1
    if s[1] >= halve_at:
        s[0] = (s[0] + 1) >> 1
        s[1] >>= 1


def adaptive_rice_decode(
    bits: str, n: int, x0: int, y0: int, model: AdaptiveRice
) -> tuple[list[int], list[int]]:
    """Inverse of `adaptive_rice_encode`: the cells of the polyline starting at (x0, y0)."""
    state = [[model.start_total, 1] for _ in range(3)]
    sx = state[0]
    pos = 0
    rx, ry = [], []
    for _ in range(n):
        a, pos = _read_rice(bits, pos, _rice_k(sx[0], sx[1]))
        sy = state[2 if model.joint and a * sx[1] > sx[0] else 1]
        _update(sx, a, model.halve_at)
        b, pos = _read_rice(bits, pos, _rice_k(sy[0], sy[1]))
        _update(sy, b, model.halve_at)
        rx.append((a >> 1) ^ -(a & 1))
        ry.append((b >> 1) ^ -(b & 1))
    return cells_from(rx, x0, 3), cells_from(ry, y0, 3)


def adaptive_rice_bits(case: Case, model: AdaptiveRice) -> int:
    return start_bits(case) + len(adaptive_rice_encode(case.xs, case.ys, model))


# ----------------------------------------------------------------------------------------------
# c) the v3 candidate as a coder, beside v2 written the same way (for the speed cost)
# ----------------------------------------------------------------------------------------------

#: the Exp-Golomb order of the v3 count (what the tuning seeds choose)
V3_COUNT_ORDER = 6


def _exp_golomb_string(z: int, order: int) -> str:
    m = format((z >> order) + 1, "b")
    return "0" * (len(m) - 1) + m + (format(z & ((1 << order) - 1), f"0{order}b") if order else "")


def _k_string(k: int, base: int) -> str:
    short = {base: "0", base + 1: "10", base - 1: "110"}
    return short.get(k) or "111" + format(k, "04b")


def _turn_residuals(dx: list[int], dy: list[int], c: int, s: int) -> tuple[list[int], list[int]]:
    half = 1 << (TURN_BITS - 1)
    rx, ry = dx[:1], dy[:1]
    for px, py, x, y in zip(dx, dy, dx[1:], dy[1:], strict=False):
        rx.append(x - ((c * px - s * py + half) >> TURN_BITS))
        ry.append(y - ((s * px + c * py + half) >> TURN_BITS))
    return rx, ry


def _best_k(zs: list[int], base: int | None) -> tuple[int, int]:
    """(k, bits incl. the k field): v2 (base None) tries M - 2..M with a 4-bit field, v3 also
    base - 1..base + 1 with the short field."""
    n = len(zs)
    m = ((sum(zs) - max(zs)) // (n - 1) if n > 1 else zs[0]).bit_length()
    ks = set(range(min(max(0, m - 2), RICE_K_MAX), min(m, RICE_K_MAX) + 1))
    if base is not None:
        ks |= {k for k in (base - 1, base, base + 1) if 0 <= k <= RICE_K_MAX}
    best = None
    for k in sorted(ks):
        field = 4 if base is None else len(_k_string(k, base))
        bits = field + rice_total(zs, k)
        if best is None or bits < best[1]:
            best = (k, bits)
    return best


def _v3_body(
    xs: list[int], ys: list[int], anchor: tuple[int, int], base: int, orientation: int
) -> tuple[int, list[str]]:
    """(bits, pieces) of one v3 polyline after its count: starts, orientation, k, codes."""
    pieces = []
    for start, a in ((xs[0], anchor[0]), (ys[0], anchor[1])):
        z1 = format(zigzag(start - a) + 1, "b")
        pieces.append(format(len(z1), "05b") + z1[1:])
    if len(xs) == 1:
        return len(pieces[0]) + len(pieces[1]), pieces
    c, sn = turn_factors(len(xs))
    rx, ry = _turn_residuals(
        [b - a for a, b in pairwise(xs)], [b - a for a, b in pairwise(ys)], c, sn * orientation
    )
    zx, zy = [zigzag(r) for r in rx], [zigzag(r) for r in ry]
    (kx, bx), (ky, by) = _best_k(zx, base), _best_k(zy, base)
    pieces += ["0" if orientation > 0 else "1", _k_string(kx, base), _k_string(ky, base)]
    for a, b in zip(zx, zy, strict=True):
        pieces.append(_rice_string(a, kx))
        pieces.append(_rice_string(b, ky))
    return len(pieces[0]) + len(pieces[1]) + 1 + bx + by, pieces


def stream_encode(
    closed: bool, xs: list[int], ys: list[int], anchor: tuple[int, int], base: int | None
) -> str:
    """One polyline as v2 (``base`` None: exactly codec.bits' stream, unpadded) or as the v3
    candidate (base: the k that eps / gsd predicts): Exp-Golomb count, a closed ring started
    where `choose_ring_start` puts it, the turning predictor with its orientation bit, short
    k fields."""
    k_count = len(xs)
    if base is not None:
        orientation = 1
        if closed and k_count > 2:
            choose = lambda zs: _best_k(zs, base)[0]  # noqa: E731
            first, _, orientation = choose_ring_start(xs, ys, anchor, ("turn",), choose)
            xs, ys = xs[first:] + xs[:first], ys[first:] + ys[:first]
        elif k_count > 1:  # an open line: the cheaper orientation
            orientation = min((1, -1), key=lambda o: _v3_body(xs, ys, anchor, base, o)[0])
        pieces = _v3_body(xs, ys, anchor, base, orientation)[1]
        head = ("1" if closed else "0") + _exp_golomb_string(k_count - 1, V3_COUNT_ORDER)
        return head + "".join(pieces)
    out = ["1" if closed else "0", format(k_count - 1, "010b")]
    for start, a in ((xs[0], anchor[0]), (ys[0], anchor[1])):
        z1 = format(zigzag(start - a) + 1, "b")
        out.append(format(len(z1), "05b") + z1[1:])
    if k_count == 1:
        return "".join(out)
    zx = [zigzag(r) for r in residuals(xs, 3)]
    zy = [zigzag(r) for r in residuals(ys, 3)]
    kx, ky = _best_k(zx, None)[0], _best_k(zy, None)[0]
    out.append(format(kx, "04b") + format(ky, "04b"))
    for a, b in zip(zx, zy, strict=True):
        out.append(_rice_string(a, kx))
        out.append(_rice_string(b, ky))
    return "".join(out)


def _read_k(bits: str, pos: int, base: int) -> tuple[int, int]:
    for code, k in (("0", base), ("10", base + 1), ("110", base - 1)):
        if bits.startswith(code, pos):
            return k, pos + len(code)
    return int(bits[pos + 3 : pos + 7], 2), pos + 7


def stream_decode(
    bits: str, anchor: tuple[int, int], base: int | None
) -> tuple[bool, list[int], list[int]]:
    """Inverse of `stream_encode` (v3: the ring as sent, from the first vertex chosen)."""
    closed = bits[0] == "1"
    pos = 1
    if base is None:
        k_count = int(bits[1:11], 2) + 1
        pos = 11
    else:
        zeros = bits.find("1", pos) - pos
        m_end = pos + 2 * zeros + 1
        low = bits[m_end : m_end + V3_COUNT_ORDER]
        k_count = ((int(bits[pos + zeros : m_end], 2) - 1) << V3_COUNT_ORDER | int(low, 2)) + 1
        pos = m_end + V3_COUNT_ORDER
    starts = []
    for a in anchor:
        b = int(bits[pos : pos + 5], 2)
        starts.append(unzigzag(int("1" + bits[pos + 5 : pos + 4 + b], 2) - 1) + a)
        pos += 4 + b
    x, y = starts
    xs, ys = [x], [y]
    if k_count == 1:
        return closed, xs, ys
    if base is None:
        kx, ky = int(bits[pos : pos + 4], 2), int(bits[pos + 4 : pos + 8], 2)
        pos += 8
        c = s = 0
    else:
        c, s = turn_factors(k_count)
        s = -s if bits[pos] == "1" else s
        kx, pos = _read_k(bits, pos + 1, base)
        ky, pos = _read_k(bits, pos, base)
    half = 1 << (TURN_BITS - 1)
    px = py = 0
    for _ in range(k_count - 1):
        a, pos = _read_rice(bits, pos, kx)
        b, pos = _read_rice(bits, pos, ky)
        if base is None:
            px = ((a >> 1) ^ -(a & 1)) + ((px + px + px) >> 2)
            py = ((b >> 1) ^ -(b & 1)) + ((py + py + py) >> 2)
        else:
            px, py = (
                ((a >> 1) ^ -(a & 1)) + ((c * px - s * py + half) >> TURN_BITS),
                ((b >> 1) ^ -(b & 1)) + ((s * px + c * py + half) >> TURN_BITS),
            )
        x += px
        y += py
        xs.append(x)
        ys.append(y)
    return closed, xs, ys


# ----------------------------------------------------------------------------------------------
# c) an adaptive binary arithmetic coder of the residuals (an implemented coder)
# ----------------------------------------------------------------------------------------------

PROB_BITS = 12
PROB_HALF = 1 << (PROB_BITS - 1)
#: unary positions with their own probability (later ones share the last)
UNARY_CONTEXTS = 12
#: classes of the unary contexts per context rule: none, the previous size on the same axis,
#: the size of the code just before (x before y, the previous y before x), both
CONTEXT_CLASSES = {0: 1, 1: 3, 2: 3, 3: 9}
_TOP = (1 << 32) - 1
_HALF = 1 << 31
_QUARTER = 1 << 30
_THREE_QUARTERS = 3 << 30


@dataclass(frozen=True)
class ArithModel:
    """Each zigzag code z is binarised as the unary size b = bit_length(z) (context coded: axis,
    class, position), the bit below the leading one (context: axis, b), the rest at p = 1/2.
    Probabilities are 12-bit P(1), moved by 1/2^shift of the error after each bit, starting
    flat or from ``initial`` (frequencies counted on the tuning seeds)."""

    shift: int = 4
    context: int = 0
    initial: tuple[int, ...] | None = None

    @property
    def table_size(self) -> int:
        return (2 * CONTEXT_CLASSES[self.context] + 2) * UNARY_CONTEXTS

    def probabilities(self) -> list[int]:
        return list(self.initial) if self.initial else [PROB_HALF] * self.table_size


def _context_class(rule: int, same_axis_b: int, last_b: int) -> int:
    if rule == 0:
        return 0
    if rule == 1:
        return min(same_axis_b, 2)
    if rule == 2:
        return min(last_b, 2)
    return 3 * min(same_axis_b, 2) + min(last_b, 2)


def _decisions(zx: Sequence[int], zy: Sequence[int], model: ArithModel):
    """(context index or -1 for p = 1/2, bit) of every binary decision, in coding order."""
    classes = CONTEXT_CLASSES[model.context]
    mantissa_base = 2 * classes * UNARY_CONTEXTS
    prev_b = [0, 0]
    last_b = 0
    for a, b in zip(zx, zy, strict=True):
        for axis, z in ((0, a), (1, b)):
            size = z.bit_length()
            base = axis * classes + _context_class(model.context, prev_b[axis], last_b)
            base *= UNARY_CONTEXTS
            for j in range(size):
                yield base + min(j, UNARY_CONTEXTS - 1), 1
            yield base + min(size, UNARY_CONTEXTS - 1), 0
            if size >= 2:
                yield (
                    mantissa_base + axis * UNARY_CONTEXTS + min(size, UNARY_CONTEXTS - 1),
                    (z >> (size - 2)) & 1,
                )
                for j in range(size - 3, -1, -1):
                    yield -1, (z >> j) & 1
            prev_b[axis] = size
            last_b = size


class _ArithEncoder:
    """A binary arithmetic coder on 32-bit integers, bits out as one Python integer."""

    def __init__(self) -> None:
        self.low, self.high, self.pending = 0, _TOP, 0
        self.out, self.nbits = 0, 0

    def _emit(self, bit: int) -> None:
        n = self.pending + 1
        self.out = (self.out << n) | ((1 << (n - 1)) if bit else ((1 << (n - 1)) - 1))
        self.nbits += n
        self.pending = 0

    def code(self, bit: int, p1: int) -> None:
        low, high = self.low, self.high
        split = low + (((high - low + 1) * p1) >> PROB_BITS)
        if bit:
            high = split - 1
        else:
            low = split
        while True:
            if high < _HALF:
                self._emit(0)
            elif low >= _HALF:
                self._emit(1)
                low -= _HALF
                high -= _HALF
            elif low >= _QUARTER and high < _THREE_QUARTERS:
                self.pending += 1
                low -= _QUARTER
                high -= _QUARTER
            else:
                break
            low += low
            high += high + 1
        self.low, self.high = low, high

    def finish(self) -> tuple[int, int]:
        """(value, bits): the final interval's point with the fewest bits, the trailing zeros
        dropped (a decoder reads zeros past the end of the stream)."""
        self.pending += 1
        self._emit(0 if self.low < _QUARTER else 1)
        out, nbits = self.out, self.nbits
        if out == 0:
            return 0, 0
        zeros = (out & -out).bit_length() - 1
        return out >> zeros, nbits - zeros


class _ArithDecoder:
    def __init__(self, value: int, nbits: int) -> None:
        self.bits = [(value >> (nbits - 1 - i)) & 1 for i in range(nbits)]
        self.pos = 32
        self.value = sum(b << (31 - i) for i, b in enumerate(self.bits[:32]))
        self.low, self.high = 0, _TOP

    def code(self, p1: int) -> int:
        low, high, value = self.low, self.high, self.value
        split = low + (((high - low + 1) * p1) >> PROB_BITS)
        if value < split:
            bit = 1
            high = split - 1
        else:
            bit = 0
            low = split
        bits, pos = self.bits, self.pos
        while True:
            if high < _HALF:
                pass
            elif low >= _HALF:
                low -= _HALF
                high -= _HALF
                value -= _HALF
            elif low >= _QUARTER and high < _THREE_QUARTERS:
                low -= _QUARTER
                high -= _QUARTER
                value -= _QUARTER
            else:
                break
            low += low
            high += high + 1
            value += value + (bits[pos] if pos < len(bits) else 0)
            pos += 1
        self.low, self.high, self.value, self.pos = low, high, value, pos
        return bit


def arith_encode(xs: Sequence[int], ys: Sequence[int], model: ArithModel) -> tuple[int, int]:
    """(value, bits) of the residual codes of one polyline."""
    zx = [zigzag(r) for r in residuals(xs, 3)]
    zy = [zigzag(r) for r in residuals(ys, 3)]
    probs = model.probabilities()
    shift = model.shift
    enc = _ArithEncoder()
    for index, bit in _decisions(zx, zy, model):
        if index < 0:
            enc.code(bit, PROB_HALF)
            continue
        p = probs[index]
        enc.code(bit, p)
        probs[index] = p + (((1 << PROB_BITS) - p) >> shift) if bit else p - (p >> shift)
    return enc.finish()


def arith_decode(
    value: int, nbits: int, n: int, x0: int, y0: int, model: ArithModel
) -> tuple[list[int], list[int]]:
    """Inverse of `arith_encode`: the cells of the polyline starting at (x0, y0)."""
    probs = model.probabilities()
    shift = model.shift
    dec = _ArithDecoder(value, nbits)
    classes = CONTEXT_CLASSES[model.context]
    mantissa_base = 2 * classes * UNARY_CONTEXTS
    prev_b = [0, 0]
    last_b = 0
    out: tuple[list[int], list[int]] = ([], [])
    for _ in range(n):
        for axis in (0, 1):
            base = axis * classes + _context_class(model.context, prev_b[axis], last_b)
            base *= UNARY_CONTEXTS
            size = 0
            while True:
                index = base + min(size, UNARY_CONTEXTS - 1)
                p = probs[index]
                bit = dec.code(p)
                probs[index] = p + (((1 << PROB_BITS) - p) >> shift) if bit else p - (p >> shift)
                if not bit:
                    break
                size += 1
            z = 0 if size == 0 else 1
            if size >= 2:
                index = mantissa_base + axis * UNARY_CONTEXTS + min(size, UNARY_CONTEXTS - 1)
                p = probs[index]
                bit = dec.code(p)
                probs[index] = p + (((1 << PROB_BITS) - p) >> shift) if bit else p - (p >> shift)
                z = 2 | bit
                for _ in range(size - 2):
                    z = (z << 1) | dec.code(PROB_HALF)
            out[axis].append((z >> 1) ^ -(z & 1))
            prev_b[axis] = size
            last_b = size
    return cells_from(out[0], x0, 3), cells_from(out[1], y0, 3)


def arith_bits(case: Case, model: ArithModel) -> int:
    return start_bits(case) + arith_encode(case.xs, case.ys, model)[1]


def trained_probabilities(cases: Sequence[Case], context: int) -> tuple[int, ...]:
    """P(1) of every context over the cases' decisions (the tuning seeds' frequencies)."""
    size = ArithModel(context=context).table_size
    ones, total = [0] * size, [0] * size
    for case in cases:
        zx = [zigzag(r) for r in residuals(case.xs, 3)]
        zy = [zigzag(r) for r in residuals(case.ys, 3)]
        for index, bit in _decisions(zx, zy, ArithModel(context=context)):
            if index >= 0:
                ones[index] += bit
                total[index] += 1
    top = (1 << PROB_BITS) - 16
    return tuple(
        min(top, max(16, round((1 << PROB_BITS) * (o + 0.4) / (t + 0.8))))
        for o, t in zip(ones, total, strict=True)
    )


# ----------------------------------------------------------------------------------------------
# the study: variants, tuning on some seeds, figures on others
# ----------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Variant:
    """A way to code the polylines: ``bits(case, params)`` is one front's stream bits (headers
    included, before the padding), ``candidates(tuning cases)`` the parameters to choose among."""

    name: str
    kind: str  # "current", "encoder-only" or "format"
    bits: Callable[[Case, object], int]
    candidates: Callable[[Sequence[Case]], list[object]]


def _fixed(params: object) -> Callable[[Sequence[Case]], list[object]]:
    return lambda _cases: [params]


def _arith_candidates(cases: Sequence[Case]) -> list[object]:
    out: list[object] = []
    for context in CONTEXT_CLASSES:
        trained = trained_probabilities(cases, context)
        for shift in (4, 5):
            out.append(ArithModel(shift, context))
            out.append(ArithModel(shift, context, trained))
    return out


def _adaptive_candidates(joint: bool) -> Callable[[Sequence[Case]], list[object]]:
    return lambda _cases: [
        AdaptiveRice(start, halve, joint)
        for start in (2, 4, 8, 16, 32)
        for halve in (8, 16, 32, 64)
    ]


PREDICTORS = (0, 2, 3, 4)
COUNT_ORDERS = (2, 3, 4, 5, 6)
START_ORDERS = (3, 4, 5, 6, 7, 8)


def _static(**fields: object) -> Callable[[Sequence[Case]], list[object]]:
    """StaticRice candidates: ``fields`` fixed, and a grid over the Exp-Golomb orders when
    ``count_order`` or ``start_order`` is given as "tuned"."""
    counts = COUNT_ORDERS if fields.get("count_order") == "tuned" else (fields.get("count_order"),)
    starts = START_ORDERS if fields.get("start_order") == "tuned" else (fields.get("start_order"),)
    rest = {k: v for k, v in fields.items() if k not in ("count_order", "start_order")}
    return lambda _cases: [
        StaticRice(count_order=c, start_order=s, **rest) for c in counts for s in starts
    ]


V3_NAME = "v3: turn+k eps/gsd+count+ring"
#: what the combined Rice variants change
_V3 = {
    "predictors": ("turn",),
    "k_field": "eps/gsd",
    "count_order": "tuned",
    "rotate": "one pass",
}
_V3_PRED = {**_V3, "predictors": PREDICTORS}


def _rice_variant(name: str, kind: str, **fields: object) -> Variant:
    return Variant(name, kind, static_rice_bits, _static(**fields))


VARIANTS: tuple[Variant, ...] = (
    Variant("current (v2, codec.encoded_size)", "current", current_bits, _fixed(None)),
    _rice_variant("k searched 0..15", "encoder-only"),
    _rice_variant("k 0..15, ring start: cheapest", "encoder-only", rotate="all"),
    _rice_variant("k 0..15, ring start: one pass", "encoder-only", rotate="one pass"),
    _rice_variant("k 0..15, ring start: longest", "encoder-only", rotate="longest"),
    _rice_variant("k as 3 bits", "format", k_field="3 bits"),
    _rice_variant("k from eps/gsd (1-7 bits)", "format", k_field="eps/gsd"),
    _rice_variant("predictor choice (2 bits)", "format", predictors=PREDICTORS),
    _rice_variant("turning predictor (1 bit)", "format", predictors=("turn",)),
    _rice_variant("count as Exp-Golomb", "format", count_order="tuned"),
    _rice_variant("start as Exp-Golomb *", "format", start_order="tuned"),
    Variant(
        "adaptive Rice (no k field)", "format", adaptive_rice_bits, _adaptive_candidates(False)
    ),
    Variant("adaptive Rice + joint ctx", "format", adaptive_rice_bits, _adaptive_candidates(True)),
    Variant("arithmetic coder", "format", arith_bits, _arith_candidates),
    _rice_variant(V3_NAME, "format", **_V3),
    _rice_variant("v3, ring start: cheapest", "format", **{**_V3, "rotate": "all"}),
    _rice_variant("v3, ring start: longest", "format", **{**_V3, "rotate": "longest"}),
    _rice_variant("v3, ring start: first", "format", **{**_V3, "rotate": "no"}),
    _rice_variant("v3, 3/4 predictor", "format", **{**_V3, "predictors": (3,)}),
    _rice_variant("v3, predictor choice", "format", **_V3_PRED),
    _rice_variant("v3, k 4 bits", "format", **{**_V3, "k_field": "4 bits"}),
    _rice_variant("v3, count 10 bits", "format", **{**_V3, "count_order": None}),
    _rice_variant("v3 + start Exp-Golomb *", "format", **{**_V3, "start_order": "tuned"}),
)


def payload_bytes(stream_bits: int) -> int:
    """The count byte and the stream padded to a byte (one polyline per message)."""
    return 1 + (stream_bits + 7) // 8


def summarise(cases: Sequence[Case], bits: Sequence[int]) -> dict[str, object]:
    payload = [payload_bytes(b) for b in bits]
    ratios = [p / c.twkb_decimal_bytes for p, c in zip(payload, cases, strict=True)]
    worst = max(range(len(cases)), key=ratios.__getitem__)
    seed_worst: dict[int, float] = {}
    for c, r in zip(cases, ratios, strict=True):
        seed_worst[c.seed] = max(r, seed_worst.get(c.seed, 0.0))
    vertices = sum(len(c.xs) for c in cases)
    return {
        "bits": sum(bits),
        "bits_per_vertex": sum(bits) / vertices,
        "payload_bytes": sum(payload),
        "ratio_total": sum(payload) / sum(c.twkb_decimal_bytes for c in cases),
        "ratio_worst": ratios[worst],
        "worst_front": cases[worst].label,
        "worst_bytes": f"{payload[worst]}/{cases[worst].twkb_decimal_bytes}",
        "fronts_over_goal": sum(r > GOAL_TWKB_DECIMAL_WORST for r in ratios),
        "fronts": len(cases),
        "seeds_meeting_goal": sum(r <= GOAL_TWKB_DECIMAL_WORST for r in seed_worst.values()),
        "seeds": len(seed_worst),
    }


def describe(params: object) -> str:
    if isinstance(params, AdaptiveRice):
        return f"start {params.start_total}, halve at {params.halve_at}"
    if isinstance(params, ArithModel):
        init = "trained" if params.initial else "flat"
        return f"shift {params.shift}, ctx {params.context}, {init}"
    if isinstance(params, StaticRice):
        parts = []
        if params.count_order is not None:
            parts.append(f"count order {params.count_order}")
        if params.start_order is not None:
            parts.append(f"start order {params.start_order}")
        return ", ".join(parts)
    return ""


def study_variant(
    variant: Variant, tune: Sequence[Case], held: Sequence[Case]
) -> dict[str, object]:
    candidates = variant.candidates(tune)
    scored = [(sum(variant.bits(c, p) for c in tune), i) for i, p in enumerate(candidates)]
    params = candidates[min(scored)[1]]
    return {
        "variant": variant.name,
        "kind": variant.kind,
        "params": describe(params),
        "candidates": len(candidates),
        "tune": summarise(tune, [variant.bits(c, params) for c in tune]),
        "held_out": summarise(held, [variant.bits(c, params) for c in held]),
        "_params": params,
    }


def check_current(cases: Sequence[Case]) -> dict[str, int]:
    """The spec model of version 2 against the codec: stream bits (codec.bits) and payload
    bytes (codec.encoded_size), front by front."""
    same_bits = same_bytes = 0
    for c in cases:
        model = current_bits(c)
        real = codec_bits.polylines_bit_count(
            [(c.closed, list(c.xs), list(c.ys))], c.anchor_x, c.anchor_y
        )
        same_bits += model == real
        same_bytes += payload_bytes(model) == c.payload_bytes
    return {"fronts": len(cases), "same_bits": same_bits, "same_payload_bytes": same_bytes}


def check_round_trips(cases: Sequence[Case], results: Sequence[dict[str, object]]) -> dict:
    """Decode what the implemented coders encoded, with the chosen parameters."""
    out = {}
    for result in results:
        params = result["_params"]
        ok = 0
        for c in cases:
            n = len(c.xs) - 1
            x0, y0 = c.xs[0], c.ys[0]
            if isinstance(params, AdaptiveRice):
                bits = adaptive_rice_encode(c.xs, c.ys, params)
                got = adaptive_rice_decode(bits, n, x0, y0, params)
            elif isinstance(params, ArithModel):
                value, nbits = arith_encode(c.xs, c.ys, params)
                got = arith_decode(value, nbits, n, x0, y0, params)
            else:
                break
            ok += got == (list(c.xs), list(c.ys))
        else:
            out[result["variant"]] = f"{ok}/{len(cases)}"
    return out


def _padded(bits: str) -> bytes:
    pad = -len(bits) % 8
    return int(bits + "0" * pad, 2).to_bytes((len(bits) + pad) // 8, "big") if bits else b""


def check_streams(cases: Sequence[Case]) -> dict[str, object]:
    """The study's v2 stream coder against codec.bits (the same bytes), and its v3 candidate:
    round trips (the ring as sent: a rotation of the one given) and bits against the model."""
    same_v2 = v3_trips = 0
    v3_bits = v3_model = 0
    model = StaticRice(("turn",), "eps/gsd", V3_COUNT_ORDER, None, "one pass")
    for c in cases:
        xs, ys, anchor = list(c.xs), list(c.ys), (c.anchor_x, c.anchor_y)
        v2 = stream_encode(c.closed, xs, ys, anchor, None)
        same_v2 += _padded(v2) == codec_bits.pack_polylines([(c.closed, xs, ys)], *anchor)
        base = eps_k_base(c)
        v3 = stream_encode(c.closed, xs, ys, anchor, base)
        closed, got_x, got_y = stream_decode(v3, anchor, base)
        ring, got = list(zip(xs, ys, strict=True)), list(zip(got_x, got_y, strict=True))
        v3_trips += closed == c.closed and any(
            ring[i:] + ring[:i] == got for i, p in enumerate(ring) if p == got[0]
        )
        v3_bits += len(v3)
        v3_model += static_rice_bits(c, model)
    n = len(cases)
    return {
        "v2_same_bytes": f"{same_v2}/{n}",
        "v3_round_trips": f"{v3_trips}/{n}",
        "v3_coder_bits": v3_bits,
        "v3_model_bits": v3_model,
    }


# ----------------------------------------------------------------------------------------------
# speed at K = 64, interleaved with the polyline package and the codec
# ----------------------------------------------------------------------------------------------


def _cpu_us(fn: Callable[[], object], loops: int) -> float:
    start = time.process_time_ns()
    for _ in range(loops):
        fn()
    return (time.process_time_ns() - start) / loops / 1000


def _median_p95(samples: list[float]) -> tuple[float, float]:
    ordered = sorted(samples)
    return statistics.median(ordered), ordered[max(0, math.ceil(0.95 * len(ordered)) - 1)]


def timing(results: Sequence[dict[str, object]], samples: int, loops: int) -> list[dict]:
    """CPU µs of encode + decode at K = 64: the polyline package, the codec (whole frame, and its
    bit stream alone, codec.bits) and the study's coders (bit stream alone)."""
    front = front_with_k(7, TIMING_K)
    msg = guidance_for(front)
    frame = codec.encode(msg)
    xy = cells(front)
    xs, ys = [x for x, _ in xy], [y for _, y in xy]
    n, x0, y0 = len(xs) - 1, xs[0], ys[0]
    gpts = google_points(xy)
    gtext = gpolyline.encode(gpts, 5)
    grid = [(True, xs, ys)]
    stream = codec_bits.pack_polylines(grid)
    pairs: dict[str, tuple[Callable[[], object], Callable[[], object]]] = {
        "polyline package": (lambda: gpolyline.encode(gpts, 5), lambda: gpolyline.decode(gtext, 5)),
        "codec.encode + decode (v2 frame)": (
            lambda: codec.encode(msg),
            lambda: codec.decode(frame),
        ),
        "codec.bits pack + unpack (v2 stream)": (
            lambda: codec_bits.pack_polylines(grid),
            lambda: codec_bits.unpack_polylines(stream, 1),
        ),
    }
    base = min(
        RICE_K_MAX, (round(front.eps_m * 1000) // round(front.gsd_m * 1000)).bit_length() + 2
    )
    anchor = (
        anchor_cell(round(msg.pose.x_m * 100) / 100, front.gsd_m),
        anchor_cell(round(msg.pose.y_m * 100) / 100, front.gsd_m),
    )
    for name, b in (("v2 stream, study's plain Python", None), ("v3 candidate, same style", base)):
        text = stream_encode(True, xs, ys, anchor, b)
        pairs[name] = (
            lambda b=b: stream_encode(True, xs, ys, anchor, b),
            lambda b=b, t=text: stream_decode(t, anchor, b),
        )
    for result in results:
        params = result["_params"]
        if isinstance(params, AdaptiveRice):
            text = adaptive_rice_encode(xs, ys, params)
            pairs[result["variant"]] = (
                lambda p=params: adaptive_rice_encode(xs, ys, p),
                lambda p=params, t=text: adaptive_rice_decode(t, n, x0, y0, p),
            )
        elif isinstance(params, ArithModel):
            value, nbits = arith_encode(xs, ys, params)
            pairs[result["variant"]] = (
                lambda p=params: arith_encode(xs, ys, p),
                lambda p=params, v=value, b=nbits: arith_decode(v, b, n, x0, y0, p),
            )
    for enc, dec in pairs.values():
        enc(), dec()  # warm up
    got: dict[str, list[tuple[float, float]]] = {name: [] for name in pairs}
    for _ in range(samples):  # interleaved: every coder sees the same load
        for name, (enc, dec) in pairs.items():
            got[name].append((_cpu_us(enc, loops), _cpu_us(dec, loops)))
    base = [e + d for e, d in got["polyline package"]]
    rows = []
    for name, values in got.items():
        both = [e + d for e, d in values]
        median, p95 = _median_p95(both)
        ratio = statistics.median(v / b for v, b in zip(both, base, strict=True))
        rows.append(
            {
                "coder": name,
                "encode_median_us": statistics.median(e for e, _ in values),
                "decode_median_us": statistics.median(d for _, d in values),
                "median_us": median,
                "p95_us": p95,
                "ratio": ratio,
            }
        )
    return rows


# ----------------------------------------------------------------------------------------------
# report
# ----------------------------------------------------------------------------------------------


def run(tune_seeds: Sequence[int], held_seeds: Sequence[int], samples: int) -> dict[str, object]:
    tune = [c for s in tune_seeds for c in cases_for(s)]
    held = [c for s in held_seeds for c in cases_for(s)]
    results = [study_variant(v, tune, held) for v in VARIANTS]
    speed = timing(results, samples, loops=10)
    by_name = {row["coder"]: row for row in speed}
    by_name[VARIANTS[0].name] = by_name["codec.encode + decode (v2 frame)"]
    by_name[V3_NAME] = by_name["v3 candidate, same style"]
    for result in results:
        row = by_name.get(result["variant"])
        result["us_per_k64"] = None if row is None else row["median_us"]
    return {
        "tune_seeds": list(tune_seeds),
        "held_out_seeds": list(held_seeds),
        "check_current": check_current(tune + held),
        "round_trips": check_round_trips(held, results),
        "streams": check_streams(held),
        "variants": [{k: v for k, v in r.items() if k != "_params"} for r in results],
        "timing_k64": speed,
        "samples": samples,
    }


def combinations(tune_seeds: Sequence[int], held_seeds: Sequence[int]) -> list[dict]:
    """Every subset of the v3 changes (ring start in one pass, turning predictor, k from
    eps/gsd, count as Exp-Golomb of order `V3_COUNT_ORDER`), on both seed sets."""
    tune = [c for s in tune_seeds for c in cases_for(s)]
    held = [c for s in held_seeds for c in cases_for(s)]
    rows = []
    for rotate, predictor, k_field, count in product(
        ("no", "one pass"), (3, "turn"), ("4 bits", "eps/gsd"), (None, V3_COUNT_ORDER)
    ):
        code = StaticRice((predictor,), k_field, count, None, rotate)
        changes = [
            name
            for name, on in (
                ("ring start", rotate != "no"),
                ("turn", predictor == "turn"),
                ("k eps/gsd", k_field != "4 bits"),
                ("count EG", count is not None),
            )
            if on
        ]
        rows.append(
            {
                "changes": " + ".join(changes) or "none (v2, k 0..15)",
                "tune": summarise(tune, [static_rice_bits(c, code) for c in tune]),
                "held_out": summarise(held, [static_rice_bits(c, code) for c in held]),
            }
        )
    return rows


def print_combinations(rows: Sequence[dict]) -> None:
    print("the v3 changes in every combination (worst front / twkbD, fronts over the goal):")
    table = [
        ["changes", "tune worst", f">{GOAL_TWKB_DECIMAL_WORST:g}", "held-out worst", ">", "bits"]
    ]
    for r in rows:
        t, h = r["tune"], r["held_out"]
        table.append(
            [
                r["changes"],
                f"{t['ratio_worst']:.3f}",
                f"{t['fronts_over_goal']}/{t['fronts']}",
                f"{h['ratio_worst']:.3f}",
                f"{h['fronts_over_goal']}/{h['fronts']}",
                str(h["bits"]),
            ]
        )
    for line in format_table(table):
        print(line)


def _seeds(seeds: Sequence[int]) -> str:
    return f"{seeds[0]}-{seeds[-1]}" if len(seeds) > 1 else str(seeds[0])


def print_report(result: dict[str, object]) -> None:
    tune_s, held_s = _seeds(result["tune_seeds"]), _seeds(result["held_out_seeds"])
    print(
        f"codec payload study: parameters chosen on seeds {tune_s} (fewest bits), figures on "
        f"held-out seeds {held_s}; payload = count byte + stream padded to a byte"
    )
    rows = [
        [
            "variant",
            "kind",
            f"tune {tune_s} /twkbD",
            "worst",
            f">{GOAL_TWKB_DECIMAL_WORST:g}",
            "held-out bits",
            "b/v",
            "/twkbD",
            "worst",
            "front",
            "bytes",
            f">{GOAL_TWKB_DECIMAL_WORST:g}",
            "seeds met",
            "µs K=64",
        ]
    ]
    for r in result["variants"]:
        t, h = r["tune"], r["held_out"]
        us = r["us_per_k64"]
        rows.append(
            [
                r["variant"],
                r["kind"],
                f"{t['ratio_total']:.3f}",
                f"{t['ratio_worst']:.3f}",
                f"{t['fronts_over_goal']}/{t['fronts']}",
                str(h["bits"]),
                f"{h['bits_per_vertex']:.2f}",
                f"{h['ratio_total']:.3f}",
                f"{h['ratio_worst']:.3f}",
                h["worst_front"],
                h["worst_bytes"],
                f"{h['fronts_over_goal']}/{h['fronts']}",
                f"{h['seeds_meeting_goal']}/{h['seeds']}",
                "-" if us is None else f"{us:.0f}",
            ]
        )
    for line in format_table(rows):
        print(line)
    print(
        "µs K=64: encode + decode, median; the current row is codec.encode + decode (whole frame,\n"
        "fast path), the others the study's plain-Python stream coders: compare like with like\n"
        "in the timing table below (v2 and v3 stream coders written the same way)"
    )
    for r in result["variants"]:
        if r["params"]:
            print(
                f"  {r['variant']}: {r['params']} (best of {r['candidates']} on the tuning seeds)"
            )
    check = result["check_current"]
    print(
        f"spec model of v2 = codec.bits stream bits on {check['same_bits']}/{check['fronts']} "
        f"fronts, = codec.encoded_size payload on {check['same_payload_bytes']}/{check['fronts']}"
    )
    trips = ", ".join(f"{k} {v}" for k, v in result["round_trips"].items())
    print(f"round trips (decoded = encoded cells, held-out fronts): {trips}")
    st = result["streams"]
    print(
        f"study's v2 stream coder = codec.bits bytes on {st['v2_same_bytes']} held-out fronts; "
        f"v3 candidate coder: round trips {st['v3_round_trips']}, {st['v3_coder_bits']} bits "
        f"(cost model: {st['v3_model_bits']})"
    )
    for r in result["variants"]:
        h = r["held_out"]["ratio_worst"]
        print(f"{r['variant']}: worst front {h:.3f} ({goal_mark(h, GOAL_TWKB_DECIMAL_WORST)})")
    bound = GOAL_RATIO_VS_POLYLINE[str(TIMING_K)]
    print(
        f"\nencode + decode at K = {TIMING_K}, CPU µs, median / p95 of {result['samples']} "
        f"interleaved samples; ratio = median of coder / polyline package (speed goal <= {bound:g})"
    )
    rows = [["coder", "encode", "decode", "e+d median", "e+d p95", "ratio"]]
    for row in result["timing_k64"]:
        rows.append(
            [
                row["coder"],
                f"{row['encode_median_us']:.1f}",
                f"{row['decode_median_us']:.1f}",
                f"{row['median_us']:.1f}",
                f"{row['p95_us']:.1f}",
                f"{row['ratio']:.2f}",
            ]
        )
    for line in format_table(rows):
        print(line)
    print(
        "the study's coders and codec.bits code the bit stream alone (cells in, cells out);\n"
        "codec.encode + decode is the whole frame (header, CRC, metres <-> cells) on the fast path"
    )


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="python -m bench.codec_payload_study", description=description(__doc__)
    )
    parser.add_argument(
        "--quick", action="store_true", help="one tuning and one held-out seed, few samples"
    )
    parser.add_argument(
        "--json", action="store_true", help="print one JSON document instead of tables"
    )
    parser.add_argument(
        "--combinations",
        action="store_true",
        help="only the table of every subset of the v3 changes (no timing)",
    )
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(list(argv) if argv is not None else None)
    tune_seeds, held_seeds = (
        (QUICK_TUNE_SEEDS, QUICK_HELD_OUT_SEEDS) if args.quick else (TUNE_SEEDS, HELD_OUT_SEEDS)
    )
    if args.combinations:
        rows = combinations(tune_seeds, held_seeds)
        if args.json:
            print(json.dumps(rows, indent=2))
        else:
            print_combinations(rows)
        return 0
    if args.quick:
        result = run(QUICK_TUNE_SEEDS, QUICK_HELD_OUT_SEEDS, samples=3)
    else:
        result = run(TUNE_SEEDS, HELD_OUT_SEEDS, samples=21)
    if args.json:
        print(json.dumps(result, indent=2))
    else:
        print_report(result)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
