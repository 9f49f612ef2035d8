"""Image messages as PNG files or one MP4 per topic; depth colour-mapped (turbo from 0 m, invalid black)."""

from __future__ import annotations

import errno
from pathlib import Path

import cv2
import numpy as np

from asr_common.images import COLOUR_ENCODINGS, DEPTH_ENCODINGS, ImageError, ImageFields, decode_colour, decode_depth


def image_fields(message) -> ImageFields:
    """The fields of a decoded sensor_msgs/Image."""
    return ImageFields(message.encoding, message.width, message.height, message.step, bytes(message.data),
                       bool(message.is_bigendian))


def to_bgr(fields: ImageFields, *, depth_max_m: float) -> np.ndarray:
    """An 8-bit BGR picture of a colour or depth image (what OpenCV writes)."""
    if fields.encoding in COLOUR_ENCODINGS:
        return np.ascontiguousarray(decode_colour(fields)[..., ::-1])
    if fields.encoding in DEPTH_ENCODINGS:
        metres = decode_depth(fields)
        scaled = np.clip(metres / depth_max_m * 255.0, 0, 255).astype(np.uint8)
        picture = cv2.applyColorMap(scaled, cv2.COLORMAP_TURBO)
        picture[metres <= 0] = 0
        return picture
    raise ImageError(f"image encoding '{fields.encoding}' is not one of "
                     f"{', '.join([*COLOUR_ENCODINGS, *DEPTH_ENCODINGS])}")


class ImageWriter:
    """Writes one topic's images into ``folder`` (PNGs) or ``folder.mp4``."""

    def __init__(self, folder: Path, *, video: bool, fps: float, depth_max_m: float) -> None:
        self._folder = folder
        self.video = video
        self._fps = fps
        self._depth_max_m = depth_max_m
        self._writer: cv2.VideoWriter | None = None
        self._size: tuple[int, int] | None = None

    def write(self, message, name: str) -> None:
        picture = to_bgr(image_fields(message), depth_max_m=self._depth_max_m)
        if not self.video:
            self._folder.mkdir(parents=True, exist_ok=True)
            if not cv2.imwrite(str(self._folder / f'{name}.png'), picture):
                raise OSError(errno.EIO, 'OpenCV could not write the PNG', str(self._folder / f'{name}.png'))
            return
        size = (picture.shape[1], picture.shape[0])
        if self._writer is None:
            self._folder.parent.mkdir(parents=True, exist_ok=True)
            self._writer = cv2.VideoWriter(str(self._folder.with_suffix('.mp4')), cv2.VideoWriter_fourcc(*'mp4v'),
                                           self._fps, size)
            self._size = size
        if size != self._size:
            raise ImageError(f'an image of {size[0]}x{size[1]} in a video of {self._size[0]}x{self._size[1]}')
        self._writer.write(picture)

    def close(self) -> None:
        if self._writer is not None:
            self._writer.release()
