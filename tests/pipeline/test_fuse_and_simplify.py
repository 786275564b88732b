"""Stages D (fuse) and E (simplify) on synthetic arrays with known answers."""

from __future__ import annotations

import itertools

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from pipeline import fuse, rdp, simplify
from pipeline.band import band_offsets
from pipeline.state import blend_vertices

PARAMS = fuse.FuseParams(
    gate_px=2.5,
    tau_e=0.3,
    canny_low=10.0,
    canny_high=30.0,
    confidence_full_magnitude=160.0,
    min_contrast_levels=10.0,
    min_fragment_samples=6,
    max_offset_step_px=1.0,
    bridge_gap_samples=8,
)


def _strip(edge_offset_px: float, n: int = 40, *, dark_inside=True, levels=(40.0, 150.0)):
    offsets = band_offsets(half_width_px=3.0, step_px=0.5)
    inside, outside = levels if dark_inside else levels[::-1]
    col = np.where(offsets < edge_offset_px, inside, outside).astype(np.float32)
    return offsets, np.repeat(col[:, None], n, axis=1)


def _select(strip, offsets, *, expected=0.0, gate=None):
    ev = fuse.edge_evidence(strip, offsets, PARAMS)
    off, conf, pol = fuse.select_edges(
        ev, offsets, PARAMS, expected_px=expected, gate_px=PARAMS.gate_px if gate is None else gate
    )
    return off, conf, pol, ev.polarity


def test_selected_edges_sit_on_the_step():
    offsets, strip = _strip(-1.0)
    off, conf, pol, polarity = _select(strip, offsets)
    assert np.all(np.isfinite(off))
    assert np.allclose(off, -1.25, atol=0.3)  # between the samples either side of the step
    assert np.all(conf >= PARAMS.tau_e) and polarity == 1.0 and np.all(pol == 1)


def test_edges_beyond_the_gate_are_ignored():
    offsets, strip = _strip(2.9)
    off, conf, _, _ = _select(strip, offsets)
    assert np.all(np.isnan(off)) and np.all(conf == 0)


def test_the_gate_follows_the_expected_offset():
    offsets, strip = _strip(2.0, n=20)
    assert np.all(np.isnan(_select(strip, offsets, expected=-1.0, gate=1.5)[0]))
    off = _select(strip, offsets, expected=1.5, gate=1.5)[0]
    assert np.allclose(off, 1.75, atol=0.3)


def test_minority_polarity_edges_are_believed_only_near_the_expected_offset():
    offsets, strip = _strip(-1.0, n=60)
    # a minority of columns shows a bright-to-dark edge instead: texture 2 px from where the
    # boundary is expected, or an ash patch right at it
    _, far = _strip(1.0, n=60, dark_inside=False)
    _, near = _strip(-0.75, n=60, dark_inside=False)
    strip[:, :15] = far[:, :15]
    strip[:, 15:25] = near[:, 15:25]
    off, _, pol, polarity = _select(strip, offsets, expected=-1.0)
    assert polarity == 1.0
    assert np.all(np.isnan(off[:15]))
    assert np.all(np.isfinite(off[15:25])) and np.all(pol[15:25] == -1)
    assert np.allclose(off[16:24], -0.75, atol=0.3)
    assert np.all(np.isfinite(off[25:])) and np.all(pol[25:] == 1)


def test_a_polarity_flip_splits_a_fragment():
    off = np.full(20, 0.5)
    pol = np.array([1] * 10 + [-1] * 4 + [1] * 6, dtype=np.int8)
    out = fuse.prune_fragments(off, min_samples=5, max_step_px=1.0, polarity=pol)
    assert np.all(np.isfinite(out[:10])) and np.all(np.isnan(out[10:14]))
    assert np.all(np.isfinite(out[14:]))


def test_prune_drops_short_and_jumpy_fragments():
    off = np.full(30, np.nan)
    off[0:10] = 0.5  # long steady run: kept
    off[12:15] = 0.5  # short run: pruned
    off[18:28] = np.where(np.arange(10) % 2 == 0, -2.0, 2.0)  # jumps every sample: pruned
    out = fuse.prune_fragments(off, min_samples=6, max_step_px=1.0)
    assert np.all(np.isfinite(out[0:10]))
    assert np.all(np.isnan(out[12:30]))


def test_bridge_interpolates_short_gaps_only():
    off = np.array([0.0, 0.0, np.nan, np.nan, 1.0, 1.0] + [np.nan] * 10 + [2.0])
    out = fuse.bridge_gaps(off, max_gap=3)
    assert np.allclose(out[2:4], [1 / 3, 2 / 3])
    assert np.all(np.isnan(out[6:16]))


def test_carry_memory_bridges_recent_frames_and_forgets_old_ones():
    mem = fuse.CarryMemory((64, 64), cell_px=4)
    xy = np.array([[10.0, 10.0], [40.0, 40.0]])
    mem.update(xy, np.array([0.7, np.nan]))
    got = mem.lookup(xy, max_age=2)
    assert got[0] == np.float32(0.7) and np.isnan(got[1])
    for _ in range(3):
        mem.update(np.zeros((0, 2)), np.zeros(0))
    assert np.isnan(mem.lookup(xy, max_age=2)[0])


