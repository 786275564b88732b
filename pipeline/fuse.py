"""Stage D, Fuse: RGB edge support gated near the thermal boundary, pruned, bridged, polygonized.

Works on the rectified band of :mod:`pipeline.band`: strip row j is the signed offset
``offsets[j]`` along the outward normal of the thermal boundary, strip column i the boundary
sample i. For each column the stage picks at most one RGB edge pixel and returns the boundary
offset it implies, together with where that offset came from:

* ``SOURCE_RGB`` — an edge pixel within ``d_g`` with confidence ``C_e >= τ_e`` that belongs to a
  fragment long and steady enough (continuity) and with enough luminance step (contrast);
* ``SOURCE_BRIDGED`` — a short spatial gap between supported fragments, interpolated;
* ``SOURCE_CARRIED`` — the offset remembered from recent frames at this place (temporal
  carry-over, see :class:`CarryMemory`);
* ``SOURCE_THERMAL`` — no RGB support (smoke, a featureless edge): the thermal boundary, shifted
  by the frame's typical RGB–thermal offset, at a lower confidence;
* ``SOURCE_BORDER`` — the sample runs along the image border and is kept where it is.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .edges import edge_map

__all__ = [
    "SOURCE_BORDER",
    "SOURCE_BRIDGED",
    "SOURCE_CARRIED",
    "SOURCE_RGB",
    "SOURCE_THERMAL",
    "CarryMemory",
    "EdgeEvidence",
    "FuseParams",
    "bridge_gaps",
    "edge_evidence",
    "prune_fragments",
    "select_edges",
]

SOURCE_BORDER, SOURCE_RGB, SOURCE_BRIDGED, SOURCE_CARRIED, SOURCE_THERMAL = 0, 1, 2, 3, 4


@dataclass(frozen=True)
class FuseParams:
    """Fusion parameters in thermal pixels (built from :class:`pipeline.PipelineConfig`)."""

    gate_px: float
    tau_e: float
    canny_low: float
    canny_high: float
    confidence_full_magnitude: float
    min_contrast_levels: float
    min_fragment_samples: int
    max_offset_step_px: float
    bridge_gap_samples: int
    use_direction_table: bool = True
    prior_slope: float = 0.8
    minority_weight: float = 0.6


@dataclass(frozen=True, eq=False)
class EdgeEvidence:
    """The Canny edges of one rectified band and the candidates stage D selects from.

    The edge confidence ``C_e = |g_across| / max(|g|, g_full)`` (strength × alignment with the
    boundary normal) is signed by the luminance step across the band: + where the scene is
    brighter outside the fire (char inside vegetation), − where it is darker (ash or a bright
    burn scar inside darker vegetation). A *candidate* is a Canny edge pixel with
    ``|C_e| >= τ_e`` whose luminance step two samples either side agrees with its sign and is at
    least ``min_contrast_levels`` (local contrast). ``polarity`` is the band's dominant sign.
    """

    mag: np.ndarray  # float32 (M, N), Sobel magnitude
    polarity: float  # +1 or −1
    rows: np.ndarray  # intp (K,), candidate pixels
    cols: np.ndarray  # intp (K,)
    value: np.ndarray  # float32 (K,), |C_e|
    major: np.ndarray  # bool (K,), of the dominant polarity


def edge_evidence(lum_strip: np.ndarray, offsets: np.ndarray, params: FuseParams) -> EdgeEvidence:
    """Canny on the band (stage C) and the candidate edge pixels for stage D.

    Parameters
    ----------
    lum_strip : ndarray of float32, shape (M, N)
        Luminance across (rows, at ``offsets``) and along (columns) the band.
    offsets : ndarray of float32, shape (M,)
    params : FuseParams
    """
    edges, mag, _g_along, g_across = edge_map(
        lum_strip,
        low=params.canny_low,
        high=params.canny_high,
        use_table=params.use_direction_table,
    )
    rows, cols = np.nonzero(edges)
    signed = g_across[rows, cols] / np.maximum(
        mag[rows, cols], np.float32(params.confidence_full_magnitude)
    )
    m = lum_strip.shape[0]
    step = lum_strip[np.minimum(rows + 2, m - 1), cols] - lum_strip[np.maximum(rows - 2, 0), cols]
    value = np.abs(signed)
    keep = (value >= params.tau_e) & (step * np.sign(signed) >= params.min_contrast_levels)
    rows, cols, signed, value = rows[keep], cols[keep], signed[keep], value[keep]
    # texture inside the band comes in both polarities; the fire edge mostly has one
    gated = np.abs(offsets[rows]) <= params.gate_px
    polarity = 1.0 if float(signed[gated].sum()) >= 0 else -1.0
    return EdgeEvidence(
        mag=mag,
        polarity=polarity,
        rows=rows,
        cols=cols,
        value=value.astype(np.float32, copy=False),
        major=signed * np.float32(polarity) > 0,
    )


def select_edges(
    ev: EdgeEvidence,
    offsets: np.ndarray,
    params: FuseParams,
    *,
    expected_px: np.ndarray | float,
    gate_px: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The best gated RGB edge per boundary sample, near where the boundary is expected.

    A candidate qualifies within ``gate_px`` of ``expected_px`` (per column); one of the
    minority polarity (an ash patch among char) only within half the gate, and it scores
    ``minority_weight`` of an equal edge of the dominant one. Among those qualifying, the
    strongest wins, weighted down linearly with the distance from the expected offset; its
    position is refined by a parabola through the magnitude across the band.

    Returns
    -------
    offset_px : ndarray of float64 (N,) — NaN where nothing qualifies
    confidence : ndarray of float64 (N,) — ``|C_e|`` of the chosen edge (0 where none)
    polarity : ndarray of int8 (N,) — its sign (0 where none)
    """
    m, n = ev.mag.shape
    expected = np.broadcast_to(np.asarray(expected_px, dtype=np.float64), (n,))
    dist = np.abs(offsets[ev.rows] - expected[ev.cols])
    ok = dist <= np.where(ev.major, gate_px, 0.5 * gate_px)
    prior = np.maximum(1.0 - params.prior_slope * dist[ok] / max(gate_px, 1e-6), 0.05)
    weight = np.where(ev.major[ok], 1.0, params.minority_weight)
    score = np.full((m, n), -1.0)
    score[ev.rows[ok], ev.cols[ok]] = ev.value[ok] * weight * prior
    j = np.argmax(score, axis=0)
    cols = np.arange(n)
    best = score[j, cols]
    found = best > 0
    jm = np.maximum(j - 1, 0)
    jp = np.minimum(j + 1, m - 1)
    a, b, c = ev.mag[jm, cols], ev.mag[j, cols], ev.mag[jp, cols]
    denom = a - 2.0 * b + c
    with np.errstate(divide="ignore", invalid="ignore"):
        delta = np.where(np.abs(denom) > 1e-6, 0.5 * (a - c) / denom, 0.0)
    delta = np.clip(delta, -0.5, 0.5)
    step_px = float(offsets[1] - offsets[0]) if m > 1 else 0.0
    offset_px = offsets[j] + delta * step_px
    found &= np.abs(offset_px - expected) <= gate_px  # gate on the refined position
    value = np.zeros((m, n), np.float32)
    value[ev.rows, ev.cols] = np.where(ev.major, ev.value, -ev.value) * np.float32(ev.polarity)
    chosen = value[j, cols]
    return (
        np.where(found, offset_px, np.nan),
        np.where(found, np.abs(chosen), 0.0).astype(np.float64),
        np.where(found, np.sign(chosen), 0).astype(np.int8),
    )


