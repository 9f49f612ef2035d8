"""Lens distortion: a point seen through the lens lands, after rectification, where the pinhole camera sees it."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from asr_common.geometry import pinhole
from asr_common.lens import PINHOLE, LensError, distort, field, lens_from, rectify

# An Azure Kinect colour camera's rational_polynomial lens (coefficients of the size one reads in its camera_info).
KINECT = lens_from(model='rational_polynomial', d=[0.58, -2.65, 0.0006, -0.0003, 1.53, 0.46, -2.48, 1.46])
CAMERA = pinhole(width=160, height=120, hfov_deg=90.0, vfov_deg=70.0)


def smooth_image() -> np.ndarray:
    v, u = np.mgrid[0:CAMERA.height, 0:CAMERA.width]
    rgb = np.stack([128 + 100 * np.sin(u / 9.0), 128 + 100 * np.cos(v / 7.0), 128 + 60 * np.sin((u + v) / 11.0)], -1)
    return rgb.astype(np.uint8)


def test_a_point_near_the_corner_lands_where_the_pinhole_camera_sees_it() -> None:
    k = np.array([[CAMERA.fx, 0, CAMERA.cx], [0, CAMERA.fy, CAMERA.cy], [0, 0, 1]])
    point = np.array([[0.8, 0.55, 1.0]])  # towards the bottom-right corner, where the lens bends most
    seen, _ = cv2.projectPoints(point, np.zeros(3), np.zeros(3), k, np.array(KINECT.coefficients))
    u, v = np.round(seen.ravel()).astype(int)
    raw = np.zeros((CAMERA.height, CAMERA.width), np.float32)
    raw[v - 1:v + 2, u - 1:u + 2] = 1.0
    rectified = rectify(raw, CAMERA, KINECT, nearest=False)
    got_v, got_u = np.unravel_index(np.argmax(rectified), rectified.shape)
    expected = (k @ point[0])[:2] / point[0, 2]
    assert np.hypot(*(expected - seen.ravel())) > 3.0  # the lens moves it by some pixels
    assert np.hypot(got_u - expected[0], got_v - expected[1]) <= 1.0


def test_rectifying_a_distorted_image_gives_the_pinhole_image_back() -> None:
    truth = smooth_image()
    raw = distort(truth, CAMERA, KINECT, nearest=False)
    back = rectify(raw, CAMERA, KINECT, nearest=False)
    inner = (slice(15, -15), slice(20, -20))
    error = np.abs(back[inner].astype(float) - truth[inner]).mean()
    assert np.abs(raw[inner].astype(float) - truth[inner]).mean() > 5 * error  # the raw image is off
    assert error < 3.0


def test_depth_is_resampled_by_the_nearest_pixel_and_never_blended() -> None:
    depth = np.full((CAMERA.height, CAMERA.width), 4.0, np.float32)
    depth[:, 80:] = 1.0  # a foreground edge
    raw = distort(depth, CAMERA, KINECT, nearest=True)
    rectified = rectify(raw, CAMERA, KINECT, nearest=True)
    assert set(np.unique(rectified)) <= {0.0, 1.0, 4.0}
    assert np.mean(rectified[20:-20, 30:70] == 4.0) > 0.99 and np.mean(rectified[20:-20, 90:130] == 1.0) > 0.99


def test_colour_where_the_lens_saw_nothing_extends_the_edge_and_depth_there_is_zero() -> None:
    grey = np.full((CAMERA.height, CAMERA.width, 3), 200, np.uint8)
    depth = rectify(np.full((CAMERA.height, CAMERA.width), 2.0, np.float32), CAMERA, KINECT, nearest=True)
    colour = rectify(grey, CAMERA, KINECT, nearest=False)
    assert 0.05 < np.mean(depth == 0) < 0.5  # the corners
    assert np.all(colour == 200)  # a black border would darken the pixels along the lens's edge


def test_a_pinhole_lens_leaves_the_image_alone() -> None:
    image = smooth_image()
    assert rectify(image, CAMERA, lens_from(model='', d=[]), nearest=False) is image
    assert distort(image, CAMERA, PINHOLE, nearest=False) is image
    assert lens_from(model='equidistant', d=[0, 0, 0, 0]).is_pinhole  # zero coefficients: no distortion to undo


def test_lenses_it_cannot_undo_are_refused_in_one_sentence() -> None:
    with pytest.raises(LensError, match="distortion model 'equidistant' is not one of plumb_bob, rational_polynomial"):
        lens_from(model='equidistant', d=[0.1, 0, 0, 0])
    with pytest.raises(LensError, match="'plumb_bob' takes 5 finite coefficients"):
        lens_from(model='plumb_bob', d=[0.1, 0.0, 0.0])
    with pytest.raises(LensError, match='takes 8 finite coefficients'):
        lens_from(model='rational_polynomial', d=[float('nan')] * 8)
    with pytest.raises(LensError, match='the image is 10x10 but the intrinsics are for 160x120'):
        rectify(np.zeros((10, 10)), CAMERA, KINECT, nearest=True)


def test_the_lens_field_is_where_rectified_depth_is_valid() -> None:
    depth = rectify(np.full((CAMERA.height, CAMERA.width), 2.0, np.float32), CAMERA, KINECT, nearest=True)
    assert np.array_equal(field(CAMERA, KINECT), depth > 0)
