"""From message fields to checked RGB-D frames: decoding, stamp matching and the reasons a frame is dropped.

No rclpy: the node hands over plain fields (encoding, size, step, bytes, stamps in
nanoseconds) and gets a Frame or a FrameError saying, in one sentence, why not.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

COLOUR_ENCODINGS = {'rgb8': (3, (0, 1, 2)), 'bgr8': (3, (2, 1, 0)), 'rgba8': (4, (0, 1, 2)), 'bgra8': (4, (2, 1, 0))}
DEPTH_ENCODINGS = {'16UC1': np.dtype('<u2'), '32FC1': np.dtype('<f4')}


class FrameError(ValueError):
    """Why a frame cannot be integrated."""


class ImageFields(NamedTuple):
    """The parts of a sensor_msgs/Image the mapping needs."""

    encoding: str
    width: int
    height: int
    step: int
    data: bytes
    is_bigendian: bool = False


class Frame(NamedTuple):
    """A checked frame: RGB uint8 (H, W, 3), depth metres float32 (H, W) with 0 invalid, intrinsics, pose."""

    stamp_ns: int
    rgb: np.ndarray
    depth: np.ndarray
    intrinsics: tuple[float, float, float, float]  # fx, fy, cx, cy of this image size
    rotation: np.ndarray
    position: np.ndarray


def _rows(image: ImageFields, bytes_per_pixel: int) -> np.ndarray:
    row = image.width * bytes_per_pixel
    if image.step < row or len(image.data) < image.step * image.height:
        raise FrameError(f'{image.encoding} image of {image.width}x{image.height} has step {image.step} and '
                         f'{len(image.data)} bytes, too few for its size')
    buffer = np.frombuffer(image.data, dtype=np.uint8, count=image.step * image.height).reshape(image.height, image.step)
    return buffer[:, :row]


def decode_colour(image: ImageFields) -> np.ndarray:
    """RGB uint8 (H, W, 3) from rgb8, bgr8, rgba8 or bgra8."""
    if image.encoding not in COLOUR_ENCODINGS:
        raise FrameError(f"colour encoding '{image.encoding}' is not one of {', '.join(COLOUR_ENCODINGS)}")
    channels, order = COLOUR_ENCODINGS[image.encoding]
    pixels = _rows(image, channels).reshape(image.height, image.width, channels)
    return np.ascontiguousarray(pixels[..., list(order)])


def decode_depth(image: ImageFields) -> np.ndarray:
    """Metres (H, W) float32 from 16UC1 millimetres or 32FC1 metres; NaN, inf and 0 become 0 (invalid)."""
    if image.encoding not in DEPTH_ENCODINGS:
        raise FrameError(f"depth encoding '{image.encoding}' is not one of {', '.join(DEPTH_ENCODINGS)}")
    dtype = DEPTH_ENCODINGS[image.encoding].newbyteorder('>' if image.is_bigendian else '<')
    raw = _rows(image, dtype.itemsize).copy().view(dtype).reshape(image.height, image.width)
    metres = raw.astype(np.float32) / (1000.0 if image.encoding == '16UC1' else 1.0)
    metres[~np.isfinite(metres) | (metres < 0)] = 0.0
    return metres


def make_frame(*, stamp_ns: int, colour: ImageFields, depth: ImageFields, k: tuple[float, ...], info_size: tuple[int, int],
               rotation: np.ndarray, position: np.ndarray) -> Frame:
    """Check and decode one frame; intrinsics from camera info ``k`` (row-major 3x3) of an image ``info_size``."""
    if (colour.width, colour.height) != (depth.width, depth.height):
        raise FrameError(f'colour is {colour.width}x{colour.height} but depth is {depth.width}x{depth.height}')
    rgb, metres = decode_colour(colour), decode_depth(depth)
    if not np.any(metres > 0):
        raise FrameError('the depth image has no valid pixel (all NaN, inf or zero)')
    fx, fy, cx, cy = k[0], k[4], k[2], k[5]
    if not (fx > 0 and fy > 0 and all(np.isfinite([fx, fy, cx, cy]))):
        raise FrameError('camera info has no valid intrinsics')
    sx, sy = depth.width / info_size[0], depth.height / info_size[1]
    intrinsics = (fx * sx, fy * sy, (cx + 0.5) * sx - 0.5, (cy + 0.5) * sy - 0.5)
    if not (np.all(np.isfinite(rotation)) and np.all(np.isfinite(position))):
        raise FrameError('the camera pose has NaN or infinite values')
    return Frame(stamp_ns, rgb, metres, intrinsics, rotation, position)


class FrameAssembler:
    """Matches colour, depth and pose by stamp; keeps the latest camera info.

    A frame is decided once a pose at or after its stamp has arrived: it takes the nearest
    pose if that is within ``max_pose_age_ns`` and is dropped with the reason otherwise.
    """

    def __init__(self, *, max_pose_age_ns: int = 50_000_000, keep: int = 64) -> None:
        self._max_pose_age_ns = max_pose_age_ns
        self._keep = keep
        self.colour: dict[int, ImageFields] = {}
        self.depth: dict[int, ImageFields] = {}
        self.poses: dict[int, tuple[np.ndarray, np.ndarray]] = {}
        self.info: tuple[tuple[float, ...], tuple[int, int]] | None = None

    def add(self, kind: str, stamp_ns: int, value) -> list[Frame | FrameError]:
        """Store one message; return the frames (or reasons to drop them) it completes."""
        if kind == 'info':
            self.info = value
            return []
        table = {'colour': self.colour, 'depth': self.depth, 'pose': self.poses}[kind]
        table[stamp_ns] = value
        while len(table) > self._keep:
            del table[min(table)]
        return self._complete()

    def _complete(self) -> list[Frame | FrameError]:
        results: list[Frame | FrameError] = []
        for stamp in sorted(set(self.colour) & set(self.depth)):
            if not self.poses:
                continue
            if max(self.poses) < stamp:
                continue  # a pose at or after the frame may still come (cameras publish it after the images)
            colour, depth = self.colour.pop(stamp), self.depth.pop(stamp)
            nearest = min(self.poses, key=lambda s: abs(s - stamp))
            if abs(nearest - stamp) > self._max_pose_age_ns:
                results.append(FrameError(f'the nearest pose is {abs(nearest - stamp) / 1e9:.3f} s away from the frame'))
            elif self.info is None:
                results.append(FrameError('no camera info has arrived yet'))
            else:
                rotation, position = self.poses[nearest]
                try:
                    results.append(make_frame(stamp_ns=stamp, colour=colour, depth=depth, k=self.info[0],
                                              info_size=self.info[1], rotation=rotation, position=position))
                except FrameError as exc:
                    results.append(exc)
        return results
