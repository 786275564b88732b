"""Residual thermal ↔ RGB misregistration, estimated per frame from the fire edge itself.

A rig's calibration gives a nominal thermal → RGB homography, but the cameras shift a little on
their mounts (vibration, temperature, a knock on landing): on a real rig the RGB image sits a
few RGB pixels and a fraction of a degree off where the calibration puts it. Fusion that trusts
the homography blindly then snaps the boundary onto an RGB edge that is displaced by exactly
that error.

Model. The true mapping is the nominal one after a small displacement of the thermal pixel,
``H_true(p) = H(p + d(p))``, with a rigid displacement in thermal pixels

    d(p) = s + ω · J (p − c)        J = [[0, −1], [1, 0]] (a quarter turn), c the image centre,

i.e. a shift ``s`` and a small rotation ``ω`` (radians) about the centre. The band is sampled
through ``H(p + d̂(p))`` with the current estimate ``d̂``. Along boundary sample i (point p_i,
outward normal n_i) the RGB edge found at offset o_i then obeys

    o_i = n_i · δ(p_i) + b + noise,

where ``δ = d − d̂`` is what the estimate still misses and ``b`` is a common offset between the
thermal boundary and the RGB edge (the thermal boundary's own bias). Both are linear in the four
unknowns ``(δs_x, δs_y, δω, b)``, solved by iteratively reweighted least squares (Huber weights,
so texture edges that slipped through pruning do not pull the fit) with a ridge prior that keeps
an ill-conditioned frame (a short, straight stretch of front) from inventing a shift along it.

The fire edge is the only structure both cameras see alike, so it is what the estimate rests
on; a thermal bias that varies with direction (a halo leaning downwind) leaks partly into the
shift. The estimate is smoothed over frames (a rig's misregistration changes slowly).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["Registration", "RegistrationFit", "fit_residual", "register_points"]


@dataclass(frozen=True)
class Registration:
    """A rigid displacement of thermal pixels: ``d(p) = shift + rot·J(p − centre)``."""

    shift_x_px: float = 0.0
    shift_y_px: float = 0.0
    rot_rad: float = 0.0
    centre_x_px: float = 0.0
    centre_y_px: float = 0.0

    def displacement_px(self, points: np.ndarray) -> np.ndarray:
        """``d(p)`` at points (N, 2) → (N, 2) float64."""
        p = np.asarray(points, dtype=np.float64).reshape(-1, 2)
        dx = p[:, 0] - self.centre_x_px
        dy = p[:, 1] - self.centre_y_px
        return np.stack(
            [self.shift_x_px - self.rot_rad * dy, self.shift_y_px + self.rot_rad * dx], axis=1
        )

    def matrix(self) -> np.ndarray:
        """The 3×3 affine matrix of ``p ↦ p + d(p)`` (to compose with the nominal homography)."""
        w = self.rot_rad
        cx, cy = self.centre_x_px, self.centre_y_px
        return np.array(
            [
                [1.0, -w, self.shift_x_px + w * cy],
                [w, 1.0, self.shift_y_px - w * cx],
                [0.0, 0.0, 1.0],
            ]
        )

    def max_displacement_px(self, width_px: float, height_px: float) -> float:
        """Largest ``|d(p)|`` over an image of that size (at a corner)."""
        corners = np.array([[0, 0], [width_px, 0], [0, height_px], [width_px, height_px]], float)
        return float(np.hypot(*self.displacement_px(corners).T).max())

    def is_zero(self) -> bool:
        """True when the displacement vanishes everywhere."""
        return self.shift_x_px == 0.0 and self.shift_y_px == 0.0 and self.rot_rad == 0.0

    def plus(self, shift_x_px: float, shift_y_px: float, rot_rad: float) -> Registration:
        """This displacement with a correction added (same centre)."""
        return Registration(
            self.shift_x_px + shift_x_px,
            self.shift_y_px + shift_y_px,
            self.rot_rad + rot_rad,
            self.centre_x_px,
            self.centre_y_px,
        )

    def clipped(self, max_shift_px: float, max_rot_rad: float) -> Registration:
        """This displacement with the shift's length and the rotation bounded."""
        sx, sy = self.shift_x_px, self.shift_y_px
        norm = float(np.hypot(sx, sy))
        if norm > max_shift_px > 0:
            sx, sy = sx * max_shift_px / norm, sy * max_shift_px / norm
        rot = float(np.clip(self.rot_rad, -max_rot_rad, max_rot_rad))
        return Registration(sx, sy, rot, self.centre_x_px, self.centre_y_px)


