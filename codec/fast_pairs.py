"""Rice codes of whole (x, y) steps: one table look-up per vertex instead of one per code.

`codec.bits` looks each code up in a table of strings (encoding) or of values (decoding), a
Python-level call per code. Here one entry holds the two codes of a step, x then y, joined:

* `pair_codes`: for Rice parameters (k_x, k_y), the string of each step keyed by its pair
  key ``zx | zy << 32`` (the step's two 32-bit lanes of `codec.fast_lanes`, read as one
  64-bit lane);
* `pair_residuals`: for (k_x, k_y), the signed residuals (rx, ry) keyed by the step's two
  codes as one string, which is what one match of `pair_pattern` gives.

A full table for k would hold (16 << k_x) * (16 << k_y) entries, up to 2**28; these are
filled on demand instead (`step_codes`, `step_residuals`), only with steps whose two codes are
plain (no escape), and each stops growing at `MAX_ENTRIES`, so that memory stays bounded
whatever the traffic: a step that is not in its table is built code by code, as `codec.bits`
builds it, at the cost of a Python call. Geometric residuals at the chosen k put most steps
in a few hundred entries, so a table fills within a few frames.
"""

from __future__ import annotations

import re
from functools import lru_cache

from codec.bits import ESCAPE_ONES, LENGTH_BITS, _code_strings, _rice_string

__all__ = [
    "MAX_ENTRIES",
    "pair_codes",
    "pair_pattern",
    "pair_residuals",
    "step_codes",
    "step_residuals",
]

#: Entries a table may hold (each ~0.1 kB): beyond that, misses are built and not kept.
MAX_ENTRIES = 8192
#: Tables kept at once (least recently used dropped): a team's fronts use a few (k_x, k_y).
_TABLES = 16
_LANE = 32
_LOW = (1 << _LANE) - 1
_ESCAPE_PREFIX = "1" * ESCAPE_ONES
_VARLEN_AT = ESCAPE_ONES + LENGTH_BITS


@lru_cache(maxsize=_TABLES)
def pair_codes(kx: int, ky: int) -> dict[int, str]:
    """Pair key -> the two codes joined, for k_x, k_y <= `codec.bits._TABLE_MAX_K`."""
    return {}


@lru_cache(maxsize=_TABLES)
def pair_residuals(kx: int, ky: int) -> dict[str, tuple[int, int]]:
    """Two joined codes -> (rx, ry), for k_x, k_y <= `codec.bits._TABLE_MAX_K`."""
    return {}


def step_codes(keys: list[int], kx: int, ky: int) -> list[str]:
    """The joined codes of every step (pair keys), the missing plain ones added to the table.

    The look-ups run in one C pass (``extend`` over ``map``) that stops at a miss, which is
    then built in Python and the pass resumes after it: nothing is scanned twice, and a few
    escapes in a long polyline cost a few restarts."""
    table = pair_codes(kx, ky)
    out: list[str] = []
    while True:
        at = len(out)
        try:
            out.extend(map(table.__getitem__, keys[at:] if at else keys))
        except KeyError:  # keys[len(out)] is not in the table
            key = keys[len(out)]
            zx, zy = key & _LOW, key >> _LANE
            if zx < ESCAPE_ONES << kx and zy < ESCAPE_ONES << ky:
                code = _code_strings(kx)[zx] + _code_strings(ky)[zy]
                if len(table) < MAX_ENTRIES:
                    table[key] = code
            else:
                code = _rice_string(zx, kx) + _rice_string(zy, ky)
            out.append(code)
            continue
        return out


@lru_cache(maxsize=64)
def pair_pattern(kx: int, ky: int) -> re.Pattern[str]:
    """One step: a Rice code at k_x then one at k_y (each plain or a whole escape), no group."""
    return re.compile(f"(?:{_code(kx)})(?:{_code(ky)})")


def _code(k: int) -> str:
    varlen = "|".join(f"{b:05b}.{{{b - 1}}}" for b in range(1, 1 << LENGTH_BITS))
    return f"1{{0,{ESCAPE_ONES - 1}}}+0.{{{k}}}|1{{{ESCAPE_ONES}}}(?:{varlen})"


def _split(code: str, at: int, k: int) -> tuple[int, int, bool] | None:
    """The residual of the code starting at ``at``, where it ends and whether it escapes; None
    for an escape that is not canonical (z >> k < 16, as `codec.bits` rejects it)."""
    if code.startswith(_ESCAPE_PREFIX, at):
        b = int(code[at + ESCAPE_ONES : at + _VARLEN_AT], 2)
        end = at + _VARLEN_AT + b - 1
        z = int("1" + code[at + _VARLEN_AT : end], 2) - 1
        if z >> k < ESCAPE_ONES:
            return None
        return (z >> 1) ^ -(z & 1), end, True
    zero = code.index("0", at)
    end = zero + 1 + k
    z = ((zero - at) << k) | (int(code[zero + 1 : end], 2) if k else 0)
    return (z >> 1) ^ -(z & 1), end, False


def step_residuals(tokens: list[str], kx: int, ky: int) -> tuple[list, int, int] | None:
    """The (rx, ry) of every step (matches of `pair_pattern`), the missing plain ones added to
    the table (C passes as in `step_codes`), and the largest |residual| of the x and of the y
    escapes (0 without any); None for a non-canonical escape."""
    table = pair_residuals(kx, ky)
    out: list[tuple[int, int]] = []
    wide_x = wide_y = 0
    while True:
        at = len(out)
        try:
            out.extend(map(table.__getitem__, tokens[at:] if at else tokens))
        except KeyError:  # tokens[len(out)] is not in the table
            token = tokens[len(out)]
            x = _split(token, 0, kx)
            if x is None:
                return None
            rx, mid, escaped_x = x
            y = _split(token, mid, ky)
            if y is None:
                return None
            ry, _, escaped_y = y
            out.append((rx, ry))
            if escaped_x:
                wide_x = max(wide_x, abs(rx))
            if escaped_y:
                wide_y = max(wide_y, abs(ry))
            if not (escaped_x or escaped_y) and len(table) < MAX_ENTRIES:
                table[token] = (rx, ry)
            continue
        return out, wide_x, wide_y
