"""The fire map: partial views merged into one burned area and its perimeter, with ages."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ground.firemap import FireMap


def square(x0, y0, x1, y1):
    return np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]], dtype=np.float64)


def test_one_view_gives_its_burned_area_and_one_fresh_perimeter_ring():
    fm = FireMap(cell_m=0.5)
    assert fm.add_view(10.0, square(0, 0, 100, 100), [square(20, 20, 60, 50)], [True])
    assert fm.burned_area_m2() == pytest.approx(40 * 30, rel=0.03)
    (ring,) = fm.rings()
    assert ring[:, 0].min() == pytest.approx(20, abs=0.6) and ring[:, 1].max() == pytest.approx(
        50, abs=0.6
    )
    stretches = fm.stretches(now_s=20.0)
    assert {s.status for s in stretches} == {"fresh"}
    assert all(s.seen_s == 10.0 for s in stretches)


def test_a_newer_view_replaces_what_it_covers_and_keeps_the_rest():
    fm = FireMap(cell_m=0.5)
    fm.add_view(0.0, square(0, 0, 100, 100), [square(10, 10, 90, 90)], [True])
    # the newer view covers the east half and sees fire only up to x = 70 there
    fm.add_view(5.0, square(50, 0, 100, 100), [square(50, 10, 70, 90)], [True])
    assert fm.burned_area_m2() == pytest.approx((40 + 20) * 80, rel=0.03)
    seen = fm.seen_at(np.array([25.0, 75.0]), np.array([50.0, 50.0]))
    assert seen.tolist() == [0.0, 5.0]


def test_a_front_cut_by_the_footprint_is_unseen_beyond_it_and_stale_after_a_while():
    fm = FireMap(cell_m=1.0, stale_s=60.0)
    # fire continues past the footprint's east edge x = 100: the polygon runs along it
    fm.add_view(0.0, square(0, 0, 100, 100), [square(60, 30, 100, 70)], [True])
    now = fm.stretches(now_s=10.0)
    unseen = [s for s in now if s.status == "unseen"]
    fresh = [s for s in now if s.status == "fresh"]
    assert unseen and fresh
    # the unseen stretch is the one along the footprint's edge
    assert all(np.all(s.points_m[:, 0] >= 98.0) for s in unseen)
    later = fm.stretches(now_s=100.0)
    assert {s.status for s in later} == {"unseen", "stale"}


def test_views_far_apart_grow_the_map_and_both_are_kept():
    fm = FireMap(cell_m=1.0)
    fm.add_view(0.0, square(0, 0, 50, 50), [square(10, 10, 20, 20)], [True])
    fm.add_view(1.0, square(3000, -2000, 3050, -1950), [square(3010, -1990, 3030, -1970)], [True])
    assert fm.burned_area_m2() == pytest.approx(100 + 400, rel=0.1)
    assert len(fm.rings()) == 2
    assert fm.burned_mask_at(
        np.array([15.0, 3020.0, 500.0]), np.array([15.0, -1980.0, 0.0])
    ).tolist() == [
        True,
        True,
        False,
    ]


def test_a_polygon_inside_another_is_a_hole():
    fm = FireMap(cell_m=0.5)
    fm.add_view(
        0.0, square(0, 0, 100, 100), [square(10, 10, 90, 90), square(40, 40, 60, 60)], [True, True]
    )
    assert fm.burned_area_m2() == pytest.approx(80 * 80 - 20 * 20, rel=0.03)
    assert len(fm.rings()) == 2  # the outer boundary and the hole's


def test_a_view_without_area_changes_nothing():
    fm = FireMap()
    assert not fm.add_view(0.0, square(0, 0, 10, 10), [np.array([[1.0, 1.0], [5.0, 5.0]])], [False])
    assert not fm.add_view(0.0, [], [], [])
    assert fm.burned_area_m2() == 0.0 and fm.rings() == [] and fm.stretches(0.0) == []


def test_coverage_is_the_fraction_of_points_seen_within_the_window():
    fm = FireMap(cell_m=1.0)
    fm.add_view(0.0, square(0, 0, 100, 100), [square(20, 20, 80, 80)], [True])
    fm.add_view(200.0, square(0, 0, 50, 100), [square(20, 20, 50, 80)], [True])
    theta = np.linspace(0, 2 * math.pi, 400, endpoint=False)
    x, y = 50 + 30 * np.cos(theta), 50 + 30 * np.sin(theta)
    # the west half was seen again at t = 200, the east half only at t = 0
    assert fm.coverage(x, y, now_s=250.0, window_s=120.0) == pytest.approx(0.5, abs=0.02)
    assert fm.coverage(x, y, now_s=250.0, window_s=300.0) == pytest.approx(1.0)
    assert FireMap().coverage(x, y, 0.0, 60.0) == 0.0


def test_polygons_pair_each_outer_ring_with_its_holes_wound_as_rfc_7946_wants():
    fm = FireMap(cell_m=0.5)
    rings = [square(10, 10, 90, 90), square(40, 40, 60, 60)]
    fm.add_view(0.0, square(0, 0, 100, 100), rings, [True, True])
    fm.add_view(0.0, square(200, 0, 300, 100), [square(210, 10, 220, 20)], [True])
    polys = fm.polygons()
    assert sorted(len(holes) for _, holes in polys) == [0, 1]

    def area2(r):
        return float(np.dot(r[:, 0], np.roll(r[:, 1], -1)) - np.dot(np.roll(r[:, 0], -1), r[:, 1]))

    for outer, holes in polys:
        assert area2(outer) > 0 and all(area2(h) < 0 for h in holes)


def test_ground_never_seen_inside_a_closed_ring_of_fire_edge_is_the_fires():
    # a 100 m square fire seen only along its edge: four 30 m strips, the interior never
    fire = square(0, 0, 100, 100)
    strips = [square(-15, -15, 115, 15), square(85, -15, 115, 115), square(-15, 85, 115, 115),
              square(-15, -15, 15, 115)]  # fmt: skip
    fm = FireMap(cell_m=1.0)
    for k, strip in enumerate(strips[:3]):
        fm.add_view(float(k), strip, [fire], [True])
    open_ring = fm.burned_area_m2()
    fm.add_view(3.0, strips[3], [fire], [True])
    assert open_ring < 0.6 * 100 * 100  # the ring is open: the interior stays unknown
    assert fm.burned_area_m2() == pytest.approx(100 * 100, rel=0.02)
    assert not FireMap(infer_enclosed=False).infer_enclosed


def test_the_fast_raster_is_exactly_the_cells_whose_centre_is_inside():
    from matplotlib.path import Path

    from ground.firemap import _raster

    rng = np.random.default_rng(7)
    for _ in range(30):
        n = int(rng.integers(3, 40))
        a = np.sort(rng.uniform(0, 2 * math.pi, n))
        r = rng.uniform(5, 40, n)
        poly = np.column_stack([50 + r * np.cos(a), 40 + r * np.sin(a)])
        cell = float(rng.choice([0.25, 0.5, 1.0, 2.0]))
        offset = (float(rng.uniform(-5, 5)), float(rng.uniform(-5, 5)))
        shape = (int(90 / cell), int(110 / cell))
        rows, cols = np.indices(shape)
        centres = np.column_stack(
            [offset[0] + (cols.ravel() + 0.5) * cell, offset[1] + (rows.ravel() + 0.5) * cell]
        )
        want = Path(poly).contains_points(centres).reshape(shape)
        assert np.array_equal(_raster(poly, offset, cell, shape), want)