@dataclass(frozen=True)
class RegistrationFit:
    """One frame's residual fit (see the module docstring)."""

    shift_x_px: float
    shift_y_px: float
    rot_rad: float
    bias_px: float
    residual_mad_px: float  # robust spread of o_i about the model (NaN without a fit)
    samples: int  # samples the fit used

    def predicted_offset_px(
        self, points: np.ndarray, normals: np.ndarray, centre_px: tuple[float, float]
    ) -> np.ndarray:
        """``n_i·δ(p_i) + b`` at boundary samples: where the RGB edge is expected."""
        return _design(points, normals, centre_px) @ np.array(
            [self.shift_x_px, self.shift_y_px, self.rot_rad, self.bias_px]
        )

    def residual_shift_px(
        self, points: np.ndarray, normals: np.ndarray, centre_px: tuple[float, float]
    ) -> np.ndarray:
        """``n_i·δ(p_i)`` alone: how far the RGB edge is displaced by the residual error."""
        return _design(points, normals, centre_px)[:, :3] @ np.array(
            [self.shift_x_px, self.shift_y_px, self.rot_rad]
        )


def _design(points: np.ndarray, normals: np.ndarray, centre_px: tuple[float, float]) -> np.ndarray:
    p = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    n = np.asarray(normals, dtype=np.float64).reshape(-1, 2)
    dx = p[:, 0] - centre_px[0]
    dy = p[:, 1] - centre_px[1]
    # n·(J(p − c)) = −n_x·dy + n_y·dx
    return np.stack([n[:, 0], n[:, 1], n[:, 1] * dx - n[:, 0] * dy, np.ones(len(p))], axis=1)


def _vote_shift(
    normals: np.ndarray,
    offsets: np.ndarray,
    weights: np.ndarray,
    *,
    reach_px: float,
    cell_px: float,
    penalty: float,
) -> np.ndarray:
    """The shift most candidate edges agree on: each votes along its line ``n·s = o``.

    A candidate at offset ``o`` along normal ``n`` is explained by every shift on the line
    ``s = o·n + t·τ`` (τ the tangent); its weight is spread along that line over a grid of
    ``cell_px`` cells covering ``|s| <= reach_px``. Lines of the fire's edge round a curved
    front meet at the true shift; an inner edge (char behind flames) offset by the same amount
    everywhere gives lines that meet nowhere; texture scatters. A box blur of three cells
    absorbs a small rotation and noise; ``penalty`` (a share of the largest vote per pixel of
    shift) settles a tie in favour of the smaller shift (a straight front: a whole ridge).
    """
    n_cells = 2 * int(np.ceil(reach_px / cell_px)) + 1
    half = (n_cells - 1) // 2
    t = np.arange(-half, half + 1, dtype=np.float64) * cell_px  # along each line
    sx = offsets[:, None] * normals[:, 0:1] - t[None, :] * normals[:, 1:2]
    sy = offsets[:, None] * normals[:, 1:2] + t[None, :] * normals[:, 0:1]
    ix = np.rint(sx / cell_px).astype(np.intp) + half
    iy = np.rint(sy / cell_px).astype(np.intp) + half
    inside = (ix >= 0) & (ix < n_cells) & (iy >= 0) & (iy < n_cells)
    flat = (iy * n_cells + ix)[inside]
    w = np.broadcast_to(weights[:, None], ix.shape)[inside]
    votes = np.bincount(flat, weights=w, minlength=n_cells * n_cells).reshape(n_cells, n_cells)
    votes = _box3(votes)
    g = (np.arange(n_cells) - half) * cell_px
    size = np.hypot(g[None, :], g[:, None])
    score = votes - penalty * float(votes.max()) * size
    r, c = np.unravel_index(int(np.argmax(score)), score.shape)
    return np.array([g[c], g[r]])


def _box3(a: np.ndarray) -> np.ndarray:
    p = np.pad(a, 1)
    return sum(p[i : i + a.shape[0], j : j + a.shape[1]] for i in range(3) for j in range(3))


