"""The residual thermal ↔ RGB misregistration: the rigid model and its robust fit."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pipeline import band, register

CENTRE = (319.5, 255.5)


def _ellipse(n=300, centre=(300.0, 260.0), axes=(150.0, 100.0)):
    t = np.linspace(0, 2 * math.pi, n, endpoint=False)
    pts = np.stack([centre[0] + axes[0] * np.cos(t), centre[1] + axes[1] * np.sin(t)], axis=1)
    return pts, band.outward_normals(pts)


def test_the_matrix_is_the_displacement():
    reg = register.Registration(1.5, -2.0, math.radians(0.4), *CENTRE)
    pts = np.array([[0.0, 0.0], [639.0, 511.0], [100.0, 400.0]])
    moved = band.apply_homography(reg.matrix(), pts)
    assert np.allclose(moved, pts + reg.displacement_px(pts))
    assert reg.max_displacement_px(640, 512) == pytest.approx(
        float(
            np.hypot(
                *reg.displacement_px(np.array([[0, 0], [640, 0], [0, 512], [640, 512.0]])).T
            ).max()
        )
    )


def _candidates(pts, normals, truth, rng, *, inner_px=3.0, inner_w=0.9, texture=200):
    """True edges (80 % of samples), an inner edge everywhere (char behind flames, stronger),
    and texture anywhere in the window."""
    d = truth.displacement_px(pts)
    o_true = np.sum(normals * d, axis=1) + rng.normal(0, 0.1, len(pts))
    has = rng.random(len(pts)) < 0.8
    cols = [np.flatnonzero(has), np.arange(len(pts)), rng.integers(0, len(pts), texture)]
    offs = [o_true[has], o_true - inner_px, rng.uniform(-5, 5, texture)]
    weights = [np.full(has.sum(), 0.6), np.full(len(pts), inner_w), np.full(texture, 0.5)]
    return np.concatenate(cols), np.concatenate(offs), np.concatenate(weights)


def test_the_fit_recovers_a_shift_and_rotation_past_an_inner_edge_and_texture():
    rng = np.random.default_rng(4)
    pts, normals = _ellipse()
    truth = register.Registration(1.5, -2.0, math.radians(0.3), *CENTRE)
    col, off, w = _candidates(pts, normals, truth, rng)
    fit = register.fit_residual(pts, normals, col, off, w, centre_px=CENTRE)
    assert fit is not None
    assert fit.shift_x_px == pytest.approx(1.5, abs=0.15)
    assert fit.shift_y_px == pytest.approx(-2.0, abs=0.15)
    assert math.degrees(fit.rot_rad) == pytest.approx(0.3, abs=0.05)
    assert fit.residual_mad_px < 0.2 and abs(fit.bias_px) < 0.1
    # a least-squares fit to the strongest edge of each sample reads the inner edge instead
    strongest = {}
    for c, o, ww in zip(col, off, w, strict=True):
        if ww > strongest.get(c, (0, -1))[1]:
            strongest[c] = (o, ww)
    o_best = np.array([strongest[c][0] for c in range(len(pts))])
    a = np.stack([normals[:, 0], normals[:, 1], np.ones(len(pts))], axis=1)
    naive = np.linalg.lstsq(a, o_best, rcond=None)[0]
    assert naive[2] == pytest.approx(-3.0, abs=0.3)


def test_a_straight_front_fixes_the_shift_across_it_only():
    rng = np.random.default_rng(5)
    y = np.linspace(50.0, 450.0, 200)
    pts = np.stack([np.full_like(y, 300.0), y], axis=1)
    normals = np.tile([1.0, 0.0], (len(y), 1))
    truth = register.Registration(2.0, 3.0, 0.0, *CENTRE)
    # (a straight front cannot tell an inner edge stronger than its own from a shift)
    col, off, w = _candidates(pts, normals, truth, rng, inner_w=0.3, texture=50)
    fit = register.fit_residual(pts, normals, col, off, w, centre_px=CENTRE)
    assert fit is not None
    assert fit.shift_x_px == pytest.approx(2.0, abs=0.2)
    assert abs(fit.shift_y_px) < 0.3  # along the front: nothing to measure, nothing invented


def test_too_few_samples_give_no_fit():
    pts, normals = _ellipse(n=40)
    col = np.arange(10)
    fit = register.fit_residual(
        pts, normals, col, np.zeros(10), np.ones(10), centre_px=CENTRE, min_samples=24
    )
    assert fit is None


def test_the_estimate_is_bounded():
    reg = register.Registration(8.0, 6.0, math.radians(5.0), *CENTRE)
    b = reg.clipped(5.0, math.radians(2.0))
    assert math.hypot(b.shift_x_px, b.shift_y_px) == pytest.approx(5.0)
    assert math.degrees(b.rot_rad) == pytest.approx(2.0)