@settings(max_examples=60, deadline=None)
@given(
    st.lists(
        st.tuples(
            st.floats(-100, 100, allow_subnormal=False), st.floats(-100, 100, allow_subnormal=False)
        ),
        min_size=2,
        max_size=60,
    ),
    st.floats(0.05, 10.0),
)
def test_rdp_keeps_every_input_point_within_eps(points, eps):
    pts = np.array(points, dtype=np.float64)
    idx = rdp.rdp_indices(pts, eps)
    assert idx[0] == 0 and idx[-1] == len(pts) - 1
    assert np.all(np.diff(idx) > 0)
    kept = pts[idx]
    for i in range(len(pts)):
        # distance to the simplified segment that spans input index i
        k = np.searchsorted(idx, i, side="right") - 1
        k = min(k, len(idx) - 2)
        a, b = kept[k], kept[k + 1]
        d = b - a
        t = 0.0 if np.dot(d, d) == 0 else np.clip(np.dot(pts[i] - a, d) / np.dot(d, d), 0, 1)
        assert np.hypot(*(pts[i] - (a + t * d))) <= eps + 1e-9


def test_rdp_is_idempotent():
    rng = np.random.default_rng(0)
    pts = np.cumsum(rng.normal(size=(200, 2)), axis=0)
    once = rdp.rdp(pts, 1.0)
    assert np.array_equal(rdp.rdp(once, 1.0), once)


def _notched_square(n_per_side: int = 100) -> np.ndarray:
    """A 100 px square with a narrow 6 px deep, 4 px wide notch in its top side, sampled ~1 px."""
    pts = [
        (0, 0), (48, 0), (48, 6), (52, 6), (52, 0), (100, 0), (100, 100), (0, 100),
    ]  # fmt: skip
    out = []
    for (x0, y0), (x1, y1) in zip(pts, pts[1:] + pts[:1], strict=True):
        n = max(1, round(np.hypot(x1 - x0, y1 - y0)))
        t = np.arange(n) / n
        out.append(np.stack([x0 + t * (x1 - x0), y0 + t * (y1 - y0)], axis=1))
    return np.concatenate(out)


def test_corner_veto_keeps_the_notch_that_plain_rdp_cuts():
    raw = _notched_square()
    sp = simplify.SimplifyParams(eps_px=7.0, min_segment_px=2.0)
    with_veto = simplify.simplify_closed(raw, sp)
    no_veto = simplify.simplify_closed(raw, simplify.SimplifyParams(7.0, 2.0, corner_turn_deg=999))
    assert with_veto[:, 1].max() >= 5.9 and (with_veto[:, 1] > 5.0).sum() >= 2
    assert not np.any((no_veto[:, 1] > 5.0) & (no_veto[:, 1] < 7.0))


def test_cap_on_vertex_count_and_minimum_segment_length():
    t = np.linspace(0, 2 * np.pi, 2000, endpoint=False)
    r = 200 + 15 * np.sin(40 * t)
    raw = np.stack([300 + r * np.cos(t), 300 + r * np.sin(t)], axis=1)
    capped = simplify.simplify_closed(raw, simplify.SimplifyParams(0.3, 2.0, max_vertices=32))
    assert 3 <= len(capped) <= 32
    v = simplify.simplify_closed(raw, simplify.SimplifyParams(0.3, 4.0, corner_turn_deg=999))
    seg = np.hypot(*(np.roll(v, -1, axis=0) - v).T)
    assert seg.min() >= 4.0 - 1e-9


def test_vertex_ema_pulls_towards_previous_boundary_within_the_gate():
    prev = [np.array([[0.0, 0.0], [10.0, 0.0], [10.0, 10.0], [0.0, 10.0]])]
    v = np.array([[5.0, 0.8], [5.0, 5.0]])  # near the bottom edge / far from every edge
    out = blend_vertices(v, prev, alpha=0.5, gate_px=1.5)
    assert np.allclose(out[0], [5.0, 0.4])
    assert np.allclose(out[1], [5.0, 5.0])


def test_rdp_ring_keeps_a_closed_outline_closed_within_eps():
    a = np.linspace(0, 2 * np.pi, 400, endpoint=False)
    pts = np.column_stack([100 * np.cos(a), 100 * np.sin(a)])
    out = rdp.rdp_ring(pts, 0.5)
    assert 10 < len(out) < 100
    ring = np.vstack([out, out[:1]])
    # every input vertex within eps of the closed result (segment distance)
    seg_d = np.min(
        [
            rdp.segment_distances(
                pts, np.repeat(p[None], len(pts), 0), np.repeat(q[None], len(pts), 0)
            )
            for p, q in itertools.pairwise(ring)
        ],
        axis=0,
    )
    assert seg_d.max() <= 0.5 + 1e-9
    assert len(rdp.rdp_ring(pts, 1e6)) == 3  # a polygon stays a polygon
