"""Stage E's stated bound: every raw sample within ε + L_min of the result, every result vertex
on the raw polyline; and the cap on K keeps the sharpest corners wherever they sit."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from pipeline import simplify


def _ring(corners) -> np.ndarray:
    """A closed polyline through ``corners`` sampled about 1 px apart."""
    out = []
    for (x0, y0), (x1, y1) in zip(corners, corners[1:] + corners[:1], strict=True):
        n = max(1, round(np.hypot(x1 - x0, y1 - y0)))
        t = np.arange(n) / n
        out.append(np.stack([x0 + t * (x1 - x0), y0 + t * (y1 - y0)], axis=1))
    return np.concatenate(out)


def _dist_to_closed(points: np.ndarray, ring: np.ndarray) -> np.ndarray:
    """Distance of each point (N, 2) to the closed polyline ``ring`` (M, 2)."""
    a = ring
    b = np.roll(ring, -1, axis=0)
    d = b - a
    rel = points[:, None, :] - a[None, :, :]
    len2 = np.maximum(np.einsum("ij,ij->i", d, d), 1e-300)
    t = np.clip(np.einsum("nmj,mj->nm", rel, d) / len2, 0.0, 1.0)
    diff = rel - t[..., None] * d[None, :, :]
    return np.sqrt(np.einsum("nmj,nmj->nm", diff, diff)).min(axis=1)


@st.composite
def fronts(draw):
    """Closed fire-front-like rings: a wobbly radius with spikes and notches, ~1 px samples."""
    n_harm = draw(st.integers(1, 6))
    amps = draw(st.lists(st.floats(0.0, 25.0), min_size=n_harm, max_size=n_harm))
    phases = draw(st.lists(st.floats(0.0, 6.3), min_size=n_harm, max_size=n_harm))
    seed = draw(st.integers(0, 2**31 - 1))
    noise = draw(st.floats(0.0, 2.0))
    rng = np.random.default_rng(seed)
    m = draw(st.integers(12, 90))
    theta = np.sort(rng.uniform(0, 2 * np.pi, m))
    r = np.full(m, 80.0)
    for k, (a, p) in enumerate(zip(amps, phases, strict=True), start=1):
        r += a * np.sin((k + 1) * theta + p)
    r += rng.normal(0.0, noise * 3, m)
    r = np.maximum(r, 5.0)
    spikes = set(draw(st.lists(st.integers(0, m - 1), max_size=6)))
    spike_len = draw(st.floats(2.0, 20.0))
    corners = []
    for i, (ri, t) in enumerate(zip(r, theta, strict=True)):
        c, s = np.cos(t), np.sin(t)
        if i in spikes:  # a narrow needle pointing outwards (noise the angle step removes)
            for dr, dt in ((0.0, -1.5), (spike_len, 0.0), (0.0, 1.5)):
                corners.append((200 + (ri + dr) * c - dt * s, 200 + (ri + dr) * s + dt * c))
        else:
            corners.append((200 + ri * c, 200 + ri * s))
    return _ring([(float(x), float(y)) for x, y in corners])


@settings(max_examples=150, deadline=None)
@given(
    raw=fronts(),
    eps_px=st.floats(0.3, 6.0),
    min_segment_px=st.floats(0.0, 8.0),
    min_interior_deg=st.floats(5.0, 60.0),
)
def test_every_raw_sample_is_within_eps_plus_min_segment_of_the_result(
    raw, eps_px, min_segment_px, min_interior_deg
):
    sp = simplify.SimplifyParams(
        eps_px=eps_px,
        min_segment_px=min_segment_px,
        min_interior_deg=min_interior_deg,
        max_vertices=100_000,  # the cap does not bite: ε stays as given
    )
    v = simplify.simplify_closed(raw, sp)
    assert len(v) >= 3
    bound = eps_px + min_segment_px
    assert _dist_to_closed(raw, v).max() <= bound + 1e-9
    assert _dist_to_closed(v, raw).max() <= 1e-9  # vertices are raw samples


def test_a_needle_longer_than_the_bound_is_kept():
    """Needle removal no longer reaches 4·ε: a 10 px spike survives ε = 3, L_min = 1."""
    raw = _ring([(0, 0), (100, 0), (100, 100), (51.5, 100), (50, 110), (48.5, 100), (0, 100)])
    sp = simplify.SimplifyParams(eps_px=3.0, min_segment_px=1.0, corner_turn_deg=999)
    v = simplify.simplify_closed(raw, sp)
    assert v[:, 1].max() >= 110 - 4.0


def _teeth_then_notch() -> np.ndarray:
    """A 200 px square whose first side carries 24 mild teeth (3 px) and whose last side,
    at the end of the ring order, a sharp 3.5 px deep, 12 px wide notch."""
    pts = [(0.0, 0.0)]
    for k in range(12):
        pts += [(10.0 * k + 5, -3.0), (10.0 * k + 10, 0.0)]
    pts += [(200, 0), (200, 200), (0, 200), (0, 106), (-3.5, 106), (-3.5, 94), (0, 94)]
    return _ring(pts)


def test_the_cap_keeps_the_sharpest_corners_not_the_first_ones_in_ring_order():
    raw = _teeth_then_notch()
    sp = simplify.SimplifyParams(eps_px=4.0, min_segment_px=2.0, max_vertices=16)
    uncapped = simplify.simplify_closed(raw, simplify.SimplifyParams(4.0, 2.0))
    assert len(uncapped) > 16  # the cap must bite
    v = simplify.simplify_closed(raw, sp)
    assert 3 <= len(v) <= 16
    # the notch (x < 0, at the end of the ring) survives the cap ...
    assert v[:, 0].min() <= -3.0
    # ... and the weak teeth are what went
    assert int(np.sum(v[:, 1] < -1.0)) < 12
