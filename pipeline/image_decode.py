"""Image planes as the pipeline takes them, from files' and ROS 2 messages' bytes.

The pipeline takes a single-channel 8- or 16-bit thermal plane and an 8-bit BGR colour image.
These functions turn what a recording holds into that, and are the one place the rules live
for both a frame directory (:mod:`pipeline.frames`) and a ROS 2 bag (:mod:`pipeline.bag`):

* :func:`thermal_plane`: a decoded image as the thermal plane (grey stored as colour is taken
  as grey; colour, or other depths, refused);
* :func:`from_ros_image`: ``sensor_msgs/Image`` fields (``encoding``, ``step``, ``is_bigendian``,
  row padding) to a plane: thermal ``mono16``/``16UC1``/``mono8``/``8UC1``; RGB ``rgb8``,
  ``bgr8``, ``rgba8``, ``bgra8``, ``8UC3`` (taken as BGR) and ``mono8``/``8UC1`` (grey, copied
  into three channels);
* :func:`from_ros_compressed`: ``sensor_msgs/CompressedImage`` (PNG, JPEG or TIFF, e.g.
  ``"png"``, ``"mono16; png compressed "``, ``"rgb8; jpeg compressed bgr8"``);
* :func:`check_sizes`: every frame the first frame's sizes.

Errors are :class:`ImageDecodeError` with a message that says what was wrong; callers prefix
the frame or topic and time.
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "RGB_ENCODINGS",
    "THERMAL_ENCODINGS",
    "ImageDecodeError",
    "check_sizes",
    "from_ros_compressed",
    "from_ros_image",
    "thermal_plane",
]

#: encoding -> (dtype, channels) a thermal topic may carry
THERMAL_ENCODINGS = {"mono16": ("u2", 1), "16UC1": ("u2", 1), "mono8": ("u1", 1), "8UC1": ("u1", 1)}
#: encoding -> (dtype, channels, channel order) an RGB topic may carry
RGB_ENCODINGS = {
    "bgr8": ("u1", 3, "bgr"),
    "8UC3": ("u1", 3, "bgr"),
    "rgb8": ("u1", 3, "rgb"),
    "bgra8": ("u1", 4, "bgr"),
    "rgba8": ("u1", 4, "rgb"),
    "mono8": ("u1", 1, "grey"),
    "8UC1": ("u1", 1, "grey"),
}
_COMPRESSED = ("png", "jpeg", "jpg", "tiff", "tif")


class ImageDecodeError(ValueError):
    """Image bytes are not an image the pipeline can take; the message says why."""


def thermal_plane(img: np.ndarray, what: str) -> np.ndarray:
    """``img`` as a single-channel 8/16-bit thermal plane (grey stored as colour accepted)."""
    if img.ndim == 3 and img.shape[2] >= 3 and np.array_equal(img[..., 0], img[..., 1]):
        img = img[..., 0]  # grey stored as colour
    if img.ndim != 2:
        raise ImageDecodeError(f"{what} must be single-channel")
    if img.dtype not in (np.uint8, np.uint16):
        raise ImageDecodeError(f"{what} must be 8- or 16-bit, got {img.dtype}")
    return np.ascontiguousarray(img)


def _supported(role: str) -> str:
    table = THERMAL_ENCODINGS if role == "thermal" else RGB_ENCODINGS
    return ", ".join(table)


def from_ros_image(
    role: str,
    *,
    encoding: str,
    height: int,
    width: int,
    step: int,
    is_bigendian: int,
    data: bytes,
) -> np.ndarray:
    """A ``sensor_msgs/Image``'s fields as the ``role`` ("thermal" or "rgb") plane."""
    if role == "thermal":
        if encoding not in THERMAL_ENCODINGS:
            raise ImageDecodeError(
                f"unknown encoding {encoding!r} for a thermal image (takes {_supported(role)})"
            )
        kind, channels = THERMAL_ENCODINGS[encoding]
        order = "grey"
    else:
        if encoding not in RGB_ENCODINGS:
            raise ImageDecodeError(
                f"unknown encoding {encoding!r} for an RGB image (takes {_supported(role)})"
            )
        kind, channels, order = RGB_ENCODINGS[encoding]
    size = int(kind[1])
    if height <= 0 or width <= 0:
        raise ImageDecodeError(f"image size {width}x{height} is empty")
    row_bytes = width * channels * size
    if step < row_bytes:
        raise ImageDecodeError(
            f"step {step} bytes does not hold a row of {width} {encoding} pixels "
            f"({row_bytes} bytes)"
        )
    needed = step * (height - 1) + row_bytes  # the last row's padding may be left out
    if len(data) < needed:
        raise ImageDecodeError(
            f"data holds {len(data)} bytes, {needed} needed for {height} rows of {step}"
        )
    dtype = np.dtype((">" if is_bigendian else "<") + kind)
    # rows by bytes, so any step (even an odd one for 16-bit pixels) is read right
    rows = np.lib.stride_tricks.as_strided(
        np.frombuffer(data, dtype=np.uint8, count=needed),
        shape=(height, row_bytes),
        strides=(step, 1),
        writeable=False,
    )
    pixels = np.ascontiguousarray(rows).view(dtype).reshape(height, width, channels)
    img = pixels.astype(dtype.newbyteorder("="), copy=False)
    if order == "grey":
        img = img[..., 0]
        if role == "thermal":
            return np.ascontiguousarray(img)
        return np.ascontiguousarray(np.repeat(img[..., None], 3, axis=2))
    img = img[..., 2::-1] if order == "rgb" else img[..., :3]
    return np.ascontiguousarray(img)


def from_ros_compressed(role: str, *, fmt: str, data: bytes) -> np.ndarray:
    """A ``sensor_msgs/CompressedImage`` as the ``role`` plane (colour as OpenCV reads a file)."""
    import cv2

    words = fmt.lower().replace(";", " ").split()
    if "compresseddepth" in words or not any(w in _COMPRESSED for w in words):
        raise ImageDecodeError(
            f"unknown compressed format {fmt!r} (takes png, jpeg or tiff; not compressedDepth)"
        )
    if not data:
        raise ImageDecodeError("compressed image has no data")
    buf = np.frombuffer(data, dtype=np.uint8)
    flags = cv2.IMREAD_UNCHANGED if role == "thermal" else cv2.IMREAD_COLOR
    img = cv2.imdecode(buf, flags)
    if img is None or img.size == 0:
        raise ImageDecodeError(f"compressed image ({fmt.strip() or 'no format'}) does not decode")
    if role == "thermal":
        return thermal_plane(img, "thermal image")
    if "compressed rgb8" in fmt.lower():  # the colour planes were stored in RGB order
        img = img[..., ::-1]
    return np.ascontiguousarray(img)


def check_sizes(
    thermal: np.ndarray,
    rgb: np.ndarray,
    expect_thermal: tuple[int, int] | None,
    expect_rgb: tuple[int, int] | None,
) -> None:
    """Every frame must have the first frame's sizes (when they are given)."""
    for what, img, want in (("thermal", thermal, expect_thermal), ("RGB", rgb, expect_rgb)):
        if want is not None and img.shape[:2] != want:
            raise ImageDecodeError(
                f"{what} size {img.shape[1]}x{img.shape[0]} differs from the first "
                f"frame's {want[1]}x{want[0]}"
            )
