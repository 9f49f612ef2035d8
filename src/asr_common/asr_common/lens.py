"""Lens distortion as sensor_msgs/CameraInfo carries it: rectifying a driver's images and distorting a twin's.

The Azure Kinect driver publishes unrectified images and a ``rational_polynomial`` model (k1, k2,
p1, p2, k3, k4, k5, k6); other drivers ``plumb_bob`` (k1, k2, p1, p2, k3). Rectified images keep
the pinhole K, as image_proc's rectification gives them when P's left block is K, so mapping,
skeleton and scoring go on with K. Colour is resampled bilinearly; depth by the nearest pixel,
which never blends a foreground depth with the background behind it. Where the lens saw nothing
(a rectified image's corners, 13 % of a Kinect 720P frame), depth is 0 and colour extends the
nearest pixel seen: a black border would darken every pixel that averages across the lens's edge
(bilinear here, area averaging when mapping shrinks a frame) while its depth is valid. Maps are
built once per lens and image size (OpenCV's initUndistortRectifyMap) and cached.
"""

from __future__ import annotations

from functools import lru_cache
from typing import NamedTuple

import cv2
import numpy as np

from asr_common.geometry import Intrinsics

MODELS = {'plumb_bob': 5, 'rational_polynomial': 8}


class LensError(ValueError):
    """A camera_info distortion this module cannot undo; the message says which and why."""


class Lens(NamedTuple):
    """A distortion model and its coefficients, in camera_info's order."""

    model: str
    coefficients: tuple[float, ...]

    @property
    def is_pinhole(self) -> bool:
        return not any(self.coefficients)


PINHOLE = Lens('plumb_bob', (0.0,) * 5)


def lens_from(*, model: str, d) -> Lens:
    """The lens of a camera_info's ``distortion_model`` and ``d``; LensError for what cannot be undone."""
    coefficients = tuple(float(c) for c in d)
    if not any(coefficients):
        return Lens(model or 'plumb_bob', coefficients)  # no distortion: any model name means none
    if model not in MODELS:
        raise LensError(f"distortion model '{model}' is not one of {', '.join(MODELS)}")
    if len(coefficients) != MODELS[model] or not np.all(np.isfinite(coefficients)):
        raise LensError(f"distortion model '{model}' takes {MODELS[model]} finite coefficients, not {list(d)}")
    return Lens(model, coefficients)


def _camera_matrix(k: Intrinsics) -> np.ndarray:
    return np.array([[k.fx, 0.0, k.cx], [0.0, k.fy, k.cy], [0.0, 0.0, 1.0]])


@lru_cache(maxsize=8)
def _rectify_maps(k: Intrinsics, lens: Lens) -> tuple[np.ndarray, np.ndarray]:
    """For each rectified pixel, where it lies in the distorted image."""
    matrix = _camera_matrix(k)
    return cv2.initUndistortRectifyMap(matrix, np.array(lens.coefficients), None, matrix, (k.width, k.height),
                                       cv2.CV_32FC1)


@lru_cache(maxsize=8)
def _distort_maps(k: Intrinsics, lens: Lens) -> tuple[np.ndarray, np.ndarray]:
    """For each distorted pixel, where it lies in the rectified image."""
    u, v = np.meshgrid(np.arange(k.width, dtype=np.float64), np.arange(k.height, dtype=np.float64))
    pixels = np.stack([u.ravel(), v.ravel()], axis=1).reshape(-1, 1, 2)
    matrix = _camera_matrix(k)
    rectified = cv2.undistortPoints(pixels, matrix, np.array(lens.coefficients), P=matrix).reshape(k.height, k.width, 2)
    return rectified[..., 0].astype(np.float32), rectified[..., 1].astype(np.float32)


def _resample(image: np.ndarray, maps: tuple[np.ndarray, np.ndarray], *, nearest: bool) -> np.ndarray:
    if nearest:
        return cv2.remap(image, maps[0], maps[1], cv2.INTER_NEAREST, borderMode=cv2.BORDER_CONSTANT, borderValue=0)
    return cv2.remap(image, maps[0], maps[1], cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)


def _check(image: np.ndarray, k: Intrinsics) -> None:
    if image.shape[:2] != (k.height, k.width):
        raise LensError(f'the image is {image.shape[1]}x{image.shape[0]} but the intrinsics are for '
                        f'{k.width}x{k.height}')


def rectify(image: np.ndarray, k: Intrinsics, lens: Lens, *, nearest: bool) -> np.ndarray:
    """The image a pinhole camera with ``k`` sees, from one taken through ``lens`` (see the module for the edges)."""
    _check(image, k)
    return image if lens.is_pinhole else _resample(image, _rectify_maps(k, lens), nearest=nearest)


@lru_cache(maxsize=8)
def field(k: Intrinsics, lens: Lens) -> np.ndarray:
    """The pixels of the rectified image that the lens sees (bool, height x width): where ``rectify`` gives depth."""
    seen = _resample(np.ones((k.height, k.width), np.uint8), _rectify_maps(k, lens), nearest=True) > 0
    seen.flags.writeable = False
    return seen


def distort(image: np.ndarray, k: Intrinsics, lens: Lens, *, nearest: bool) -> np.ndarray:
    """The image ``lens`` gives of what a pinhole camera with ``k`` sees (a simulated driver's raw image)."""
    _check(image, k)
    return image if lens.is_pinhole else _resample(image, _distort_maps(k, lens), nearest=nearest)
