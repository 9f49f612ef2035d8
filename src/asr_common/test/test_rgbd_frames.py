"""RGB-D frames from messages: every bad input is one reason, good frames decode and rectify exactly."""

from __future__ import annotations

import numpy as np
import pytest
from sensor_msgs.msg import CameraInfo

from asr_common.images import ImageFields, decode_colour, decode_depth
from asr_common.lens import lens_from, rectify
from asr_common.rgbd_frames import CameraInfoFields, Frame, FrameAssembler, FrameError, part_value

K = (50.0, 0.0, 31.5, 0.0, 50.0, 23.5, 0.0, 0.0, 1.0)
EYE = (np.eye(3), np.zeros(3))
HOLD = 5_000_000_000


def colour(w=64, h=48, encoding='rgb8') -> ImageFields:
    channels = 4 if encoding.endswith('a8') else 3
    data = np.arange(w * h * channels, dtype=np.uint32).astype(np.uint8).tobytes()
    return ImageFields(encoding, w, h, w * channels, data)


def depth(values: np.ndarray, encoding='16UC1') -> ImageFields:
    h, w = values.shape
    array = (values * 1000).astype('<u2') if encoding == '16UC1' else values.astype('<f4')
    return ImageFields(encoding, w, h, w * array.itemsize, array.tobytes())


def test_colour_encodings_agree() -> None:
    rgb = decode_colour(colour(encoding='rgb8'))
    raw = np.frombuffer(colour(encoding='bgra8').data, np.uint8).reshape(48, 64, 4)
    assert np.array_equal(decode_colour(colour(encoding='bgra8')), raw[..., [2, 1, 0]])
    assert rgb.shape == (48, 64, 3)


def test_depth_encodings_agree_and_invalid_values_become_zero() -> None:
    values = np.full((48, 64), 1.5, np.float32)
    assert np.allclose(decode_depth(depth(values, '16UC1')), decode_depth(depth(values, '32FC1')))
    values[0, :3] = [np.nan, np.inf, -np.inf]
    decoded = decode_depth(depth(values, '32FC1'))
    assert np.all(decoded[0, :3] == 0) and decoded[1, 1] == pytest.approx(1.5)


def assemble(colour_img, depth_img, *, pose_stamp=100, info=CameraInfoFields(K, (64, 48))) -> list:
    a = FrameAssembler(max_pose_age_ns=50, slop_ns=10, hold_ns=HOLD)
    if info is not None:
        a.add('info', 100, info, now_ns=0)
    a.add('pose', pose_stamp, EYE, now_ns=0)
    results = a.add('colour', 100, colour_img, now_ns=0) + a.add('depth', 100, depth_img, now_ns=0)
    results += a.add('pose', 1000, EYE, now_ns=0) if pose_stamp < 100 else []  # a later pose decides it
    return results + a.expire(now_ns=HOLD)  # what still waits for a part is dropped


def test_a_good_frame_matches_by_stamp() -> None:
    (frame,) = assemble(colour(), depth(np.full((48, 64), 2.0, np.float32)))
    assert isinstance(frame, Frame) and frame.stamp_ns == 100 and frame.intrinsics == (64, 48, 50.0, 50.0, 31.5, 23.5)


def test_intrinsics_scale_to_the_image_size() -> None:
    (frame,) = assemble(colour(32, 24), depth(np.full((24, 32), 2.0, np.float32)))
    assert frame.intrinsics[:2] == (32, 24) and frame.intrinsics[2:] == pytest.approx((25.0, 25.0, 15.5, 11.5))


@pytest.mark.parametrize(('case', 'phrase'), [
    ('all_nan', 'no valid pixel'), ('all_zero', 'no valid pixel'), ('sizes', 'but depth is'),
    ('encoding', "depth encoding 'mono16'"), ('colour_encoding', "colour encoding 'yuv422'"),
    ('no_info', 'no camera info has arrived within'), ('old_pose', 'away from the frame'),
    ('short', 'too few for its size'),
])
def test_bad_frames_give_one_reason(case: str, phrase: str) -> None:
    good_depth = depth(np.full((48, 64), 2.0, np.float32))
    args = {
        'all_nan': (colour(), depth(np.full((48, 64), np.nan, np.float32), '32FC1')),
        'all_zero': (colour(), depth(np.zeros((48, 64), np.float32))),
        'sizes': (colour(32, 24), good_depth),
        'encoding': (colour(), good_depth._replace(encoding='mono16')),
        'colour_encoding': (colour()._replace(encoding='yuv422'), good_depth),
        'no_info': (colour(), good_depth),
        'old_pose': (colour(), good_depth),
        'short': (colour()._replace(data=b'\x00' * 10), good_depth),
    }[case]
    kwargs = {'info': None} if case == 'no_info' else {'pose_stamp': -10_000} if case == 'old_pose' else {}
    (result,) = assemble(*args, **kwargs)
    assert isinstance(result, FrameError) and phrase in str(result)


def test_a_frame_waits_for_its_own_pose() -> None:
    a = FrameAssembler(max_pose_age_ns=50, slop_ns=10, hold_ns=HOLD)
    a.add('info', 100, CameraInfoFields(K, (64, 48)), now_ns=0)
    a.add('pose', 90, EYE, now_ns=0)  # before the frame: its own pose may still come
    good = depth(np.full((48, 64), 2.0, np.float32))
    assert a.add('colour', 100, colour(), now_ns=0) + a.add('depth', 100, good, now_ns=0) == []
    (frame,) = a.add('pose', 100, (np.eye(3), np.ones(3)), now_ns=0)
    assert np.array_equal(frame.position, np.ones(3))


def test_a_frame_whose_camera_info_comes_last_is_integrated() -> None:
    a = FrameAssembler(max_pose_age_ns=50, slop_ns=10, hold_ns=HOLD)
    good = depth(np.full((48, 64), 2.0, np.float32))
    assert a.add('colour', 100, colour(), now_ns=0) + a.add('depth', 100, good, now_ns=0) == []
    assert a.add('pose', 100, EYE, now_ns=1) + a.expire(now_ns=HOLD - 1) == []
    (frame,) = a.add('info', 100, CameraInfoFields(K, (64, 48)), now_ns=HOLD - 1)
    assert isinstance(frame, Frame) and a.pending == 0


def test_a_frame_through_a_distorting_lens_is_rectified_with_its_intrinsics_kept() -> None:
    lens = lens_from(model='rational_polynomial', d=[0.58, -2.65, 0.0006, -0.0003, 1.53, 0.46, -2.48, 1.46])
    values = np.full((48, 64), 2.0, np.float32)
    values[:, 40:] = 1.0
    (plain,) = assemble(colour(), depth(values))
    (frame,) = assemble(colour(), depth(values), info=CameraInfoFields(K, (64, 48), lens))
    assert frame.intrinsics == plain.intrinsics
    np.testing.assert_array_equal(frame.rgb, rectify(plain.rgb, plain.intrinsics, lens, nearest=False))
    np.testing.assert_array_equal(frame.depth, rectify(plain.depth, plain.intrinsics, lens, nearest=True))
    assert not np.array_equal(frame.rgb, plain.rgb)


def test_a_camera_info_whose_lens_cannot_be_undone_is_refused_with_its_model() -> None:
    info = CameraInfo(width=64, height=48, k=list(K), distortion_model='fisheye', d=[0.1, 0.0, 0.0, 0.0])
    with pytest.raises(ValueError, match="distortion model 'fisheye' is not one of plumb_bob, rational_polynomial"):
        part_value('info', info)