def fit_residual(
    points: np.ndarray,
    normals: np.ndarray,
    cand_column: np.ndarray,
    cand_offset_px: np.ndarray,
    cand_weight: np.ndarray,
    *,
    centre_px: tuple[float, float],
    reach_px: float = 6.0,
    cell_px: float = 0.5,
    displacement_penalty: float = 0.06,
    inlier_px: float = 0.6,
    prior_samples: float = 5.0,
    bias_prior_samples: float | None = None,
    huber_px: float = 0.3,
    min_samples: int = 24,
) -> RegistrationFit | None:
    """Fit ``o = n·δ(p) + b`` to one frame's RGB edge candidates, robustly.

    A band holds more than the fire's edge: texture, and inner edges of the fire itself (char
    behind a band of flames). A least-squares fit to the strongest edge of each sample would
    read a uniform inner edge as a shift. Instead the shift is first found by voting
    (:func:`_vote_shift`), then refined with the rotation by iteratively reweighted least
    squares (Huber) on the candidate nearest the model in each sample, twice (within
    ``2·inlier_px``, then ``inlier_px``), with a ridge prior of ``prior_samples`` towards no
    residual at all (what the samples do not constrain stays at the current estimate).

    The common offset ``b`` is held towards zero: the thermal edge (the steepest fall, at the
    flames' leading edge or the burned ground's rim) and the RGB edge (vegetation against
    flames or char) mark the same perimeter, and a free ``b`` would soak up most of a shift
    across a gently curved front. With ``bias_prior_samples`` set it is fitted under a ridge
    prior that strong (a wide thermal PSF moves the steepest fall outward all round, which on
    a partial arc would otherwise read as a shift); with ``None`` it is left out.
    ``bias_px`` reports it plus the median of what the model leaves.

    Parameters
    ----------
    points, normals : ndarray (N, 2)
        Thermal boundary samples and their outward unit normals (thermal px).
    cand_column : ndarray of int (K,)
        The boundary sample each candidate edge belongs to.
    cand_offset_px, cand_weight : ndarray (K,)
        Its offset along that sample's normal, and its weight (edge confidence).
    centre_px : (x, y)
        Centre of rotation (the thermal image centre).
    reach_px : float
        Largest residual shift searched.
    min_samples : int
        Fewer boundary samples with a candidate → None (no fit: the estimate stays).

    Returns
    -------
    RegistrationFit or None
    """
    col = np.asarray(cand_column, dtype=np.intp)
    o = np.asarray(cand_offset_px, dtype=np.float64)
    w = np.asarray(cand_weight, dtype=np.float64)
    keep = np.isfinite(o) & (w > 0)
    col, o, w = col[keep], o[keep], w[keep]
    if len(np.unique(col)) < min_samples:
        return None
    design = _design(points, normals, centre_px)
    radius = max(float(np.max(np.abs(design[:, 2]))), 1.0)
    design[:, 2] /= radius  # rotation in px of displacement at the boundary's far end
    shift = _vote_shift(
        np.asarray(normals, dtype=np.float64)[col],
        o,
        w,
        reach_px=reach_px,
        cell_px=cell_px,
        penalty=displacement_penalty,
    )
    free_bias = bias_prior_samples is not None
    k = 4 if free_bias else 3
    # the vote only picks the candidates; the prior holds what they leave open at the current
    # estimate (zero residual), so on a partial arc a common offset and a shift share the blame
    theta = np.array([shift[0], shift[1], 0.0, 0.0])[:k]
    prior = np.zeros(k)
    a = design[col, :k]
    pick = np.zeros(0, dtype=np.intp)
    for gate in (2.0 * inlier_px, inlier_px):
        # per sample the candidate nearest the model, if it is within the gate
        r = np.abs(o - a @ theta)
        order = np.lexsort((r, col))
        first = np.ones(len(order), dtype=bool)
        first[1:] = col[order][1:] != col[order][:-1]
        pick = order[first]
        pick = pick[r[pick] <= gate]
        if len(pick) < min_samples:
            return None
        x, y, wb = a[pick], o[pick], w[pick]
        strength = [prior_samples] * 3 + ([bias_prior_samples] if free_bias else [])
        ridge = np.diag(strength) * float(wb.mean())
        wk = wb
        for _ in range(3):
            xw = x * wk[:, None]
            theta = np.linalg.solve(x.T @ xw + ridge, xw.T @ y + ridge @ prior)
            wk = wb * (huber_px / np.maximum(np.abs(y - x @ theta), huber_px))
    resid_fit = o[pick] - a[pick] @ theta
    centre_resid = float(np.median(resid_fit))
    mad = float(1.4826 * np.median(np.abs(resid_fit - centre_resid)))
    bias = centre_resid + (float(theta[3]) if free_bias else 0.0)
    return RegistrationFit(
        shift_x_px=float(theta[0]),
        shift_y_px=float(theta[1]),
        rot_rad=float(theta[2] / radius),
        bias_px=bias,
        residual_mad_px=mad,
        samples=len(pick),
    )


def register_points(points: np.ndarray, registration: Registration) -> np.ndarray:
    """``p + d(p)``: where thermal points really fall, before the nominal homography."""
    if registration.is_zero():
        return np.asarray(points, dtype=np.float64)
    return np.asarray(points, dtype=np.float64) + registration.displacement_px(points)
