"""asr_bag_export --dataset on the committed sample bag: the capture loads back with the bag's poses and intrinsics."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import cv2
import numpy as np
import pytest
from rosbags.highlevel import AnyReader

sys.path.insert(0, str(Path(__file__).resolve().parent / 'support'))
from processes import ROOT  # noqa: E402

from asr_common.geometry import rotation_from_quaternion  # noqa: E402
from asr_common.images import decode_colour, decode_depth, image_fields  # noqa: E402

SAMPLE = ROOT / 'bags' / 'sample_episode'
NERFSTUDIO_TO_OPENCV = np.diag([1.0, -1.0, -1.0, 1.0])  # nerfstudio's camera y up, z back -> OpenCV's y down, z forward


def run(*argv: str) -> subprocess.CompletedProcess:
    return subprocess.run(list(argv), capture_output=True, text=True, timeout=300)


def stamp_of(msg) -> int:
    return msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec


def bag_messages(topic: str) -> dict[int, object]:
    """The topic's messages by header stamp."""
    with AnyReader([SAMPLE]) as reader:
        wanted = [c for c in reader.connections if c.topic == topic]
        messages = (reader.deserialize(raw, c.msgtype) for c, _, raw in reader.messages(connections=wanted))
        return {stamp_of(msg): msg for msg in messages}


@pytest.fixture(scope='module')
def dataset(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp('dataset') / 'capture'
    result = run('asr_bag_export', str(SAMPLE), '--dataset', '--output', str(out))
    assert result.returncode == 0, result.stderr
    assert f'Wrote 60 frames under {out}' in result.stdout
    return out


def test_the_transforms_hold_the_bags_intrinsics_and_every_frames_camera_pose(dataset: Path) -> None:
    transforms = json.loads((dataset / 'transforms.json').read_text())
    info = next(iter(bag_messages('/rgb/camera_info').values()))
    assert transforms['camera_model'] == 'OPENCV' and (transforms['w'], transforms['h']) == (info.width, info.height)
    assert [transforms[k] for k in ('fl_x', 'fl_y', 'cx', 'cy')] == pytest.approx(info.k[[0, 4, 2, 5]].tolist())
    poses = bag_messages('/camera_pose')
    assert len(transforms['frames']) == 60
    for frame in transforms['frames']:
        stamp = int(Path(frame['file_path']).stem)
        pose = poses[stamp].pose  # the sample's poses carry their frame's stamp
        opencv = np.array(frame['transform_matrix']) @ NERFSTUDIO_TO_OPENCV  # how gsplat's parser reads it
        q = pose.orientation
        assert np.allclose(opencv[:3, :3], rotation_from_quaternion(np.array([q.x, q.y, q.z, q.w])), atol=1e-9)
        assert np.allclose(opencv[:3, 3], [pose.position.x, pose.position.y, pose.position.z], atol=1e-9)
        assert np.allclose(opencv[3], [0, 0, 0, 1])


def test_images_and_16_bit_millimetre_depth_are_the_bags_frames(dataset: Path) -> None:
    colours, depths = bag_messages('/rgb/image_raw'), bag_messages('/depth_to_rgb/image_raw')
    frames = json.loads((dataset / 'transforms.json').read_text())['frames']
    for frame in frames[::7]:
        stamp = int(Path(frame['file_path']).stem)
        rgb = cv2.imread(str(dataset / frame['file_path']), cv2.IMREAD_UNCHANGED)[..., ::-1]
        depth = cv2.imread(str(dataset / frame['depth_file_path']), cv2.IMREAD_UNCHANGED)
        assert depth.dtype == np.uint16 and rgb.dtype == np.uint8
        assert np.array_equal(rgb, decode_colour(image_fields(colours[stamp])))  # the sample's pinhole: no resampling
        metres = decode_depth(image_fields(depths[stamp]))
        assert np.array_equal(depth, np.rint(metres * 1000).astype(np.uint16))


def test_the_tum_trajectory_has_one_line_per_frame_in_stamp_order(dataset: Path) -> None:
    lines = [line.split() for line in (dataset / 'trajectory.tum').read_text().splitlines() if not line.startswith('#')]
    frames = json.loads((dataset / 'transforms.json').read_text())['frames']
    assert len(lines) == len(frames) == 60
    stamps = [float(line[0]) for line in lines]
    assert stamps == sorted(stamps)
    for line, frame in zip(lines, frames):
        assert float(line[0]) == pytest.approx(int(Path(frame['file_path']).stem) / 1e9, abs=1e-9)
        assert np.allclose([float(v) for v in line[1:4]], np.array(frame['transform_matrix'])[:3, 3], atol=1e-6)
        quaternion = np.array([float(v) for v in line[4:]])
        opencv = np.array(frame['transform_matrix']) @ NERFSTUDIO_TO_OPENCV
        assert np.allclose(rotation_from_quaternion(quaternion), opencv[:3, :3], atol=1e-6)


def test_every_nth_frame_and_bad_input(tmp_path: Path) -> None:
    result = run('asr_bag_export', str(SAMPLE), '--dataset', '--every', '10', '--output', str(tmp_path / 'tenth'))
    assert result.returncode == 0, result.stderr
    assert len(json.loads((tmp_path / 'tenth' / 'transforms.json').read_text())['frames']) == 6
    result = run('asr_bag_export', str(SAMPLE), '--dataset', '--output', str(tmp_path / 'o'),
                 '--frame-topics', '/rgb/image_raw', '/depth_to_rgb/image_raw', '/rgb/camera_info', '/no_pose')
    assert result.returncode == 2 and "has no /no_pose topic, which a frame needs" in result.stderr
    assert not (tmp_path / 'o').exists()  # nothing written
    result = run('asr_bag_export', str(SAMPLE), '--dataset', '--every', '0', '--output', str(tmp_path / 'o'))
    assert result.returncode == 2 and '--every must be at least 1' in result.stderr and not (tmp_path / 'o').exists()
    result = run('asr_bag_export', str(SAMPLE), '--dataset', '--topics', '/rgb/image_raw', '-o', str(tmp_path / 'o'))
    assert result.returncode == 2 and '--topics does not go with --dataset' in result.stderr
    assert not (tmp_path / 'o').exists()
