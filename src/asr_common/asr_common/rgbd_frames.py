"""From messages to checked, rectified RGB-D frames: decoding, pairing by stamp and the reasons a frame is dropped.

No rclpy: the mapping node, the headless runner and the bag tools hand over messages (rclpy's
or as rosbags decodes them) or their plain fields, with stamps in nanoseconds, and get a Frame
or a FrameError saying, in one sentence, why not.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from asr_common.geometry import Intrinsics, rotation_from_quaternion
from asr_common.images import ImageError, ImageFields, decode_colour, decode_depth, image_fields
from asr_common.lens import PINHOLE, Lens, lens_from, rectify
from asr_common.sync import Dropped, Matched, StampSync

FrameError = ImageError  # a decoding error is a reason to drop the frame like any other
PART_KINDS = ('colour', 'depth', 'info', 'pose')


class CameraInfoFields(NamedTuple):
    """What a frame takes of sensor_msgs/CameraInfo: K (row-major 3x3), the image size it is for, the lens."""

    k: tuple[float, ...]
    size: tuple[int, int]
    lens: Lens = PINHOLE


class Frame(NamedTuple):
    """A checked, rectified frame: RGB uint8 (H, W, 3), depth metres float32 (H, W) with 0 invalid, intrinsics, pose."""

    stamp_ns: int
    rgb: np.ndarray
    depth: np.ndarray
    intrinsics: Intrinsics  # of this image's size
    rotation: np.ndarray
    position: np.ndarray


def make_frame(*, stamp_ns: int, colour: ImageFields, depth: ImageFields, info: CameraInfoFields,
               rotation: np.ndarray, position: np.ndarray) -> Frame:
    """Check, decode and rectify one frame; its intrinsics are camera info's K at the image's size."""
    if (colour.width, colour.height) != (depth.width, depth.height):
        raise FrameError(f'colour is {colour.width}x{colour.height} but depth is {depth.width}x{depth.height}')
    rgb, metres = decode_colour(colour), decode_depth(depth)
    if not np.any(metres > 0):
        raise FrameError('the depth image has no valid pixel (all NaN, inf or zero)')
    k, info_size, lens = info
    fx, fy, cx, cy = k[0], k[4], k[2], k[5]
    if not (fx > 0 and fy > 0 and all(np.isfinite([fx, fy, cx, cy]))):
        raise FrameError('camera info has no valid intrinsics')
    if min(info_size) <= 0:
        raise FrameError(f'camera info is for a {info_size[0]}x{info_size[1]} image')
    camera = Intrinsics(width=info_size[0], height=info_size[1], fx=fx, fy=fy, cx=cx, cy=cy)
    intrinsics = camera.scaled(depth.width, depth.height)
    if not (np.all(np.isfinite(rotation)) and np.all(np.isfinite(position))):
        raise FrameError('the camera pose has NaN or infinite values')
    rgb, metres = rectify(rgb, intrinsics, lens, nearest=False), rectify(metres, intrinsics, lens, nearest=True)
    return Frame(stamp_ns=stamp_ns, rgb=rgb, depth=metres, intrinsics=intrinsics, rotation=rotation, position=position)


class FrameAssembler:
    """Pairs colour, depth, camera info and pose by stamp (asr_common.sync) into checked frames.

    Colour is the pivot; depth must lie within ``slop_ns`` of its stamp (the Azure Kinect
    stamps colour and depth captures apart), the pose within ``max_pose_age_ns``. Camera
    info is a state: a frame takes the latest one at or before its stamp (plus the slop),
    so that a camera info stream stalled by a DDS repair does not hold frames up. A frame
    whose parts have not all come waits up to ``hold_ns`` of arrival time, then is dropped
    with the reason; so is a depth image no colour came for.
    """

    LABELS = {'colour': 'frame', 'depth': 'depth image', 'info': 'camera info', 'pose': 'camera pose'}

    def __init__(self, *, max_pose_age_ns: int = 50_000_000, slop_ns: int = 10_000_000,
                 hold_ns: int = 30_000_000_000, keep: int = 256) -> None:
        self._sync = StampSync(pivot='colour', tolerances={'depth': slop_ns, 'info': slop_ns, 'pose': max_pose_age_ns},
                               states=('info',), hold_ns=hold_ns, labels=self.LABELS, unmatched=('depth',), keep=keep)

    @property
    def pending(self) -> int:
        """Colour images whose frame is not decided yet."""
        return self._sync.pending

    def add(self, kind: str, stamp_ns: int, value, *, now_ns: int) -> list[Frame | FrameError]:
        """Store one part (colour, depth: ImageFields; info: CameraInfoFields; pose: (rotation, position));
        return the frames, or reasons to drop them, that it decides."""
        return [self._frame(r) for r in self._sync.add(kind, stamp_ns, value, now_ns=now_ns)]

    def expire(self, *, now_ns: int) -> list[Frame | FrameError]:
        """Frames that have waited ``hold_ns`` by ``now_ns``: complete ones, or reasons."""
        return [self._frame(r) for r in self._sync.expire(now_ns=now_ns)]

    @staticmethod
    def _frame(result: Matched | Dropped) -> Frame | FrameError:
        if isinstance(result, Dropped):
            return FrameError(result.reason)
        parts = result.parts
        rotation, position = parts['pose']
        try:
            return make_frame(stamp_ns=result.stamp_ns, colour=parts['colour'], depth=parts['depth'],
                              info=parts['info'], rotation=rotation, position=position)
        except FrameError as exc:
            return exc


def part_value(kind: str, msg) -> object:
    """What the frame assembler keeps of one message (Image, CameraInfo or PoseStamped); ValueError for a pose with a
    degenerate orientation or a camera info whose lens cannot be undone."""
    if kind in ('colour', 'depth'):
        return image_fields(msg)
    if kind == 'info':
        return CameraInfoFields(tuple(msg.k), (msg.width, msg.height), lens_from(model=msg.distortion_model, d=msg.d))
    if kind == 'pose':
        o, q = msg.pose.position, msg.pose.orientation
        return rotation_from_quaternion(np.array([q.x, q.y, q.z, q.w])), np.array([o.x, o.y, o.z])
    raise KeyError(f'{kind!r} is not one of {", ".join(PART_KINDS)}')
