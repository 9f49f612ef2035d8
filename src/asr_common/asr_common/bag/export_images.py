"""Image messages as PNG files or one MP4 per topic; depth colour-mapped (turbo from 0 m, invalid black).

The MP4 is H.264 (PyAV's libx264, yuv420p, the index up front) so that browsers and every player
open it; H.264 takes even sizes, so an odd last row or column is repeated.
"""

from __future__ import annotations

import errno
from fractions import Fraction
from pathlib import Path

import av
import cv2
import numpy as np

from asr_common.images import (
    COLOUR_ENCODINGS,
    DEPTH_ENCODINGS,
    ImageError,
    ImageFields,
    decode_colour,
    decode_depth,
    image_fields,
)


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


def write_png(path: Path, image: np.ndarray) -> None:
    """``image`` (BGR, or one channel of 8 or 16 bits) as a PNG at ``path``; OSError if OpenCV cannot write it."""
    if not cv2.imwrite(str(path), image):
        raise OSError(errno.EIO, 'OpenCV could not write the PNG', str(path))


class _H264:
    """One H.264 MP4 file, frame by frame."""

    def __init__(self, path: Path, *, fps: float, size: tuple[int, int]) -> None:
        self.size = size
        self._container = av.open(str(path), mode='w', options={'movflags': '+faststart'})
        self._stream = self._container.add_stream('libx264', rate=Fraction(fps).limit_denominator(1001))
        self._stream.width, self._stream.height = (side + side % 2 for side in size)
        self._stream.pix_fmt = 'yuv420p'
        self._stream.options = {'crf': '18'}

    def write(self, bgr: np.ndarray) -> None:
        even = np.pad(bgr, ((0, bgr.shape[0] % 2), (0, bgr.shape[1] % 2), (0, 0)), mode='edge')
        self._container.mux(self._stream.encode(av.VideoFrame.from_ndarray(even, format='bgr24')))

    def close(self) -> None:
        self._container.mux(self._stream.encode(None))
        self._container.close()


class ImageWriter:
    """Writes one topic's images into ``folder`` (PNGs) or ``folder.mp4``."""

    def __init__(self, folder: Path, *, video: bool, fps: float, depth_max_m: float) -> None:
        self._folder = folder
        self.video = video
        self._fps = fps
        self._depth_max_m = depth_max_m
        self._video: _H264 | None = None

    def write(self, message, name: str) -> None:
        picture = to_bgr(image_fields(message), depth_max_m=self._depth_max_m)
        if not self.video:
            self._folder.mkdir(parents=True, exist_ok=True)
            write_png(self._folder / f'{name}.png', picture)
            return
        size = (picture.shape[1], picture.shape[0])
        if self._video is None:
            self._folder.parent.mkdir(parents=True, exist_ok=True)
            self._video = _H264(self._folder.with_suffix('.mp4'), fps=self._fps, size=size)
        if size != self._video.size:
            width, height = self._video.size
            raise ImageError(f'an image of {size[0]}x{size[1]} in a video of {width}x{height}')
        self._video.write(picture)

    def close(self) -> None:
        if self._video is not None:
            self._video.close()