def _runs(flag: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Start indices and lengths of the runs of True in a 1-D bool array."""
    d = np.diff(np.concatenate([[0], flag.astype(np.int8), [0]]))
    starts = np.flatnonzero(d == 1)
    ends = np.flatnonzero(d == -1)
    return starts, ends - starts


def prune_fragments(
    offset_px: np.ndarray,
    *,
    min_samples: int,
    max_step_px: float,
    polarity: np.ndarray | None = None,
) -> np.ndarray:
    """Continuity check: drop supported runs shorter than ``min_samples``.

    A run is a stretch of consecutive finite offsets whose neighbours differ by at most
    ``max_step_px`` (and, given ``polarity``, have the same edge polarity: a fire edge keeps its
    polarity along a stretch, texture flips it). Returns a copy with pruned samples NaN.
    """
    out = offset_px.copy()
    valid = np.isfinite(out)
    if not valid.any():
        return out
    jump = np.zeros_like(valid)
    jump[1:] = np.abs(np.diff(np.where(valid, out, 0.0))) > max_step_px
    if polarity is not None:
        jump[1:] |= np.diff(np.asarray(polarity, dtype=np.int16)) != 0
    # split runs at jumps: mark jump positions as run breaks by giving them their own start
    run_id = np.cumsum(~valid | jump)
    length = np.bincount(run_id, weights=valid.astype(np.float64))  # supported samples per run
    out[valid & (length[run_id] < min_samples)] = np.nan
    return out


def bridge_gaps(offset_px: np.ndarray, *, max_gap: int) -> np.ndarray:
    """Linearly interpolate gaps of at most ``max_gap`` NaN samples between finite ones."""
    out = offset_px.copy()
    valid = np.isfinite(out)
    if valid.sum() < 2 or max_gap <= 0:
        return out
    starts, lengths = _runs(~valid)
    idx = np.flatnonzero(valid)
    for s, length in zip(starts, lengths, strict=True):
        if length > max_gap or s == 0 or s + length >= len(out):
            continue
        x = np.arange(s, s + length)
        out[s : s + length] = np.interp(x, idx, offset_px[idx])
    return out


class CarryMemory:
    """Temporal carry-over: the last RGB-supported offset seen in each cell of a coarse grid.

    Parameters
    ----------
    shape : (H, W)
        Thermal frame shape.
    cell_px : int
        Grid cell size in thermal pixels.
    """

    def __init__(self, shape: tuple[int, int], cell_px: int) -> None:
        self.cell_px = int(cell_px)
        gh = shape[0] // self.cell_px + 1
        gw = shape[1] // self.cell_px + 1
        self.shape = (int(shape[0]), int(shape[1]))
        self.offset_px = np.full((gh, gw), np.nan, dtype=np.float32)
        self.age = np.full((gh, gw), 255, dtype=np.uint8)

    def _cells(self, xy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        gh, gw = self.offset_px.shape
        cx = np.clip((xy[:, 0] / self.cell_px).astype(np.intp), 0, gw - 1)
        cy = np.clip((xy[:, 1] / self.cell_px).astype(np.intp), 0, gh - 1)
        return cy, cx

    def lookup(self, xy: np.ndarray, *, max_age: int) -> np.ndarray:
        """Remembered offsets at points (N, 2) (NaN where none or older than ``max_age``)."""
        cy, cx = self._cells(xy)
        value = self.offset_px[cy, cx].astype(np.float64)
        return np.where(self.age[cy, cx] <= max_age, value, np.nan)

    def update(self, xy: np.ndarray, offset_px: np.ndarray) -> None:
        """Age every cell by one frame, then store the finite offsets at points ``xy``."""
        np.minimum(self.age.astype(np.uint16) + 1, 255, out=self.age, casting="unsafe")
        keep = np.isfinite(offset_px)
        if keep.any():
            cy, cx = self._cells(xy[keep])
            self.offset_px[cy, cx] = offset_px[keep]
            self.age[cy, cx] = 0
