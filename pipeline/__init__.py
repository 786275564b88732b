"""Perception: the Thermal–RGB fusion pipeline, its ablations and baselines.

Stages (paper, Method A–E and Appendix A), each a pure function over numpy arrays:

========================  ==========================================================
``pipeline.sense``        radiometric scaling with percentile tail clipping, luminance
``pipeline.thermal``      Otsu on a cropped histogram, ambient gap, mask logits + EMA,
                          open–close, hole filling, outer contours, seeds
``pipeline.front``        stages A–B per frame and the sub-pixel thermal boundary
``pipeline.band``         the rectified band around the thermal boundary
``pipeline.edges``        separable Sobel, direction table, NMS, hysteresis
``pipeline.fuse``         gated edge support, pruning, bridging, carry-over, fallback
``pipeline.simplify``     RDP (ε = k·GSD), corner veto, L_min, angle bounds, cap K
``pipeline.baselines``    rgb-only, canny-contours, snake, grabcut
``pipeline.metrics``      IoU, boundary F1, Hausdorff 95, jitter, ``fill_polylines``
``pipeline.camera``       pinhole ground-plane camera model
``pipeline.core``         ``Pipeline``: the modes, stage C–E orchestration, world output
``pipeline.frames``       recorded frame directories (I/O, outside the stages)
``pipeline.cli``          ``emberline perceive DIR [--mode NAME] --out OUT``
========================  ==========================================================

``Pipeline(config, mode).process(...) -> Perimeter`` runs one frame pair. Attributes are
loaded on first use so that ``import pipeline.camera`` and the CLI stay light.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

__all__ = [
    "MODES",
    "ConfigError",
    "GeoOrigin",
    "Perimeter",
    "Pipeline",
    "PipelineConfig",
    "PipelineInputError",
    "PipelineState",
    "enu_to_wgs84",
    "metrics",
]

_LAZY = {
    "MODES": "pipeline.config",
    "ConfigError": "pipeline.config",
    "PipelineConfig": "pipeline.config",
    "Perimeter": "pipeline.perimeter",
    "PipelineInputError": "pipeline.perimeter",
    "Pipeline": "pipeline.core",
    "PipelineState": "pipeline.state",
    "GeoOrigin": "pipeline.geodesy",
    "enu_to_wgs84": "pipeline.geodesy",
}

if TYPE_CHECKING:
    from . import metrics
    from .config import MODES, ConfigError, PipelineConfig
    from .core import Pipeline
    from .geodesy import GeoOrigin, enu_to_wgs84
    from .perimeter import Perimeter, PipelineInputError
    from .state import PipelineState


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        value = getattr(importlib.import_module(_LAZY[name]), name)
        globals()[name] = value
        return value
    if name == "metrics":
        return importlib.import_module("pipeline.metrics")
    raise AttributeError(f"module 'pipeline' has no attribute {name!r}")
