"""Perception: the Thermal–RGB fusion pipeline, its ablations and baselines.

Stages (paper, Method A–E and Appendix A), each a pure function over numpy arrays:

========================  ==========================================================
``pipeline.sense``        radiometric scaling with percentile tail clipping, luminance
``pipeline.thermal``      Otsu on a cropped histogram, ambient gap (above the coldest
                          mode), mask logits + EMA, open–close, hole filling, contours
``pipeline.front``        stages A–B per frame; the sub-pixel thermal boundary at the
                          steepest fall of temperature across the mask's contour
``pipeline.band``         the rectified band around the thermal boundary
``pipeline.edges``        separable Sobel, direction table, NMS, hysteresis
``pipeline.fuse``         sparse RGB edge evidence with polarity, gated selection,
                          pruning, bridging, carry-over, fallback
``pipeline.register``     the residual thermal → RGB misregistration (shift, rotation,
                          common offset) measured from the fire's edge, per frame
``pipeline.simplify``     RDP (ε = k·GSD), corner veto, L_min, angle bounds, cap K
``pipeline.rdp``          Ramer–Douglas–Peucker, open and closed (the project's only one)
``pipeline.geodesy``      ENU ↔ WGS84 on pymap3d (the project's only one)
``pipeline.baselines``    otsu-fill, rgb-only, canny-contours, snake, grabcut
``pipeline.metrics``      IoU, boundary F1, Hausdorff 95, jitter, ``fill_polylines``
``pipeline.camera``       pinhole ground-plane camera model
``pipeline.core``         ``Pipeline``: the modes, stage C–E orchestration, world output
``pipeline.frames``       recorded frame directories (I/O, outside the stages)
``pipeline.calibration``  the calibration of a camera pair (frames.json, YAML/JSON files)
``pipeline.image_decode`` image planes from files' and ROS 2 Image/CompressedImage bytes
``pipeline.bag``          ROS 2 bags in MCAP as frames (I/O, outside the stages)
``pipeline.bag_frames``   a bag's messages as frames: stamps, pairing, images, pose
``pipeline.bag_sync``     pairing thermal, RGB and poses by stamp (sans-I/O)
``pipeline.ros_pose``     camera poses from PoseStamped/Odometry/NavSatFix, and back
``pipeline.bag_write``    frames as a ROS 2 MCAP bag (tests, benchmarks)
``pipeline.perceive``     one perceive run over a source, writing what was perceived
``pipeline.cli``          ``emberline perceive SOURCE [--mode NAME] --out OUT``
========================  ==========================================================

``Pipeline(config, mode).process(...) -> Perimeter`` runs one frame pair. Attributes are
loaded on first use so that ``import pipeline.camera`` and the CLI stay light.
"""

import lazy_loader

__getattr__, __dir__, __all__ = lazy_loader.attach(
    __name__,
    submodules=["metrics"],
    submod_attrs={
        "config": ["MODES", "ConfigError", "PipelineConfig"],
        "perimeter": ["Perimeter", "PipelineInputError"],
        "core": ["Pipeline"],
        "state": ["PipelineState"],
        "geodesy": ["GeoOrigin", "enu_to_wgs84"],
    },
)
