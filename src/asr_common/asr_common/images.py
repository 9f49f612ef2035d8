"""sensor_msgs/Image payloads as arrays: colour as RGB uint8, depth as metres with 0 invalid.

No rclpy: callers hand over plain fields (encoding, size, step, bytes), as a node or a bag reader has them.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

COLOUR_ENCODINGS = {'rgb8': (3, (0, 1, 2)), 'bgr8': (3, (2, 1, 0)), 'rgba8': (4, (0, 1, 2)), 'bgra8': (4, (2, 1, 0))}
DEPTH_ENCODINGS = {'16UC1': np.dtype('<u2'), '32FC1': np.dtype('<f4')}


class ImageError(ValueError):
    """Why an image cannot be decoded."""


class ImageFields(NamedTuple):
    """The parts of a sensor_msgs/Image the mapping needs."""

    encoding: str
    width: int
    height: int
    step: int
    data: bytes
    is_bigendian: bool = False


def image_fields(message) -> ImageFields:
    """The fields of a sensor_msgs/Image, from rclpy or as rosbags decodes it from a bag."""
    return ImageFields(message.encoding, message.width, message.height, message.step, bytes(message.data),
                       bool(message.is_bigendian))


def _rows(image: ImageFields, bytes_per_pixel: int) -> np.ndarray:
    row = image.width * bytes_per_pixel
    if image.step < row or len(image.data) < image.step * image.height:
        raise ImageError(f'{image.encoding} image of {image.width}x{image.height} has step {image.step} and '
                         f'{len(image.data)} bytes, too few for its size')
    count = image.step * image.height
    buffer = np.frombuffer(image.data, dtype=np.uint8, count=count).reshape(image.height, image.step)
    return buffer[:, :row]


def decode_colour(image: ImageFields) -> np.ndarray:
    """RGB uint8 (H, W, 3) from rgb8, bgr8, rgba8 or bgra8."""
    if image.encoding not in COLOUR_ENCODINGS:
        raise ImageError(f"colour encoding '{image.encoding}' is not one of {', '.join(COLOUR_ENCODINGS)}")
    channels, order = COLOUR_ENCODINGS[image.encoding]
    pixels = _rows(image, channels).reshape(image.height, image.width, channels)
    return np.ascontiguousarray(pixels[..., list(order)])


def decode_depth(image: ImageFields) -> np.ndarray:
    """Metres (H, W) float32 from 16UC1 millimetres or 32FC1 metres; NaN, inf and 0 become 0 (invalid)."""
    if image.encoding not in DEPTH_ENCODINGS:
        raise ImageError(f"depth encoding '{image.encoding}' is not one of {', '.join(DEPTH_ENCODINGS)}")
    dtype = DEPTH_ENCODINGS[image.encoding].newbyteorder('>' if image.is_bigendian else '<')
    raw = _rows(image, dtype.itemsize).copy().view(dtype).reshape(image.height, image.width)
    metres = raw.astype(np.float32) / (1000.0 if image.encoding == '16UC1' else 1.0)
    metres[~np.isfinite(metres) | (metres < 0)] = 0.0
    return metres
