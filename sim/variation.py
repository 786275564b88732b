"""Variation axes for a robustness table: one knob swept over a few levels, the rest fixed.

:data:`VARIATION_AXES` maps an axis name to ``(knob, levels, fixed)``: the scenario knob that
varies, its levels (the first is the default look of the base preset, so a table's first
column is the nominal figure) and knobs held at a value along the axis (the halo width is
swept at a halo strong enough to notice). :func:`variation_scenario` builds the scenario of one
cell of the table::

    for axis, (knob, levels, _fixed) in sim.VARIATION_AXES.items():
        for level in levels:
            scn = sim.variation_scenario(axis, level, base="calm")

Cheap to import: data and :func:`sim.scenario` only (no OpenCV).
"""

from __future__ import annotations

import math
import typing

from .scenarios import Scenario, ScenarioError, scenario

__all__ = ["VARIATION_AXES", "variation_scenario"]


def _diagonal_px(magnitude_px: float) -> tuple[float, float]:
    """A registration shift of ``magnitude_px`` RGB pixels along the image diagonal."""
    c = round(magnitude_px / math.sqrt(2.0), 3)
    return (c, c)


#: ``axis -> (knob, levels, fixed knobs)``; the first level is the default.
VARIATION_AXES: dict[str, tuple[str, tuple[typing.Any, ...], dict[str, typing.Any]]] = {
    # hot-gas halo width (m) at a clearly visible halo strength
    "halo_width": ("halo_sigma_m", (4.0, 2.0, 8.0, 12.0), {"halo_frac": 0.12}),
    # hot-gas halo strength (fraction of the fire's excess spread around it)
    "halo_strength": ("halo_frac", (0.04, 0.0, 0.1, 0.2, 0.3), {}),
    # heated ground beyond the front (K at the edge, decaying over 3 m)
    "ground_heat": ("ground_heat_K", (0.0, 8.0, 16.0, 30.0), {}),
    # RGB boresight error: 0, 2, 4, 8 RGB pixels along the image diagonal
    "registration": ("reg_shift_rgb_px", tuple(_diagonal_px(m) for m in (0, 2, 4, 8)), {}),
    # smoke plume optical density
    "smoke": ("smoke_density", (0.15, 0.0, 0.4, 0.7, 1.0), {}),
    # thermal temporal noise (K)
    "netd": ("netd_K", (0.05, 0.1, 0.2, 0.4), {}),
    # thermal optics blur (PSF sigma, thermal pixels)
    "psf": ("psf_sigma_px", (1.3, 0.7, 2.0, 3.0, 4.0), {}),
    # fraction of burned-out ground under light ash (the RGB edge polarity flips there)
    "ash": ("ash_frac", (0.0, 0.15, 0.3, 0.5), {}),
    # sun elevation (deg): None = no cast shadows; lower = longer shadows, deeper shading
    "sun_elevation": ("sun_elev_deg", (None, 60.0, 30.0, 15.0), {}),
    # RGB exposure gain (over-exposure saturates, under-exposure crushes contrast)
    "exposure": ("rgb_exposure", (1.0, 0.6, 1.4, 1.8), {}),
}


def variation_scenario(
    axis: str, level: typing.Any, *, base: str = "calm", seed: int | None = None
) -> Scenario:
    """The scenario of one cell of a robustness table: ``base`` with the axis's knob at ``level``.

    ``level`` is usually one of the axis's levels, but any value the knob accepts will do. The
    axis's fixed knobs apply first; ``seed`` goes to :func:`sim.scenario` (it matters only for
    a base preset drawn per seed).

    Raises
    ------
    ScenarioError
        For an unknown axis or base, or a level the knob rejects.
    """
    if axis not in VARIATION_AXES:
        raise ScenarioError(
            f"unknown variation axis {axis!r}; choose one of {', '.join(VARIATION_AXES)}"
        )
    knob, _levels, fixed = VARIATION_AXES[axis]
    return scenario(base, seed=seed, **{**fixed, knob: level})
